"""`python -m experiments compile` (setfusion.precompile): after it, a run compiles no kernel."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

from experiments.cli import main
from setfusion import precompile

ROOT = Path(__file__).resolve().parents[1]

# runs the CLI with a listener on numba's compile event (a kernel loaded from the cache fires
# none) and prints the toolkit kernels it compiled
_LISTEN = """
import sys
import numba.core.event as ev
compiled = set()
class Listener(ev.Listener):
    def on_start(self, event):
        pass
    def on_end(self, event):
        f = event.data["dispatcher"].py_func
        if f.__module__.split(".")[0] in ("setfusion", "planning", "experiments"):
            compiled.add(f.__module__ + "." + f.__qualname__)
ev.register("numba:compile", Listener())
from experiments.cli import main
rc = main(sys.argv[1:])
print("COMPILED", sorted(compiled))
sys.exit(rc)
"""


@pytest.mark.slow
def test_a_paper_run_after_the_compile_command_compiles_nothing(tmp_path: Path) -> None:
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path / "numba")}  # an empty numba cache
    first = subprocess.run([sys.executable, "-c", _LISTEN, "compile", "--no-progress"],
                           cwd=ROOT, env=env, capture_output=True, text=True, timeout=1200)
    assert first.returncode == 0, first.stderr
    assert "kernels compiled or loaded in" in first.stdout
    assert "setfusion.fusion.batch.sequence_rows" in first.stdout  # it compiled, cold
    run = subprocess.run([sys.executable, "-c", _LISTEN, "paper", "--legs", "1", "--no-figures",
                          "--no-progress", "--out", str(tmp_path / "out")],
                         cwd=ROOT, env=env, capture_output=True, text=True, timeout=1200)
    assert run.returncode == 0, run.stderr
    assert "COMPILED []" in run.stdout


def test_a_failing_call_is_reported_and_the_others_still_run(monkeypatch: pytest.MonkeyPatch,
                                                              capsys: pytest.CaptureFixture[str]
                                                              ) -> None:
    ran: list[str] = []

    def fails() -> None:
        raise RuntimeError("no such kernel")

    monkeypatch.setattr(precompile, "warmups", lambda: [
        ("broken", fails), ("fine", lambda: ran.append("fine"))])
    assert main(["compile", "--no-progress"]) == 1
    out, err = capsys.readouterr()
    assert ran == ["fine"] and "kernels compiled or loaded in" in out
    assert "not compiled: broken: RuntimeError: no such kernel" in err
