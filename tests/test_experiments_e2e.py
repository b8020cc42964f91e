"""End to end: the shipped test configs show the character of the paper's Table 1.

Paper, section 5 and Table 1: test 1 (path b + C-estimator) completes every leg with a drift
that does not grow; tests 2-4 drift and collide; in test 3 (path a + C-estimator) the drift is
mostly along x, the direction area A's parallel edges cannot constrain.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from experiments.claims import paper_character
from experiments.config import load_config
from experiments.paper import run_paper
from experiments.runner import prepare, run_experiment, simulate
from experiments.sweep import digest, drift_slope

SEEDS = (0, 1)
MANY_SEEDS = tuple(range(16))  # "test 4 fails first" is a claim over seeds, not of one run
FAILING_LEGS = 12  # every seed of tests 2-4 collides well before (sweeps: by leg 9)


@pytest.fixture(scope="module")
def path_cache():
    return {}


def _runs(name, legs, path_cache, seeds=SEEDS):
    setup = prepare(load_config(name, {"legs": legs}), path_cache=path_cache)
    return setup, [simulate(setup, seed=s) for s in seeds]


@pytest.fixture(scope="module")
def failing_runs(path_cache):
    """Tests 2-4 over MANY_SEEDS, FAILING_LEGS legs each (a run stops at its collision)."""
    return {name: _runs(name, FAILING_LEGS, path_cache, MANY_SEEDS)
            for name in ("test2", "test3", "test4")}


def test_test1_completes_with_bounded_drift_and_sound_sets(path_cache):
    setup, runs = _runs("test1", 8, path_cache)
    assert "B" in setup.path_info["areas_visited"]  # the SUF path goes through area B
    for r in runs:
        assert r.status == "completed" and r.legs_completed == 8
        assert r.max_drift < 3.0  # inches; the paper saw 0-6 in
        d = digest(r, "test1", 0)
        assert drift_slope(d.leg_max_drift) <= 0.1  # no upward trend (in/leg)
        inside, total = r.containment()
        assert inside == total == len(r.records)  # guarantee: noise within declared bounds


LONG_LEGS = 32  # four times the paper's 8 legs


def test_test1_stays_bounded_over_many_more_legs_than_the_paper(path_cache):
    """Paper, section 5: only test 1 keeps the drift bounded; checked over 4x the paper's legs.

    The paper ran 8 legs (Table 1, drift 0-6 in with no growing trend). Over LONG_LEGS legs the
    run completes, the per-leg maximum drift shows no upward trend (a least-squares slope of at
    most 0.02 in/leg, i.e. under 1 in over the whole run), the drift of the last 8 legs is no
    larger than 1.5x that of the first 8 plus 0.5 in, and the true pose is inside the consensus
    at every waypoint.
    """
    setup, runs = _runs("test1", LONG_LEGS, path_cache, seeds=(3,))
    (r,) = runs
    assert r.status == "completed" and r.legs_completed == LONG_LEGS
    per_leg = np.asarray(digest(r, "test1", 0).leg_max_drift, dtype=float)
    assert per_leg.shape == (LONG_LEGS,)
    assert drift_slope(per_leg) <= 0.02
    assert per_leg[-8:].max() <= 1.5 * per_leg[:8].max() + 0.5
    inside, total = r.containment()
    assert inside == total == len(r.records)


@pytest.mark.parametrize("name", ["test2", "test3", "test4"])
def test_tests_2_to_4_drift_and_collide(name, failing_runs):
    _, runs = failing_runs[name]
    for r in runs[: len(SEEDS)]:
        assert r.status == "collided", name
        assert 2 <= r.collision.leg <= FAILING_LEGS
        per_leg = digest(r, name, 0).leg_max_drift
        assert max(per_leg[-2:]) > per_leg[0] + 3.0  # the drift grew by inches
        assert r.max_drift > 5.0
    assert all(r.status == "collided" for r in runs), name  # every seed fails


def test_test4_collides_first_over_seeds(failing_runs):
    """Paper, Table 1: test 4 (path a, dead reckoning) collides first (leg 4; tests 2, 3: 7-8, 6).

    Over seeds: the mean collision leg of test 4 is the earliest, and in most seeds test 4
    collides no later than both tests 2 and 3.
    """
    legs = {name: np.array([r.collision.leg for r in runs[1]], dtype=float)
            for name, runs in failing_runs.items()}
    assert legs["test4"].mean() < legs["test2"].mean()
    assert legs["test4"].mean() < legs["test3"].mean()
    first = legs["test4"] <= np.minimum(legs["test2"], legs["test3"])
    assert first.mean() > 0.5, first


def test_test3_drift_is_mostly_along_x_and_its_sets_stay_sound(failing_runs):
    setup, runs = failing_runs["test3"]
    assert setup.path_info["areas_visited"] == ["A"]  # the shortest path stays in area A
    sum_dx = sum_dy = 0.0
    for seed, r in zip(MANY_SEEDS, runs, strict=True):
        dx = sum(abs(x.drift_x) for x in r.records)
        dy = sum(abs(x.drift_y) for x in r.records)
        assert dx > dy, seed  # in every seed
        sum_dx, sum_dy = sum_dx + dx, sum_dy + dy
        inside, total = r.containment()
        assert inside == total == len(r.records)  # guarantee: noise within declared bounds
    assert sum_dx > 2.0 * sum_dy  # pooled over the seeds (sweeps: about 3)


def test_same_seed_gives_identical_summary_json(tmp_path, path_cache):
    cfg = load_config("test3", {"legs": 3, "output": {"figures": False}})
    a = run_experiment(cfg, tmp_path / "a", path_cache=path_cache)
    b = run_experiment(cfg, tmp_path / "b", path_cache=path_cache)
    sa = (tmp_path / "a" / "summary.json").read_bytes()
    assert sa == (tmp_path / "b" / "summary.json").read_bytes()
    assert a.status == b.status
    other = load_config("test3", {"legs": 3, "output": {"figures": False}, "seed": 1})
    c = run_experiment(other, tmp_path / "c", path_cache=path_cache)
    assert c.status in ("completed", "collided")
    assert (tmp_path / "c" / "summary.json").read_bytes() != sa


def test_paper_command_writes_the_four_tests_and_the_report(tmp_path):
    run = run_paper(tmp_path, legs=8, figures=False, calibration_seeds=2)
    assert set(run.outcomes) == {"test1", "test2", "test3", "test4"}
    for name in run.outcomes:
        for f in ("summary.json", "run.json", "table.md", "table.csv"):
            assert (tmp_path / name / f).is_file()
    text = run.report.read_text()
    assert text.count("beside the paper's Table 1, test") == 4
    # each drift table is one grid pairing this run and the paper, with its legend under it
    header = "| waypoint | leg 1: this run | leg 1: paper |"
    assert sum(ln.startswith(header) for ln in text.splitlines()) == 4
    assert text.count("Rows are matched by waypoint index") == 4
    assert text.count("`C`: the robot collided on its way to that waypoint") == 4
    test1 = text.split("### test1", 1)[1].split("### ", 1)[0]
    row1 = next(ln for ln in test1.splitlines() if ln.startswith("| 1 |"))
    assert row1.split("|")[2].strip().count(".") == 1  # this run's drift with one decimal
    # the calibration is disclosed, measured over seeds, and the claims are labelled as its check
    assert "## Calibration" in text and "not independent evidence" in text
    assert "a check of the calibrated configuration" in text
    cal = json.loads((tmp_path / "calibration.json").read_text())
    assert cal["seeds"] == [0, 1] and set(cal["tests"]) == {"test1", "test2", "test3", "test4"}
    results = {k: o.result for k, o in run.outcomes.items()}
    char = paper_character(results)
    assert char.checks["test1 never collides"]
    assert char.checks["test1 drift has no upward trend"]
    assert char.checks["test3 drift mostly along x"]
    for name in ("test2", "test3", "test4"):  # seed 0; "test 4 first" is checked over seeds
        assert char.checks[f"{name} collides"], name
    np.testing.assert_equal(sorted(char.checks), sorted(run.character.checks))
