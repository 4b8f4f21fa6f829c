"""Write images and animations atomically: a temporary file in the target's directory, then ``os.replace``.

A crash or Ctrl-C mid-write leaves the previous file (or none), never a half-written one. The caller names
the output explicitly, so replacing that one file is intended; nothing else is touched.
"""
from __future__ import annotations

import contextlib
import io
import os
import tempfile
from pathlib import Path
from typing import Iterable, Iterator

import numpy as np

from .errors import FacerenderError


class ImageFileError(FacerenderError, OSError):
    """An output path that cannot be written (missing directory, no permission, a directory) or bad pixels."""

    def __str__(self) -> str:
        return str(self.args[0]) if self.args else ""


def check_writable(path: Path, suffixes: tuple[str, ...]) -> None:
    """Raise ImageFileError unless ``path`` (with one of ``suffixes``) can be created or replaced."""
    if path.suffix.lower() not in suffixes:
        raise ImageFileError(f"{path}: the file name must end in {' or '.join(suffixes)}")
    if path.is_dir():
        raise ImageFileError(f"{path}: is a directory")
    parent = path.parent
    if not parent.is_dir():
        raise ImageFileError(f"{path}: directory {str(parent) or '.'} does not exist")
    if not os.access(parent, os.W_OK | os.X_OK):
        raise ImageFileError(f"{path}: directory {parent} is not writable")
    if path.exists() and not os.access(path, os.W_OK):
        raise ImageFileError(f"{path}: exists and is not writable")


def _file_mode(target: Path) -> int:
    """The mode of the file being replaced, or of a new file under the process umask."""
    try:
        return target.stat().st_mode & 0o7777
    except FileNotFoundError:
        umask = os.umask(0)
        os.umask(umask)
        return 0o666 & ~umask


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike, suffixes: tuple[str, ...]) -> Iterator[Path]:
    """Yield a temporary path beside ``path`` (same suffix); on success it replaces ``path``, else it is removed."""
    target = Path(path)
    check_writable(target, suffixes)
    try:
        fd, tmp_name = tempfile.mkstemp(prefix=f".{target.name}.", suffix=f".tmp{target.suffix}", dir=target.parent or ".")
    except OSError as exc:
        raise ImageFileError(f"{target}: cannot create a file there ({exc.strerror})") from None
    os.close(fd)
    tmp = Path(tmp_name)
    try:
        yield tmp
        with open(tmp, "rb+") as fh:  # data on disk before the rename makes it visible
            os.fsync(fh.fileno())
        os.chmod(tmp, _file_mode(target))  # mkstemp makes 0600; outputs get the mode any new file would
        os.replace(tmp, target)
    except OSError as exc:
        raise ImageFileError(f"{target}: cannot write ({exc.strerror or exc})") from None
    finally:  # BaseException too: Ctrl-C must not leave the temporary behind
        with contextlib.suppress(FileNotFoundError):
            tmp.unlink()


def _as_image(array: np.ndarray, what: str = "image") -> np.ndarray:
    a = np.asarray(array)
    if a.dtype != np.uint8 or a.ndim != 3 or a.shape[2] not in (3, 4) or a.shape[0] < 1 or a.shape[1] < 1:
        raise ImageFileError(f"{what} must be a uint8 (H, W, 3) or (H, W, 4) array, not {a.dtype} {a.shape}")
    return np.ascontiguousarray(a)


def _save_png(img: np.ndarray, fp, text: dict[str, str] | None) -> None:
    """Pillow's PNG of a checked uint8 array into a path or binary file (optional text chunks)."""
    from PIL import Image, PngImagePlugin

    info = None
    if text:
        info = PngImagePlugin.PngInfo()
        for key, value in text.items():
            info.add_text(str(key), str(value))
    Image.fromarray(img).save(fp, format="PNG", pnginfo=info)


def png_bytes(image: np.ndarray, text: dict[str, str] | None = None) -> bytes:
    """The bytes ``write_png`` writes for an RGB or RGBA uint8 array: the one PNG encoding of facerender
    (the CLI, batch records and the studio's full previews and exports)."""
    buf = io.BytesIO()
    _save_png(_as_image(image), buf, text)
    return buf.getvalue()


