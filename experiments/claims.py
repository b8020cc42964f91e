"""The paper's claims, checked on runs: per seed (:func:`digest_character`) and per cell.

* :func:`digest_character` — the claims of section 5 on one seed's digests of tests 1-4
  (:class:`~experiments.sweep.RunDigest`), :func:`paper_character` the same on tracker
  results: what ``python -m experiments paper`` reports;
* :data:`CONCLUSION` — their conjunction, the paper's conclusion;
* :func:`cell_summary` — over the seeds of one configuration, the fraction of seeds where each
  claim holds and the figures behind them: the calibration section of ``report.md`` and every
  cell of the robustness study (:mod:`experiments.robustness`).

Notes
-----
Paper, section 5: "only the combination [of the C-estimator and the SUF path] is actually able
to move the robot back and forth s and g within a bounded drift (test 1)".
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from .config import PAPER_TESTS
from .records import TrackerResult
from .sweep import RunDigest, digest

TREND_SLOPE_LIMIT = 0.1
"""Largest per-leg slope (in/leg) of the per-leg maximum drift still called "no upward trend"."""

CLAIM_WORDING = {
    "test4 collides first": "test4 collides first (no later than tests 2 and 3: a tie counts)",
}
"""How a claim is worded for a reader where its key is terse (the key stays the record's)."""


def claim_text(claim: str) -> str:
    """The reader's wording of a claim key (:data:`CLAIM_WORDING`, else the key itself)."""
    return CLAIM_WORDING.get(claim, claim)


@dataclass(frozen=True)
class Character:
    """The qualitative claims of the paper, checked on a set of results.

    Attributes
    ----------
    checks : dict of str to bool
        Named claims and whether they hold.
    facts : dict of str to object
        The numbers they were decided on.
    """

    checks: dict[str, bool]
    facts: dict[str, Any]


def paper_character(results: Mapping[str, TrackerResult]) -> Character:
    """Check the paper's claims on the results of tests 1-4 (keys ``test1`` ... ``test4``).

    The claims are decided on the runs' digests (:func:`digest_character`), so that a sweep
    or the robustness study checks exactly the same claims.
    """
    return digest_character({name: digest(r, name, 0) for name, r in results.items()})


def _digest_collision_leg(d: RunDigest) -> float:
    return float(d.collision_leg) if d.collision_leg is not None else math.inf


def _digest_xy_ratio(d: RunDigest) -> float:
    # mean |Δx| / mean |Δy| over the same waypoints = Σ|Δx| / Σ|Δy|
    return d.mean_abs_dx / d.mean_abs_dy if d.mean_abs_dy > 0 else math.inf


def digest_character(d: Mapping[str, RunDigest]) -> Character:
    """Check the paper's claims on one seed's digests of tests 1-4 (keys ``test1`` ...).

    Claims: test 1 never collides and its per-leg maximum drift has no upward trend (slope
    ≤ :data:`TREND_SLOPE_LIMIT` in/leg); tests 2-4 collide; test 4 collides first (on a leg no
    later than tests 2 and 3); in test 3 the x component of the drift dominates
    (mean |Δx| > mean |Δy|).
    """
    checks: dict[str, bool] = {}
    facts: dict[str, Any] = {}
    if "test1" in d:
        slope1 = d["test1"].drift_slope
        checks["test1 never collides"] = not d["test1"].collided
        checks["test1 drift has no upward trend"] = bool(
            math.isfinite(slope1) and slope1 <= TREND_SLOPE_LIMIT
        )
        facts["test1 drift slope (in/leg)"] = slope1
        facts["test1 max drift (in)"] = d["test1"].max_drift
    for name in ("test2", "test3", "test4"):
        if name in d:
            checks[f"{name} collides"] = d[name].collided
            facts[f"{name} collision leg"] = d[name].collision_leg
    if all(n in d for n in ("test2", "test3", "test4")):
        l4 = _digest_collision_leg(d["test4"])
        checks["test4 collides first"] = bool(
            l4 < math.inf
            and l4 <= _digest_collision_leg(d["test3"])
            and l4 <= _digest_collision_leg(d["test2"])
        )
    if "test3" in d:
        ratio = _digest_xy_ratio(d["test3"])
        checks["test3 drift mostly along x"] = ratio > 1.0
        facts["test3 x/y drift ratio"] = ratio
    return Character(checks, facts)


CONCLUSION = "conclusion: only C-estimator on SUF path keeps drift bounded"
"""Name of the combined claim (see the module's Notes)."""

CONCLUSION_PARTS = (
    "test1 never collides",
    "test1 drift has no upward trend",
    "test2 collides",
    "test3 collides",
    "test4 collides",
)
"""The claims whose conjunction is :data:`CONCLUSION`."""

def cell_summary(digests: Sequence[RunDigest]) -> dict[str, Any]:
    """Per-cell fractions of seeds where each claim holds, and the figures behind them.

    Parameters
    ----------
    digests : sequence of RunDigest
        One cell's runs; names end in ``-test1`` ... ``-test4``.
    """
    by_seed: dict[int, dict[str, RunDigest]] = {}
    for d in digests:
        by_seed.setdefault(d.seed, {})[d.name.rsplit("-", 1)[1]] = d
    seeds = sorted(by_seed)
    counts: dict[str, int] = {}
    for s in seeds:
        checks = digest_character(by_seed[s]).checks
        checks[CONCLUSION] = all(checks.get(c, False) for c in CONCLUSION_PARTS)
        for k, ok in checks.items():
            counts[k] = counts.get(k, 0) + int(ok)
    n = len(seeds)
    tests: dict[str, Any] = {}
    for t in PAPER_TESTS:
        runs = [by_seed[s][t] for s in seeds if t in by_seed[s]]
        if not runs:
            continue
        legs = [r.collision_leg for r in runs if r.collision_leg is not None]
        dx = sum(r.mean_abs_dx for r in runs)
        dy = sum(r.mean_abs_dy for r in runs)
        tests[t] = {
            "fraction_collided": sum(r.collided for r in runs) / len(runs),
            "mean_collision_leg": float(np.mean(legs)) if legs else None,
            "median_max_drift": float(np.median([r.max_drift for r in runs])),
            "max_max_drift": float(max(r.max_drift for r in runs)),
            "median_drift_slope": float(np.nanmedian([r.drift_slope for r in runs]))
            if any(math.isfinite(r.drift_slope) for r in runs) else None,
            "xy_ratio": dx / dy if dy > 0 else None,
            "containment": (sum(r.inside for r in runs) / sum(r.with_set for r in runs))
            if sum(r.with_set for r in runs) else None,
        }
    return {"n_seeds": n, "claims": {k: counts[k] / n for k in counts}, "tests": tests}
