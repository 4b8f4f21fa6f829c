"""The expression library: named expressions (``data/expressions.csv``) and definitions (``data/words.fr``).

A :class:`Library` maps names to either an :class:`Expression` (a FacialState with a description and a
source note) or a :class:`~facerender.language.Definition` (a parametrised sentence). Users add their own
with :meth:`Library.load` (a ``.csv`` in the packaged format, or a definitions file in the language).
"""
from __future__ import annotations

import csv
import difflib
import io
import re
import threading
from dataclasses import dataclass
from functools import lru_cache
from importlib import resources
from pathlib import Path
from typing import Iterable, Union

from .errors import FacerenderError
from .language import Definition, LanguageError, functions, parse_definition, parse_literal

MAX_FILE_BYTES = 2_000_000
CSV_COLUMNS = ("name", "kind", "description", "faps", "source")
RESERVED = frozenset({"blend", "facs"})


@dataclass(frozen=True)
class Expression:
    """A named facial state with a one-line description and where its values come from."""

    name: str
    state: object  # facerender.algebra.FacialState
    description: str
    source: str
    kind: str = "user"  # basic, viseme, other, au, user
    origin: str = ""  # file and line it was read from


Entry = Union[Expression, Definition]


_PARSE_LOCK = threading.Lock()


class _Pending:
    """An entry of the packaged library read but not parsed yet: it is parsed the first time it is looked up,
    so a sentence pays only for the names it uses (one word of 60 for ``render joy``). Copies of a library
    share it, and with it the parsed entry. ``kind`` ("expression"/"definition") is known before parsing."""

    __slots__ = ("kind", "_make", "_entry")

    def __init__(self, kind: str, make) -> None:
        self.kind = kind
        self._make = make
        self._entry: Entry | None = None

    def resolve(self) -> Entry:
        entry = self._entry
        if entry is None:
            with _PARSE_LOCK:  # two threads looking up one word parse it once (and never see _make gone)
                if self._entry is None:
                    self._entry = self._make()
                    self._make = None
                entry = self._entry
        return entry


def _resolved(entry):
    return entry.resolve() if isinstance(entry, _Pending) else entry


