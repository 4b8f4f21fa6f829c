"""What the command line does to start and end fast (docs/batch.md, cold start): numpy's BLAS threads
sleep instead of spinning beside llvmpipe, and the interpreter's garbage collections at exit are skipped,
only when it is the process's own command line and after every exit handler ran."""
from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def run(code: str, *args: str) -> dict:
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    proc = subprocess.run([sys.executable, "-c", textwrap.dedent(code), *args], capture_output=True, text=True,
                          env=env, timeout=300)
    assert proc.returncode == 0, proc.stderr
    return json.loads(proc.stdout.strip().splitlines()[-1])


def test_the_command_line_freezes_the_heap_only_after_the_other_exit_handlers():
    out = run("""
        import atexit, gc, json, sys
        from facerender import cli
        order = []
        atexit.register(lambda: order.append(("registered before main", gc.get_freeze_count())))
        sys.argv = ["facerender", "faps"]
        rc = cli.main()                       # the process's own command line
        atexit.register(lambda: order.append(("registered after main", gc.get_freeze_count())))
        before = gc.get_freeze_count()
        atexit._run_exitfuncs()
        print(json.dumps({"rc": rc, "before": before, "after": gc.get_freeze_count(), "order": order}))
    """)
    assert out["rc"] == 0 and out["before"] == 0
    assert out["after"] > 0  # frozen in the end
    # after every handler registered while it ran (the renderer's close is one); one from before runs later
    assert out["order"][0] == ["registered after main", 0] and out["order"][1][0] == "registered before main"


def test_main_called_with_arguments_leaves_the_collector_alone():
    out = run("""
        import atexit, gc, json
        from facerender import cli
        rc = cli.main(["faps"])               # a caller's own process (tests, scripts): not ours to end
        atexit._run_exitfuncs()
        print(json.dumps({"rc": rc, "frozen": gc.get_freeze_count()}))
    """)
    assert out == {"rc": 0, "frozen": 0}


def test_the_command_line_lets_blas_threads_sleep_before_numpy_loads_and_a_users_setting_wins(monkeypatch):
    code = """
        import importlib.abc, json, os, sys
        seen = {}
        class Watch(importlib.abc.MetaPathFinder):
            def find_spec(self, name, path, target=None):
                if name == "numpy" and "numpy" not in seen:
                    seen["numpy"] = os.environ.get("OPENBLAS_THREAD_TIMEOUT")
                return None
        sys.meta_path.insert(0, Watch())
        from facerender import cli
        sys.argv = ["facerender", "eval", "joy"]   # evaluating imports numpy
        rc = cli.main()
        print(json.dumps({"rc": rc, "at numpy import": seen.get("numpy")}))
    """
    monkeypatch.delenv("OPENBLAS_THREAD_TIMEOUT", raising=False)
    assert run(code) == {"rc": 0, "at numpy import": "4"}
    monkeypatch.setenv("OPENBLAS_THREAD_TIMEOUT", "20")
    assert run(code) == {"rc": 0, "at numpy import": "20"}
