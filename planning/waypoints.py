"""Where the robot localizes along a path: the waypoint rule of the paper's section 3.

Section 3: between two estimations the consensus is maintained by odometry, which adds an
error Δε; an estimation at distance Δt is worth doing only if ``Δε > W^{t+Δt}``, W being the
uncertainty of the estimate obtained there ("the distance separating two new estimations is
chosen so that Δε > W^{t+Δt}"). The robot moves along straight lines between waypoints and
localizes at each waypoint.

The rule implemented (:func:`place_waypoints`):

1. The path is sampled densely (every ``sample_step`` inches of arc, vertices included).
2. From the current waypoint w_k, the leg to a sample q is the straight segment w_k → q; it
   is admissible if the robot disk swept along it is free.
3. Δε(q) is the growth of the location uncertainty over that leg (:func:`drift_growth`,
   an analytic bound from the declared :class:`OdometryErrorBounds`), W(q) the predicted
   uncertainty of an estimate at q (:mod:`planning.suf`).
4. The next waypoint is the sample of lowest W among the admissible samples with Δε > W in a
   window of ``window`` inches of arc starting at the first sample where Δε > W holds (the
   preference for low field values). If no admissible sample satisfies Δε > W (a longer
   straight leg would collide), the waypoint is the farthest admissible sample (reason
   ``"leg_end"``). If the window reaches the goal, the goal is taken.
5. Start and goal are always waypoints.

What "Δε > W" compares
----------------------
Δε and W are sets (relation (1): W is the estimate's uncertainty set; Δε the error odometry
adds). We read ``Δε > W`` as *the odometric error set is not contained in the estimate's set*:
an estimation then reduces the uncertainty in at least one direction. Δε is bounded by a disk
of radius Δε (below), and a disk of radius ρ fits in an ellipse iff ρ ≤ its smallest
semi-axis, so the test is ``Δε > a_min(W)``, the smallest semi-axis of the predicted fused
location set — the default (``WaypointConfig`` documents the alternative, the largest
semi-axis, under which an estimation must reduce every direction: in the paper's area A, where
x is never observed, that never happens, and a path there gets no waypoint but s and g).
"""

from __future__ import annotations

import dataclasses
import enum
import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from setfusion._typing import ArrayLike, FloatArray, IntArray
from setfusion.errors import ValidationError
from setfusion.estimator.maintenance import displacement_set
from setfusion.sets import AngleInterval
from setfusion.validation import check_finite_scalar, check_positive, check_shape
from setfusion.world.odometry import MotionCommand

from .graph import CollisionChecker

if TYPE_CHECKING:
    from setfusion.world.odometry import OdometryErrorBounds

FieldLookup = Callable[[FloatArray], FloatArray]
"""Maps points (m, 2) to field values (m,)."""



class WaypointReason(enum.StrEnum):
    """Why a waypoint is placed (a ``str`` enum: its value is what the run files record).

    Attributes
    ----------
    START
        The path's start.
    GOAL
        The path's goal.
    DRIFT
        Δε > W: the odometric drift since the last waypoint would exceed the field's
        uncertainty (section 3).
    LEG_END
        A longer straight leg would collide.
    """

    START = "start"
    GOAL = "goal"
    DRIFT = "drift_exceeds_uncertainty"
    LEG_END = "leg_end"


REASON_START = WaypointReason.START
REASON_GOAL = WaypointReason.GOAL
REASON_DRIFT = WaypointReason.DRIFT
REASON_LEG_END = WaypointReason.LEG_END


