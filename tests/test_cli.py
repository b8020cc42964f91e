"""The command line, run in subprocesses: clear one-line errors (exit 2), runs and outputs."""

from __future__ import annotations

import json
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

AREA_B = "[[30, 62], [60, 72], [92, 72], [124, 72], [150, 62]]"


def _cli(args: list[str], cwd: Path) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "experiments", *args],
        cwd=cwd, capture_output=True, text=True, timeout=300,
        env={**__import__("os").environ, "MPLBACKEND": "Agg"},
    )


def _config(tmp_path: Path, body: str) -> Path:
    p = tmp_path / "cfg.yaml"
    p.write_text(textwrap.dedent(body), encoding="utf-8")
    return p


@pytest.mark.parametrize(
    ("body", "needle"),
    [
        ("extends: test1\nodometry:\n  true:\n    distance_scale: 0.01\n",
         "odometry.true.distance_scale: extra inputs are not permitted"),
        ("extends: test1\nlegs: many\n", "legs: input should be a valid integer"),
        ("extends: test1\nmap: missing_map.yaml\n", "map: map file not found"),
        ("extends: test1\npath:\n  kind: waypoints\n  waypoints: [[20, 23], [90, 43], "
         "[160, 23]]\n", "path.waypoints[1]: waypoint (90, 43) is inside"),
    ],
    ids=["unknown-key", "wrong-type", "missing-map", "waypoint-in-obstacle"],
)
def test_bad_configs_give_one_line_and_exit_2(tmp_path, body, needle):
    cfg = _config(tmp_path, body)
    proc = _cli(["run", str(cfg), "--out", str(tmp_path / "out"), "--no-progress"], tmp_path)
    assert proc.returncode == 2, proc.stderr
    assert "Traceback" not in proc.stderr
    lines = [ln for ln in proc.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1 and needle in lines[0], proc.stderr
    if "waypoint" in needle:  # found after the run started: run.json says where and why
        run = json.loads((tmp_path / "out" / "run.json").read_text())
        assert run["status"] == "failed" and run["where"]["stage"] == "prepare"
        assert needle in run["reason"]


def test_bad_arguments_exit_2(tmp_path):
    proc = _cli(["sweep", "test1"], tmp_path)  # --seeds is required
    assert proc.returncode == 2 and "Traceback" not in proc.stderr
    assert "--seeds" in proc.stderr


def test_run_writes_its_outputs_from_any_directory(tmp_path):
    cfg = _config(tmp_path, f"""
        extends: test1
        name: cli-run
        legs: 2
        path:
          kind: waypoints
          waypoints: {AREA_B}
        output: {{figures: true}}
    """)
    work = tmp_path / "elsewhere"
    work.mkdir()
    proc = _cli(["run", str(cfg), "--out", "out", "--seed", "4", "--no-progress"], work)
    assert proc.returncode == 0, proc.stderr
    out = work / "out"
    for name in ("config.resolved.yaml", "run.json", "summary.json", "timings.json", "table.md",
                 "table.csv", "map.png", "drift.png", "drift_components.png"):
        assert (out / name).is_file(), name
    run = json.loads((out / "run.json").read_text())
    assert run["seed"] == 4 and run["status"] == "completed"
    assert run["versions"]["numpy"] and run["start_time"] <= run["end_time"]
    summary = json.loads((out / "summary.json").read_text())
    assert summary["legs_completed"] == 2 and summary["collided"] is False
    assert "seconds" not in (out / "summary.json").read_text()
    assert "cli-run: completed" in proc.stdout


def test_shipped_config_name_resolves_outside_the_repository(tmp_path):
    # `test4` is package data (importlib.resources), found from any working directory
    proc = _cli(["run", "test4", "--legs", "1", "--out", "o", "--no-figures", "--no-progress"],
                tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert json.loads((tmp_path / "o" / "summary.json").read_text())["name"] == "test4"
