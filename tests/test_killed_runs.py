"""Nothing lost: a run or a sweep killed mid-way keeps what it did, and ``--resume`` finishes it.

The process is killed with SIGKILL (no handler runs, no cleanup) once its incremental output
shows progress; the resumed command is run in-process.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

from experiments.cli import EXIT_CONFIG, EXIT_OK, main
from experiments.persist import read_jsonl

AREA_B = "[[30, 62], [60, 72], [92, 72], [124, 72], [150, 62]]"
ROOT = Path(__file__).resolve().parents[1]  # the subprocess runs this checkout's code


def _config(tmp_path: Path, legs: int) -> Path:
    p = tmp_path / "cfg.yaml"
    p.write_text(textwrap.dedent(f"""
        extends: test1
        name: killed
        legs: {legs}
        path:
          kind: waypoints
          waypoints: {AREA_B}
        output: {{figures: false}}
    """), encoding="utf-8")
    return p


def _start_and_kill(args: list[str], cwd: Path, journal: Path, lines: int) -> None:
    """Start ``python -m experiments ARGS``; SIGKILL it once ``journal`` has ``lines`` lines."""
    proc = subprocess.Popen([sys.executable, "-m", "experiments", *args], cwd=cwd,
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                            env={**os.environ, "MPLBACKEND": "Agg", "PYTHONPATH": os.pathsep.join(
                                [str(ROOT), *filter(None, [os.environ.get("PYTHONPATH")])])})
    deadline = time.monotonic() + 240
    try:
        while time.monotonic() < deadline and proc.poll() is None:
            if journal.is_file() and journal.read_text().count("\n") >= lines:
                break
            time.sleep(0.05)
        assert proc.poll() is None, f"finished before it could be killed: {proc.stderr.read()}"
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
        proc.stderr.close()


def test_killed_run_keeps_its_legs_and_resumes(tmp_path: Path,
                                               capsys: pytest.CaptureFixture[str]) -> None:
    legs = 10
    cfg = _config(tmp_path, legs)
    out = tmp_path / "run"
    _start_and_kill(["run", str(cfg), "--out", str(out), "--no-progress"], tmp_path,
                    out / "legs.jsonl", 2)
    kept = read_jsonl(out / "legs.jsonl")
    run = json.loads((out / "run.json").read_text())
    assert 2 <= len(kept) < legs and [k["leg"] for k in kept] == list(range(1, len(kept) + 1))
    # run.json is replaced right after each leg's line: the kill may fall in between
    assert run["status"] == "running" and run["legs_done"] in (len(kept) - 1, len(kept))
    assert (out / "config.resolved.yaml").is_file() and not (out / "summary.json").exists()

    assert main(["run", str(cfg), "--out", str(out), "--resume", "--no-progress"]) == EXIT_OK
    assert "killed: completed" in capsys.readouterr().out
    done = read_jsonl(out / "legs.jsonl")
    assert len(done) == legs and done[: len(kept)] == kept  # the kept legs, kept verbatim
    summary = json.loads((out / "summary.json").read_text())
    assert summary["legs_completed"] == legs and summary["status"] == "completed"

    assert main(["run", str(cfg), "--out", str(out), "--resume", "--no-progress"]) == EXIT_OK
    assert "already finished, not repeated" in capsys.readouterr().out


def test_killed_sweep_keeps_its_seeds_and_resumes(tmp_path: Path) -> None:
    cfg = _config(tmp_path, 2)
    out = tmp_path / "sweep"
    seeds = 5
    args = ["sweep", str(cfg), "--seeds", str(seeds), "--threads", "--workers", "1",
            "--out", str(out), "--no-progress"]
    _start_and_kill(args, tmp_path, out / "runs.jsonl", 2)
    kept = read_jsonl(out / "runs.jsonl")
    assert 2 <= len(kept) < seeds and not (out / "sweep.json").exists()

    assert main([*args, "--resume"]) == EXIT_OK
    journal = read_jsonl(out / "runs.jsonl")
    assert journal[: len(kept)] == kept  # kept verbatim, never rerun
    assert sorted(r["seed"] for r in journal) == list(range(seeds))  # each seed exactly once
    data = json.loads((out / "sweep.json").read_text())
    assert [r["seed"] for r in data["runs"]] == list(range(seeds))
    assert data["provenance"]["code_digest"] == journal[0]["code_digest"]

    # a journal written by other code is not resumed
    lines = (out / "runs.jsonl").read_text().splitlines(keepends=True)
    other = json.dumps({**json.loads(lines[0]), "code_digest": "0" * 64}) + "\n"
    (out / "runs.jsonl").write_text(other + "".join(lines[1:]))
    assert main([*args, "--resume"]) == EXIT_CONFIG

    from experiments.config import load_config
    from experiments.runner import prepare
    from experiments.sweep import run_seed

    setup = prepare(load_config(cfg))
    for rec in kept:  # what the killed process recorded is what a serial run gives
        d = run_seed(setup, rec["seed"])
        assert rec["max_drift"] == pytest.approx(d.max_drift, rel=1e-6)
        assert rec["legs_completed"] == d.legs_completed


def test_append_after_a_torn_line_cuts_it_and_warns(tmp_path: Path) -> None:
    from experiments.persist import TornLineWarning, append_jsonl

    journal = tmp_path / "runs.jsonl"
    append_jsonl(journal, {"seed": 0, "x": 1.5})
    append_jsonl(journal, {"seed": 1, "x": 2.5})
    whole = journal.read_bytes()
    journal.write_bytes(whole + b'{"seed": 2, "x": 3')  # a kill mid-write of the third line
    with pytest.warns(TornLineWarning, match=r"runs\.jsonl.*skipped a torn last line"):
        assert [r["seed"] for r in read_jsonl(journal)] == [0, 1]
    with pytest.warns(TornLineWarning, match=r"runs\.jsonl.*cut a torn last line of 18 bytes"):
        append_jsonl(journal, {"seed": 2, "x": 3.5})
    assert journal.read_bytes() == whole + b'{"seed":2,"x":3.5}\n'  # not glued onto the tear
    assert [r["seed"] for r in read_jsonl(journal)] == [0, 1, 2]


def test_a_complete_journal_is_appended_to_without_a_warning(tmp_path: Path) -> None:
    import warnings

    from experiments.persist import append_jsonl

    journal = tmp_path / "seeds.jsonl"
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        append_jsonl(journal, {"seed": 0})
        append_jsonl(journal, {"seed": 1})
        assert read_jsonl(journal) == [{"seed": 0}, {"seed": 1}]
    journal.write_text('{"seed": 0}\nnot json\n{"seed": 2}\n', encoding="utf-8")
    with pytest.raises(ValueError, match=r"seeds\.jsonl: line 2"):  # corruption inside: refused
        read_jsonl(journal)