@dataclass(frozen=True)
class WaypointConfig:
    """Parameters of the waypoint rule.

    Attributes
    ----------
    sample_step : float
        Arc-length spacing of the candidate positions (in).
    window : float
        Arc length (in) after the first position where Δε > W within which the position of
        lowest W is chosen (default 6 in: on the paper map, with the default odometry bounds
        of :func:`planning.suf.default_odometry_bounds`, windows of 0 / 6 / 12 / 24 in give
        8 / 7 / 7 / 5 waypoints on path a and 10 / 9 / 7 / 7 on path b; the paper had 7 and 9).
    uncertainty : {"min_semi_axis", "max_semi_axis"}
        Which size of the predicted location set is W (module docstring: the set reading of
        Δε > W uses the smallest semi-axis). Read by :func:`planning.suf.plan_path`, which
        passes the matching lookup as ``field``.
    """

    sample_step: float = 1.0
    window: float = 6.0
    uncertainty: str = "min_semi_axis"

    def __post_init__(self) -> None:
        check_positive(self.sample_step, "sample_step")
        check_positive(self.window, "window", strict=False)
        if self.uncertainty not in ("min_semi_axis", "max_semi_axis"):
            raise ValidationError(f"uncertainty: expected 'min_semi_axis' or 'max_semi_axis', "
                                  f"found {self.uncertainty!r}")


def drift_growth(
    distance: ArrayLike, bounds: OdometryErrorBounds, theta0: ArrayLike = 0.0
) -> FloatArray:
    """Δε: bound on the location error added by odometry over a straight move.

    Parameters
    ----------
    distance : array_like
        Commanded straight-line distance(s) d ≥ 0 (in).
    bounds : OdometryErrorBounds
        Declared error bounds (``distance_scale``, ``distance_noise``, ``drift_per_inch``).
    theta0 : array_like
        Heading uncertainty (half-width, rad) at the start of the move (the estimate's own
        plus the turn's error).

    Returns
    -------
    ndarray
        ``Δε``: the largest distance between the commanded displacement ``(d, 0)`` (in the
        frame of the nominal heading) and any displacement of maintenance's own displacement
        set for that move.

    Notes
    -----
    Built on :func:`setfusion.estimator.maintenance.displacement_set` (the set the estimator's
    maintenance grows the consensus by; ``docs/theory.md``, "Maintenance"), for the command
    ``(turn 0, drive d)`` from the heading arc ``0 ± θ₀`` with the turn's own errors already
    in θ₀. The chord lies in the sector ``{ℓ u(φ) : ℓ ∈ [ℓ₋, ℓ₊], |φ| ≤ w_D}`` (or the disk
    ``|D| ≤ s̄``); ``|ℓu(φ) − (d, 0)|² = ℓ² − 2ℓd cos φ + d²`` is convex in ℓ, so its maximum
    is at ``ℓ = ℓ±`` with ``φ = w_D`` for ``ℓ ≥ 0`` and ``φ = 0`` for ``ℓ < 0``. Paper section 3:
    this is Δε.
    """
    d_arr = np.asarray(distance, dtype=np.float64)
    t_arr = np.asarray(theta0, dtype=np.float64)
    d_b, t_b = np.broadcast_arrays(d_arr, t_arr)
    straight = dataclasses.replace(bounds, turn_scale=0.0, turn_noise=0.0)  # turn errors in θ₀
    out = np.empty(d_b.shape)
    for idx in np.ndindex(d_b.shape):
        d = float(d_b[idx])
        ds = displacement_set(AngleInterval(0.0, float(t_b[idx])), MotionCommand(0.0, d),
                              straight)
        if ds.disk_radius is not None:
            out[idx] = d + ds.disk_radius  # |D − (d, 0)| ≤ |D| + d
            continue
        w = min(ds.direction_halfwidth, math.pi)
        best = 0.0
        for ell in (ds.length_lo, ds.length_hi):
            c = math.cos(w) if ell >= 0.0 else 1.0
            best = max(best, ell * ell - 2.0 * ell * d * c + d * d)  # ℓ² − 2ℓd cos φ + d²
        out[idx] = math.sqrt(best)
    return out if out.ndim else out[()]


def turn_error(turn: ArrayLike, bounds: OdometryErrorBounds) -> FloatArray:
    """Bound on the heading error of a turn in place: ``turn_scale·|turn| + turn_noise``."""
    return bounds.turn_scale * np.abs(np.asarray(turn, dtype=np.float64)) + bounds.turn_noise