class Library:
    """Names a sentence can use: expressions and definitions, in the order they were added."""

    def __init__(self) -> None:
        self._entries: dict[str, Entry] = {}
        self._origins: dict[str, str] = {}

    # -- reading
    def lookup(self, name: str) -> Entry | None:
        """The expression or definition called ``name``, or None."""
        return _resolved(self._entries.get(name))

    def __contains__(self, name: str) -> bool:
        return name in self._entries

    def __getitem__(self, name: str) -> Entry:
        entry = self._entries.get(name)
        if entry is None:
            close = difflib.get_close_matches(name, list(self._entries), n=3, cutoff=0.6)
            hint = f"; did you mean {', '.join(close)}?" if close else ""
            raise LanguageError(f"unknown name {name!r}{hint}")
        return _resolved(entry)

    def names(self) -> tuple[str, ...]:
        """All names, packaged ones first, in the order they were defined."""
        return tuple(self._entries)

    def expressions(self) -> tuple[Expression, ...]:
        return tuple(e for e in map(_resolved, self._entries.values()) if isinstance(e, Expression))

    def definitions(self) -> tuple[Definition, ...]:
        return tuple(e for e in map(_resolved, self._entries.values()) if isinstance(e, Definition))

    def describe(self, name: str) -> str:
        """The one-line description of ``name`` (for a definition, its comment, else its text)."""
        entry = self[name]
        if isinstance(entry, Expression):
            return entry.description
        return entry.description or " ".join(entry.text.split())

    def state(self, name: str):
        """The FacialState of a named expression or of a definition without parameters."""
        from .language import evaluate

        return evaluate(name, library=self)

    def __getstate__(self) -> dict:
        """Pickled (sent to another process) or deep-copied with every entry parsed: a pending entry holds a
        function that only this process can run."""
        state = dict(self.__dict__)
        state["_entries"] = {n: _resolved(e) for n, e in self._entries.items()}
        return state

    def copy(self) -> "Library":
        new = Library()
        new._entries = dict(self._entries)
        new._origins = dict(self._origins)
        return new

    # -- adding
    def _add(self, name: str, entry: Entry, origin: str, *, text: str | None = None, line: int | None = None,
             column: int | None = None, source: str | None = None, line_offset: int = 0) -> None:
        if name in RESERVED or name in functions():
            raise LanguageError(f"{name!r} is a keyword of the language and cannot be defined", text=text,
                                line=line, column=column, source=source, line_offset=line_offset)
        if name in self._entries:
            raise LanguageError(f"{name!r} is already defined ({self._origins[name]}); choose another name",
                                text=text, line=line, column=column, source=source, line_offset=line_offset)
        self._entries[name] = entry
        self._origins[name] = origin

    def add_expression(self, name: str, state, description: str = "", source: str = "",
                       kind: str = "user") -> "Library":
        """Add a named state built in Python (``state`` is a FacialState)."""
        from .algebra import FacialState

        if not isinstance(state, FacialState):
            raise LanguageError(f"expression {name!r}: a FacialState is needed, not {type(state).__name__}")
        _check_name(name)
        self._add(name, Expression(name, state, description, source, kind, "Python"), "added from Python")
        return self

    def add_pending_expression(self, name: str, make_state, description: str = "", source: str = "",
                               kind: str = "user") -> "Library":
        """Add a named state that ``make_state()`` builds when the name is first used (for tables of many
        words, of which a sentence uses few); the result is checked as ``add_expression`` checks it."""
        _check_name(name)

        def make() -> Expression:
            from .algebra import FacialState

            state = make_state()
            if not isinstance(state, FacialState):
                raise LanguageError(f"expression {name!r}: a FacialState is needed, not {type(state).__name__}")
            return Expression(name, state, description, source, kind, "Python")

        self._add(name, _Pending("expression", make), "added from Python")
        return self

    def define(self, text: str, description: str = "") -> "Library":
        """Add one definition written in the language, e.g. ``"grin(w=1) = w * smile[mouth]"``."""
        self._add_definitions([parse_definition(text, description=description)], origin="added from Python")
        return self

    def load(self, path: str | Path) -> "Library":
        """Add the expressions (``.csv``) or definitions (any other file) of a user file; returns self."""
        path = Path(path)
        try:
            size = path.stat().st_size
            if size > MAX_FILE_BYTES:
                raise LanguageError(f"{path}: the library file is {size:,} bytes; the limit is {MAX_FILE_BYTES:,}")
            text = path.read_text(encoding="utf-8")
        except FileNotFoundError:
            raise LanguageError(f"library file not found: {path}") from None
        except IsADirectoryError:
            raise LanguageError(f"{path} is a directory, not a library file") from None
        except UnicodeDecodeError as exc:
            raise LanguageError(f"{path}: not UTF-8 text ({exc.reason} at byte {exc.start})") from None
        except OSError as exc:
            raise LanguageError(f"cannot read library file {path}: {exc.strerror}") from None
        if path.suffix.lower() == ".csv":
            self._load_csv(text, str(path))
        else:
            self.load_text(text, str(path))
        return self

    def load_text(self, text: str, source: str = "<definitions>") -> "Library":
        """Add the definitions written in ``text`` (the syntax of ``words.fr``)."""
        self._add_definitions(list(split_definitions(text, source)), origin=source)
        return self

    def _add_definitions(self, definitions: list[Definition], origin: str) -> None:
        trial = self.copy()  # a bad file leaves the library as it was
        for d in definitions:
            where = f"{d.source}, line {d.line_offset + 1}" if d.source else origin
            trial._add(d.name, d, where, text=d.text, line=1, column=1, source=d.source,
                       line_offset=d.line_offset)
        for d in definitions:
            trial._check_names(d)
        trial._check_recursion({d.name for d in definitions})
        self._entries, self._origins = trial._entries, trial._origins

    def _check_names(self, d: Definition) -> None:
        """Every name a definition uses must exist (checked at load, so a typo is found early)."""
        params = {p.name for p in d.params}
        for tree in [d.body] + [p.default for p in d.params if p.default is not None]:
            for node in tree.iter_subtrees():
                if node.data not in ("name", "call"):
                    continue
                tok = node.children[0]
                name = str(tok)
                if name in params and node.data == "name":
                    continue
                if node.data == "call" and name not in params and name in functions():
                    continue  # a function of the language (fap, envelope, ...)
                if name not in self._entries:
                    close = difflib.get_close_matches(name, list(self._entries) + sorted(params), n=3, cutoff=0.6)
                    hint = f"; did you mean {', '.join(close)}?" if close else ""
                    raise LanguageError(f"definition {d.name!r} uses unknown name {name!r}{hint}", text=d.text,
                                        line=tok.line, column=tok.column, source=d.source,
                                        line_offset=d.line_offset)

    def _check_recursion(self, new: set[str]) -> None:
        """A definition that reaches itself (directly or through others) is an error, found at load time.

        Only the ``new`` definitions can close a cycle: those already in the library were checked when they
        came, and none of them can use a name defined after it (a name is never defined twice); so the walk
        stays among the new ones, and the packaged words need not be parsed for it."""
        defs = {n: e for n, e in self._entries.items() if n in new and isinstance(e, Definition)}
        graph = {n: sorted(u for u in d.names_used() if u in defs) for n, d in defs.items()}
        state: dict[str, int] = {}  # 1 = on the path, 2 = done
        for root in graph:
            if state.get(root):
                continue
            path, stack = [root], [iter(graph[root])]
            state[root] = 1
            while stack:
                nxt = next(stack[-1], None)
                if nxt is None:
                    state[path.pop()] = 2
                    stack.pop()
                    continue
                if state.get(nxt) == 1:
                    cycle = path[path.index(nxt):] + [nxt]
                    d = defs[cycle[0]]
                    raise LanguageError("recursive definition: " + " -> ".join(cycle) +
                                        " (a definition may not use itself, directly or through others)",
                                        text=d.text, line=1, column=1, source=d.source, line_offset=d.line_offset)
                if not state.get(nxt):
                    state[nxt] = 1
                    path.append(nxt)
                    stack.append(iter(graph[nxt]))

    def _load_csv(self, text: str, source: str, lazy: bool = False) -> None:
        """Add the rows of an expressions CSV; ``lazy`` (the packaged file only, which the tests read whole)
        checks names now and parses each row's FAP literal when the name is first looked up."""
        reader = csv.DictReader(io.StringIO(text))
        missing = [c for c in CSV_COLUMNS if c not in (reader.fieldnames or ())]
        if missing:
            raise LanguageError(f"{source}: missing column{'s' if len(missing) > 1 else ''} "
                                f"{', '.join(missing)} (expected {', '.join(CSV_COLUMNS)})")
        trial = self.copy()
        for row in reader:
            line = reader.line_num
            name = (row["name"] or "").strip()
            if lazy:
                _check_name(name)
                entry = _Pending("expression", lambda row=row, line=line: _csv_expression(row, line, source))
            else:
                entry = _csv_expression(row, line, source)
            trial._add(name, entry, f"{source}, line {line}", source=source, line=line)
        self._entries, self._origins = trial._entries, trial._origins

    def _load_words_lazily(self, text: str, source: str) -> None:
        """Add the packaged definitions (``words.fr``) named now and parsed on first use; ``load_text`` reads
        a user's definitions file whole instead (every error found at load). Tests check both agree."""
        trial = self.copy()
        for chunk, start, comment in _definition_chunks(text, source):
            name = _DEFINED_NAME.match(chunk)
            if name is None:  # not the shape of a definition: let the parser say why, now
                parse_definition(chunk, source=source, line_offset=start, description=comment)
                raise LanguageError(f"{source}, line {start + 1}: cannot read the definition's name")
            entry = _Pending("definition", lambda c=chunk, s=start, d=comment, n=name.group(1):
                             _named(parse_definition(c, source=source, line_offset=s, description=d), n))
            trial._add(name.group(1), entry, f"{source}, line {start + 1}", text=chunk, line=1, column=1,
                       source=source, line_offset=start)
        self._entries, self._origins = trial._entries, trial._origins


