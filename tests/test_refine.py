"""CasADi refinement (planning.refine): collision-free and no worse than the graph path.

Oracles: shapely buffers for collision; the common evaluator path_objective for both paths;
forced failures (iteration limit, a checker that rejects everything) for the fallback.
"""

from __future__ import annotations

import numpy as np
import pytest
import shapely
from shapely.geometry import Polygon, box

from planning.graph import (
    GridField2D,
    WorldCollisionChecker,
    build_grid_graph,
    path_objective,
    shortest_path,
)
from planning.refine import RefineConfig, refine_path
from setfusion.errors import ValidationError
from setfusion.world.maps import WorldMap

R = 4.1
H = 2.0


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
    return world, chk, g, GridField2D.from_array(xs, ys, f), GridField2D.from_array(
        xs, ys, g.clearance)


def _collision_free(world, path, r):
    line = shapely.LineString(path)
    walls = shapely.union_all([*world.obstacles, world.boundary.exterior])
    return world.boundary.contains(line) and line.distance(walls) >= r - 1e-9


@pytest.mark.parametrize("lam", [0.0, 0.5])
def test_refined_path_is_collision_free_and_no_worse(setup, lam):
    world, chk, g, F, C = setup
    gp = shortest_path(g, (6.3, 33.2), (55.1, 5.4), chk, cost_field=F.values, lam=lam)
    res = refine_path(gp.points, F, C, lam, chk)
    assert res.solver_status in ("Solve_Succeeded", "Solved_To_Acceptable_Level")
    assert res.accepted, res.reason
    assert _collision_free(world, res.path, R)
    J_graph, _, _ = path_objective(gp.points, F, lam)
    J_ref, L_ref, _ = path_objective(res.path, F, lam)
    assert res.objective_before == pytest.approx(J_graph, rel=1e-12)
    assert res.objective_after == pytest.approx(J_ref, rel=1e-12)
    assert J_ref <= J_graph
    assert res.length_after == pytest.approx(L_ref, rel=1e-12)
    assert np.allclose(res.path[0], gp.points[0]) and np.allclose(res.path[-1], gp.points[-1])
    if lam == 0.0:  # the 16-connected grid path is not straight: refinement shortens it
        assert res.length_after < res.length_before


def test_solver_failure_keeps_the_graph_path(setup):
    world, chk, g, F, C = setup
    gp = shortest_path(g, (6.3, 33.2), (55.1, 5.4), chk, cost_field=F.values, lam=0.5)
    res = refine_path(gp.points, F, C, 0.5, chk, config=RefineConfig(max_iter=1))
    assert not res.accepted
    assert res.solver_status == "Maximum_Iterations_Exceeded"
    assert "Maximum_Iterations_Exceeded" in res.reason
    assert np.array_equal(res.path, gp.points)


class _RejectAll:
    """A checker whose exact test finds every segment in collision."""

    def __init__(self, base):
        self.base = base
        self.radius = base.radius

    def points_free(self, p):
        return self.base.points_free(p)

    def clearance(self, p):
        return self.base.clearance(p)

    def segments_free(self, a, b):
        return np.zeros(np.asarray(a).reshape(-1, 2).shape[0], dtype=bool)


def test_collision_in_exact_check_keeps_the_graph_path(setup):
    world, chk, g, F, C = setup
    gp = shortest_path(g, (6.3, 33.2), (55.1, 5.4), chk, cost_field=F.values, lam=0.0)
    res = refine_path(gp.points, F, C, 0.0, _RejectAll(chk), config=RefineConfig(max_retries=0))
    assert not res.accepted
    assert "collides" in res.reason and "1 attempts" in res.reason
    assert np.array_equal(res.path, gp.points)
    res = refine_path(gp.points, F, C, 0.0, _RejectAll(chk), config=RefineConfig(max_retries=1))
    assert not res.accepted and "attempt 0: margin 0.5 in" in res.reason  # retried, then gave up
    assert np.array_equal(res.path, gp.points)


def test_bad_arguments(setup):
    world, chk, g, F, C = setup
    with pytest.raises(ValidationError, match="lam"):
        refine_path(np.array([[6.3, 33.2], [10.0, 33.0]]), F, C, -0.1, chk)
    with pytest.raises(ValidationError, match="max_segment_factor"):
        RefineConfig(max_segment_factor=0.5)