@dataclass(frozen=True)
class WaypointPlan:
    """Waypoints along a path.

    Attributes
    ----------
    waypoints : ndarray, shape (k, 3)
        (x, y, θ): θ is the heading of the leg arriving at the waypoint (the heading at which
        the robot senses there); for the start, the given start heading or the first leg's.
    indices : ndarray of int, shape (k,)
        Indices into :attr:`samples`.
    arclength : ndarray, shape (k,)
        Arc length of each waypoint along the input path (in).
    reasons : tuple of WaypointReason
        Why each waypoint is placed (:class:`WaypointReason`).
    drift : ndarray, shape (k,)
        Δε accumulated on arrival at each waypoint (0 at the start).
    field : ndarray, shape (k,)
        W, the field value at each waypoint.
    samples : ndarray, shape (n, 2)
        The candidate positions (dense resampling of the path).
    """

    waypoints: FloatArray
    indices: IntArray
    arclength: FloatArray
    reasons: tuple[WaypointReason, ...]
    drift: FloatArray
    field: FloatArray
    samples: FloatArray

    @property
    def n(self) -> int:
        """Number of waypoints, start and goal included."""
        return int(self.waypoints.shape[0])


def resample_path(points: FloatArray, step: float) -> tuple[FloatArray, FloatArray]:
    """Points every ≤ ``step`` along a polyline (its vertices kept) and their arc lengths."""
    out = [points[:1]]
    for a, b in zip(points[:-1], points[1:], strict=True):
        L = float(np.hypot(*(b - a)))
        if L == 0.0:
            continue
        n = max(1, math.ceil(L / step))
        t = np.arange(1, n + 1) / n
        out.append(a[None, :] + t[:, None] * (b - a)[None, :])
    q = np.vstack(out)
    s = np.concatenate([[0.0], np.cumsum(np.hypot(*(np.diff(q, axis=0).T)))])
    return q, s


def _visible_prefix(
    a: int, q: FloatArray, checker: CollisionChecker, chunk: int = 64
) -> int:
    """Largest j ≥ a such that every leg q[a] → q[a+1 .. j] is free."""
    j = a
    n = q.shape[0]
    while j < n - 1:
        hi = min(n, j + 1 + chunk)
        ok = checker.segments_free(np.repeat(q[a:a + 1], hi - j - 1, axis=0), q[j + 1:hi])
        ok = np.asarray(ok, dtype=bool)
        if not ok.all():
            return j + int(np.argmin(ok))  # last free before the first blocked
        j = hi - 1
    return j


