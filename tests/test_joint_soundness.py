"""The joint methods' TANGENT verdicts and fallbacks, against an independent oracle.

A strip that touches the prior is settled by the closed form's certified cut, so every result of
``sdp`` and ``exact`` must contain ``prior ∩ strips`` of the given doubles: checked on the true
boundary points of ``tests/exact_region.py`` and ``tests/exact_region_nd.py`` (60 digits), with
every miss confirmed or refuted by double points decided in exact rationals
(``tests/soundness_sweep.py``). ``sdp`` never raises ``ValidationError`` on valid input, and a
solver failure in ``fuse`` falls back to the certified sequential closed form unless the caller
asks for the error.
"""

from __future__ import annotations

import math
from decimal import Decimal
from types import SimpleNamespace

import numpy as np
import pytest
from soundness_sweep import (
    MethodTally,
    StripTuple,
    edge_at,
    in_region_exact,
    judge,
    oracle_points,
    outside_exact,
)

from setfusion import Ellipsoid, FusionResult, FusionStatus, SolverError, Strip
from setfusion.errors import ValidationError
from setfusion.fusion import conic as conic_mod
from setfusion.fusion.api import fuse
from setfusion.fusion.closed_form import parallel_cut, sequential_cuts

# a reported cap: α₋ = 1 − 2.8e-12 (a real cap), cond(P) ≈ 5e5, and a point of
# prior ∩ strip (checked below in exact rationals) that the old TANGENT ball of radius 0 missed
CAP_P = np.array([[2354851789.381125, 1491982163.2062607],
                  [1491982163.2062607, 945291972.597586]])
CAP_C = np.array([-35.15061854277063, -10.159471843338721])
CAP_STRIP: StripTuple = (np.array([0.0370422933230464, -0.05854715706351241]),
                         4.129934559466458, 11.15857432563028)
CAP_X = (-25298.37852898678, -16076.611399023006)
# a reported case: an SDP whose ellipse is not positive definite to working precision
THIN_P = np.array([[5283230.87615477, -2704966.9911087938],
                   [-2704966.9911087938, 1386036.1493001922]])
THIN_C = np.array([14.745702799632753, -33.947743085150336])
THIN_STRIPS: list[StripTuple] = [
    (np.array([0.05170425034869523, 0.10265058430247162]), -2.6869608233156943,
     -2.6869570334911703),
    (np.array([0.00736130951274998, 0.02009050553082144]), -math.inf, 4.967854096287067)]


def _fuse(c: np.ndarray, P: np.ndarray, strips: list[StripTuple], method: str,
          **options: object) -> FusionResult:
    return fuse(Ellipsoid(c, P), [Strip(a, lo, hi) for a, lo, hi in strips], method=method,
                **options)


def _same(E: Ellipsoid | None, F: Ellipsoid | None) -> bool:
    return E is not None and F is not None and np.array_equal(E.center, F.center) and \
        np.array_equal(E.shape, F.shape)


def _judged(c: np.ndarray, P: np.ndarray, strips: list[StripTuple], res: FusionResult,
            seed: int = 0) -> MethodTally:
    tally = MethodTally()
    judge(c, P, strips, res, oracle_points(c, P, strips, np.random.default_rng(seed)), tally)
    return tally


@pytest.mark.parametrize("method", ["sdp", "exact", "closed_form"])
def test_issue_cap_reproducer_holds_the_point(method: str) -> None:
    assert in_region_exact(CAP_C, CAP_P, [CAP_STRIP], CAP_X)  # the witness is in the region
    res = _fuse(CAP_C, CAP_P, [CAP_STRIP], method)
    assert not outside_exact(res, CAP_X)
    tally = _judged(CAP_C, CAP_P, [CAP_STRIP], res)
    assert not tally.violations and not tally.wrong_empty
    # the better sound set: the closed form's certified thin cap, not a ball
    cut = parallel_cut(Ellipsoid(CAP_C, CAP_P), Strip(*CAP_STRIP))
    assert res.status is FusionStatus.REDUCED and _same(res.ellipsoid, cut.ellipsoid)


def test_the_old_radius_zero_ball_is_caught_by_the_oracle() -> None:
    """The checker has teeth: the ball the joint methods used to return is a confirmed miss."""
    tip = CAP_C + CAP_P @ CAP_STRIP[0] / math.sqrt(float(CAP_STRIP[0] @ CAP_P @ CAP_STRIP[0]))
    old = FusionResult(FusionStatus.TANGENT, None, "sdp", point=tip, radius=0.0)
    assert outside_exact(old, CAP_X)
    tally = _judged(CAP_C, CAP_P, [CAP_STRIP], old)
    assert tally.violations["TANGENT"] == tally.confirmed["TANGENT"] == 1
    assert tally.confirmed_points > 0


@pytest.mark.parametrize("method", ["sdp", "exact"])
def test_issue_thin_reproducer_gives_a_sound_set_not_an_error(method: str) -> None:
    res = _fuse(THIN_C, THIN_P, THIN_STRIPS, method)
    assert res.status is FusionStatus.REDUCED and res.method == method
    assert "returned the sequential closed-form bound" in res.message
    tally = _judged(THIN_C, THIN_P, THIN_STRIPS, res)
    assert not tally.violations and not tally.wrong_empty


