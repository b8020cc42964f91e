"""Lines fitted to range points, with guaranteed bounds on their parameters.

A line in the sensor's frame is ``{q : n(φ)ᵀq = p}`` with ``n(φ) = (cos φ, sin φ)``, the points
``q = ρ u(β)`` measured from the laser (the estimators give the bearings in the robot's axes,
``β + m_θ`` for a laser mounted with heading ``m_θ``). Convention: the normal points from the
line towards the laser, so ``p ≤ 0`` (``−p`` is the distance from the laser to the line). A map
edge seen from free space has its outward normal pointing at the laser, so with this convention
the line of map edge ``m`` is ``φ = αₘ − θ``, ``p = rₘ − n(αₘ)ᵀs`` with ``s`` the laser's
position (``t`` for a laser at the robot's origin; the paper's section 4.1; ``docs/theory.md``,
"Line bounds", which also gives the strip on the robot's position for a mounted laser).

The bounds (a guarantee, not a standard deviation)
--------------------------------------------------
A return reported at the nominal bearing ``βᵢ`` with range ``ρᵢ`` comes from the true point
``qᵢ* = rᵢ·u(βᵢ + bᵢ)`` (``u(a) = (cos a, sin a)``) with ``|ρᵢ − rᵢ| ≤ ε_r`` (the sensor's declared
``range_bound``, bias included) and ``|bᵢ| ≤ ε_β`` (``bearing_bound``). The reported point
``qᵢ = ρᵢ·u(βᵢ)`` then satisfies (law of cosines)

    |qᵢ − qᵢ*|² = (ρᵢ − rᵢ)² + 4ρᵢrᵢ sin²(bᵢ/2) ≤ ε_r² + ρᵢ(ρᵢ + ε_r)·h² =: dᵢ²,  h = 2 sin(ε_β/2),

(the right side is increasing in ``|bᵢ|`` and convex in ``rᵢ``, so its maximum over the error box
is at ``|bᵢ| = ε_β``, ``rᵢ = ρᵢ + ε_r``; it is attained, so the bound is tight),

and since ``qᵢ*`` lies on the true line (φ*, p*): ``|n(φ*)ᵀqᵢ − p*| ≤ dᵢ`` for every point.

* Orientation. For two points ``i, j`` with chord ``qⱼ − qᵢ = L·u(γ)``:
  ``|n(φ*)ᵀ(qⱼ − qᵢ)| = L·|cos(φ* − γ)| ≤ dᵢ + dⱼ``, so ``φ* ∈ ψᵢⱼ ± asin((dᵢ + dⱼ)/L) (mod π)``
  with ``ψᵢⱼ = γ + π/2`` the chord's normal. The points are ordered along the line and every point
  of the first ``k = min(pairs_per_end, n // 3)`` is paired with every point of the last ``k``
  (long chords give tight intervals); pairs with ``(dᵢ + dⱼ)/L > max_pair_sine`` are not used.
  The intervals are taken on the branch of the tightest pair and intersected (robustly: see
  ``LineBoundConfig.robust_points``). With every half-width at most
  ``asin(max_pair_sine) ≤ π/6`` two true intervals overlap only on one branch, so the branch
  choice is exact; the remaining π-ambiguity (the normal's sign) is resolved by requiring
  ``p < 0`` on the whole bound (the sensor is on the normal's side), else the line is refused.
* Distance. ``p* ∈ [maxᵢ min_{φ∈Φ} (ρᵢ cos(φ − βᵢ) − dᵢ), minᵢ max_{φ∈Φ} (ρᵢ cos(φ − βᵢ) + dᵢ)]``,
  the extrema of the cosine over the interval being computed exactly (robustly: the
  ``(t + 1)``-th largest lower and smallest upper end, ``t = robust_points``). ``Φ`` may be narrowed
  first by any other sound orientation information (the C-estimator intersects it with the
  fused orientation of the robot, mapped through ``φ = αₘ − θ``).

Both bounds contain the true parameters whenever the errors are within the declared bounds and
at most ``robust_points`` of the points do not belong to the line; ``tests/test_lines.py`` checks
this on thousands of seeded scans with errors at and inside the bounds, and with an outlier.

The point estimate is the weighted total-least-squares line (weights ``1/dᵢ²``, in the style of
Pfister, Roumeliotis & Burdick, "Weighted line fitting algorithms for mobile robot map building
and efficient data representation", ICRA 2003), whose first-order covariance is given by
:func:`line_covariance` (used by the EKF baseline). Under random (uniform) errors it lies in
the bound box (tested); under adversarial errors at the bounds (e.g. every range biased by
``+ε_r``) it can fall just outside, the box being then the better information.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from .._numba import argsort_stable, order_statistic
from .._typing import ArrayLike, FloatArray
from ..errors import ValidationError
from ..tolerances import CONTAINS_TOL
from ..validation import check_finite_scalar, check_positive, check_shape

__all__ = [
    "LineBoundConfig",
    "LineFit",
    "LineStatus",
    "fit_line",
    "line_covariance",
    "point_error_bound",
]

TWO_PI = 2.0 * math.pi
HALF_PI = 0.5 * math.pi


class LineStatus(enum.IntEnum):
    """Outcome of fitting a bounded line to points.

    Attributes
    ----------
    OK
        Estimate and bounds are available.
    TOO_FEW
        Fewer points than ``min_points``.
    TOO_SHORT
        No pair of points is far enough apart to bound the orientation.
    INCONSISTENT
        The pair intervals (or the distance bounds) do not intersect: the points cannot lie on
        one line within their error bounds (outliers or a wrong assignment).
    NEAR_SENSOR
        The distance bound reaches ``p ≥ 0``: the normal's sign cannot be decided.
    """

    OK = 0
    TOO_FEW = 1
    TOO_SHORT = 2
    INCONSISTENT = 3
    NEAR_SENSOR = 4


@dataclass(frozen=True)
class LineBoundConfig:
    """Parameters of the line bounds (shared by the estimator and the prediction path).

    Parameters
    ----------
    min_points : int
        Fewest points a line needs (≥ 3).
    pairs_per_end : int
        ``k``: the first ``k`` points (along the line) are paired with the last ``k``; the
        actual ``k`` is ``min(pairs_per_end, n // 3)``, at least 1.
    max_pair_sine : float
        A pair is used only when ``(dᵢ + dⱼ)/L ≤ max_pair_sine`` (in (0, 0.5]).
    robust_points : int
        The bounds stay valid when up to ``t = robust_points`` of a line's points are outliers:
        the distance bound uses the ``(t + 1)``-th most constraining point on each side, the
        orientation bound ignores the ``t·k`` most constraining pair ends on each side (a point
        is in at most ``k`` pairs); must be smaller than ``min_points``.
    gate_passes : int
        Gating passes of the estimator (and of the prediction path): pass 1 gates the points
        with the maintained consensus; pass k > 1 re-gates them with the consensus fused in
        pass k − 1 (smaller, so fewer points are ambiguous) and fuses the new lines with the
        maintained consensus again (see :mod:`setfusion.estimator.cestimator`).
    """

    min_points: int = 6
    pairs_per_end: int = 8
    max_pair_sine: float = 0.5
    robust_points: int = 1
    gate_passes: int = 2

    def __post_init__(self) -> None:
        if int(self.min_points) != self.min_points or self.min_points < 3:
            raise ValidationError(
                f"min_points: expected an integer >= 3, found {self.min_points!r}"
            )
        if int(self.pairs_per_end) != self.pairs_per_end or self.pairs_per_end < 1:
            raise ValidationError(
                f"pairs_per_end: expected an integer >= 1, found {self.pairs_per_end!r}"
            )
        if int(self.gate_passes) != self.gate_passes or self.gate_passes < 1:
            raise ValidationError(
                f"gate_passes: expected an integer >= 1, found {self.gate_passes!r}"
            )
        object.__setattr__(self, "gate_passes", int(self.gate_passes))
        if int(self.robust_points) != self.robust_points or not (
            0 <= self.robust_points < self.min_points
        ):
            raise ValidationError(
                f"robust_points: expected an integer in [0, min_points), found "
                f"{self.robust_points!r}"
            )
        object.__setattr__(self, "robust_points", int(self.robust_points))
        s = check_finite_scalar(self.max_pair_sine, "max_pair_sine")
        if not 0.0 < s <= 0.5:
            raise ValidationError(f"max_pair_sine: expected a number in (0, 0.5], found {s}")
        object.__setattr__(self, "min_points", int(self.min_points))
        object.__setattr__(self, "pairs_per_end", int(self.pairs_per_end))
        object.__setattr__(self, "max_pair_sine", s)


@dataclass(frozen=True)
class LineFit:
    """A fitted line with guaranteed parameter bounds (about the laser, module docstring).

    Attributes
    ----------
    status : LineStatus
        Outcome; the numbers below are meaningful only when ``OK`` (NaN otherwise, except the
        estimate, which is kept when it exists).
    phi, p : float
        Weighted total-least-squares estimate φ̂ (normal angle, wrapped to [−π, π)) and p̂ ≤ 0.
    phi_lo, phi_hi : float
        Bound ``φ* ∈ [phi_lo, phi_hi]`` on the branch of ``phi`` (not wrapped).
    p_lo, p_hi : float
        Bound ``p* ∈ [p_lo, p_hi]`` (computed over ``[phi_lo, phi_hi]``, narrowed by any
        orientation limit given to :func:`fit_line`).
    n_points : int
        Number of points used.
    """

    status: LineStatus
    phi: float
    p: float
    phi_lo: float
    phi_hi: float
    p_lo: float
    p_hi: float
    n_points: int

    @property
    def ok(self) -> bool:
        """Whether the bounds are available."""
        return self.status is LineStatus.OK

    def contains(self, phi: float, p: float, tol: float = CONTAINS_TOL) -> bool:
        """Whether ``(phi, p)`` lies in the bound box (``phi`` compared on the circle)."""
        if not self.ok:
            return False
        d = math.remainder(phi - 0.5 * (self.phi_lo + self.phi_hi), TWO_PI)
        return (abs(d) <= 0.5 * (self.phi_hi - self.phi_lo) + tol
                and self.p_lo - tol <= p <= self.p_hi + tol)


# ----------------------------------------------------------------------------- kernels
@njit(cache=True)
def wrap_scalar(a: float) -> float:
    """Wrap to [−π, π)."""
    return (a + math.pi) % TWO_PI - math.pi


@njit(cache=True)
def _tls(x: FloatArray, y: FloatArray, w: FloatArray, n: int) -> tuple[float, float]:
    """Weighted total-least-squares line (φ̂, p̂) with p̂ ≤ 0."""
    sw = 0.0
    mx = 0.0
    my = 0.0
    for i in range(n):
        sw += w[i]
        mx += w[i] * x[i]
        my += w[i] * y[i]
    mx /= sw  # x̄ = Σwᵢxᵢ / Σwᵢ
    my /= sw
    sxx = 0.0
    syy = 0.0
    sxy = 0.0
    for i in range(n):
        dx = x[i] - mx
        dy = y[i] - my
        sxx += w[i] * dx * dx
        syy += w[i] * dy * dy
        sxy += w[i] * dx * dy
    phi = 0.5 * math.atan2(-2.0 * sxy, syy - sxx)  # φ̂ = ½ atan2(−2Sxy, Syy − Sxx)
    p = math.cos(phi) * mx + math.sin(phi) * my  # p̂ = n(φ̂)ᵀq̄
    if p > 0.0:  # normal towards the sensor: p̂ ≤ 0
        phi += math.pi
        p = -p
    return wrap_scalar(phi), p


@njit(cache=True)
def phi_stage(x: FloatArray, y: FloatArray, d: FloatArray, n: int, pairs_per_end: int,
               max_pair_sine: float, robust: int) -> tuple[float, float, float, float, int]:
    """TLS estimate and the orientation bound of one line.

    Returns ``(phi_hat, p_hat, phi_lo, phi_hi, status)``; ``phi_lo ≤ phi_hat ≤ phi_hi`` is not
    guaranteed (the bound is about the truth), but holds in practice. With ``robust = t`` the
    ``t·k`` most constraining pair ends are ignored on each side (an outlier is in at most
    ``k`` pairs), so the bound holds when at most ``t`` points are outliers.
    """
    w = np.empty(n)
    for i in range(n):
        w[i] = 1.0 / (d[i] * d[i])  # weights 1/dᵢ²
    phi_hat, p_hat = _tls(x, y, w, n)
    # order along the line: s = tᵀq with t = (−sin φ̂, cos φ̂)
    s = np.empty(n)
    ts, tc = -math.sin(phi_hat), math.cos(phi_hat)
    for i in range(n):
        s[i] = ts * x[i] + tc * y[i]
    order = argsort_stable(s)  # ties (equal s) keep their input order
    k = min(pairs_per_end, n // 3)
    if k < 1:
        k = 1
    # pass 1: chord normals ψᵢⱼ (relative to φ̂, representative mod π in [−π/2, π/2]) and
    # half-widths asin((dᵢ + dⱼ)/Lᵢⱼ) of the usable pairs
    cen = np.empty(k * k)
    hw = np.empty(k * k)
    used = 0
    best = -1
    for a in range(k):
        i = order[a]
        for b in range(k):
            j = order[n - 1 - b]
            vx = x[j] - x[i]
            vy = y[j] - y[i]
            L = math.sqrt(vx * vx + vy * vy)
            e = d[i] + d[j]
            if L <= 0.0 or e > max_pair_sine * L:
                continue
            rel = wrap_scalar(math.atan2(vy, vx) + HALF_PI - phi_hat)  # ψ = γ + π/2, minus φ̂
            if rel > HALF_PI:
                rel -= math.pi
            elif rel < -HALF_PI:
                rel += math.pi
            cen[used] = rel
            hw[used] = math.asin(e / L)  # asin((dᵢ + dⱼ)/Lᵢⱼ)
            if best < 0 or hw[used] < hw[best]:
                best = used
            used += 1
    # pass 2: every interval on the branch of the tightest pair, intersected
    T = robust * k  # pairs an outlier can spoil
    if used <= T:
        return phi_hat, p_hat, math.nan, math.nan, 2
    los = np.empty(used)
    his = np.empty(used)
    for u in range(used):
        c = cen[u] - cen[best]
        if c > HALF_PI:  # the representative of ψᵢⱼ (mod π) nearest the reference
            c -= math.pi
        elif c < -HALF_PI:
            c += math.pi
        c += cen[best]
        los[u] = c - hw[u]
        his[u] = c + hw[u]
    if T == 0:
        lo = los.max()
        hi = his.min()
    else:
        # los.shape[0] (= used), not used: a counter that starts as the literal 0 would
        # compile a second order_statistic
        lo = order_statistic(los, los.shape[0], used - 1 - T)  # (T+1)-th largest lower end
        hi = order_statistic(his, his.shape[0], T)  # (T+1)-th smallest upper end
    if lo > hi:
        return phi_hat, p_hat, math.nan, math.nan, 3
    return phi_hat, p_hat, phi_hat + lo, phi_hat + hi, 0


@njit(cache=True)
def trimmed_phi_stage(x: FloatArray, y: FloatArray, d: FloatArray, min_points: int,
                       pairs_per_end: int, max_pair_sine: float, robust: int,
                       trim_threshold: float, max_trim: int
                       ) -> tuple[float, float, float, float, int, np.ndarray]:
    """:func:`phi_stage` after removing outliers, one at a time (heuristic; only removes).

    The point with the largest normalized TLS residual ``|n(φ̂)ᵀqᵢ − p̂|/dᵢ`` is removed while
    that residual exceeds ``trim_threshold`` or the pair intervals do not intersect, at most
    ``max_trim`` times and never below ``min_points`` points. Removing a point never breaks the
    bound (it holds for any subset of the line's points); it only drops outliers that would.
    Returns ``(phi_hat, p_hat, phi_lo, phi_hi, status, keep)``.
    """
    n_all = x.shape[0]
    keep = np.ones(n_all, dtype=np.bool_)
    n = n_all
    for it in range(max_trim + 1):
        xs = np.empty(n)
        ys = np.empty(n)
        ds = np.empty(n)
        idx = np.empty(n, dtype=np.int64)
        j = 0
        for i in range(n_all):
            if keep[i]:
                xs[j] = x[i]
                ys[j] = y[i]
                ds[j] = d[i]
                idx[j] = i
                j += 1
        if n < min_points:
            return math.nan, math.nan, math.nan, math.nan, 1, keep
        w = np.empty(n)
        for i in range(n):
            w[i] = 1.0 / (ds[i] * ds[i])
        phi_hat, p_hat = _tls(xs, ys, w, n)
        c = math.cos(phi_hat)
        sn = math.sin(phi_hat)
        worst = 0
        worst_r = -1.0
        for i in range(n):
            r = abs(c * xs[i] + sn * ys[i] - p_hat) / ds[i]  # |n(φ̂)ᵀqᵢ − p̂|/dᵢ
            if r > worst_r:
                worst_r = r
                worst = i
        can_trim = it < max_trim and n - 1 >= min_points
        if worst_r > trim_threshold:
            if not can_trim:
                return phi_hat, p_hat, math.nan, math.nan, 3, keep  # too many outliers
            keep[idx[worst]] = False
            n -= 1
            continue
        out = phi_stage(xs, ys, ds, n, pairs_per_end, max_pair_sine, robust)
        if out[4] == 3 and can_trim:
            keep[idx[worst]] = False
            n -= 1
            continue
        return out[0], out[1], out[2], out[3], out[4], keep
    return math.nan, math.nan, math.nan, math.nan, 3, keep


@njit(cache=True)
def _cos_range(a: float, b: float) -> tuple[float, float]:
    """Exact (min, max) of cos over [a, b] with 0 ≤ b − a < 2π."""
    a0 = wrap_scalar(a)  # a0 ∈ [−π, π)
    b0 = a0 + (b - a)
    ca = math.cos(a)
    cb = math.cos(b)
    cmax = ca if ca > cb else cb
    cmin = ca if ca < cb else cb
    if a0 <= 0.0 <= b0 or b0 >= TWO_PI:  # contains 2kπ
        cmax = 1.0
    if a0 <= math.pi <= b0 or a0 <= -math.pi <= b0:  # contains π + 2kπ
        cmin = -1.0
    return cmin, cmax


@njit(cache=True)
def p_stage(rho: FloatArray, beta: FloatArray, d: FloatArray, n: int, phi_lo: float,
             phi_hi: float, robust: int) -> tuple[float, float, int]:
    """Distance bound over φ ∈ [phi_lo, phi_hi]; returns ``(p_lo, p_hi, status)``.

    ``p ≥ (robust+1)-th largest of minᵩ(ρᵢcos(φ − βᵢ) − dᵢ)`` and ``p ≤ (robust+1)-th
    smallest of maxᵩ(ρᵢcos(φ − βᵢ) + dᵢ)``: valid when at most ``robust`` points are outliers.
    """
    lo_i = np.empty(n)
    hi_i = np.empty(n)
    for i in range(n):
        cmin, cmax = _cos_range(phi_lo - beta[i], phi_hi - beta[i])
        lo_i[i] = rho[i] * cmin - d[i]  # min_φ ρᵢcos(φ − βᵢ) − dᵢ
        hi_i[i] = rho[i] * cmax + d[i]  # max_φ ρᵢcos(φ − βᵢ) + dᵢ
    if robust <= 0:
        p_lo = lo_i.max()
        p_hi = hi_i.min()
    elif robust >= n:
        return math.nan, math.nan, 3
    else:
        p_lo = order_statistic(lo_i, n, n - 1 - robust)  # (robust+1)-th largest
        p_hi = order_statistic(hi_i, n, robust)  # (robust+1)-th smallest
    if p_lo > p_hi:
        return math.nan, math.nan, 3
    if p_hi >= 0.0:
        return p_lo, p_hi, 4
    return p_lo, p_hi, 0


@njit(cache=True)
def narrow_arc(f_lo: float, f_hi: float, lim_lo: float, lim_hi: float) -> tuple[float, float, int]:
    """Intersect [f_lo, f_hi] with the arc [lim_lo, lim_hi] (brought to the branch of f)."""
    if not (math.isfinite(lim_lo) and math.isfinite(lim_hi)):
        return f_lo, f_hi, 0
    mid = 0.5 * (f_lo + f_hi)
    shift = mid - wrap_scalar(mid - 0.5 * (lim_lo + lim_hi)) - 0.5 * (lim_lo + lim_hi)
    lo = max(f_lo, lim_lo + shift)
    hi = min(f_hi, lim_hi + shift)
    if lo > hi:
        return math.nan, math.nan, 3
    return lo, hi, 0


# ----------------------------------------------------------------------------- public API
def point_error_bound(ranges: ArrayLike, range_bound: float, bearing_bound: float) -> FloatArray:
    """Bound ``dᵢ`` on the distance between a reported point and the true point.

    Parameters
    ----------
    ranges : array_like
        Measured ranges ρᵢ (in; not finite: no return).
    range_bound : float
        ε_r, the declared bound on the total range error (bias included), ≥ 0.
    bearing_bound : float
        ε_β, the declared bound on the bearing error (rad), ≥ 0.

    Returns
    -------
    ndarray
        ``dᵢ = √(ε_r² + ρᵢ(ρᵢ + ε_r)·h²)``, ``h = 2 sin(min(ε_β, π)/2)``: the largest distance
        between the reported and the true point (attained); NaN where there is no return.

    Notes
    -----
    Derivation in the module docstring (the paper's "model of the sensor errors", section 4.1).
    """
    er = check_positive(range_bound, "range_bound", strict=False)
    eb = check_positive(bearing_bound, "bearing_bound", strict=False)
    rho = np.asarray(ranges, dtype=np.float64)
    h = 2.0 * math.sin(0.5 * min(eb, math.pi))  # h = 2 sin(ε_β/2)
    d = np.sqrt(er * er + rho * (rho + er) * (h * h))  # dᵢ = √(ε_r² + ρᵢ(ρᵢ + ε_r)h²)
    return np.where(np.isfinite(rho), d, np.nan)


def fit_line(
    ranges: ArrayLike,
    bearings: ArrayLike,
    range_bound: float,
    bearing_bound: float,
    *,
    config: LineBoundConfig | None = None,
    phi_limit: tuple[float, float] | None = None,
) -> LineFit:
    """Fit a line to range points and bound its parameters (robot frame).

    Parameters
    ----------
    ranges, bearings : array_like, shape (n,)
        Reported ranges ρᵢ (in) and nominal bearings βᵢ (rad) of the points, any order.
    range_bound, bearing_bound : float
        The sensor's declared bounds ε_r (in) and ε_β (rad), see :func:`point_error_bound`.
    config : LineBoundConfig, optional
        Pair selection and ``min_points`` (default ``LineBoundConfig()``).
    phi_limit : (float, float), optional
        Other sound knowledge ``φ* ∈ [lo, hi]`` (an arc): the orientation bound is intersected
        with it before the distance bound is computed.

    Returns
    -------
    LineFit
        Estimate and bounds; see :class:`LineStatus` for the failure modes.

    Notes
    -----
    The paper's section 4.1 ("a form of least square fitting", the LS-lines lᵢ, and the
    uncertainties σ_pᵢ, σ_θᵢ of relations (2)-(3)); here σ's are guaranteed bounds, derived in
    the module docstring.
    """
    cfg = config if config is not None else LineBoundConfig()
    rho = check_shape(ranges, (None,), "ranges")
    beta = check_shape(bearings, (rho.shape[0],), "bearings")
    er = check_positive(range_bound, "range_bound", strict=False)
    eb = check_positive(bearing_bound, "bearing_bound", strict=False)
    if (rho <= 0).any():
        raise ValidationError(f"ranges: expected positive ranges, found min {rho.min()}")
    n = rho.shape[0]
    if er == 0.0 and eb == 0.0:
        raise ValidationError("range_bound, bearing_bound: expected at least one > 0, found 0, 0")
    if n < cfg.min_points:
        return LineFit(LineStatus.TOO_FEW, math.nan, math.nan, math.nan, math.nan, math.nan,
                       math.nan, n)
    if phi_limit is None:
        lim_lo, lim_hi = -math.inf, math.inf
    else:
        lim_lo = check_finite_scalar(phi_limit[0], "phi_limit[0]")
        lim_hi = check_finite_scalar(phi_limit[1], "phi_limit[1]")
        if lim_hi < lim_lo:
            raise ValidationError(f"phi_limit: expected lo <= hi, found {phi_limit}")
    rho, beta = np.ascontiguousarray(rho), np.ascontiguousarray(beta)
    d = point_error_bound(rho, er, eb)
    # the estimator's stages: Φ from the point pairs, narrowed by phi_limit, then [p₋, p₊]
    phi_hat, p_hat, f_lo, f_hi, st = phi_stage(rho * np.cos(beta), rho * np.sin(beta), d, n,
                                               cfg.pairs_per_end, cfg.max_pair_sine,
                                               cfg.robust_points)  # qᵢ = ρᵢ u(βᵢ)
    p_lo = p_hi = math.nan
    if st == 0:
        f_lo, f_hi, st = narrow_arc(f_lo, f_hi, lim_lo, lim_hi)
    if st == 0:
        p_lo, p_hi, st = p_stage(rho, beta, d, n, f_lo, f_hi, cfg.robust_points)
    return LineFit(LineStatus(int(st)), float(phi_hat), float(p_hat), float(f_lo), float(f_hi),
                   float(p_lo), float(p_hi), n)


def line_covariance(
    ranges: ArrayLike,
    bearings: ArrayLike,
    var_range: float,
    var_bearing: float,
    *,
    weights: ArrayLike | None = None,
) -> tuple[float, float, FloatArray]:
    """First-order covariance of the (weighted) total-least-squares line ``(φ̂, p̂)``.

    Parameters
    ----------
    ranges, bearings : array_like, shape (n,)
        Points in polar form (ρᵢ, βᵢ).
    var_range, var_bearing : float
        Variances of the independent range and bearing errors of each point.
    weights : array_like, optional
        TLS weights (default uniform; the estimator uses ``1/dᵢ²``).

    Returns
    -------
    phi, p : float
        The TLS estimate (same convention as :func:`fit_line`, ``p ≤ 0``).
    covariance : ndarray, shape (2, 2)
        ``Σ = Σᵢ Jᵢ diag(σ_ρ², σ_β²) Jᵢᵀ`` with ``Jᵢ = ∂(φ̂, p̂)/∂(ρᵢ, βᵢ)``.

    Notes
    -----
    Implicit differentiation of the TLS optimality condition
    ``F(φ, q) = Σ wᵢ (nᵀvᵢ)(n′ᵀvᵢ) = 0``, ``vᵢ = qᵢ − q̄``, ``n′ = dn/dφ``:
    ``∂φ/∂qᵢ = −wᵢ[(n′ᵀvᵢ)n + (nᵀvᵢ)n′] / Σⱼ wⱼ[(n′ᵀvⱼ)² − (nᵀvⱼ)²]`` and
    ``∂p/∂qᵢ = wᵢnᵀ/Σw + (n′ᵀq̄)·∂φ/∂qᵢ``; then ``∂qᵢ/∂ρᵢ = u(βᵢ)``, ``∂qᵢ/∂βᵢ = ρᵢu′(βᵢ)``.
    This is the first-order line covariance of Pfister, Roumeliotis & Burdick (ICRA 2003)
    for independent polar point errors.
    """
    rho = check_shape(ranges, (None,), "ranges")
    beta = check_shape(bearings, (rho.shape[0],), "bearings")
    n = rho.shape[0]
    if n < 2:
        raise ValidationError(f"ranges: expected at least 2 points, found {n}")
    sr2 = check_positive(var_range, "var_range", strict=False)
    sb2 = check_positive(var_bearing, "var_bearing", strict=False)
    w = np.ones(n) if weights is None else check_shape(weights, (n,), "weights")
    x = rho * np.cos(beta)
    y = rho * np.sin(beta)
    phi, p = _tls(x, y, np.ascontiguousarray(w, dtype=np.float64), n)
    nv = np.array([math.cos(phi), math.sin(phi)])  # n(φ)
    nd = np.array([-math.sin(phi), math.cos(phi)])  # n′(φ)
    q = np.stack([x, y], axis=1)
    qbar = (w[:, None] * q).sum(axis=0) / w.sum()  # q̄
    v = q - qbar  # vᵢ = qᵢ − q̄
    a = v @ nd  # n′ᵀvᵢ
    b = v @ nv  # nᵀvᵢ
    dF = float(np.sum(w * (a * a - b * b)))  # ∂F/∂φ = Σ wᵢ[(n′ᵀvᵢ)² − (nᵀvᵢ)²]
    if dF == 0.0:
        raise ValidationError("ranges, bearings: the points do not define a line (isotropic)")
    dphi_dq = -(w[:, None] * (a[:, None] * nv + b[:, None] * nd)) / dF  # ∂φ/∂qᵢ, (n, 2)
    dp_dq = w[:, None] * nv / w.sum() + float(nd @ qbar) * dphi_dq  # ∂p/∂qᵢ
    u = np.stack([np.cos(beta), np.sin(beta)], axis=1)  # ∂qᵢ/∂ρᵢ
    up = rho[:, None] * np.stack([-np.sin(beta), np.cos(beta)], axis=1)  # ∂qᵢ/∂βᵢ
    J_rho = np.stack([(dphi_dq * u).sum(1), (dp_dq * u).sum(1)], axis=1)  # (n, 2)
    J_beta = np.stack([(dphi_dq * up).sum(1), (dp_dq * up).sum(1)], axis=1)
    cov = sr2 * J_rho.T @ J_rho + sb2 * J_beta.T @ J_beta  # Σ = Σᵢ Jᵢ diag(σ_ρ², σ_β²) Jᵢᵀ
    return float(phi), float(p), 0.5 * (cov + cov.T)
