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
    def predict(poses: np.ndarray, arriving) -> list[Consensus]:  # a fixed set, whatever arrives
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


@pytest.mark.parametrize("radius", [8.0, 20.0])
def test_repairs_that_cannot_certify_never_march_waypoints_together(radius):
    # every leg fails with these sets; before the fix, split -> shift away -> split again marched
    # a chain of ever closer waypoints (legs of 0.23 in at 8 in, 0.0004 in at 20 in) until the
    # repairs ran out (depot's way back: 23 waypoints within 2.6 in of one another)
    cfg = CertifiedPlannerConfig(max_repairs=80)
    cp = certify_waypoints(WORLD, CUT, _constant(radius), BOUNDS, RADIUS, CHECKER, path=PATH,
                           config=cfg)
    assert not cp.certified and cp.repairs == cfg.max_repairs
    legs = np.linalg.norm(np.diff(cp.waypoints[:, :2], axis=0), axis=1)
    assert legs.min() >= 0.25 * cfg.min_leg - 1e-9
    assert np.all(CHECKER.points_free(cp.waypoints[:, :2]))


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


# ----------------------------------------------------------------------------- the held sets
def _near(p, pts) -> bool:
    return any(np.allclose(p[:2], q[:2], atol=1e-9) for q in pts)


def test_held_sets_chain_leg_to_leg_and_nothing_fused_hands_the_growth_on():
    """With a laser that sees nothing, each set held is the maintained set that arrived."""
    from planning.certified import predicted_sets
    from setfusion.world.laser import LaserSensor

    blind = LaserSensor(n_beams=36, max_range=2.0, range_error=0.5, bearing_error=0.004)
    wp = np.array([[20.0, 20.0], [60.0, 20.0], [60.0, 12.0], [20.0, 12.0]])  # far from the box
    cp = certify_waypoints(WORLD, wp, predicted_sets(WORLD, blind), BOUNDS, RADIUS, CHECKER,
                           config=CertifiedPlannerConfig(max_repairs=0))
    assert len(cp.certificates) == 3
    for before, after in zip(cp.certificates, cp.certificates[1:], strict=False):
        assert before.end is not None
        np.testing.assert_array_equal(after.start.location.shape, before.end.location.shape)
        assert after.start.orientation.halfwidth == before.end.orientation.halfwidth
    areas = [c.start.location.area for c in cp.certificates]
    assert areas[0] < areas[1] < areas[2]  # the growth accumulates, leg after leg


def test_held_sets_are_the_estimators_cycle_from_the_arriving_set():
    """Oracle: the C-estimator itself, on the ideal scan, from each leg's maintained set."""
    from planning.certified import predicted_sets
    from setfusion.estimator.cestimator import CEstimator
    from setfusion.world.laser import LaserSensor

    sensor = LaserSensor(n_beams=180, max_range=150.0, range_error=0.5, bearing_error=0.004)
    wp = np.array([[20.0, 20.0], [60.0, 15.0], [60.0, 85.0]])
    cp = certify_waypoints(WORLD, wp, predicted_sets(WORLD, sensor), BOUNDS, RADIUS, CHECKER,
                           config=CertifiedPlannerConfig(max_repairs=0))
    est = CEstimator(WORLD, sensor)
    for k, (before, after) in enumerate(zip(cp.certificates, cp.certificates[1:],
                                             strict=False)):
        q = np.array([*cp.waypoints[k + 1, :2], before.end.pose[2]])  # at the waypoint
        want = est.estimate(before.end, sensor.ideal_scan(WORLD, q)).consensus
        np.testing.assert_allclose(after.start.location.shape, want.location.shape, rtol=1e-12)
        assert after.start.location.area < before.end.location.area  # the scan fused


def test_growth_from_blind_waypoints_is_repaired_where_it_arose():
    """A leg that fails from a grown set: the blind leg before it is split, not the leg.

    The predictor localizes (a 0.5 in disk) at every inserted waypoint and nowhere else (the
    given ones are blind: the arriving set is kept), so only a waypoint before the failing
    leg's start can shrink the set that leg starts from.
    """
    given = np.array([[20.0, 50.0], [100.0, 87.0], [175.0, 87.0], [180.0, 50.0]])

    def predict(poses, arriving):
        return [x if _near(q, given) else Consensus.around(q, 0.5, 0.005)
                for q, x in zip(poses, arriving, strict=True)]

    wide = dataclasses.replace(BOUNDS, distance_scale=0.06, drift_per_inch=0.0006)
    raw = certify_waypoints(WORLD, given, predict, wide, RADIUS, CHECKER,
                            config=CertifiedPlannerConfig(max_repairs=0))
    assert not raw.certified and not raw.certificates[1].certified  # leg 2, along the wall
    assert raw.certificates[1].clearances[0] < 0.0  # it fails from its very start
    cp = certify_waypoints(WORLD, given, predict, wide, RADIUS, CHECKER)
    assert cp.certified
    inserted = [w for w in cp.waypoints if not _near(w, given)]
    assert any(w[0] < 100.0 for w in inserted)  # on the first leg, the blind one
    rng = np.random.default_rng(1)
    for cert in cp.certificates:  # and each leg is sound (the module's oracle)
        assert _oracle_min_clearance(cert, rng) >= cert.min_clearance - 1e-9


