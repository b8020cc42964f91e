"""``python -m experiments results``: shipped results regenerated and checked against re-runs."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from experiments.cli import EXIT_FAILED, EXIT_OK, main
from experiments.results import (
    RESULTS,
    check_results,
    first_difference,
    provenance_line,
    result_rows,
    write_provenance,
)

ROOT = Path(__file__).resolve().parents[1]
# a small certified study: one config, one mode, two seeds, one leg
ARGV = ("-m", "experiments.certified", "--configs", "test5", "--modes", "random", "--seeds",
        "{seeds}", "--legs", "1", "--out", "{out}", "--quiet")


@pytest.fixture(scope="module")
def shipped(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A results folder holding one small certified study and its provenance."""
    root = tmp_path_factory.mktemp("results")
    folder = root / "certified"
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH",
                                                                                   "")]))
    cmd = [a.replace("{out}", str(folder)).replace("{seeds}", "2") for a in ARGV]
    subprocess.run([sys.executable, *cmd], check=True, env=env, capture_output=True)
    write_provenance(folder, "certified", ARGV, 2, 1.0)
    return root


@pytest.fixture(autouse=True)
def _checkout_on_path(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("PYTHONPATH", os.pathsep.join([str(ROOT),
                                                      os.environ.get("PYTHONPATH", "")]))


def test_check_reproduces_a_result_and_names_an_altered_number(shipped: Path,
                                                               tmp_path: Path) -> None:
    assert check_results(shipped, 1) == []
    assert main(["results", "--check", "--sample", "1", "--out", str(shipped)]) == EXIT_OK
    altered = tmp_path / "altered"
    (altered / "certified").mkdir(parents=True)
    for f in (shipped / "certified").iterdir():
        if f.is_file():
            (altered / "certified" / f.name).write_bytes(f.read_bytes())
    lines = (altered / "certified" / "runs.jsonl").read_text().splitlines()
    rows = [json.loads(ln) for ln in lines]
    seed0 = next(i for i, r in enumerate(rows) if r["seed"] == 0)
    rows[seed0]["min_true_clearance"] += 0.5
    (altered / "certified" / "runs.jsonl").write_text(
        "\n".join(json.dumps(r) for r in rows) + "\n")
    problems = check_results(altered, 1)
    assert len(problems) == 1 and "min_true_clearance" in problems[0], problems
    assert main(["results", "--check", "--sample", "1", "--out", str(altered)]) == EXIT_FAILED


def test_a_result_without_provenance_is_not_checkable(shipped: Path, tmp_path: Path) -> None:
    (tmp_path / "certified").mkdir()
    (tmp_path / "certified" / "runs.jsonl").write_text(
        (shipped / "certified" / "runs.jsonl").read_text())
    [problem] = check_results(tmp_path, 1)
    assert problem.startswith("certified: no provenance.json")


def test_provenance_records_commit_digest_command_seeds_and_versions(shipped: Path) -> None:
    record = json.loads((shipped / "certified" / "provenance.json").read_text())
    assert record["command"] == ["python", *ARGV] and record["seeds"] == 2
    assert len(record["provenance"]["code_digest"]) == 64
    assert "commit" in record["provenance"] and record["versions"]["numpy"]


def test_timings_are_not_compared_and_seeds_beyond_the_sample_are_not_read() -> None:
    key0, key1 = (("config", "a"), ("seed", 0)), (("config", "a"), ("seed", 1))
    stored = {key0: {"x": 1.0, "wall_seconds": 3.0, "cycle_ms": [1.0]}, key1: {"x": 5.0}}
    assert first_difference(stored, {key0: {"x": 1.0 + 1e-12, "wall_seconds": 9.0,
                                             "cycle_ms": [2.0]}}, 1) is None
    assert "x" in (first_difference(stored, {key0: {"x": 1.1}}, 1) or "")
    assert "not made by the re-run" in (first_difference(stored, {key0: {"x": 1.0}}, 2) or "")


def test_every_shipped_result_has_a_spec_with_placeholders() -> None:
    for spec in RESULTS:
        assert any("{out}" in a for a in spec.argv), spec.name
        if spec.rows not in ("replay", "fusion"):  # re-run whole: one seed
            assert "{seeds}" in spec.argv, spec.name
        assert (ROOT / "docs" / "results" / spec.name).is_dir(), spec.name


def test_the_real_data_page_shows_the_shipped_replays() -> None:
    """docs/real_data.md's figures are the block generated from docs/results/real (no typing)."""
    from experiments.results import REAL_BLOCK, real_results_block

    text = (ROOT / "docs" / "real_data.md").read_text(encoding="utf-8")
    start, end = text.index(REAL_BLOCK[0]), text.index(REAL_BLOCK[1]) + len(REAL_BLOCK[1])
    block = real_results_block(ROOT / "docs" / "results")
    assert text[start:end] == block
    # one row per estimator of each shipped replay (C-estimator, beam set, EKF, MCL)
    expected = sum(len(json.loads((ROOT / "docs" / "results" / s.name / "replay.json")
                                  .read_text())["estimators"])
                   for s in RESULTS if s.rows == "replay")
    assert expected == 4 * sum(1 for s in RESULTS if s.rows == "replay")
    assert block.count("| `real/") == expected


def test_the_shipped_fusion_comparison_reproduces_row_by_row(tmp_path: Path) -> None:
    """``fusion`` is re-run whole (its cases share one generator) and matches every row."""
    rows = result_rows(ROOT / "docs" / "results" / "fusion", "fusion")
    assert (("case", "random_s0_M1_0"), ("method", "exact"), ("seed", 0)) in rows
    assert {dict(k)["method"] for k in rows} == {"closed_form", "sdp", "exact"}
    assert check_results(ROOT / "docs" / "results", 1, only=["fusion"]) == []
    altered = tmp_path / "fusion"
    altered.mkdir()
    for f in (ROOT / "docs" / "results" / "fusion").iterdir():
        (altered / f.name).write_bytes(f.read_bytes())
    data = json.loads((altered / "results.json").read_text())
    data["random"]["rows"][0]["area"] *= 1.01
    (altered / "results.json").write_text(json.dumps(data))
    [problem] = check_results(tmp_path, 1, only=["fusion"])
    assert "random_s0_M1_0" in problem and "area" in problem, problem


def test_the_provenance_line_names_commit_date_and_seeds(shipped: Path, tmp_path: Path) -> None:
    record = json.loads((shipped / "certified" / "provenance.json").read_text())
    line = provenance_line(shipped / "certified")
    assert record["provenance"]["commit"]["sha"][:10] in line
    assert record["generated"] in line and "2 seed(s)" in line
    assert "no provenance.json" in provenance_line(tmp_path)


def test_the_refinement_study_is_a_result_whose_seeds_are_its_maps(tmp_path: Path) -> None:
    """``refine-study --maps 1`` is the first map of ``--maps 2``: ``--sample K`` maps onto it."""
    from experiments.refine_study import run_refine_study
    from setfusion.errors import ConfigError

    spec = next(s for s in RESULTS if s.name == "refine")
    assert "refine-study" in spec.argv and "{seeds}" in spec.argv
    run_refine_study(tmp_path / "two", maps=2, pairs=1, paper=False)
    run_refine_study(tmp_path / "one", maps=1, pairs=1, paper=False)
    two, one = result_rows(tmp_path / "two", "refine"), result_rows(tmp_path / "one", "refine")
    assert sorted(two) == [(("case", "map 0 pair 0"), ("seed", 0)),
                           (("case", "map 1 pair 0"), ("seed", 1))]
    assert first_difference(two, one, 1) is None
    assert "not made by the re-run" in (first_difference(two, one, 2) or "")
    record = json.loads((tmp_path / "one" / "refine.json").read_text())
    assert record["command"] == "python -m experiments refine-study --maps 1 --pairs 1 --no-paper"
    assert len(record["provenance"]["code_digest"]) == 64
    with pytest.raises(ConfigError, match="--pairs"):
        run_refine_study(tmp_path / "bad", maps=1, pairs=0)


def test_refine_study_command_names_a_bad_option(tmp_path: Path,
                                                 capsys: pytest.CaptureFixture[str]) -> None:
    from experiments.cli import EXIT_CONFIG

    assert main(["refine-study", "--pairs", "0", "--out", str(tmp_path)]) == EXIT_CONFIG
    assert "--pairs" in capsys.readouterr().err


# a result whose command writes its folder's runs.jsonl, then sleeps (to be killed) or not
_WRITE = ("import pathlib, sys, time; out = pathlib.Path(sys.argv[1]); "
          "(out / 'runs.jsonl').write_text(sys.argv[2] + '\\n'); time.sleep(float(sys.argv[3]))")


def _tiny(text: str, sleep: float) -> tuple[str, ...]:
    return ("-c", _WRITE, "{out}", text, str(sleep))


def test_a_killed_regeneration_is_cleaned_by_the_next(tmp_path: Path) -> None:
    """A regeneration killed mid-command leaves ``.new-NAME.*``; the next one removes it (and
    not another result's temporary folder) and swaps its result in."""
    import signal
    import time

    from experiments import results

    root = tmp_path / "results"
    (root / "tiny").mkdir(parents=True)
    (root / "tiny" / "runs.jsonl").write_text("old\n")
    other = root / f"{results.TEMPORARY_PREFIX}other.abcd_123"  # another result's, running
    other.mkdir()
    script = ("import sys; from experiments import results as r; "
              "r.RESULTS = (r.ResultSpec('tiny', tuple(sys.argv[2:]), 1, 'runs'),); "
              "r.regenerate(sys.argv[1], only=['tiny'])")
    proc = subprocess.Popen([sys.executable, "-c", script, str(root), *_tiny("killed", 600)],
                            start_new_session=True)
    try:
        deadline = time.monotonic() + 120
        while not list(root.glob(".new-tiny.*/result/runs.jsonl")):
            assert proc.poll() is None and time.monotonic() < deadline, "never started"
            time.sleep(0.1)
    finally:
        os.killpg(proc.pid, signal.SIGKILL)  # the regeneration and its command
        proc.wait()
    [left] = results.stale_temporaries(root / "tiny")
    assert left.name.startswith(".new-tiny.") and (left / "result" / "runs.jsonl").is_file()
    assert (root / "tiny" / "runs.jsonl").read_text() == "old\n"  # the killed run swapped nothing
    said: list[str] = []
    spec = results.ResultSpec("tiny", _tiny("fresh", 0), 1, "runs")
    original = results.RESULTS
    results.RESULTS = (spec,)
    try:
        [done] = results.regenerate(root, only=["tiny"], say=said.append)
    finally:
        results.RESULTS = original
    assert done == root / "tiny" and (done / "runs.jsonl").read_text() == "fresh\n"
    assert (done / "provenance.json").is_file()
    assert not left.exists() and results.stale_temporaries(root / "tiny") == []
    assert any(left.name in line and "killed" in line for line in said), said
    assert sorted(p.name for p in root.iterdir()) == [other.name, "tiny"]


def test_stale_temporaries_name_only_the_results_own_and_unnamed_ones(tmp_path: Path) -> None:
    from experiments.results import stale_temporaries

    for name in (".new-a.x1y2z3_4", ".new-ab.x1y2z3_4", ".new-q1w2e3r4", ".new-a.short", "a",
                 ".new-a.x1y2z3_4.txt"):
        (tmp_path / name).mkdir()
    assert [p.name for p in stale_temporaries(tmp_path / "a")] == [".new-a.x1y2z3_4",
                                                                   ".new-q1w2e3r4"]
    assert stale_temporaries(tmp_path / "missing" / "a") == []


def test_a_regeneration_keeps_the_records_its_command_does_not_make(tmp_path: Path) -> None:
    """``keep`` files of the shipped folder survive the swap; other stale files do not."""
    from experiments import results

    root = tmp_path / "results"
    (root / "tiny").mkdir(parents=True)
    (root / "tiny" / "runs.jsonl").write_text("old\n")
    (root / "tiny" / "record.json").write_text('{"before": 1}\n')
    (root / "tiny" / "stale.txt").write_text("gone\n")
    spec = results.ResultSpec("tiny", _tiny("fresh", 0), 1, "runs", keep=("record.json",))
    original = results.RESULTS
    results.RESULTS = (spec,)
    try:
        [done] = results.regenerate(root, only=["tiny"])
    finally:
        results.RESULTS = original
    assert (done / "runs.jsonl").read_text() == "fresh\n"
    assert (done / "record.json").read_text() == '{"before": 1}\n'
    assert not (done / "stale.txt").exists()
    shipped = {s.name: s for s in results.RESULTS}["robustness"]
    assert set(shipped.keep) == {"leg_clearance.py", "leg_clearance.json"}
    assert all((ROOT / "docs" / "results" / "robustness" / k).is_file() for k in shipped.keep)
