"""CasADi refinement (planning.refine): converged, accepted, collision-free and no worse.

Oracles: shapely buffers for collision (independent of the NLP's constraints and of the
collision kernels); the common evaluator path_objective for both paths; the certified
planner's leg certificates; forced failures (iteration and time limits, a checker that rejects
everything) for the fallback. The 50-pair measurement is
experiments/refine_study.py (``python -m experiments refine-study``).
"""

from __future__ import annotations

import numpy as np
import pytest
import shapely
from shapely.geometry import Polygon, box

from planning.field import GridSpec, compute_suf_field
from planning.graph import (
    GridField2D,
    WorldCollisionChecker,
    build_grid_graph,
    path_objective,
    shortest_path,
)
from planning.refine import IPOPT_SUCCESS, RefineConfig, polyline_vertices, refine_path
from planning.suf import PlannerConfig, plan_path, sample_queries
from setfusion.errors import ValidationError
from setfusion.world.laser import paper_sensor
from setfusion.world.maps import WorldMap, random_map

R = 4.1
H = 2.0
START, GOAL = (6.3, 33.2), (55.1, 5.4)


@pytest.fixture(scope="module")
def setup():
    world = WorldMap(box(0, 0, 60, 40),
                     [box(20.3, 11.3, 27.7, 27.1), Polygon([(40.2, 12.3), (50.1, 22.6),
                                                            (36.9, 26.2)])],
                     name="synthetic")
    xs, ys = np.arange(H / 2, 60, H), np.arange(H / 2, 40, H)
    chk = WorldCollisionChecker(world, R)
    g = build_grid_graph(xs, ys, chk)
    X, Y = np.meshgrid(xs, ys, indexing="ij")
    f = 1.0 + 4.0 * np.exp(-((X - 12.0) ** 2 + (Y - 30.0) ** 2) / 60.0)
    f = np.where(g.free, f, np.nan)
    return world, chk, g, GridField2D.from_array(xs, ys, f)


def _swept_disk_free(world, path, r):
    """Shapely: the polyline stays inside the boundary at distance ≥ r from every wall."""
    line = shapely.LineString(path)
    walls = shapely.union_all([*world.obstacles, world.boundary.exterior])
    return world.boundary.contains(line) and line.distance(walls) >= r - 1e-9


def _check_refined(world, res, graph_points, field, lam, r):
    assert res.solver_status == "Solve_Succeeded", res.reason
    assert res.accepted, res.reason
    assert _swept_disk_free(world, res.path, r)
    J_graph, _, _ = path_objective(graph_points, field, lam)
    J_ref, L_ref, _ = path_objective(res.path, field, lam)
    assert res.objective_before == pytest.approx(J_graph, rel=1e-12)
    assert res.objective_after == pytest.approx(J_ref, rel=1e-12)
    assert J_ref <= J_graph
    assert res.length_after == pytest.approx(L_ref, rel=1e-12)
    assert np.allclose(res.path[0], graph_points[0]) and np.allclose(res.path[-1],
                                                                      graph_points[-1])


@pytest.mark.parametrize("lam", [0.0, 0.5])
def test_refined_path_is_collision_free_and_no_worse(setup, lam):
    world, chk, g, F = setup
    gp = shortest_path(g, START, GOAL, chk, cost_field=F.values, lam=lam)
    res = refine_path(gp.points, F, lam, chk)
    _check_refined(world, res, gp.points, F, lam, R)
    if lam == 0.0:  # the 16-connected grid path is not straight: refinement shortens it
        assert res.length_after < res.length_before


def test_more_rounds_never_raise_the_objective(setup):
    world, chk, g, F = setup
    gp = shortest_path(g, START, GOAL, chk, cost_field=F.values, lam=0.5)
    one = refine_path(gp.points, F, 0.5, chk, config=RefineConfig(trust_radius=0.5))
    more = refine_path(gp.points, F, 0.5, chk, config=RefineConfig(trust_radius=0.5,
                                                                   max_rounds=3))
    assert one.rounds == 1 and 1 <= more.rounds <= 3 and more.accepted
    assert more.objective_after <= one.objective_after
    assert _swept_disk_free(world, more.path, R)


def test_vertices_trace_the_graph_path(setup):
    _, chk, g, F = setup
    gp = shortest_path(g, START, GOAL, chk, cost_field=F.values, lam=0.5)
    v = polyline_vertices(gp.points, 3.0)
    a, b = shapely.LineString(gp.points), shapely.LineString(v)
    assert shapely.hausdorff_distance(a, b) <= 1e-9 and abs(a.length - b.length) <= 1e-9
    assert np.linalg.norm(np.diff(v, axis=0), axis=1).max() <= 3.0 + 1e-9


@pytest.mark.parametrize("cfg, status", [(RefineConfig(max_iter=1), "Maximum_Iterations_Exceeded"),
                                         (RefineConfig(max_cpu_time=1e-6),
                                          "Maximum_CpuTime_Exceeded")])
def test_solver_failure_keeps_the_graph_path(setup, cfg, status):
    world, chk, g, F = setup
    gp = shortest_path(g, START, GOAL, chk, cost_field=F.values, lam=0.5)
    res = refine_path(gp.points, F, 0.5, chk, config=cfg)
    assert not res.accepted
    assert res.solver_status == status and status in res.reason
    assert np.array_equal(res.path, gp.points)


