"""Grid graph and shortest paths (planning.graph).

Oracles: an independently built networkx graph (edges decided by shapely distances, not by the
planner's clearance certificate or H3's kernels), shapely buffers for collision, and analytic
values for the bilinear interpolant.
"""

from __future__ import annotations

import math

import networkx as nx
import numpy as np
import pytest
import shapely
from shapely.geometry import Polygon, box

from planning.errors import PlanningError
from planning.graph import (
    CONNECTIVITY_OFFSETS,
    GridField2D,
    WorldCollisionChecker,
    build_grid_graph,
    path_objective,
    shortest_path,
)
from setfusion.errors import ShapeError, ValidationError
from setfusion.world.maps import WorldMap

R = 4.1  # robot radius of the synthetic tests (avoids exact ties with the 2-in grid)
H = 2.0


def _world(wall: bool = False) -> WorldMap:
    obstacles = [box(20.3, 11.3, 27.7, 27.1), Polygon([(40.2, 12.3), (50.1, 22.6), (36.9, 26.2)])]
    if wall:
        obstacles = [box(28.3, 0.0, 31.7, 40.0)]
    return WorldMap(box(0, 0, 60, 40), obstacles, name="synthetic", boundary_visible=True)


def _axes() -> tuple[np.ndarray, np.ndarray]:
    return np.arange(H / 2, 60, H), np.arange(H / 2, 40, H)


def _field(xs: np.ndarray, ys: np.ndarray) -> np.ndarray:
    X, Y = np.meshgrid(xs, ys, indexing="ij")
    return 1.0 + 4.0 * np.exp(-((X - 12.0) ** 2 + (Y - 30.0) ** 2) / 60.0)  # a bump near s–g


def _obstacle_geometry(world: WorldMap):
    return shapely.union_all([*world.obstacles, world.boundary.exterior])


def _oracle_free_segment(world: WorldMap, a, b, r: float) -> bool:
    """Swept disk free iff the segment stays inside and ≥ r from every edge (shapely)."""
    geom = shapely.LineString([a, b]) if tuple(a) != tuple(b) else shapely.Point(a)
    inside = world.boundary.contains(geom) and not any(o.intersects(geom) for o in world.obstacles)
    return inside and geom.distance(_obstacle_geometry(world)) >= r


def _networkx_cost(world, xs, ys, f, lam, connectivity, start, goal, attach):
    """Independent graph: loops over cells, shapely decides every node and edge."""
    G = nx.Graph()
    ok = {}
    for i, x in enumerate(xs):
        for j, y in enumerate(ys):
            ok[i, j] = _oracle_free_segment(world, (x, y), (x, y), R)
    for (i, j), free in ok.items():
        if not free:
            continue
        for di, dj in CONNECTIVITY_OFFSETS[connectivity]:
            k = (i + di, j + dj)
            if not ok.get(k, False):
                continue
            a, b = (xs[i], ys[j]), (xs[k[0]], ys[k[1]])
            if _oracle_free_segment(world, a, b, R):
                L = math.dist(a, b)
                G.add_edge((i, j), k, weight=L * (1 + lam * 0.5 * (f[i, j] + f[k])))
    for name, p in (("S", start), ("G", goal)):
        for (i, j), free in ok.items():
            q = (xs[i], ys[j])
            d = math.dist(p, q)
            if free and d <= attach and _oracle_free_segment(world, p, q, R):
                w = d * (1 + lam * f[i, j])
                G.add_edge(name, (i, j), weight=w) if name == "S" else G.add_edge((i, j), "G",
                                                                                   weight=w)
    return nx.dijkstra_path_length(G, "S", "G"), G


@pytest.mark.parametrize("connectivity", [8, 16])
@pytest.mark.parametrize("lam", [0.0, 0.7])
def test_graph_path_is_optimal_against_networkx(connectivity, lam):
    world = _world()
    xs, ys = _axes()
    chk = WorldCollisionChecker(world, R)
    g = build_grid_graph(xs, ys, chk, connectivity=connectivity)
    f = _field(xs, ys)
    start, goal = (6.3, 33.2), (55.1, 5.4)
    p = shortest_path(g, start, goal, chk, cost_field=f, lam=lam)
    attach = (2.0 if connectivity == 8 else math.sqrt(5.0)) * H
    cost, G = _networkx_cost(world, xs, ys, f, lam, connectivity, start, goal, attach)
    assert p.cost == pytest.approx(cost, rel=1e-12)
    # same edge set as the independent construction
    ours = {frozenset((tuple(g.cells[u]), tuple(g.cells[v])))
            for u, v in zip(g.edge_u, g.edge_v, strict=True)}
    theirs = {frozenset(e) for e in G.edges if "S" not in e and "G" not in e}
    assert ours == theirs
    # the reported cost is the sum of its parts
    assert p.cost == pytest.approx(p.length + lam * p.field_integral, rel=1e-12)
    assert np.allclose(p.points[0], start) and np.allclose(p.points[-1], goal)