def test_weak_cells_are_made_expensive_and_nothing_else_changes():
    """Oracle: the field's own components (blind: no constraint at any heading)."""
    from planning.certified import BLIND_COST_FACTOR, avoiding_weak_cells
    from planning.field import GridSpec, compute_suf_field
    from setfusion.world.laser import LaserSensor

    hall = WorldMap(shapely.box(0.0, 0.0, 240.0, 200.0), [shapely.box(20.0, 90.0, 30.0, 110.0)],
                    name="hall", boundary_visible=True)
    short = LaserSensor(n_beams=90, max_range=45.0, range_error=0.5, bearing_error=0.004)
    suf = compute_suf_field(hall, short, GridSpec(12.0, 12.0, 90.0), robot_radius=RADIUS,
                            use_cache=False, progress=False)
    free = suf.free
    blind = free & np.all(suf.n_constraints <= 0, axis=-1)
    assert blind.any() and (free & ~blind).any()  # the hall's middle sees no wall
    out = avoiding_weak_cells(suf)
    assert out is not None
    big = out.values[free].max()
    top = np.nanmax(suf.values[free & (out.values[:, :, 0] != big)])
    assert big == pytest.approx(BLIND_COST_FACTOR * top)
    expensive = free & (out.values[:, :, 0] == big)
    assert (expensive >= blind).all()  # every blind cell is weak
    r0 = np.nanmin(suf.max_semi_axis[blind], axis=-1).max()
    weak = np.nanmin(np.where(free[:, :, None], suf.max_semi_axis, np.inf), axis=-1) >= r0 - 1e-9
    np.testing.assert_array_equal(expensive, free & weak)
    np.testing.assert_array_equal(out.values[free & ~weak], suf.values[free & ~weak])
    for name in ("area", "max_semi_axis", "n_constraints", "status"):  # only the values change
        assert getattr(out, name) is getattr(suf, name)
    plain = compute_suf_field(hall, LaserSensor(n_beams=90, max_range=300.0, range_error=0.5,
                                                bearing_error=0.004),
                              GridSpec(12.0, 12.0, 90.0), robot_radius=RADIUS, use_cache=False,
                              progress=False)
    assert avoiding_weak_cells(plain) is None  # no blind cell: nothing to avoid


def test_uncertified_candidates_are_ranked_by_how_far_their_way_there_certifies():
    """The best uncertified path is the one the robot can follow farthest before it halts.

    Oracle: the certified fraction of the way there, by hand (legs of 59.4, 60 and 59.4 in).
    """
    from planning.certified import uncertified_rank

    cp = certify_waypoints(WORLD, PATH, _constant(1.5), BOUNDS, RADIUS, CHECKER,
                           config=CertifiedPlannerConfig(max_repairs=0))
    assert len(cp.certificates) == 3  # real certificates, their verdicts set below

    def legs(*clearances: float):
        certs = tuple(dataclasses.replace(c, certified=m >= 0.0, min_clearance=m)
                      for c, m in zip(cp.certificates, clearances, strict=True))
        return dataclasses.replace(cp, certificates=certs, certified=min(clearances) >= 0.0)

    def failing(leg: int, clearance: float):
        return legs(*[clearance if k == leg else 1.0 for k in range(3)])

    early, late = failing(0, -0.01), failing(2, -9.0)  # fails on the first leg / on the last
    assert early.min_clearance > late.min_clearance  # by clearance alone, early would win
    lengths = np.linalg.norm(np.diff(PATH, axis=0), axis=1)
    assert uncertified_rank(late)[1] == pytest.approx(-lengths[:2].sum() / lengths.sum())
    assert uncertified_rank(early)[1] == 0.0
    assert uncertified_rank(late) < uncertified_rank(early)  # it certifies farther
    assert uncertified_rank(failing(2, -1.0)) < uncertified_rank(late)  # same reach: clearance
    assert uncertified_rank(legs(1.0, 1.0, 1.0)) < uncertified_rank(late)  # certified first
