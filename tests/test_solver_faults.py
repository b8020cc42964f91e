"""A solver fault in the tracking loop never aborts a run; fallbacks are counted and reported."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from experiments.config import load_config
from experiments.runner import run_experiment
from setfusion.errors import SolverError

AREA_B = [[30, 62], [60, 72], [92, 72], [124, 72], [150, 62]]


def _config(legs: int = 2):
    return load_config("test1", {"legs": legs, "name": "faults",
                                 "path": {"kind": "waypoints", "waypoints": AREA_B},
                                 "output": {"figures": False}})


def test_solver_errors_fall_back_and_are_counted(tmp_path: Path,
                                                  monkeypatch: pytest.MonkeyPatch) -> None:
    from setfusion.estimator.cestimator import CEstimator

    original = CEstimator.estimate
    calls = {"n": 0, "raised": 0}

    def flaky(self, prior, scan):  # noqa: ANN001, ANN202 - fault injection
        calls["n"] += 1
        if calls["n"] % 3 == 2:  # every third estimation stalls
            calls["raised"] += 1
            raise SolverError("SDP stalled", status="optimal_inaccurate")
        return original(self, prior, scan)

    monkeypatch.setattr(CEstimator, "estimate", flaky)
    outcome = run_experiment(_config(), tmp_path / "run")
    r = outcome.result
    assert outcome.status == "completed" and r.legs_completed == 2
    assert calls["raised"] >= 2 and r.solver_fallbacks == calls["raised"]
    fell = [rec for rec in r.records if rec.solver_fallback]
    assert len(fell) == calls["raised"]
    for rec in fell:  # the fallback keeps the maintained set, which still holds the true pose
        assert rec.estimation_status == "solver_fallback"
        assert rec.estimated is rec.predicted and rec.inside_estimated is True
    summary = json.loads((tmp_path / "run" / "summary.json").read_text())
    assert summary["solver_fallbacks"] == calls["raised"]
    run = json.loads((tmp_path / "run" / "run.json").read_text())
    assert run["solver_fallbacks"] == calls["raised"] and run["status"] == "completed"


def test_the_estimators_own_fallback_record_is_counted(tmp_path: Path,
                                                        monkeypatch: pytest.MonkeyPatch) -> None:
    """``EstimationResult.solver_fallback`` (set by the estimator) is read and counted."""
    from setfusion.estimator.cestimator import CEstimator

    original = CEstimator.estimate
    flagged = {"n": 0}

    class Flagged:
        def __init__(self, result: object, flag: bool) -> None:
            self._result, self.solver_fallback = result, flag

        def __getattr__(self, name: str) -> object:
            return getattr(self._result, name)

    def marking(self, prior, scan):  # noqa: ANN001, ANN202
        result = original(self, prior, scan)
        flag = len(result.constraints) % 2 == 1
        flagged["n"] += flag
        return Flagged(result, flag)

    monkeypatch.setattr(CEstimator, "estimate", marking)
    outcome = run_experiment(_config(legs=1), tmp_path / "run")
    assert outcome.status == "completed"
    assert outcome.result.solver_fallbacks == flagged["n"] > 0
    assert json.loads((tmp_path / "run" / "summary.json").read_text())["solver_fallbacks"] == \
        flagged["n"]


def test_sweep_counts_fallbacks_and_shows_failed_runs() -> None:
    from experiments.sweep import RunDigest, aggregate, aggregates_markdown, failed_digest

    ok = RunDigest(name="c", seed=0, status="completed", collided=False, collision_leg=None,
                   legs_completed=2, max_drift=1.0, leg_max_drift=[0.5, 1.0], mean_abs_dx=0.3,
                   mean_abs_dy=0.2, inside=5, with_set=5, estimate_seconds=0.1,
                   solver_fallbacks=3)
    bad = failed_digest("c", 1, "MemoryError: field too large")
    agg = aggregate([ok, bad])["c"]
    assert (agg.n_runs, agg.failed, agg.solver_fallbacks) == (2, 1, 3)
    assert agg.failures == [(1, "MemoryError: field too large")]
    table = aggregates_markdown({"c": agg})
    assert "| 1 | 3 |" in table.splitlines()[2]  # failed and solver-fallback columns
    assert "- c, seed 1: MemoryError: field too large" in table


def test_a_worker_exception_is_a_failed_digest(monkeypatch: pytest.MonkeyPatch) -> None:
    from experiments import sweep
    from experiments.runner import prepare

    setup = prepare(_config(legs=1))

    def boom(*args: object, **kwargs: object) -> None:
        raise MemoryError("cannot allocate")

    monkeypatch.setattr(sweep, "simulate", boom)
    d = sweep.run_seed(setup, 7)
    assert (d.status, d.seed, d.reason) == ("failed", 7, "MemoryError: cannot allocate")


def test_an_uncertifiable_inaccurate_sdp_falls_back_to_exact(monkeypatch: pytest.MonkeyPatch
                                                             ) -> None:
    """``optimal_inaccurate`` with a point that fails the exact containment check is a fault:
    the cycle uses the exact 2-D method instead, records it, and still holds the true pose."""
    import math

    import numpy as np

    from setfusion.estimator import CEstimator, CEstimatorConfig, Consensus
    from setfusion.fusion import sdp as sdp_mod
    from setfusion.fusion.conic import SolverStatus
    from setfusion.sets import AngleInterval, Ellipsoid
    from setfusion.world import load_paper_map, paper_sensor

    real = sdp_mod.SdpFusion.solve_quadratic
    calls = {"n": 0}

    def inaccurate(self, quad, *, backend="compiled"):  # noqa: ANN001, ANN202 - injection
        X, bt, t, _status = real(self, quad, backend=backend)
        calls["n"] += 1
        return 1.3 * X, 1.3 * bt, t, SolverStatus.OPTIMAL_INACCURATE  # an ellipse too small

    monkeypatch.setattr(sdp_mod.SdpFusion, "solve_quadratic", inaccurate)
    world, sensor = load_paper_map(), paper_sensor()
    rng = np.random.default_rng(11)
    X = np.array([92.0, 62.0, 0.3])  # area B: several walls in view
    prior = Consensus(Ellipsoid(X[:2] + [0.8, -0.5], np.diag([4.0, 3.0])),
                      AngleInterval(0.3 + 0.01, 0.04))
    est = CEstimator(world, sensor, CEstimatorConfig(method="sdp"))
    res = est.estimate(prior, sensor.measure(world, X, rng))
    assert calls["n"] >= 1 and res.solver_fallback is not None
    assert (res.solver_fallback.requested, res.solver_fallback.used) == ("sdp", "exact")
    assert "optimal_inaccurate" in res.solver_fallback.reason
    assert res.location_fusion.method == "exact" and res.consensus.contains(X)
    assert res.consensus.location.volume < prior.location.volume / math.e  # a real update