def write_png(path: str | os.PathLike, image: np.ndarray, text: dict[str, str] | None = None) -> Path:
    """Write an RGB or RGBA uint8 array as PNG (optional text chunks), atomically. Returns the path."""
    img = _as_image(image)
    with atomic_path(path, (".png",)) as tmp:
        _save_png(img, tmp, text)
    return Path(path)


def _frames(frames: Iterable[np.ndarray]) -> list[np.ndarray]:
    out = [_as_image(f, f"frame {i}") for i, f in enumerate(frames)]
    if not out:
        raise ImageFileError("an animation needs at least one frame")
    if any(f.shape != out[0].shape for f in out):
        raise ImageFileError(f"all frames must have the same shape; frame 0 is {out[0].shape}")
    return out


def write_gif(path: str | os.PathLike, frames: Iterable[np.ndarray], fps: float = 25.0, loop: int = 0) -> Path:
    """Write frames as an animated GIF (looping forever by default), atomically."""
    from PIL import Image

    if not fps > 0:
        raise ImageFileError(f"fps must be positive, not {fps}")
    imgs = [Image.fromarray(f[..., :3]) for f in _frames(frames)]
    with atomic_path(path, (".gif",)) as tmp:
        imgs[0].save(tmp, format="GIF", save_all=True, append_images=imgs[1:], duration=round(1000 / fps), loop=loop)
    return Path(path)


def write_mp4(path: str | os.PathLike, frames: Iterable[np.ndarray], fps: float = 25.0, quality: int = 8) -> Path:
    """Write frames as H.264 MP4 (yuv420p, so width and height must be even), atomically."""
    fr = _frames(frames)
    with open_mp4(path, fps=fps, quality=quality) as writer:
        for f in fr:
            writer.append(f)
    return Path(path)


class Mp4Stream:
    """Frames appended one at a time to ffmpeg (its own process encodes), so no frame list is held."""

    def __init__(self, writer, path: str | os.PathLike) -> None:
        self._writer = writer
        self._path = path
        self._shape: tuple[int, ...] | None = None
        self.frames = 0

    def append(self, frame: np.ndarray) -> None:
        f = _as_image(frame, f"frame {self.frames}")
        if self._shape is None:
            h, w = f.shape[:2]
            if h % 2 or w % 2:
                raise ImageFileError(f"{self._path}: MP4 (yuv420p) needs even width and height, not {w}x{h}")
            self._shape = f.shape
        elif f.shape != self._shape:
            raise ImageFileError(f"all frames must have the same shape; frame 0 is {self._shape}")
        self._writer.append_data(f[..., :3])
        self.frames += 1


@contextlib.contextmanager
def open_mp4(path: str | os.PathLike, fps: float = 25.0, quality: int = 8) -> Iterator[Mp4Stream]:
    """An H.264 MP4 written frame by frame (``Mp4Stream.append``); it appears at ``path`` only when the
    block ends without an error and with at least one frame (atomically, as every output here)."""
    import imageio.v2 as imageio

    if not fps > 0:
        raise ImageFileError(f"fps must be positive, not {fps}")
    # imageio-ffmpeg starts ffmpeg with preexec_fn=os.setpgrp, which makes subprocess fork() and run
    # Python in the child before exec: at-fork hooks (OpenBLAS stopping its busy workers) and a garbage
    # collection there (a leaked pyrender context's __del__ calling EGL) both hung the child, and with it
    # this process. Without preexec_fn, subprocess uses vfork/posix_spawn and no Python runs in the child.
    # The only cost: Ctrl-C also reaches ffmpeg, and an interrupted write is discarded anyway.
    os.environ.setdefault("IMAGEIO_FFMPEG_NO_PREVENT_SIGINT", "1")
    with atomic_path(path, (".mp4",)) as tmp:
        writer = imageio.get_writer(str(tmp), format="FFMPEG", mode="I", fps=fps, codec="libx264",
                                    quality=quality, pixelformat="yuv420p", macro_block_size=1)
        stream = Mp4Stream(writer, path)
        try:
            yield stream
        finally:
            writer.close()
        if not stream.frames:
            raise ImageFileError("an animation needs at least one frame")