def _cap_case(k: int, m: int, cond: float, upper: bool, rng: np.random.Generator
              ) -> tuple[np.ndarray, np.ndarray, list[StripTuple]]:
    """A prior of condition ``cond``, a cap ``α = 1 − 10⁻ᵏ`` (for the given doubles) across its
    thinnest axis, where a float ``τ`` rounds worst, and ``m − 1`` strips through its tip."""
    t = rng.uniform(0, math.pi)
    R = np.array([[math.cos(t), -math.sin(t)], [math.sin(t), math.cos(t)]])
    big = 10.0 ** rng.uniform(0, 3)
    P = R @ np.diag([big**2, big**2 / cond]) @ R.T
    P = 0.5 * (P + P.T)
    c = rng.uniform(-1, 1, 2) * big
    a = R[:, 1] + 1e-3 * rng.standard_normal(2)  # near the thin axis
    tau = math.sqrt(float(a @ P @ a))
    edge = edge_at(a, c, P, 1 - Decimal(10) ** -k)
    strips: list[StripTuple] = [(a, edge, math.inf) if upper else (-a, -math.inf, -edge)]
    tip = c + P @ a / tau
    for _ in range(m - 1):
        b = rng.standard_normal(2)
        tb, bx = math.sqrt(float(b @ P @ b)), float(b @ tip)
        w_lo, w_hi = 10.0 ** rng.uniform(-9, -3, 2)
        strips.append((b, bx - tb * w_lo, bx + tb * w_hi))
    return c, P, strips


@pytest.mark.parametrize("method", ["sdp", "exact"])
def test_near_tangent_caps_contain_the_true_region(method: str) -> None:
    # α = 1 − 10⁻ᵏ for k = 6..14, M = 1..3, condition numbers 1, 1e3, 1e6, both sides
    rng = np.random.default_rng(27)
    seen: set[FusionStatus] = set()
    for k in range(6, 15):
        for m in (1, 2, 3):
            cond = 10.0 ** (3 * ((k + m) % 3))
            c, P, strips = _cap_case(k, m, cond, bool((k + m) % 2), rng)
            res = _fuse(c, P, strips, method)
            seen.add(res.status)
            tally = _judged(c, P, strips, res, seed=k)
            assert not tally.violations and not tally.wrong_empty, (k, m, cond, res)
            assert res.status is not FusionStatus.EMPTY, (k, m)  # the tip is in every strip
    assert {FusionStatus.TANGENT, FusionStatus.REDUCED} <= seen  # both verdicts exercised


def _failing_solver(monkeypatch: pytest.MonkeyPatch) -> None:
    def boom(*args: object, **kwargs: object) -> SimpleNamespace:
        raise RuntimeError("injected solver crash")

    monkeypatch.setattr(conic_mod, "_clarabel_solve", boom)


@pytest.mark.parametrize("method", ["sdp", "exact"])
def test_a_solver_failure_falls_back_to_the_sequential_closed_form(
        method: str, monkeypatch: pytest.MonkeyPatch) -> None:
    E = Ellipsoid([0.5, -1.0], np.diag([3.0, 1.0]))
    strips = [Strip([1.0, 0.3], -0.5, 1.0), Strip([-0.2, 1.0], -1.5, 0.2)]
    _failing_solver(monkeypatch)
    res = fuse(E, strips, method=method)
    seq = sequential_cuts(E, strips)
    assert res.method == method and res.status is seq.status is FusionStatus.REDUCED
    assert _same(res.ellipsoid, seq.ellipsoid) and res.constraint_status == seq.constraint_status
    assert res.message.startswith("solver failure (") and "injected solver crash" in res.message
    assert res.certificate is not None and res.certificate.solver_status == "solver_error"
    with pytest.raises(SolverError, match="injected solver crash") as info:
        fuse(E, strips, method=method, on_solver_error="raise")
    assert isinstance(info.value.__cause__, RuntimeError)


def test_a_fallback_keeps_one_status_per_input_strip(monkeypatch: pytest.MonkeyPatch) -> None:
    # two parallel strips are merged before the SDP; the fallback is expanded back
    E = Ellipsoid([0.0, 0.0], np.diag([4.0, 1.0]))
    strips = [Strip([1.0, 0.0], -1.0, 1.5), Strip([2.0, 0.0], -1.0, 2.0),
              Strip([0.3, 1.0], -0.5, 0.5)]
    _failing_solver(monkeypatch)
    res = fuse(E, strips, method="sdp")
    assert "solver failure" in res.message and len(res.constraint_status) == 3
    assert res.status is FusionStatus.REDUCED


def test_on_solver_error_is_validated() -> None:
    E = Ellipsoid([0.0, 0.0], np.eye(2))
    with pytest.raises(ValidationError, match="on_solver_error: expected 'fallback' or 'raise'"):
        fuse(E, Strip([1.0, 0.0], -0.5, 0.5), method="sdp", on_solver_error="ignore")


@pytest.mark.parametrize("case", [
    # two sweep cases where exact's separation, evaluated in the trigonometric form, missed the
    # maximum of a thin candidate by 0.31 and 0.008 of its quadratic form
    (np.array([1.9664977176806093, 4.444025244703022]),
     np.array([[5.4818479446654615, 1.3538233330212157], [1.3538233330212157, 2.455362722770828]]),
     [(np.array([-0.05066358009402577, -0.0657557871054623]), -0.694651242709873,
       -0.5754466829686241)]),
    (np.array([-0.04420814300911877, 0.007215996376269663]),
     np.array([[0.47875763104184604, 0.24819853102450928],
               [0.24819853102450928, 2.1858123890259864]]),
     [(np.array([-1.1620052226516535, -1.9393392307724904]), 3.1974403520266073,
       4.955324353687637)]),
])
def test_exact_thin_caps_contain_the_true_region(case: tuple) -> None:
    c, P, strips = case
    res = _fuse(c, P, strips, "exact")
    tally = _judged(c, P, strips, res)
    assert res.status is FusionStatus.REDUCED
    assert not tally.violations and not tally.wrong_empty