def _csv_expression(row: dict, line: int, source: str) -> Expression:
    """One row of an expressions CSV as an Expression; errors name the file and line."""
    from .algebra import FacialState

    name = (row["name"] or "").strip()
    try:
        _check_name(name)
        values = parse_literal(row["faps"] or "", source=f"{source}, line {line}, column faps")
        state = FacialState.from_dict(values)
    except LanguageError as exc:  # parse_literal already names the file and line
        msg = str(exc)
        raise LanguageError(msg if msg.startswith(source) else f"{source}, line {line}: {msg}") from None
    except FacerenderError as exc:
        raise LanguageError(f"{source}, line {line} ({name}): {exc}") from None
    return Expression(name, state, (row["description"] or "").strip(), (row["source"] or "").strip(),
                      (row["kind"] or "user").strip(), f"{source}, line {line}")


# The name a definition starts with (``asym(E, w=2) = ...`` or ``wink = ...``), read without the parser.
_DEFINED_NAME = re.compile(r"([A-Za-z_][A-Za-z0-9_]*)\s*[(=]")


def _named(d: Definition, name: str) -> Definition:
    if d.name != name:  # pragma: no cover - the pattern above reads names as the grammar does
        raise LanguageError(f"definition read as {name!r} parses as {d.name!r}", text=d.text, source=d.source,
                            line_offset=d.line_offset)
    return d


