"""Progress displays: whole lines off a terminal (no carriage returns), bars with a total."""

from __future__ import annotations

import io
import os
import re
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from experiments.cli import LineProgress, Progress

ROOT = Path(__file__).resolve().parents[1]  # the subprocess runs this checkout's code
AREA_B = "[[30, 62], [60, 72], [92, 72], [124, 72], [150, 62]]"


def test_a_run_with_stderr_redirected_writes_a_line_per_stage_and_per_leg(tmp_path):
    cfg = tmp_path / "cfg.yaml"
    cfg.write_text(textwrap.dedent(f"""
        extends: test1
        name: lines
        legs: 3
        path:
          kind: waypoints
          waypoints: {AREA_B}
    """), encoding="utf-8")
    env = dict(os.environ, MPLBACKEND="Agg")
    env["PYTHONPATH"] = os.pathsep.join([str(ROOT), *filter(None, [env.get("PYTHONPATH")])])
    proc = subprocess.run([sys.executable, "-m", "experiments", "run", str(cfg), "--out",
                           str(tmp_path / "out"), "--no-figures"], cwd=tmp_path,
                          capture_output=True, text=True, timeout=300, env=env)
    assert proc.returncode == 0, proc.stderr
    err = proc.stderr
    assert "\r" not in err and "\x1b" not in err, repr(err)
    lines = err.splitlines()
    legs = [ln for ln in lines if ln.startswith("[tracking] leg ")]
    assert [ln.split(":")[0] for ln in legs] == [f"[tracking] leg {k}/3" for k in (1, 2, 3)]
    assert legs[0].startswith("[tracking] leg 1/3: 4/12 waypoints, ") and "ETA" in legs[0]
    assert legs[-1].startswith("[tracking] leg 3/3: 12/12 waypoints, ")
    # each stage: its line and its "done in" line; the legs; "[finished]"
    stages = [ln for ln in lines if not ln.startswith("[tracking] leg ")]
    assert len(stages) <= 2 * 5 + 1 and lines[-1] == "[finished]", err


def test_line_progress_off_a_terminal_says_each_tenth_with_an_eta():
    out = io.StringIO()
    with LineProgress("sweep", "runs", 40, stream=out) as p:
        for _ in range(40):
            p.step()
    lines = out.getvalue().splitlines()
    assert len(lines) == 11 and "\r" not in out.getvalue()  # the first item, then each tenth
    assert lines[1].startswith("[sweep] 4/40 runs, ") and ", ETA " in lines[1]
    assert lines[-1].startswith("[sweep] 40/40 runs, ") and "ETA" not in lines[-1]


def test_line_progress_by_group_says_each_group_once_also_without_a_total():
    out = io.StringIO()
    with LineProgress("paper", "waypoints", stream=out) as p:
        for test in ("test1", "test2"):
            for leg in (1, 2):
                for _ in range(3):
                    p.step(key=f"{test} leg {leg}")
    assert out.getvalue().splitlines() == [
        f"[paper] {key}: {n} waypoints, 0.0 s"
        for key, n in (("test1 leg 1", 3), ("test1 leg 2", 6), ("test2 leg 1", 9),
                       ("test2 leg 2", 12))]


def test_line_progress_of_a_resumed_run_counts_from_what_was_done():
    out = io.StringIO()
    p = LineProgress("tracking", "waypoints", stream=out)
    p.start(12, done=8)
    for _ in range(4):
        p.step(key="leg 3/3")
    p.close()
    assert out.getvalue().startswith("[tracking] leg 3/3: 12/12 waypoints, ")


def test_a_bar_on_a_terminal_shows_its_total_and_an_eta(monkeypatch: pytest.MonkeyPatch):
    err = io.StringIO()
    monkeypatch.setattr(sys, "stderr", err)
    with Progress(True, "tracking", "waypoints") as bar:
        bar.start(12)
        for wp in range(1, 7):
            bar.step(f"waypoint={wp}")
    text = err.getvalue()
    assert re.search(r"\d+/12 ", text), text
    assert re.search(r"\[\d\d:\d\d<\d\d:\d\d", text), text  # elapsed<ETA


def test_plan_off_a_terminal_names_its_stages_without_a_field_bar(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from experiments.cli import EXIT_OK, main

    cfg = tmp_path / "cfg.yaml"
    cfg.write_text("extends: test1\npath:\n  planner:\n    resolution_xy: 12.0\n"
                   "    resolution_theta_deg: 90.0\n    refine: false\n", encoding="utf-8")
    assert main(["plan", str(cfg), "--out", str(tmp_path / "o"), "--no-figures"]) == EXIT_OK
    err = capsys.readouterr().err
    assert "\r" not in err and "SUF field" not in err, repr(err)
    assert err.splitlines()[0].startswith("[computing the field] ")