class _RejectAll:
    """A checker whose exact test finds every segment in collision."""

    def __init__(self, base):
        self.base = base
        self.radius = base.radius
        self.world = base.world

    def points_free(self, p):
        return self.base.points_free(p)

    def clearance(self, p):
        return self.base.clearance(p)

    def segments_free(self, a, b):
        return np.zeros(np.asarray(a).reshape(-1, 2).shape[0], dtype=bool)


def test_collision_in_exact_check_keeps_the_graph_path(setup):
    world, chk, g, F = setup
    gp = shortest_path(g, START, GOAL, chk, cost_field=F.values, lam=0.0)
    res = refine_path(gp.points, F, 0.0, _RejectAll(chk), config=RefineConfig(max_retries=0))
    assert not res.accepted and res.solver_status == "collision"
    assert "collides" in res.reason and res.reason.count("trust radius") == 1
    assert np.array_equal(res.path, gp.points)
    res = refine_path(gp.points, F, 0.0, _RejectAll(chk), config=RefineConfig(max_retries=1))
    assert not res.accepted and res.reason.count("trust radius") == 2  # halved, then gave up
    assert np.array_equal(res.path, gp.points)


def test_bad_arguments(setup):
    world, chk, g, F = setup
    p = np.array([[6.3, 33.2], [10.0, 33.0]])
    with pytest.raises(ValidationError, match="lam"):
        refine_path(p, F, -0.1, chk)
    with pytest.raises(ValidationError, match="max_segment_factor"):
        RefineConfig(max_segment_factor=0.5)
    with pytest.raises(ValidationError, match="trust_radius"):
        refine_path(p, F, 0.0, chk, config=RefineConfig(trust_radius=R))  # √2·δ ≥ R
    with pytest.raises(ValidationError, match="max_rounds"):
        RefineConfig(max_rounds=0)
    with pytest.raises(ValidationError, match="world"):
        refine_path(p, F, 0.0, _NoWorld(chk))


class _NoWorld:
    def __init__(self, base):
        self.radius = base.radius


def test_random_map_pairs_are_refined_and_accepted():
    """Three seeded start/goal pairs on a random map, the benchmark's setting."""
    world = random_map(np.random.default_rng(1000), n_obstacles=6, size=(200.0, 150.0))
    cfg = PlannerConfig(grid=GridSpec(dx=4.0, dy=4.0, dtheta_deg=60.0))
    checker = WorldCollisionChecker(world, 9.0)
    pc = WorldCollisionChecker(world, 9.0 + cfg.path_margin)
    suf = compute_suf_field(world, paper_sensor(), cfg.grid, cfg.prior, robot_radius=9.0,
                            measure=cfg.measure, use_cache=False, checker=checker)
    graph = build_grid_graph(suf.xs, suf.ys, pc, free=suf.free & (suf.clearance >= pc.radius),
                             clearance=suf.clearance)
    queries = sample_queries(graph, np.random.default_rng(0), 3, min_distance=100.0)
    assert len(queries) == 3
    for j, (s, g) in enumerate(queries):
        lam = 1.0 if j % 2 else 0.0
        pp = plan_path(suf, graph, s, g, checker, lam=lam, config=cfg, plan_checker=pc)
        _check_refined(world, pp.refinement, pp.graph.points, suf.field2d(), lam, pc.radius)
        assert np.array_equal(pp.path, pp.refinement.path)


def test_paper_path_b_is_refined_certified_and_reports_the_planning_stages():
    """Path b as test 1 plans it, with the certified planner: the refinement converges, is
    accepted, its waypoint legs certify and it is no worse; the stages are reported."""
    from experiments.config import load_config
    from experiments.runner import PLANNING_STAGES, build_sensor, load_world, plan_config_path

    cfg = load_config("test1", {"path": {"planner": {"certified": True}}})
    world = load_world(cfg)
    seen: list[tuple[str, str]] = []
    store: dict = {}
    wp, info, pp = plan_config_path(cfg, world, build_sensor(cfg), cache=store,
                                    on_stage=lambda st, d: seen.append((st, d)))
    ref = info["refinement"]
    assert ref["status"] in IPOPT_SUCCESS and ref["status"] == "Solve_Succeeded"
    assert ref["accepted"] is True and ref["certified"] is True, ref["reason"]
    assert ref["refined_objective"] <= ref["graph_objective"]
    cert = info["certification"]
    assert cert["certified"] is True and cert["source"] == "refined"
    assert all(c["certified"] and c["min_clearance"] >= 0.0 for c in cert["certificates"])
    r = cfg.robot.radius + cfg.path.planner.path_margin
    assert _swept_disk_free(world, pp.path, r)
    J_graph = path_objective(pp.graph.points, store[next(iter(store))]["field"].field2d(),
                             pp.lam)[0]
    assert ref["graph_objective"] == pytest.approx(J_graph, rel=1e-12)
    names = [st for st, _ in seen]
    assert [n for n in names if n in PLANNING_STAGES] == list(PLANNING_STAGES)
    assert any(st == "certifying the legs" and "legs" in d for st, d in seen)

