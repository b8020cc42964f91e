"""Shortest paths on the (x, y) grid graph of the free configuration space.

The graph's nodes are the grid cells whose robot disk is free; its edges join a node to its
8 or 16 neighbours (16: the 8 king moves plus the 8 knight moves, so headings come in steps of
about 22.5° and the graph length of a straight line is within 2.7 % of its Euclidean length,
against 8.2 % for 8-connectivity). The default is 16. An edge exists only if the robot disk
swept along it is free; this is decided exactly (see :func:`build_grid_graph`).

The heading θ is not part of the state: the Nomad-200 is a synchro-drive robot that turns in
place, so a heading can be chosen freely at every point, and the planner uses the minimum of
the field over θ at each (x, y) (with the paper's full-circle laser the field is, up to the
beam discretization, invariant in θ anyway; see :mod:`planning.suf`).

With a partial field-of-view laser (e.g. 180° or 270°) the field depends on θ, and the minimum
over θ is the uncertainty *only if the robot senses at the minimizing heading*. That is the
rule the planner assumes and the tracker carries out: on arrival at a waypoint the robot turns
in place to θ*(x, y) = argmin_θ f(x, y, θ) (:func:`sensing_headings`, passed to
:class:`experiments.tracker.PathTracker` as ``sensing_headings``), scans there, then turns
toward the next waypoint. A disk turning in place sweeps nothing, so the rule costs no
clearance, and the graph stays 2-D (no θ layer: the same search time as a full-circle laser).

Cost of a path (Takeda & Latombe's SUF planner as the paper uses it, section 1: "a C-path is
defined across the fields that minimizes the sum of the uncertainty values along it"):

    J(path) = length + λ · ∫ f ds,

discretized per edge (u, v) of length L by the trapezoid rule,
``w(u, v) = L · (1 + λ · (f(u) + f(v)) / 2)``. With λ = 0 the search returns the plain
shortest path (the paper's path a).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import TYPE_CHECKING, Protocol

import numpy as np
import scipy.sparse as sp
from scipy.sparse import csgraph

from setfusion._typing import ArrayLike, BoolArray, FloatArray, IntArray
from setfusion.errors import ShapeError, ValidationError
from setfusion.validation import check_finite_scalar, check_shape

from .errors import PlanningError

if TYPE_CHECKING:
    from setfusion.world.maps import WorldMap

CONNECTIVITY_OFFSETS: dict[int, tuple[tuple[int, int], ...]] = {
    8: ((1, 0), (0, 1), (1, 1), (1, -1)),
    16: ((1, 0), (0, 1), (1, 1), (1, -1), (2, 1), (1, 2), (2, -1), (1, -2)),
}
"""Half of each neighbourhood (the other half is the reverse edges): grid offsets (di, dj)."""


class CollisionChecker(Protocol):
    """Collision queries for a disk robot of radius :attr:`radius` (exact geometry)."""

    radius: float

    def points_free(self, points: FloatArray) -> BoolArray:
        """(m,) bool: the disk centred at each point is free."""
        ...

    def segments_free(self, p0: FloatArray, p1: FloatArray) -> BoolArray:
        """(m,) bool: the disk swept from ``p0[k]`` to ``p1[k]`` is free."""
        ...

    def clearance(self, points: FloatArray) -> FloatArray:
        """(m,) distance from each point to the nearest obstacle or boundary wall."""
        ...


class WorldCollisionChecker:
    """:class:`CollisionChecker` of a :class:`setfusion.world.maps.WorldMap`.

    Parameters
    ----------
    world : WorldMap
        The map.
    radius : float
        Robot disk radius (in).

    Notes
    -----
    Delegates to ``setfusion.world.collision`` (``free_mask``, ``swept_free_mask`` (the batched
    ``swept_disk_collision``), ``clearance``), the toolkit's one collision model.
    """

    def __init__(self, world: WorldMap, radius: float) -> None:
        from setfusion.validation import check_positive

        self.world = world
        self.radius = check_positive(radius, "radius")

    def points_free(self, points: FloatArray) -> BoolArray:
        """See :class:`CollisionChecker`."""
        from setfusion.world.collision import free_mask

        pts = np.asarray(points, dtype=np.float64).reshape(-1, 2)
        return np.asarray(free_mask(self.world, pts, self.radius), dtype=np.bool_)

    def segments_free(self, p0: FloatArray, p1: FloatArray) -> BoolArray:
        """See :class:`CollisionChecker`."""
        from setfusion.world.collision import swept_free_mask

        a = np.asarray(p0, dtype=np.float64).reshape(-1, 2)
        b = np.asarray(p1, dtype=np.float64).reshape(-1, 2)
        if a.shape[0] == 0:
            return np.zeros(0, dtype=np.bool_)
        return np.asarray(swept_free_mask(self.world, a, b, self.radius), dtype=np.bool_)

    def clearance(self, points: FloatArray) -> FloatArray:
        """See :class:`CollisionChecker`."""
        from setfusion.world.collision import clearance

        pts = np.asarray(points, dtype=np.float64).reshape(-1, 2)
        return np.asarray(clearance(self.world, pts), dtype=np.float64)


def _check_axis(axis: ArrayLike, name: str) -> FloatArray:
    a = check_shape(axis, (None,), name)
    if a.shape[0] < 2:
        raise ShapeError(f"{name}: expected at least 2 grid values, found {a.shape[0]}")
    step = np.diff(a)
    if not (step > 0).all() or not np.allclose(step, step[0], rtol=1e-9, atol=0.0):
        raise ValidationError(f"{name}: expected a uniform increasing grid, found steps "
                              f"{np.unique(np.round(step, 12))[:5].tolist()}")
    return a


@dataclass(frozen=True)
class GridGraph:
    """The free (x, y) grid graph.

    Attributes
    ----------
    xs, ys : ndarray, shape (nx,), (ny,)
        Grid axes (cell centres), inches.
    free : ndarray of bool, shape (nx, ny)
        Cells whose robot disk is free (the graph's nodes).
    clearance : ndarray, shape (nx, ny)
        Distance of each cell centre to the nearest obstacle or wall.
    node_of : ndarray of int, shape (nx, ny)
        Node index of each cell, −1 where not free.
    cells : ndarray of int, shape (N, 2)
        (i, j) of each node.
    points : ndarray, shape (N, 2)
        (x, y) of each node.
    edge_u, edge_v : ndarray of int, shape (E,)
        Undirected edges (each once, ``edge_u < edge_v`` not implied).
    edge_length : ndarray, shape (E,)
        Euclidean edge lengths.
    connectivity : int
        8 or 16.
    radius : float
        Robot radius the graph was built for.
    n_certified, n_exact_checks : int
        Edges proven free by the clearance bound, and edges sent to the exact swept-disk test.
    time : float
        Build time (s).
    """

    xs: FloatArray
    ys: FloatArray
    free: BoolArray
    clearance: FloatArray
    node_of: IntArray
    cells: IntArray
    points: FloatArray
    edge_u: IntArray
    edge_v: IntArray
    edge_length: FloatArray
    connectivity: int
    radius: float
    n_certified: int
    n_exact_checks: int
    time: float

    @property
    def n_nodes(self) -> int:
        """Number of nodes."""
        return int(self.cells.shape[0])

    def edge_weights(self, cost_field: FloatArray | None, lam: float) -> FloatArray:
        """``w = L · (1 + λ · (f(u) + f(v))/2)`` for every edge (trapezoid rule)."""
        if cost_field is None or lam == 0.0:
            return self.edge_length.copy()
        f = self.node_values(cost_field)
        return self.edge_length * (1.0 + lam * 0.5 * (f[self.edge_u] + f[self.edge_v]))

    def node_values(self, cost_field: FloatArray) -> FloatArray:
        """Return the field at each node (validated: shape, finite and ≥ 0 on free cells)."""
        f2 = np.asarray(cost_field, dtype=np.float64)
        if f2.shape != self.free.shape:
            raise ShapeError(f"cost_field: expected shape {self.free.shape}, found {f2.shape}")
        f = f2[self.cells[:, 0], self.cells[:, 1]]
        if not np.isfinite(f).all() or (f < 0).any():
            bad = np.flatnonzero(~np.isfinite(f) | (f < 0))[0]
            raise ValidationError(
                f"cost_field: expected finite values >= 0 on free cells, found {f[bad]} at "
                f"cell {tuple(self.cells[bad])}"
            )
        return f


def build_grid_graph(
    xs: ArrayLike,
    ys: ArrayLike,
    checker: CollisionChecker,
    *,
    connectivity: int = 16,
    free: BoolArray | None = None,
    clearance: FloatArray | None = None,
) -> GridGraph:
    """Build the free grid graph for a disk robot.

    Parameters
    ----------
    xs, ys : array_like
        Uniform grid axes (in).
    checker : CollisionChecker
        Exact collision queries (its ``radius`` is the robot's).
    connectivity : {8, 16}
        Neighbourhood in (x, y).
    free, clearance : ndarray, shape (nx, ny), optional
        Precomputed free mask and clearance of the cell centres (computed if omitted).

    Returns
    -------
    GridGraph

    Notes
    -----
    An edge (u, v) of length L between free nodes is kept iff the disk swept along it is
    free. Clearance c is 1-Lipschitz, so every point of the segment has clearance
    ≥ (c(u) + c(v) − L)/2; the edge is certified free without further work when
    ``c(u) + c(v) ≥ 2r + L``. The remaining edges (those that pass near an obstacle) go to
    the exact swept-disk test ``checker.segments_free``.
    """
    t0 = time.perf_counter()
    x = _check_axis(xs, "xs")
    y = _check_axis(ys, "ys")
    if connectivity not in CONNECTIVITY_OFFSETS:
        raise ValidationError(f"connectivity: expected 8 or 16, found {connectivity!r}")
    r = float(checker.radius)
    nx, ny = x.shape[0], y.shape[0]
    X, Y = np.meshgrid(x, y, indexing="ij")
    pts = np.column_stack([X.ravel(), Y.ravel()])
    if clearance is None:
        clear = checker.clearance(pts).reshape(nx, ny)
    else:
        clear = np.asarray(clearance, dtype=np.float64)
        if clear.shape != (nx, ny):
            raise ShapeError(f"clearance: expected shape {(nx, ny)}, found {clear.shape}")
    if free is None:
        fr = checker.points_free(pts).reshape(nx, ny)
    else:
        fr = np.asarray(free, dtype=bool)
        if fr.shape != (nx, ny):
            raise ShapeError(f"free: expected shape {(nx, ny)}, found {fr.shape}")
    node_of = np.full((nx, ny), -1, dtype=np.int64)
    cells = np.argwhere(fr).astype(np.int64)
    node_of[cells[:, 0], cells[:, 1]] = np.arange(cells.shape[0])
    points = np.column_stack([x[cells[:, 0]], y[cells[:, 1]]])

    dx, dy = x[1] - x[0], y[1] - y[0]
    us: list[IntArray] = []
    vs: list[IntArray] = []
    ls: list[FloatArray] = []
    pending_u: list[IntArray] = []
    pending_v: list[IntArray] = []
    pending_l: list[FloatArray] = []
    for di, dj in CONNECTIVITY_OFFSETS[connectivity]:
        i0, i1 = 0, nx - di
        j0, j1 = max(0, -dj), ny - max(0, dj)
        if i1 <= i0 or j1 <= j0:
            continue
        a = node_of[i0:i1, j0:j1]
        b = node_of[i0 + di:i1 + di, j0 + dj:j1 + dj]
        ok = (a >= 0) & (b >= 0)
        length = math.hypot(di * dx, dj * dy)
        ca = clear[i0:i1, j0:j1][ok]
        cb = clear[i0 + di:i1 + di, j0 + dj:j1 + dj][ok]
        au, bv = a[ok], b[ok]
        cert = ca + cb >= 2.0 * r + length  # Lipschitz bound on the segment's clearance
        us.append(au[cert])
        vs.append(bv[cert])
        ls.append(np.full(int(cert.sum()), length))
        pending_u.append(au[~cert])
        pending_v.append(bv[~cert])
        pending_l.append(np.full(int((~cert).sum()), length))
    n_cert = int(sum(u.shape[0] for u in us))
    pu = np.concatenate(pending_u) if pending_u else np.zeros(0, np.int64)
    pv = np.concatenate(pending_v) if pending_v else np.zeros(0, np.int64)
    pl = np.concatenate(pending_l) if pending_l else np.zeros(0)
    if pu.shape[0]:
        ok = np.asarray(checker.segments_free(points[pu], points[pv]), dtype=bool)
        us.append(pu[ok])
        vs.append(pv[ok])
        ls.append(pl[ok])
    return GridGraph(
        xs=x, ys=y, free=fr, clearance=clear, node_of=node_of, cells=cells, points=points,
        edge_u=np.concatenate(us) if us else np.zeros(0, np.int64),
        edge_v=np.concatenate(vs) if vs else np.zeros(0, np.int64),
        edge_length=np.concatenate(ls) if ls else np.zeros(0),
        connectivity=connectivity, radius=r, n_certified=n_cert,
        n_exact_checks=int(pu.shape[0]), time=time.perf_counter() - t0,
    )


@dataclass(frozen=True)
class GraphPath:
    """A shortest path of the grid graph, from the start to the goal configuration.

    Attributes
    ----------
    points : ndarray, shape (m, 2)
        The polyline: start, the node chain, goal (consecutive duplicates removed).
    nodes : ndarray of int, shape (m − 2,)
        Graph nodes of the chain (the start and goal are attached by extra edges).
    cost : float
        Graph cost ``Σ L · (1 + λ (f(u) + f(v))/2)`` (the Dijkstra distance).
    length : float
        Polyline length (in).
    field_integral : float
        Graph discretization of ``∫ f ds`` (``Σ L (f(u) + f(v))/2``); 0 when no field.
    lam : float
        The weight λ.
    time : float
        Search time (s), graph construction excluded.
    """

    points: FloatArray
    nodes: IntArray
    cost: float
    length: float
    field_integral: float
    lam: float
    time: float


def _attach(
    graph: GridGraph, p: FloatArray, checker: CollisionChecker, radius: float, which: str
) -> tuple[IntArray, FloatArray]:
    """Nodes within ``radius`` of ``p`` reachable by a free straight segment, and distances."""
    if not bool(checker.points_free(p[None, :])[0]):
        raise PlanningError(
            f"{which}: the robot disk (radius {checker.radius}) at ({p[0]:.3f}, {p[1]:.3f}) is "
            f"in collision", reason=f"{which}_in_collision")
    d = np.hypot(graph.points[:, 0] - p[0], graph.points[:, 1] - p[1])
    cand = np.flatnonzero(d <= radius)
    if cand.shape[0]:
        ok = checker.segments_free(np.repeat(p[None, :], cand.shape[0], 0), graph.points[cand])
        cand = cand[np.asarray(ok, dtype=bool)]
    if cand.shape[0] == 0:
        raise PlanningError(
            f"{which}: no free grid node within {radius:.3f} in of ({p[0]:.3f}, {p[1]:.3f}) can "
            f"be reached by a straight collision-free move (grid too coarse for this "
            f"configuration?)", reason=f"{which}_not_connected")
    return cand, d[cand]


def shortest_path(
    graph: GridGraph,
    start: ArrayLike,
    goal: ArrayLike,
    checker: CollisionChecker,
    *,
    cost_field: FloatArray | None = None,
    lam: float = 0.0,
    attach_radius: float | None = None,
) -> GraphPath:
    """Minimum-cost path ``length + λ · ∫ f ds`` from ``start`` to ``goal`` on the grid graph.

    Parameters
    ----------
    graph : GridGraph
        From :func:`build_grid_graph`.
    start, goal : array_like, shape (2,) or (3,)
        Configurations (a heading, if given, is ignored: θ is free).
    checker : CollisionChecker
        Used to attach start and goal to nearby nodes by free straight segments.
    cost_field : ndarray, shape (nx, ny), optional
        The field f (min over θ) on the grid; finite and ≥ 0 on free cells.
    lam : float
        λ ≥ 0; 0 gives the shortest path.
    attach_radius : float, optional
        Start/goal attach to the free nodes within this distance (default: the longest
        edge of the neighbourhood, i.e. √5 · max(dx, dy) for 16-connectivity).

    Returns
    -------
    GraphPath

    Raises
    ------
    PlanningError
        Start or goal in collision (``reason`` ``"start_in_collision"`` /
        ``"goal_in_collision"``), not attachable, or the goal unreachable (``"unreachable"``).

    Notes
    -----
    Dijkstra (``scipy.sparse.csgraph.dijkstra``) on the symmetric CSR graph augmented with a
    start node and a goal node; attaching edges are weighted ``L · (1 + λ f(node))``.
    Paper section 1 / Takeda & Latombe [7]: the path minimizes the sum of the field along it.
    """
    lam = check_finite_scalar(lam, "lam")
    if lam < 0:
        raise ValidationError(f"lam: expected a number >= 0, found {lam}")
    s = np.asarray(start, dtype=np.float64).ravel()
    g = np.asarray(goal, dtype=np.float64).ravel()
    for name, v in (("start", s), ("goal", g)):
        if v.shape[0] not in (2, 3) or not np.isfinite(v).all():
            raise ValidationError(f"{name}: expected a finite (x, y) or (x, y, θ), found {v}")
    s, g = s[:2], g[:2]
    t0 = time.perf_counter()
    dx, dy = graph.xs[1] - graph.xs[0], graph.ys[1] - graph.ys[0]
    h = max(dx, dy)
    rad = (2.0 if graph.connectivity == 8 else math.sqrt(5.0)) * h if attach_radius is None \
        else check_finite_scalar(attach_radius, "attach_radius")
    f = graph.node_values(cost_field) if cost_field is not None else np.zeros(graph.n_nodes)
    sn, sd = _attach(graph, s, checker, rad, "start")
    gn, gd = _attach(graph, g, checker, rad, "goal")
    n = graph.n_nodes
    S, G = n, n + 1
    w = graph.edge_weights(cost_field, lam)
    u = np.concatenate([graph.edge_u, graph.edge_v, np.full(sn.shape[0], S), gn])
    v = np.concatenate([graph.edge_v, graph.edge_u, sn, np.full(gn.shape[0], G)])
    ww = np.concatenate([w, w, sd * (1.0 + lam * f[sn]), gd * (1.0 + lam * f[gn])])
    A = sp.csr_matrix((ww, (u, v)), shape=(n + 2, n + 2))
    dist, pred = csgraph.dijkstra(A, directed=True, indices=S, return_predecessors=True)
    if not np.isfinite(dist[G]):
        raise PlanningError(
            f"goal ({g[0]:.3f}, {g[1]:.3f}) is unreachable from start ({s[0]:.3f}, {s[1]:.3f}) "
            f"for a robot of radius {checker.radius} on the {graph.connectivity}-connected grid",
            reason="unreachable")
    chain: list[int] = []
    k = int(pred[G])
    while k != S:
        chain.append(k)
        k = int(pred[k])
    chain.reverse()
    nodes = np.asarray(chain, dtype=np.int64)
    pts = np.vstack([s, graph.points[nodes], g])
    keep = np.ones(pts.shape[0], dtype=bool)
    keep[1:] = np.hypot(*(np.diff(pts, axis=0).T)) > 0.0
    pts = pts[keep]
    seg = np.hypot(*(np.diff(pts, axis=0).T))
    fv = np.concatenate([[f[nodes[0]]], f[nodes], [f[nodes[-1]]]])[keep]
    integral = float(np.sum(seg * 0.5 * (fv[:-1] + fv[1:]))) if cost_field is not None else 0.0
    return GraphPath(points=pts, nodes=nodes, cost=float(dist[G]), length=float(seg.sum()),
                     field_integral=integral, lam=lam, time=time.perf_counter() - t0)


@dataclass(frozen=True)
class GridField2D:
    """A scalar field on the (x, y) grid, evaluated anywhere by bilinear interpolation.

    Attributes
    ----------
    xs, ys : ndarray
        Uniform grid axes.
    values : ndarray, shape (nx, ny)
        Field values; NaN (or inf) where not defined (cells in collision).
    fill : float
        Value used for undefined cells (default: the largest defined value), so that the
        interpolant is finite everywhere and high next to obstacles.

    Notes
    -----
    Points outside the grid are clamped to its border.
    """

    xs: FloatArray
    ys: FloatArray
    values: FloatArray
    fill: float

    @classmethod
    def from_array(
        cls, xs: ArrayLike, ys: ArrayLike, values: ArrayLike, fill: float | None = None
    ) -> GridField2D:
        """Validate and build; ``fill`` defaults to the maximum finite value."""
        x = _check_axis(xs, "xs")
        y = _check_axis(ys, "ys")
        v = np.asarray(values, dtype=np.float64)
        if v.shape != (x.shape[0], y.shape[0]):
            raise ShapeError(f"values: expected shape {(x.shape[0], y.shape[0])}, found {v.shape}")
        finite = np.isfinite(v)
        if not finite.any():
            raise ValidationError("values: expected at least one finite value, found none")
        fv = float(np.max(v[finite])) if fill is None else check_finite_scalar(fill, "fill")
        return cls(xs=x, ys=y, values=v, fill=fv)

    @property
    def filled(self) -> FloatArray:
        """``values`` with undefined cells replaced by ``fill``."""
        return np.where(np.isfinite(self.values), self.values, self.fill)

    def __call__(self, points: ArrayLike) -> FloatArray:
        """Bilinear interpolation at points (m, 2) (or one point (2,))."""
        p = np.asarray(points, dtype=np.float64)
        single = p.ndim == 1
        p = p.reshape(-1, 2)
        V = self.filled
        dx, dy = self.xs[1] - self.xs[0], self.ys[1] - self.ys[0]
        fx = np.clip((p[:, 0] - self.xs[0]) / dx, 0.0, self.xs.shape[0] - 1.0)
        fy = np.clip((p[:, 1] - self.ys[0]) / dy, 0.0, self.ys.shape[0] - 1.0)
        i = np.minimum(np.floor(fx).astype(np.int64), self.xs.shape[0] - 2)
        j = np.minimum(np.floor(fy).astype(np.int64), self.ys.shape[0] - 2)
        tx, ty = fx - i, fy - j
        out = ((1 - tx) * (1 - ty) * V[i, j] + tx * (1 - ty) * V[i + 1, j]
               + (1 - tx) * ty * V[i, j + 1] + tx * ty * V[i + 1, j + 1])
        return out[0:1].reshape(()) if single else out


def path_objective(
    points: ArrayLike, field: GridField2D | None, lam: float, *, step: float | None = None
) -> tuple[float, float, float]:
    """``J = length + λ ∫ f ds`` of a polyline, by the trapezoid rule on a fine resampling.

    Parameters
    ----------
    points : array_like, shape (m, 2)
        The polyline.
    field : GridField2D or None
        The field f (bilinear); ``None`` means f = 0.
    lam : float
        λ ≥ 0.
    step : float, optional
        Largest sub-segment used for the integral (default: half the grid step).

    Returns
    -------
    (J, length, integral) : tuple of float

    Notes
    -----
    This is the one evaluator used to compare a graph path and its refinement, so both are
    judged by the same numbers.
    """
    p = check_shape(points, (None, 2), "points")
    seg = np.hypot(*(np.diff(p, axis=0).T))
    length = float(seg.sum())
    if field is None:
        return length, length, 0.0
    h = 0.5 * min(field.xs[1] - field.xs[0], field.ys[1] - field.ys[0]) if step is None else step
    total = 0.0
    for a, b, L in zip(p[:-1], p[1:], seg, strict=True):
        if L == 0.0:
            continue
        n = max(1, math.ceil(L / h))
        t = np.linspace(0.0, 1.0, n + 1)
        q = a[None, :] + t[:, None] * (b - a)[None, :]
        fq = field(q)
        total += float(L / n * (0.5 * fq[0] + fq[1:-1].sum() + 0.5 * fq[-1]))  # ∫ f ds
    return length + lam * total, length, total


class HeadingField(Protocol):
    """A field over (x, y, θ) that knows its minimizing heading per cell (a ``SufField``)."""

    @property
    def thetas(self) -> FloatArray:
        """(nθ,) headings of the field's θ layers."""
        ...

    def argmin_theta(self) -> IntArray:
        """(nx, ny): index of the minimizing heading per cell."""
        ...

    def index_of(self, pose: ArrayLike) -> tuple[int, int, int]:
        """Grid index (i, j, k) nearest to a pose."""
        ...


def sensing_headings(field: HeadingField, points: ArrayLike) -> FloatArray:
    """θ*(x, y) = argmin_θ f(x, y, θ) at the grid cell nearest to each point, shape (m,).

    The heading the robot turns to before it scans at a waypoint (module docstring): with it,
    the field value the waypoint rule and the path cost use (the minimum over θ) is the value
    at the heading the robot actually senses at.
    """
    p = check_shape(points, (None, None), "points")
    if p.shape[1] not in (2, 3):
        raise ShapeError(f"points: expected (m, 2) or (m, 3), found {p.shape}")
    k = field.argmin_theta()
    out = np.empty(p.shape[0])
    for n, q in enumerate(p):
        i, j, _ = field.index_of((float(q[0]), float(q[1]), 0.0))
        out[n] = float(field.thetas[k[i, j]])  # θ* of the nearest cell
    return out