def place_waypoints(
    path: ArrayLike,
    field: FieldLookup,
    bounds: OdometryErrorBounds,
    checker: CollisionChecker,
    *,
    theta_halfwidth: FieldLookup | None = None,
    start_heading: float | None = None,
    sensing_heading: FieldLookup | None = None,
    config: WaypointConfig | None = None,
) -> WaypointPlan:
    """Place the localization waypoints along a path (paper section 3, Δε > W).

    Parameters
    ----------
    path : array_like, shape (m, 2)
        A collision-free polyline from start to goal.
    field : callable
        W: points (m, 2) → predicted uncertainty of an estimate there (inches, like Δε; the
        smallest semi-axis of the predicted location set for the set reading of Δε > W).
    bounds : OdometryErrorBounds
        Declared odometry error bounds (drive Δε).
    checker : CollisionChecker
        Collision model of the robot (radius = robot radius).
    theta_halfwidth : callable, optional
        Predicted heading half-width after an estimation at a point (rad); 0 if omitted.
    start_heading : float, optional
        Heading at the start (rad); the first leg's heading if omitted.
    sensing_heading : callable, optional
        Points (m, 2) → the heading (rad) the robot turns to before it scans there (a partial
        field-of-view laser, ``planning.graph.sensing_headings``). The turn out of a waypoint
        then starts from that heading, not from the arrival heading (its turn error enters
        Δε). Omitted: the robot scans at its arrival heading.
    config : WaypointConfig, optional
        Rule parameters.

    Returns
    -------
    WaypointPlan

    Notes
    -----
    See the module docstring; paper section 3 (relation (1) and the rule Δε > W^{t+Δt}).
    """
    cfg = WaypointConfig() if config is None else config
    p = check_shape(path, (None, 2), "path")
    if p.shape[0] < 2:
        raise ValidationError(f"path: expected at least 2 points, found {p.shape[0]}")
    q, s = resample_path(p, cfg.sample_step)
    n = q.shape[0]
    W = np.asarray(field(q), dtype=np.float64).reshape(n)
    if not np.isfinite(W).all():
        raise ValidationError("field: expected finite values along the path, found non-finite")
    TH = (np.zeros(n) if theta_halfwidth is None
          else np.asarray(theta_halfwidth(q), dtype=np.float64).reshape(n))
    heading_prev = (float(np.arctan2(*(q[1] - q[0])[::-1])) if start_heading is None
                    else check_finite_scalar(start_heading, "start_heading"))

    def sensed(k: int, arrival: float) -> float:
        """The heading the robot leaves sample ``k`` from: θ*(q_k) if it turns to sense."""
        if sensing_heading is None:
            return arrival
        return float(np.asarray(sensing_heading(q[k:k + 1]), dtype=np.float64).reshape(1)[0])

    heading_prev = sensed(0, heading_prev)

    idx = [0]
    reasons = [REASON_START]
    drift = [0.0]
    a = 0
    while a < n - 1:
        jv = _visible_prefix(a, q, checker)
        if jv == a:  # the path's own next piece is blocked: the path is not collision-free
            raise ValidationError(
                f"path: expected a collision-free path, found the straight move "
                f"{q[a].tolist()} → {q[a + 1].tolist()} in collision for radius {checker.radius}")
        j = np.arange(a + 1, jv + 1)
        vec = q[j] - q[a]
        dist = np.hypot(vec[:, 0], vec[:, 1])
        turn = np.angle(np.exp(1j * (np.arctan2(vec[:, 1], vec[:, 0]) - heading_prev)))
        th0 = TH[a] + turn_error(turn, bounds)  # heading uncertainty on leaving w_k
        de = drift_growth(dist, bounds, th0)  # Δε over the leg w_k → q_j
        hit = np.flatnonzero(de > W[j])  # section 3: Δε > W
        if hit.size:
            first = hit[0]
            in_win = (s[j] <= s[j[first]] + cfg.window) & (de > W[j])
            if jv == n - 1 and s[n - 1] <= s[j[first]] + cfg.window:
                pick = j.shape[0] - 1  # the window reaches the goal: stop there
            else:
                cand = np.flatnonzero(in_win)
                pick = int(cand[np.argmin(W[j[cand]])])
            reason = REASON_DRIFT
        elif jv == n - 1:
            pick = j.shape[0] - 1
            reason = REASON_GOAL
        else:
            pick = j.shape[0] - 1  # the farthest sample reachable by a straight leg
            reason = REASON_LEG_END
        b = int(j[pick])
        if b == n - 1:
            reason = REASON_GOAL
        idx.append(b)
        reasons.append(reason)
        drift.append(float(de[pick]))
        heading_prev = sensed(b, float(np.arctan2(vec[pick, 1], vec[pick, 0])))
        a = b
    ind = np.asarray(idx, dtype=np.int64)
    wp = q[ind]
    head = np.empty(ind.shape[0])
    d = np.diff(wp, axis=0)
    head[1:] = np.arctan2(d[:, 1], d[:, 0])
    head[0] = (head[1] if start_heading is None else float(start_heading)) if head.shape[0] > 1 \
        else 0.0
    return WaypointPlan(
        waypoints=np.column_stack([wp, head]), indices=ind, arclength=s[ind],
        reasons=tuple(reasons), drift=np.asarray(drift), field=W[ind], samples=q,
    )
