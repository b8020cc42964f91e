"""End to end: the shipped test configs show the character of the paper's Table 1.

Paper, section 5 and Table 1: test 1 (path b + C-estimator) completes every leg with a drift
that does not grow; tests 2-4 drift and collide; in test 3 (path a + C-estimator) the drift is
mostly along x, the direction area A's parallel edges cannot constrain.
"""

from __future__ import annotations

import numpy as np
import pytest

from experiments.config import load_config
from experiments.paper import paper_character, run_paper
from experiments.runner import prepare, run_experiment, simulate
from experiments.sweep import digest, drift_slope

SEEDS = (0, 1)


@pytest.fixture(scope="module")
def path_cache():
    return {}


def _runs(name, legs, path_cache, seeds=SEEDS):
    setup = prepare(load_config(name, {"legs": legs}), path_cache=path_cache)
    return setup, [simulate(setup, seed=s) for s in seeds]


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


@pytest.mark.parametrize("name", ["test2", "test3", "test4"])
def test_tests_2_to_4_drift_and_collide(name, path_cache):
    _, runs = _runs(name, 12, path_cache)
    for r in runs:
        assert r.status == "collided", name
        assert 2 <= r.collision.leg <= 12
        per_leg = digest(r, name, 0).leg_max_drift
        assert max(per_leg[-2:]) > per_leg[0] + 3.0  # the drift grew by inches
        assert r.max_drift > 5.0


def test_test3_drift_is_mostly_along_x_and_its_sets_stay_sound(path_cache):
    setup, runs = _runs("test3", 12, path_cache)
    assert setup.path_info["areas_visited"] == ["A"]  # the shortest path stays in area A
    for r in runs:
        dx = sum(abs(x.drift_x) for x in r.records)
        dy = sum(abs(x.drift_y) for x in r.records)
        assert dx > 1.5 * dy
        inside, total = r.containment()
        assert inside == total == len(r.records)


def test_same_seed_gives_identical_summary_json(tmp_path, path_cache):
    cfg = load_config("test3", {"legs": 3, "output": {"figures": False}})
    a = run_experiment(cfg, tmp_path / "a", path_cache=path_cache)
    b = run_experiment(cfg, tmp_path / "b", path_cache=path_cache)
    sa = (tmp_path / "a" / "summary.json").read_bytes()
    assert sa == (tmp_path / "b" / "summary.json").read_bytes()
    assert a.status == b.status
    c = run_experiment(cfg.with_updates(seed=1), tmp_path / "c", path_cache=path_cache)
    assert c.status in ("completed", "collided")
    assert (tmp_path / "c" / "summary.json").read_bytes() != sa


def test_paper_command_writes_the_four_tests_and_the_report(tmp_path):
    run = run_paper(tmp_path, legs=8, figures=False)
    assert set(run.outcomes) == {"test1", "test2", "test3", "test4"}
    for name in run.outcomes:
        for f in ("summary.json", "run.json", "table.md", "table.csv"):
            assert (tmp_path / name / f).is_file()
    text = run.report.read_text()
    assert text.count("The paper's Table 1, test") == 4
    results = {k: o.result for k, o in run.outcomes.items()}
    char = paper_character(results)
    assert char.checks["test1 never collides"]
    assert char.checks["test1 drift has no upward trend"]
    assert char.checks["test3 drift mostly along x"]
    assert sum(r.collided for k, r in results.items() if k != "test1") >= 2
    np.testing.assert_equal(sorted(char.checks), sorted(run.character.checks))
