"""The certified planner (planning.certified): repaired waypoints whose legs certify.

Oracle: for every leg of a returned certified path, starts on the boundary, the centre and
inside the leg's start set (both ends of its heading arc), errors at every fourth vertex of the
error box (16 of its 64) and inside it, positions along the whole motion (``apply_motion``
with the true arc length ``s = d(1 + ε_d) + η_d`` cut at ``f·s``) — every robot disk keeps at
least the certified clearance from the obstacles and the surface's edge (the numba point
clearance of ``setfusion.world.collision``, independent of the certificate's polygons).
"""

from __future__ import annotations

import dataclasses
import itertools

import numpy as np
import pytest
import shapely

from planning.certified import CertifiedPlannerConfig, certify_waypoints
from planning.graph import WorldCollisionChecker
from setfusion.errors import ValidationError
from setfusion.estimator.state import Consensus
from setfusion.world.collision import clearance
from setfusion.world.maps import WorldMap
from setfusion.world.odometry import ERROR_FIELDS, MotionErrors, OdometryErrorBounds, apply_motion

RADIUS = 9.0
BOUNDS = OdometryErrorBounds(distance_scale=0.015, distance_noise=0.1, drift_per_inch=0.00015,
                             turn_scale=0.006, turn_noise=0.003, heading_noise=0.002)
WORLD = WorldMap(shapely.box(0.0, 0.0, 200.0, 100.0), [shapely.box(80.0, 30.0, 120.0, 70.0)],
                 name="one_box", boundary_visible=True)
CHECKER = WorldCollisionChecker(WORLD, RADIUS)
# a free corridor over the box (clearance 12 in from its top, 18 in from the top wall)
PATH = np.array([[20.0, 50.0], [70.0, 82.0], [130.0, 82.0], [180.0, 50.0]])
# the waypoints cut the corner: the first leg passes ~5.7 in from the box's corner (80, 70)
CUT = np.array([[20.0, 50.0], [100.0, 85.0], [180.0, 50.0]])


def _constant(radius: float, halfwidth: float = 0.02):
    def predict(poses: np.ndarray) -> list[Consensus]:
        return [Consensus.around(q, radius, halfwidth) for q in poses]
    return predict


def _oracle_min_clearance(cert, rng: np.random.Generator) -> float:
    """Least sampled clearance of the robot disk over the leg (module docstring)."""
    c = cert.start
    pts = np.vstack([c.location.boundary_points(24), c.location.sample(rng, 8),
                     c.location.center[None, :]])
    ths = (c.orientation.lo, c.orientation.hi, c.orientation.center)
    b = np.array([getattr(BOUNDS, f) for f in ERROR_FIELDS])
    verts = np.array(list(itertools.product((-1.0, 1.0), repeat=len(ERROR_FIELDS)))) * b
    errs = np.vstack([verts[::4], rng.uniform(-1, 1, (8, len(ERROR_FIELDS))) * b])
    out = np.inf
    for e in errs:
        kw = dict(zip(ERROR_FIELDS, e, strict=True))
        s = cert.command.distance * (1.0 + kw["distance_scale"]) + kw["distance_noise"]
        me = MotionErrors(**{**kw, "distance_scale": 0.0, "distance_noise": 0.0})
        for f in (0.0, 0.25, 0.5, 0.75, 1.0):  # the true motion cut at arc length f·s
            cmd = dataclasses.replace(cert.command, distance=f * s)
            ends = np.array([apply_motion([p[0], p[1], t], cmd, me)[:2]
                             for p in pts for t in ths])
            out = min(out, float(np.min(clearance(WORLD, ends))) - RADIUS)
    return out


def test_cut_corner_is_repaired_and_every_leg_is_sound():
    rng = np.random.default_rng(0)
    # the corner-cutting leg does not certify as given
    raw = certify_waypoints(WORLD, CUT, _constant(1.5), BOUNDS, RADIUS, CHECKER, path=PATH,
                            config=CertifiedPlannerConfig(max_repairs=0))
    assert not raw.certified and raw.reason.startswith("leg 1 (of 2, to waypoint 2)")
    cp = certify_waypoints(WORLD, CUT, _constant(1.5), BOUNDS, RADIUS, CHECKER, path=PATH)
    assert cp.certified and cp.reason == "" and cp.repairs >= 1
    assert cp.waypoints.shape[0] > CUT.shape[0]
    assert np.allclose(cp.waypoints[0, :2], CUT[0]) and np.allclose(cp.waypoints[-1, :2], CUT[-1])
    assert len(cp.certificates) == cp.waypoints.shape[0] - 1
    for k, cert in enumerate(cp.certificates):
        assert cert.certified
        np.testing.assert_allclose(cert.start.location.center, cp.waypoints[k, :2])
        assert _oracle_min_clearance(cert, rng) >= cert.min_clearance - 1e-9
    d = cp.to_dict()
    assert d["certified"] and len(d["certificates"]) == len(cp.certificates)


def test_sets_too_large_give_no_certified_path_and_the_reason():
    # a 40-in predicted disk cannot pass between the box (y <= 70) and the wall (y = 100)
    cp = certify_waypoints(WORLD, CUT, _constant(40.0), BOUNDS, RADIUS, CHECKER, path=PATH,
                           config=CertifiedPlannerConfig(max_repairs=6))
    assert not cp.certified
    assert "does not certify" in cp.reason and "clearance" in cp.reason
    assert cp.repairs <= 6
    assert cp.waypoints.shape[0] >= CUT.shape[0]  # the best path is still returned
    assert min(c.min_clearance for c in cp.certificates) < 0.0


@pytest.mark.parametrize("bad", [{"max_repairs": -1}, {"min_leg": 0.0}, {"max_repairs": 1.5}])
def test_config_rejects_bad_values_by_name(bad):
    with pytest.raises(ValidationError, match=next(iter(bad))):
        CertifiedPlannerConfig(**bad)


def test_waypoints_shape_is_checked():
    with pytest.raises(ValidationError, match="waypoints"):
        certify_waypoints(WORLD, np.zeros((1, 2)), _constant(1.0), BOUNDS, RADIUS, CHECKER)


def test_test5_plans_a_certified_path_and_records_its_certificates_and_refinement(tmp_path,
                                                                                monkeypatch):
    from experiments.config import load_config
    from experiments.runner import prepare

    monkeypatch.setenv("SETFUSION_CACHE", str(tmp_path))
    setup = prepare(load_config("test5", {"output": {"figures": False}}))
    info = setup.path_info
    cert = info["certification"]
    assert cert["certified"] is True and cert["reason"] == ""
    assert len(cert["certificates"]) == setup.waypoints.shape[0] - 1 == info["n_waypoints"] - 1
    assert all(c["certified"] and c["min_clearance"] >= 0.0 for c in cert["certificates"])
    ref = info["refinement"]
    assert {"status", "accepted", "graph_objective", "refined_objective", "reason"} <= set(ref)
    assert isinstance(ref["accepted"], bool) and ref["reason"]