def test_graph_paths_are_collision_free_with_the_robot_radius():
    world = _world()
    xs, ys = _axes()
    chk = WorldCollisionChecker(world, R)
    g = build_grid_graph(xs, ys, chk)
    assert g.n_exact_checks > 0 and g.n_certified > 0  # both edge tests are exercised
    f = _field(xs, ys)
    for lam in (0.0, 0.3, 2.0):
        p = shortest_path(g, (6.3, 33.2), (55.1, 5.4), chk, cost_field=f, lam=lam)
        swept = shapely.LineString(p.points).buffer(R, quad_segs=64)
        assert world.boundary.contains(swept)
        assert all(swept.intersection(o).area < 1e-6 for o in world.obstacles)
        assert shapely.LineString(p.points).distance(_obstacle_geometry(world)) >= R - 1e-9


def test_lambda_zero_gives_the_shortest_graph_path():
    world = _world()
    xs, ys = _axes()
    chk = WorldCollisionChecker(world, R)
    g = build_grid_graph(xs, ys, chk)
    f = _field(xs, ys)
    base = shortest_path(g, (6.3, 33.2), (55.1, 5.4), chk, cost_field=f, lam=0.0)
    integrals = []
    for lam in (0.05, 0.3, 1.0, 5.0):
        p = shortest_path(g, (6.3, 33.2), (55.1, 5.4), chk, cost_field=f, lam=lam)
        assert base.length <= p.length + 1e-9
        integrals.append(p.field_integral)
    assert integrals[-1] < base.field_integral  # a large λ buys a lower field integral
    assert np.all(np.diff(integrals) <= 1e-9)  # and it does not increase with λ


def test_start_goal_in_collision_and_unreachable_goal_raise():
    world = _world()
    xs, ys = _axes()
    chk = WorldCollisionChecker(world, R)
    g = build_grid_graph(xs, ys, chk)
    with pytest.raises(PlanningError, match="start") as e:
        shortest_path(g, (24.0, 20.0), (55.1, 5.4), chk)
    assert e.value.reason == "start_in_collision" and isinstance(e.value, ValueError)
    with pytest.raises(PlanningError, match="goal") as e:
        shortest_path(g, (6.3, 33.2), (58.5, 20.0), chk)  # 1.5 in from the wall, r = 4.1
    assert e.value.reason == "goal_in_collision"
    walled = _world(wall=True)
    chk2 = WorldCollisionChecker(walled, R)
    g2 = build_grid_graph(xs, ys, chk2)
    with pytest.raises(PlanningError, match="unreachable") as e:
        shortest_path(g2, (6.3, 20.0), (55.1, 20.0), chk2)
    assert e.value.reason == "unreachable"


def test_bad_arguments_raise_validation_errors():
    world = _world()
    xs, ys = _axes()
    chk = WorldCollisionChecker(world, R)
    with pytest.raises(ValidationError, match="connectivity"):
        build_grid_graph(xs, ys, chk, connectivity=4)
    with pytest.raises(ValidationError, match="xs"):
        build_grid_graph(np.array([0.0, 1.0, 3.0]), ys, chk)
    g = build_grid_graph(xs, ys, chk)
    with pytest.raises(ShapeError, match="cost_field"):
        shortest_path(g, (6.3, 33.2), (55.1, 5.4), chk, cost_field=np.ones((3, 3)), lam=1.0)
    bad = _field(xs, ys)
    bad[g.cells[0][0], g.cells[0][1]] = np.nan
    with pytest.raises(ValidationError, match="cost_field"):
        shortest_path(g, (6.3, 33.2), (55.1, 5.4), chk, cost_field=bad, lam=1.0)
    with pytest.raises(ValidationError, match="lam"):
        shortest_path(g, (6.3, 33.2), (55.1, 5.4), chk, lam=-1.0)


def test_bilinear_field_and_path_objective_are_exact_on_affine_fields():
    xs, ys = np.linspace(0.0, 10.0, 11), np.linspace(-5.0, 5.0, 6)
    X, Y = np.meshgrid(xs, ys, indexing="ij")
    F = GridField2D.from_array(xs, ys, 2.0 + 0.5 * X - 0.25 * Y)
    rng = np.random.default_rng(3)
    pts = np.column_stack([rng.uniform(0, 10, 50), rng.uniform(-5, 5, 50)])
    assert np.allclose(F(pts), 2.0 + 0.5 * pts[:, 0] - 0.25 * pts[:, 1], atol=1e-12)
    # J of a straight segment on an affine field: L + λ L f(midpoint)
    a, b = np.array([1.0, -2.0]), np.array([7.0, 3.0])
    J, L, integ = path_objective(np.vstack([a, b]), F, 0.3)
    m = 0.5 * (a + b)
    assert L == pytest.approx(math.dist(a, b))
    assert integ == pytest.approx(L * (2.0 + 0.5 * m[0] - 0.25 * m[1]), rel=1e-12)
    assert J == pytest.approx(L + 0.3 * integ, rel=1e-12)