def _check_name(name: str) -> None:
    if not re.fullmatch(r"[A-Za-z_][A-Za-z0-9_]*", name or ""):
        raise LanguageError(f"{name!r} is not a valid name (letters, digits and _, not starting with a digit)")


def split_definitions(text: str, source: str | None = None) -> Iterable[Definition]:
    """Cut a definitions file into definitions: a line starting in column 1 begins one, an indented line
    continues it, ``#`` lines are comments (the one right above a definition is its description)."""
    for chunk, start, comment in _definition_chunks(text, source):
        yield parse_definition(chunk, source=source, line_offset=start, description=comment)


def _definition_chunks(text: str, source: str | None = None) -> Iterable[tuple[str, int, str]]:
    """(text, first line - 1, description) of each definition of a definitions file, unparsed."""
    lines = text.split("\n")
    start, chunk, comment, pending_comment = None, [], "", ""
    for i, raw in enumerate(lines + [""]):
        line = raw.rstrip("\r")
        stripped = line.strip()
        begins = bool(stripped) and not line[0].isspace() and not stripped.startswith("#")
        if (begins or i == len(lines)) and chunk:
            yield "\n".join(chunk).rstrip(), start, comment
            chunk, start = [], None
        if i == len(lines):
            break
        if begins:
            start, chunk, comment = i, [line], pending_comment
            pending_comment = ""
        elif stripped.startswith("#") and not line[0].isspace():
            pending_comment = stripped.lstrip("#").strip()
            if chunk:  # a comment in column 1 ends the definition above
                yield "\n".join(chunk).rstrip(), start, comment
                chunk, start = [], None
        elif not stripped:
            pending_comment = ""
            if chunk:
                chunk.append(line)
        elif chunk:
            chunk.append(line)
        else:
            raise LanguageError("an indented line must continue a definition, but none started above",
                                text=text, line=i + 1, column=1, source=source)


@lru_cache(maxsize=1)
def _packaged() -> Library:
    """The packaged library, its entries parsed on first use (``_packaged_eager`` parses them all at once)."""
    return _packaged_library(lazy=True)


def _packaged_library(lazy: bool) -> Library:
    lib = Library()
    data = resources.files("facerender.data")
    lib._load_csv(data.joinpath("expressions.csv").read_text(encoding="utf-8"), "expressions.csv", lazy=lazy)
    words = data.joinpath("words.fr").read_text(encoding="utf-8")
    if lazy:
        lib._load_words_lazily(words, "words.fr")
    else:
        lib.load_text(words, "words.fr")
    from .interop import facs

    facs.register(lib, lazy=lazy)  # AU1 ... AU64 as words (kind "au")
    return lib


def _packaged_eager() -> Library:
    """The packaged library parsed and checked whole, as a user's files are (the tests compare the two)."""
    return _packaged_library(lazy=False)


def default_library() -> Library:
    """A fresh copy of the packaged library (expressions and words); loading into it leaves others alone."""
    return _packaged().copy()
