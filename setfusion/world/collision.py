"""Collisions of a disk robot with the map: clearance, free masks and swept disks.

A disk of radius ρ centred at ``c`` is in collision when its clearance is below ρ, where the
clearance of a point is its distance to the nearest obstacle or to the boundary's edge
(0 for a point inside an obstacle or outside the boundary): leaving the navigable surface is a
collision, whether or not the laser sees the boundary. A straight motion ``c(t) = a + t (b − a)``,
``t ∈ [0, 1]``, collides when the clearance along it drops below ρ somewhere (its swept disk,
``LineString([a, b]).buffer(ρ)``, meets an obstacle or leaves the boundary); the first contact
is the smallest ``t`` at which the distance to some edge reaches ρ.

For each edge E the distance ``f(t) = dist(c(t), E)`` is convex in ``t``; its minimum over
``[0, 1]`` is found in closed form (segment–segment distance) and, when it is below ρ, the
first root of ``f(t) = ρ`` on the decreasing branch is found by bisection
(:data:`~setfusion.tolerances.CONTACT_TOL`). Everything is compiled with numba and checked
against shapely in the tests.

A drive under a heading drift is an arc (:func:`swept_arc_collision`): from ``p₀`` with
heading ``t̂`` (left normal ``n̂``) and curvature κ, the rational parametrization

    c(v) = p₀ + (v t̂ + (κ v²/2) n̂) / (1 + κ² v²/4),   σ(v) = 2 atan(κ v/2) / κ

(``v = 2 tan(κσ/2)/κ``, the straight line ``c = p₀ + σ t̂`` at κ = 0) traces the arc by its arc
length σ. The disk touches edge ``[a, b]`` where ``c(v)`` enters the edge's capsule (its
points within ρ); the capsule's boundary is two lines parallel to the edge at ±ρ and two
circles of radius ρ around ``a`` and ``b``, and ``c(v)`` on a line or on a circle is a
quadratic equation in ``v`` whose coefficients are polynomials in κ (no ``1/κ``): the first
contact is the least root in ``[0, v(s)]`` over every edge, in closed form. Arcs are cut into
pieces of turning angle at most π/2, so ``v`` stays bounded.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
import shapely
from numba import njit

from .._numba import run_chunks
from .._typing import ArrayLike, BoolArray, FloatArray, Vector2
from ..errors import ValidationError
from ..tolerances import CONTACT_TOL
from ..validation import check_finite_scalar, check_shape

if TYPE_CHECKING:
    from .maps import WorldMap

__all__ = [
    "CollisionResult",
    "clearance",
    "free_mask",
    "in_collision",
    "swept_arc_collision",
    "swept_disk_collision",
    "swept_free_mask",
]


@dataclass(frozen=True)
class CollisionResult:
    """The outcome of a straight motion of a disk.

    Attributes
    ----------
    collided : bool
        Whether the swept disk meets an obstacle or leaves the boundary.
    fraction : float
        Fraction ``t ∈ [0, 1]`` of the motion at the first contact (1.0 when no collision).
    point : ndarray, shape (2,)
        The disk's centre at the first contact (the end point when no collision).
    obstacle : int
        Index of the obstacle touched first, ``-1`` for the boundary or no collision.
    min_clearance : float
        Smallest clearance of the centre along the whole motion.
    contact : ndarray, shape (2,), or None
        The point of the obstacle (or of the boundary's edge) the disk touches first; ``None``
        when there is no collision or when the start is already inside an obstacle or outside
        the boundary.
    """

    collided: bool
    fraction: float
    point: Vector2
    obstacle: int
    min_clearance: float
    contact: Vector2 | None = None


# --------------------------------------------------------------------------- kernels
@njit(cache=True, inline="always")
def _pt_seg_dist(px, py, ax, ay, bx, by):
    """Distance from P to the segment AB, and the parameter of the closest point."""
    ex = bx - ax
    ey = by - ay
    ee = ex * ex + ey * ey
    t = 0.0
    if ee > 0.0:
        t = ((px - ax) * ex + (py - ay) * ey) / ee
        t = min(1.0, max(0.0, t))
    dx = ax + t * ex - px
    dy = ay + t * ey - py
    return math.sqrt(dx * dx + dy * dy), t


@njit(cache=True)
def _inside_ring(px, py, ring_a, ring_b, lo, hi):
    """Even-odd rule for the point P and the ring made of edges lo..hi−1."""
    inside = False
    for k in range(lo, hi):
        ay = ring_a[k, 1]
        by = ring_b[k, 1]
        if (ay > py) != (by > py):
            ax = ring_a[k, 0]
            bx = ring_b[k, 0]
            xc = ax + (py - ay) * (bx - ax) / (by - ay)
            if px < xc:
                inside = not inside
    return inside


@njit(cache=True)
def _point_clearance(px, py, ea, eb, ring_off):
    """Clearance of P: min distance to every edge; 0 inside an obstacle or outside the boundary.

    Rings ``r`` are edges ``ring_off[r] .. ring_off[r+1]−1``; the last ring is the boundary.
    """
    nr = ring_off.shape[0] - 1
    if not _inside_ring(px, py, ea, eb, ring_off[nr - 1], ring_off[nr]):
        return 0.0
    for r in range(nr - 1):
        if _inside_ring(px, py, ea, eb, ring_off[r], ring_off[r + 1]):
            return 0.0
    d = math.inf
    for k in range(ea.shape[0]):
        dk, _ = _pt_seg_dist(px, py, ea[k, 0], ea[k, 1], eb[k, 0], eb[k, 1])
        d = min(d, dk)
    return d


@njit(cache=True, nogil=True)
def _clearance_batch(i0, i1, pts, ea, eb, ring_off, out):
    for i in range(i0, i1):  # rows i0..i1−1: setfusion._numba.run_chunks splits them
        out[i] = _point_clearance(pts[i, 0], pts[i, 1], ea, eb, ring_off)


@njit(cache=True, inline="always")
def _seg_seg_min(sx, sy, vx, vy, ax, ay, bx, by):
    """Min over t ∈ [0,1] of dist(s + t v, AB), and an argmin t."""
    wx = bx - ax
    wy = by - ay
    den = vx * wy - vy * wx  # v × w
    if den != 0.0:
        qx = ax - sx
        qy = ay - sy
        t = (qx * wy - qy * wx) / den  # s + t v = a + u w
        u = (qx * vy - qy * vx) / den
        if 0.0 <= t <= 1.0 and 0.0 <= u <= 1.0:
            return 0.0, t
    best, _ = _pt_seg_dist(sx, sy, ax, ay, bx, by)  # t = 0
    tm = 0.0
    d1, _ = _pt_seg_dist(sx + vx, sy + vy, ax, ay, bx, by)  # t = 1
    if d1 < best:
        best = d1
        tm = 1.0
    da, ta = _pt_seg_dist(ax, ay, sx, sy, sx + vx, sy + vy)  # edge end A to the motion
    if da < best:
        best = da
        tm = ta
    db, tb = _pt_seg_dist(bx, by, sx, sy, sx + vx, sy + vy)
    if db < best:
        best = db
        tm = tb
    return best, tm


@njit(cache=True)
def _first_contact(sx, sy, gx, gy, radius, ea, eb, ring_off):
    """(first-contact t or 2.0 if none, edge index or −1, min clearance along the motion)."""
    vx = gx - sx
    vy = gy - sy
    c0 = _point_clearance(sx, sy, ea, eb, ring_off)
    if c0 == 0.0:
        return 0.0, -2, 0.0  # starts inside an obstacle, on an edge or outside the boundary
    t_best = 2.0
    k_best = -1
    dmin = math.inf
    for k in range(ea.shape[0]):
        ax = ea[k, 0]
        ay = ea[k, 1]
        bx = eb[k, 0]
        by = eb[k, 1]
        fmin, tm = _seg_seg_min(sx, sy, vx, vy, ax, ay, bx, by)
        dmin = min(dmin, fmin)
        if fmin >= radius and fmin > 0.0:
            continue
        f0, _ = _pt_seg_dist(sx, sy, ax, ay, bx, by)
        if f0 <= radius:
            t_best = 0.0
            k_best = k
            continue
        lo = 0.0  # f(lo) > ρ
        hi = tm  # f(hi) < ρ; f is convex, decreasing on [0, tm]
        while hi - lo > CONTACT_TOL:
            mid = 0.5 * (lo + hi)
            fm, _ = _pt_seg_dist(sx + mid * vx, sy + mid * vy, ax, ay, bx, by)
            if fm <= radius:
                hi = mid
            else:
                lo = mid
        if hi < t_best:
            t_best = hi
            k_best = k
    return t_best, k_best, dmin


@njit(cache=True, nogil=True)
def _swept_batch(i0, i1, starts, ends, radius, ea, eb, ring_off, out):
    for i in range(i0, i1):  # rows i0..i1−1: setfusion._numba.run_chunks splits them
        t, _, _ = _first_contact(starts[i, 0], starts[i, 1], ends[i, 0], ends[i, 1], radius,
                                 ea, eb, ring_off)
        out[i] = t > 1.0


# --------------------------------------------------------------------------- public API
def _edges(world: WorldMap) -> tuple[FloatArray, FloatArray, np.ndarray, np.ndarray]:
    a, b, owner = world.collision_edges
    counts = [len(p.exterior.coords) - 1 for p in (*world.obstacles, world.boundary)]
    ring_off = np.concatenate([[0], np.cumsum(counts)]).astype(np.int64)
    return a, b, owner, ring_off


def _check_radius(radius: float) -> float:
    r = check_finite_scalar(radius, "radius")
    if r < 0.0:
        raise ValidationError(f"radius: expected a number >= 0, found {r}")
    return r


def _points(points: ArrayLike, name: str = "points") -> FloatArray:
    p = np.asarray(points, dtype=np.float64)
    if p.ndim == 1:
        p = p[None, :]
    return np.ascontiguousarray(check_shape(p, (None, 2), name))


def clearance(world: WorldMap, points: ArrayLike) -> FloatArray:
    """Distance of each point to the nearest obstacle or to the boundary's edge.

    Parameters
    ----------
    world : WorldMap
        The map.
    points : array_like, shape (m, 2)
        Points (inches).

    Returns
    -------
    ndarray, shape (m,)
        Clearance, 0 for a point inside an obstacle or outside the boundary.
    """
    p = _points(points)
    a, b, _, off = _edges(world)
    out = np.empty(p.shape[0])
    run_chunks(_clearance_batch, p.shape[0], p, a, b, off, out, parallel=True)
    return out


def free_mask(world: WorldMap, points: ArrayLike, radius: float) -> BoolArray:
    """Whether a disk of ``radius`` centred at each point is collision-free (clearance ≥ ρ)."""
    r = _check_radius(radius)
    c = clearance(world, points)
    return (c >= r) & (c > 0.0)


def in_collision(world: WorldMap, point: ArrayLike, radius: float) -> bool:
    """Whether a disk of ``radius`` centred at ``point`` (2,) collides."""
    p = check_shape(point, (2,), "point")
    return not bool(free_mask(world, p[None, :], radius)[0])


def swept_disk_collision(
    world: WorldMap, start: ArrayLike, end: ArrayLike, radius: float
) -> CollisionResult:
    """Test the swept disk of the straight motion ``start → end`` against the map.

    Parameters
    ----------
    world : WorldMap
        The map (obstacles and boundary; leaving the boundary is a collision).
    start, end : array_like, shape (2,)
        Centre of the disk at the start and at the end of the motion.
    radius : float
        Disk radius (≥ 0).

    Returns
    -------
    CollisionResult
        ``collided`` when the clearance drops below ``radius`` somewhere along the motion;
        ``fraction`` and ``point`` locate the first contact (distance to an edge = radius).
    """
    s = check_shape(start, (2,), "start")
    g = check_shape(end, (2,), "end")
    r = _check_radius(radius)
    a, b, owner, off = _edges(world)
    t, k, dmin = _first_contact(s[0], s[1], g[0], g[1], r, a, b, off)
    if t > 1.0:
        return CollisionResult(False, 1.0, g.copy(), -1, float(dmin))
    if k == -2:  # the start itself is inside an obstacle or outside the boundary
        pt = shapely.Point(float(s[0]), float(s[1]))
        inside = [i for i, poly in enumerate(world.obstacles) if poly.covers(pt)]
        return CollisionResult(True, 0.0, s.copy(), inside[0] if inside else -1, 0.0)
    centre = s + t * (g - s)
    e = b[k] - a[k]
    u = min(1.0, max(0.0, float((centre - a[k]) @ e) / float(e @ e)))  # closest point on edge k
    return CollisionResult(True, float(t), centre, int(owner[k]), float(dmin), a[k] + u * e)


def swept_free_mask(
    world: WorldMap, starts: ArrayLike, ends: ArrayLike, radius: float
) -> BoolArray:
    """Batched :func:`swept_disk_collision`: True where the motion is collision-free.

    Parameters
    ----------
    starts, ends : array_like, shape (m, 2)
        Motions ``starts[i] → ends[i]``.
    radius : float
        Disk radius (≥ 0).
    """
    s = _points(starts, "starts")
    g = _points(ends, "ends")
    if g.shape != s.shape:
        raise ValidationError(f"ends: expected shape {s.shape} like starts, found {g.shape}")
    r = _check_radius(radius)
    a, b, _, off = _edges(world)
    out = np.empty(s.shape[0], dtype=np.bool_)
    run_chunks(_swept_batch, s.shape[0], s, g, r, a, b, off, out, parallel=True)
    return out



# --------------------------------------------------------------------------- arcs
def _quadratic_roots(qa: FloatArray, qb: FloatArray, qc: FloatArray) -> FloatArray:
    """Real roots of ``qa v² + qb v + qc = 0`` per row, shape (m, 2) (NaN where none).

    The numerically stable pair ``q/qa`` and ``qc/q``, ``q = −(qb + sign(qb)·√disc)/2``, so a
    root near 0 keeps its relative accuracy when ``qa`` is tiny (a nearly straight arc).
    """
    disc = qb * qb - 4.0 * qa * qc
    out = np.full((qa.shape[0], 2), np.nan)
    ok = disc >= 0.0
    sq = np.sqrt(np.where(ok, disc, 0.0))
    q = -0.5 * (qb + np.where(qb >= 0.0, sq, -sq))
    with np.errstate(divide="ignore", invalid="ignore"):
        r1 = np.where(qa != 0.0, q / qa, np.nan)
        r2 = np.where(q != 0.0, qc / q, np.where(qa != 0.0, 0.0, np.nan))  # q = 0: qc = 0
    out[:, 0] = np.where(ok, r1, np.nan)
    out[:, 1] = np.where(ok, r2, np.nan)
    return out


def _arc_points(p0: FloatArray, t: FloatArray, n: FloatArray, kappa: float,
                v: FloatArray) -> FloatArray:
    """``c(v)`` (module docstring) for an array of ``v``, shape ``v.shape + (2,)``."""
    den = 1.0 + 0.25 * kappa * kappa * v * v
    along = v / den
    side = 0.5 * kappa * v * v / den
    return p0 + along[..., None] * t + side[..., None] * n


def _arc_length_of(kappa: float, v: FloatArray) -> FloatArray:
    """``σ(v) = 2 atan(κ v/2)/κ`` (``v`` at κ v = 0)."""
    x = 0.5 * kappa * v
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = np.where(np.abs(x) > 1e-8, np.arctan(x) / x, 1.0 - x * x / 3.0)
    return v * ratio


def _arc_piece_contact(p0: FloatArray, theta: float, kappa: float, length: float,
                       radius: float, ea: FloatArray, eb: FloatArray) -> tuple[float, int]:
    """First contact (arc length, edge) of the forward arc piece, ``(inf, -1)`` if none."""
    t = np.array([math.cos(theta), math.sin(theta)])
    n = np.array([-t[1], t[0]])
    x = 0.5 * kappa * length  # |x| ≤ π/4
    v_end = length * (math.tan(x) / x if x != 0.0 else 1.0)  # v(s) = 2 tan(κs/2)/κ
    e = eb - ea
    elen2 = np.einsum("ij,ij->i", e, e)
    ehat = e / np.sqrt(elen2)[:, None]
    ne = np.stack([-ehat[:, 1], ehat[:, 0]], axis=1)
    cand = []
    a_n, b_n = ne @ t, ne @ n  # A = n_E·t̂, B = n_E·n̂
    base = np.einsum("ij,ij->i", ne, ea - p0)
    for sign in (1.0, -1.0):  # lines n_E·p = n_E·a ± ρ: (Bκ/2 − Dκ²/4) v² + A v − D = 0
        d = base + sign * radius
        roots = _quadratic_roots(0.5 * b_n * kappa - 0.25 * d * kappa * kappa, a_n, -d)
        pts = _arc_points(p0, t, n, kappa, np.nan_to_num(roots, nan=0.0))
        lam = np.einsum("ijk,ik->ij", pts - ea[:, None, :], e) / elen2[:, None]
        cand.append(np.where((lam >= 0.0) & (lam <= 1.0), roots, np.nan))
    for q in (ea, eb):  # circles |c − q| = ρ: (1 + w_n κ + W κ²/4) v² + 2 w_t v + W = 0
        w = p0 - q
        wt, wn = w @ t, w @ n
        big_w = np.einsum("ij,ij->i", w, w) - radius * radius
        cand.append(_quadratic_roots(1.0 + wn * kappa + 0.25 * big_w * kappa * kappa,
                                     2.0 * wt, big_w))
    roots = np.concatenate(cand, axis=1)  # (m, 8)
    roots = np.where((roots >= 0.0) & (roots <= v_end), roots, np.inf)
    per_edge = roots.min(axis=1)
    k = int(np.argmin(per_edge))
    if not math.isfinite(per_edge[k]):
        return math.inf, -1
    return float(_arc_length_of(kappa, np.array(per_edge[k]))), k


def swept_arc_collision(world: WorldMap, pose: ArrayLike, length: float, curvature: float,
                        radius: float) -> CollisionResult:
    """Test the swept disk of an arc drive against the map, exactly (module docstring).

    Parameters
    ----------
    world : WorldMap
        The map (obstacles and boundary; leaving the boundary is a collision).
    pose : array_like, shape (3,)
        ``(x, y, θ)`` of the disk's centre at the start of the arc, θ its heading.
    length : float
        Signed arc length ``s`` (in); a negative one drives backward along the same circle.
    curvature : float
        κ (rad/in): the heading after an arc length σ is ``θ + κσ``.
    radius : float
        Disk radius (≥ 0).

    Returns
    -------
    CollisionResult
        ``collided`` when the disk's distance to some edge reaches ``radius`` on the arc
        (or the start is inside an obstacle or outside the boundary); ``fraction`` is the
        arc length at the first contact over ``|s|`` and ``point`` the centre there.
        ``min_clearance`` is not computed for an arc (NaN).

    Notes
    -----
    Exact up to floating point: the first contact is the least root of closed-form
    quadratics (no chords, no bisection), so the contact point's distance to the touched
    edge equals ``radius`` to round-off (about 1e-9 in on maps of a few thousand inches), and
    no contact of the true arc is missed.
    """
    q = check_shape(pose, (3,), "pose")
    s = check_finite_scalar(length, "length")
    kappa = check_finite_scalar(curvature, "curvature")
    r = _check_radius(radius)
    a, b, owner, off = _edges(world)
    p0 = q[:2].astype(np.float64)
    if _point_clearance(p0[0], p0[1], a, b, off) == 0.0:  # inside an obstacle or outside
        pt = shapely.Point(float(p0[0]), float(p0[1]))
        inside = [i for i, poly in enumerate(world.obstacles) if poly.covers(pt)]
        return CollisionResult(True, 0.0, p0.copy(), inside[0] if inside else -1, math.nan)
    e = b - a
    lam = np.clip(np.einsum("ij,ij->i", p0 - a, e) / np.einsum("ij,ij->i", e, e), 0.0, 1.0)
    d0 = np.hypot(*(a + lam[:, None] * e - p0).T)  # distance of the start to each edge
    if (d0 <= r).any():  # already touching
        k = int(np.argmin(d0))
        return CollisionResult(True, 0.0, p0.copy(), int(owner[k]), math.nan)
    total = abs(s)
    theta, k_fwd = float(q[2]), kappa
    if s < 0.0:  # backward along the same circle: heading θ + π, curvature −κ
        theta, k_fwd = theta + math.pi, -kappa
    n_pieces = max(1, math.ceil(abs(k_fwd) * total / (0.5 * math.pi)))
    piece = total / n_pieces
    start, heading = p0.copy(), theta
    for i in range(n_pieces):
        sigma, k = _arc_piece_contact(start, heading, k_fwd, piece, r, a, b)
        if k >= 0:
            frac = (i * piece + sigma) / total if total > 0.0 else 0.0
            t = np.array([math.cos(heading), math.sin(heading)])
            n = np.array([-t[1], t[0]])
            v = 2.0 * math.tan(0.5 * k_fwd * sigma) / k_fwd if k_fwd != 0.0 else sigma
            point = _arc_points(start, t, n, k_fwd, np.array(v))
            return CollisionResult(True, float(min(1.0, frac)), np.asarray(point, dtype=float),
                                   int(owner[k]), math.nan)
        t = np.array([math.cos(heading), math.sin(heading)])
        n = np.array([-t[1], t[0]])
        v = 2.0 * math.tan(0.5 * k_fwd * piece) / k_fwd if k_fwd != 0.0 else piece
        start = np.asarray(_arc_points(start, t, n, k_fwd, np.array(v)), dtype=float)
        heading += k_fwd * piece
    return CollisionResult(False, 1.0, start, -1, math.nan)
