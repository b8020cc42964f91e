"""The real-data targets judged from replay summaries (experiments.real_targets).

The thresholds are the real-data issue's, as ``docs/real_data.md`` ("The targets, judged")
lists them; each is tested on both sides of its boundary with hand-made summaries.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pytest

from experiments.real_targets import (
    JUDGED,
    TARGET_BLOCK,
    TARGETS,
    judge,
    judge_all,
    load_summaries,
    target_block,
)

ROOT = Path(__file__).resolve().parents[1]


def _summary(**figures: Any) -> dict[str, Any]:
    base = {"containment": 1.0, "informative": 1.0, "median_max_semi_axis_in": 1.0,
            "p95_max_semi_axis_in": 1.0, "median_heading_halfwidth_deg": 0.5,
            "median_error_in": 1.0, "cycle_ms_median": 1.0, "longest_uninformative_run": 0}
    base.update(figures)
    return base


def _target(label_start: str) -> Any:
    (t,) = [t for t in TARGETS if t.label == label_start
            or (t.label.startswith(label_start) and label_start.endswith(" "))]
    return t


@pytest.mark.parametrize(("label", "mode", "key", "met", "missed"), [
    ("`single`: containment ≥ 99 %", "single", "containment", 0.99, 0.9899),
    ("`single`: informative ≥ 90 %", "single", "informative", 0.90, 0.8999),
    ("`single`: median largest semi-axis ≤ 4 in", "single", "median_max_semi_axis_in", 4.0,
     4.001),
    ("`single`: median heading half-width ≤ 1.5°", "single", "median_heading_halfwidth_deg",
     1.5, 1.501),
    ("`track`: informative ≥ 95 %", "track", "informative", 0.95, 0.9499),
    ("`track`: median largest semi-axis ≤ 8 in", "track", "median_max_semi_axis_in", 8.0, 8.01),
    ("`track`: p95 largest semi-axis ≤ 24 in", "track", "p95_max_semi_axis_in", 24.0, 24.01),
    ("`track`: longest uninformative run ≤ 20 scans", "track", "longest_uninformative_run",
     20, 21),
])
def test_each_threshold_on_both_sides(label: str, mode: str, key: str, met: float,
                                      missed: float) -> None:
    t = _target(label)
    ok = judge(t, "log", {mode: {JUDGED: _summary(**{key: met})}})
    bad = judge(t, "log", {mode: {JUDGED: _summary(**{key: missed})}})
    assert (ok.value, ok.met) == (pytest.approx(met), True)
    assert (bad.value, bad.met) == (pytest.approx(missed), False)


def test_against_mcl_ratios_read_the_same_replay() -> None:
    err = _target("`track`: median centre error ≤ 2× MCL's")
    cyc = _target("`track`: median cycle ≤ MCL's update")
    s = {"track": {JUDGED: _summary(median_error_in=6.0, cycle_ms_median=30.0),
                   "mcl": _summary(median_error_in=3.0, cycle_ms_median=20.0)}}
    assert (judge(err, "x", s).value, judge(err, "x", s).met) == (2.0, True)  # 6 / 3
    assert (judge(cyc, "x", s).value, judge(cyc, "x", s).met) == (1.5, False)  # 30 / 20
    s["track"]["mcl"]["median_error_in"] = 2.9
    assert judge(err, "x", s).met is False
    del s["track"]["mcl"]
    assert judge(err, "x", s).met is None  # no MCL in the replay: not run


def test_containment_where_mcl_is_lower() -> None:
    t = _target("`track`: containment ≥ 99 % where MCL's is lower")
    low = {"track": {JUDGED: _summary(containment=0.95), "mcl": _summary(containment=0.80)}}
    high = {"track": {JUDGED: _summary(containment=0.95), "mcl": _summary(containment=0.97)}}
    assert judge(t, "x", low).met is False  # MCL holds less and ours is under 99 %
    assert judge(t, "x", high).met is True  # MCL holds more: the target asks nothing here
    ours = {"track": {JUDGED: _summary(containment=0.995), "mcl": _summary(containment=0.5)}}
    assert judge(t, "x", ours).met is True


def test_global_targets_read_the_global_summary() -> None:
    conv = _target("`global`: ≥ 80 % ")
    wrong = _target("`global`: no informative set ")
    g = {"starts": 10, "converged": 8, "converged_without_reference": 0,
         "informative_without_reference": 0}
    s = {"global": {JUDGED: _summary(**{"global": g})}}
    assert (judge(conv, "x", s).value, judge(conv, "x", s).met) == (0.8, True)
    assert judge(wrong, "x", s).met is True
    g.update(converged=7, converged_without_reference=1, informative_without_reference=1)
    assert (judge(conv, "x", s).met, judge(wrong, "x", s).met) == (False, False)
    # a wrong informative set after the window counts too: the target has no window
    g.update(converged=8, converged_without_reference=0, informative_without_reference=1)
    assert (judge(conv, "x", s).met, judge(wrong, "x", s).met) == (True, False)


def _write(root: Path, log: str, mode: str, estimators: Any) -> None:
    d = root / "real" / f"{log}-{mode}"
    d.mkdir(parents=True)
    (d / "replay.json").write_text(json.dumps({"estimators": estimators}), encoding="utf-8")


def test_absent_or_bad_replays_are_not_run(tmp_path: Path) -> None:
    _write(tmp_path, "intel", "single", {JUDGED: _summary()})
    d = tmp_path / "real" / "intel-track"
    d.mkdir(parents=True)
    (d / "replay.json").write_text("{not json", encoding="utf-8")
    assert set(load_summaries(tmp_path, "intel")) == {"single"}
    results = judge_all(tmp_path, ["intel"])
    assert len(results) == len(TARGETS)
    for r in results:
        assert (r.met is None) == (r.target.mode != "single" or r.target.unit == "x")
    block = target_block(tmp_path, ["intel"])
    assert block.startswith(TARGET_BLOCK[0]) and block.endswith(TARGET_BLOCK[1])
    assert block.count("not run") >= sum(r.met is None for r in results)


def test_the_real_data_page_shows_the_targets_of_the_shipped_replays() -> None:
    """docs/real_data.md's targets block is the one generated from docs/results (no typing)."""
    text = (ROOT / "docs" / "real_data.md").read_text(encoding="utf-8")
    start = text.index(TARGET_BLOCK[0])
    end = text.index(TARGET_BLOCK[1]) + len(TARGET_BLOCK[1])
    assert text[start:end] == target_block(ROOT / "docs" / "results")
    for r in judge_all(ROOT / "docs" / "results"):  # every shipped replay is judged
        shipped = (ROOT / "docs" / "results" / "real" / f"{r.log}-{r.target.mode}"
                   / "replay.json").is_file()
        assert shipped and r.met is not None, (r.log, r.target.label)
