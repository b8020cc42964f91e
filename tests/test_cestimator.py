"""The C-estimator: the guarantee, area A, inconsistent input, fusion methods, delay, result."""

from __future__ import annotations

import copy
import dataclasses
import math
from importlib import resources

import numpy as np
import pytest
import shapely
import yaml

from setfusion.errors import ConfigError, ValidationError
from setfusion.estimator import (
    CEstimator,
    CEstimatorConfig,
    Consensus,
    EstimationStatus,
    PointCode,
    RejectionReason,
    maintain,
)
from setfusion.sets import AngleInterval, Ellipsoid
from setfusion.world import (
    LaserSensor,
    MotionCommand,
    OdometryErrorBounds,
    WorldMap,
    free_mask,
    load_paper_map,
    paper_sensor,
)


@pytest.fixture(scope="module")
def world() -> WorldMap:
    return load_paper_map()


@pytest.fixture(scope="module")
def sensor() -> LaserSensor:
    return paper_sensor()


def _poses_in(world: WorldMap, area: str, n: int, rng: np.random.Generator) -> np.ndarray:
    """``n`` random poses in a named area, at clearance ≥ the robot radius."""
    poly = world.areas[area]
    x0, y0, x1, y1 = poly.bounds
    out = []
    while len(out) < n:
        xy = rng.uniform([x0, y0], [x1, y1], (4 * n, 2))
        ok = shapely.contains_xy(poly, xy[:, 0], xy[:, 1]) & free_mask(world, xy, 9.0)
        out.extend(xy[ok].tolist())
    xy = np.array(out[:n])
    return np.column_stack([xy, rng.uniform(-math.pi, math.pi, n)])


def _prior(rng: np.random.Generator, X: np.ndarray, amax: float = 6.0,
           wmax: float = 0.08) -> Consensus:
    """A random consensus containing ``X``: random ellipse and arc, ``X`` anywhere inside."""
    E = Ellipsoid.from_axes([0.0, 0.0], rng.uniform(0.5, amax, 2), rng.uniform(0, math.pi))
    off = E.sample(rng, 1)[0]
    w = rng.uniform(0.005, wmax)
    return Consensus(Ellipsoid(X[:2] - off, E.shape),
                     AngleInterval(float(X[2]) + rng.uniform(-w, w), w))


def _check_guarantee(est: CEstimator, sensor: LaserSensor, world: WorldMap, poses: np.ndarray,
                     rng: np.random.Generator) -> tuple[int, int]:
    """Truth inside every time; a fused set is never larger and almost always smaller.

    Returns the number of fused cycles and of those whose location set strictly shrank.
    """
    fused = 0
    smaller = 0
    for X in poses:
        prior = _prior(rng, X)
        res = est.estimate(prior, sensor.measure(world, X, rng))
        assert res.consensus.contains(X), (X, res.status, res.message)
        if res.status.fused:
            fused += 1
            a, a0 = res.consensus.area, prior.area
            w, w0 = res.consensus.orientation.halfwidth, prior.orientation.halfwidth
            assert a <= a0 * (1 + 1e-12) and w <= w0 + 1e-15
            smaller += a < a0 * (1 - 1e-9)
        else:
            assert res.consensus is prior
    assert smaller >= 0.97 * fused
    return fused, smaller


def test_guarantee_area_b_default_config(world: WorldMap, sensor: LaserSensor) -> None:
    # 1000 seeded poses and priors in area B, the default estimator (N = 57, 360 beams)
    rng = np.random.default_rng(2024)
    poses = _poses_in(world, "B", 1000, rng)
    fused, smaller = _check_guarantee(CEstimator(world, sensor), sensor, world, poses, rng)
    # measured 1000 fused, 998 strictly smaller (seed 2024); margin for platform round-off
    assert fused >= 990 and smaller >= 985


def test_guarantee_with_biased_sensor_and_small_n(world: WorldMap) -> None:
    # systematic errors inside the declared bounds; fewer hypotheses and beams
    sensor = LaserSensor(n_beams=180, max_range=60.0, range_error=0.3, range_bias=0.2,
                         bearing_error=math.radians(0.15), bearing_bias=math.radians(0.1))
    cfg = CEstimatorConfig(matching=dataclasses.replace(CEstimatorConfig().matching,
                                                        rings=(6,), n_orientations=3))
    rng = np.random.default_rng(7)
    poses = _poses_in(world, "B", 300, rng)
    fused, smaller = _check_guarantee(CEstimator(world, sensor, cfg), sensor, world, poses, rng)
    # measured 299 fused, 299 strictly smaller (seed 7)
    assert fused >= 290 and smaller >= 285


def test_area_a_constrains_y_but_not_x(world: WorldMap, sensor: LaserSensor) -> None:
    # path a (y = 23) sees only the two bars' x-parallel edges (the paper's test 3)
    rng = np.random.default_rng(3)
    est = CEstimator(world, sensor)
    ex, ey = np.array([1.0, 0.0]), np.array([0.0, 1.0])
    for x in np.linspace(25, 155, 14):
        X = np.array([x, 23.0, rng.uniform(-0.3, 0.3)])
        prior = Consensus(Ellipsoid.ball(X[:2] + rng.uniform(-1, 1, 2), 4.0),
                          AngleInterval(float(X[2]) + rng.uniform(-0.01, 0.01), 0.03))
        res = est.estimate(prior, sensor.measure(world, X, rng))
        assert res.status.fused
        assert res.consensus.contains(X)
        assert all(abs(c.strip.normal[0]) < 1e-12 for c in res.constraints)
        assert res.consensus.location.halfwidth(ey) < 0.5 * prior.location.halfwidth(ey)
        assert res.consensus.location.halfwidth(ex) >= prior.location.halfwidth(ex) - 1e-9


def test_scan_from_a_different_pose_is_rejected(world: WorldMap, sensor: LaserSensor) -> None:
    rng = np.random.default_rng(4)
    est = CEstimator(world, sensor)
    poses = _poses_in(world, "B", 120, rng)
    n_rejected = 0
    for X, Y in zip(poses[:60], poses[60:], strict=True):
        if np.hypot(*(X[:2] - Y[:2])) < 20.0:
            continue
        prior = _prior(rng, X, amax=4.0, wmax=0.05)
        res = est.estimate(prior, sensor.measure(world, Y, rng))
        assert not (res.status.fused and not res.consensus.contains(Y))
        if res.status is EstimationStatus.INCONSISTENT:
            n_rejected += 1
            assert res.consensus is prior and res.message
    assert n_rejected >= 40


def _shifted_paper_map(dx: float) -> WorldMap:
    d = yaml.safe_load(resources.files("setfusion.world").joinpath("maps/paper.yaml").read_text())
    d2 = copy.deepcopy(d)
    for ob in d2["obstacles"]:
        if ob["name"] == "pentagon":
            ob["regular"]["center"] = [ob["regular"]["center"][0] + dx, ob["regular"]["center"][1]]
    return WorldMap.from_dict(d2)


def test_wrong_map_segment_is_rejected_not_fused(world: WorldMap, sensor: LaserSensor) -> None:
    # the estimator's map has the pentagon 12 in off; the scans come from the true world
    wrong = _shifted_paper_map(12.0)
    pent = wrong.obstacle_index("pentagon")
    pent_segments = set(np.flatnonzero(wrong.segments.owner == pent).tolist())
    est = CEstimator(wrong, sensor)
    rng = np.random.default_rng(5)
    n_reported = 0
    n_pent_rejected = 0
    n = 0
    while n < 60:
        xy = rng.uniform([85, 62], [135, 88])
        if not (free_mask(world, xy[None], 9.0)[0] and free_mask(wrong, xy[None], 9.0)[0]):
            continue
        n += 1
        X = np.array([xy[0], xy[1], rng.uniform(-math.pi, math.pi)])
        prior = _prior(rng, X, amax=4.0, wmax=0.05)
        scan = sensor.measure(world, X, rng)
        res = est.estimate(prior, scan)
        assert res.consensus.contains(X)
        # the contract (cestimator.EstimationResult): a pentagon segment either gives nothing,
        # or is listed in ``rejected`` with a reason, or its constraint is used, and then it
        # must still hold the true pose (soundness); the wrong lines are never fused
        for c in res.constraints:
            if c.segment in pent_segments:
                assert c.strip.contains(X[:2]) and c.orientation.contains(X[2]), c.segment
        for r in res.rejected:
            if r.segment in pent_segments:
                assert isinstance(r.reason, RejectionReason) and r.reason.value and r.message
                n_pent_rejected += 1
        seen = np.isin(scan.true_segment, list(pent_segments))
        codes = res.match.codes[seen]
        # returns of the pentagon that fit no segment are reported as such
        if np.any((codes == PointCode.UNEXPLAINED) | (codes == PointCode.OFF_SEGMENT)):
            n_reported += 1
    assert n_reported >= 30
    assert n_pent_rejected >= 40  # measured 53 (seed 5): the shifted lines are caught


def test_gross_outliers_in_ten_percent_of_beams(world: WorldMap, sensor: LaserSensor) -> None:
    rng = np.random.default_rng(6)
    est = CEstimator(world, sensor)
    poses = _poses_in(world, "B", 150, rng)
    n_fused = 0
    for X in poses:
        prior = _prior(rng, X, amax=4.0, wmax=0.05)
        scan = sensor.measure(world, X, rng)
        r, v = scan.ranges.copy(), scan.valid.copy()
        idx = rng.choice(sensor.n_beams, sensor.n_beams // 10, replace=False)
        r[idx] = np.where(v[idx], r[idx] * rng.uniform(0.2, 0.9, idx.size),
                          rng.uniform(5.0, 60.0, idx.size))  # phantom returns
        v[idx] = True
        res = est.estimate(prior, dataclasses.replace(scan, ranges=r, valid=v))
        assert res.consensus.contains(X), (res.status, res.message)
        if res.status.fused:
            n_fused += 1
        else:
            assert res.consensus is prior and res.message
        # most phantom returns are flagged, never silently used
        assert np.mean(res.match.codes[idx] != PointCode.ACCEPTED) >= 0.7
    assert n_fused >= 60


def test_all_rejected_keeps_the_maintained_consensus(world: WorldMap,
                                                      sensor: LaserSensor) -> None:
    # the prior is 8° off the true heading (the truth is outside it): nothing may be fused
    rng = np.random.default_rng(8)
    X = np.array([90.0, 71.0, 0.4])
    for dtheta, check_unexplained in ((0.14, False), (0.14, True)):
        cfg = CEstimatorConfig(max_unexplained=0.25 if check_unexplained else None)
        prior = Consensus(Ellipsoid.ball(X[:2], 3.0), AngleInterval(0.4 + dtheta, 0.01))
        res = CEstimator(world, sensor, cfg).estimate(prior, sensor.measure(world, X, rng))
        assert res.status is EstimationStatus.INCONSISTENT, res.message
        assert res.consensus is prior and res.constraints == () and res.message
        if not check_unexplained:  # every line formed is rejected, with a reason
            assert res.rejected and all(r.reason in (RejectionReason.ORIENTATION_MISSES,
                                                     RejectionReason.STRIP_MISSES,
                                                     RejectionReason.TOO_FEW_POINTS,
                                                     RejectionReason.LINE_TOO_SHORT)
                                        for r in res.rejected)


def test_q_relaxation_zero_refuses_partial_updates(sensor: LaserSensor,
                                                   world: WorldMap) -> None:
    wrong = _shifted_paper_map(6.0)  # small enough to be consistent with some priors
    est0 = CEstimator(wrong, sensor, CEstimatorConfig(max_rejected=0))
    est = CEstimator(wrong, sensor)
    rng = np.random.default_rng(9)
    n_partial = 0
    for _ in range(60):
        xy = rng.uniform([85, 62], [135, 88])
        if not (free_mask(world, xy[None], 9.0)[0] and free_mask(wrong, xy[None], 9.0)[0]):
            continue
        X = np.array([xy[0], xy[1], rng.uniform(-math.pi, math.pi)])
        prior = _prior(rng, X, amax=4.0, wmax=0.05)
        scan = sensor.measure(world, X, rng)
        r = est.estimate(prior, scan)
        r0 = est0.estimate(prior, scan)
        assert r0.status is not EstimationStatus.PARTIAL
        if r.status is EstimationStatus.PARTIAL:
            n_partial += 1
            assert r0.status is EstimationStatus.INCONSISTENT and r0.consensus is prior
    assert n_partial >= 3


ONE_BAR = {
    "name": "bar",
    "boundary": {"rectangle": [0, 0, 200, 100]},
    "boundary_visible": False,
    "obstacles": [{"name": "bar", "rectangle": [20, 40, 180, 45]}],
}


def test_methods_agree_for_one_constraint_and_exact_is_smallest(world: WorldMap,
                                                                sensor: LaserSensor) -> None:
    rng = np.random.default_rng(10)
    bar = WorldMap.from_dict(ONE_BAR)
    X = np.array([100.0, 25.0, 0.2])
    prior = Consensus(Ellipsoid.from_axes(X[:2] + [0.5, -0.4], [4.0, 3.0], 0.3),
                      AngleInterval(0.21, 0.03))
    scan = sensor.measure(bar, X, rng)
    areas = {}
    for method in ("closed_form", "sdp", "exact"):
        res = CEstimator(bar, sensor, CEstimatorConfig(method=method)).estimate(prior, scan)
        assert len(res.constraints) == 1 and res.consensus.contains(X)
        areas[method] = res.consensus.area
    assert areas["sdp"] == pytest.approx(areas["closed_form"], rel=1e-5)
    assert areas["exact"] == pytest.approx(areas["closed_form"], rel=1e-5)
    # several constraints (area B): exact ≤ closed form and exact ≤ sdp
    poses = _poses_in(world, "B", 40, rng)
    n_multi = 0
    for X in poses:
        prior = _prior(rng, X, amax=4.0, wmax=0.05)
        scan = sensor.measure(world, X, rng)
        res = {m: CEstimator(world, sensor, CEstimatorConfig(method=m)).estimate(prior, scan)
               for m in ("closed_form", "sdp", "exact")}
        if len(res["exact"].constraints) < 2:
            continue
        n_multi += 1
        for r in res.values():
            assert r.consensus.contains(X)
        a = {m: r.consensus.area for m, r in res.items()}
        assert a["exact"] <= a["closed_form"] * (1 + 1e-6)
        assert a["exact"] <= a["sdp"] * (1 + 1e-6)
        if n_multi >= 8:
            break
    assert n_multi >= 8


def test_delay_is_maintained_after_the_estimate(world: WorldMap, sensor: LaserSensor) -> None:
    bounds = OdometryErrorBounds(distance_scale=0.02, distance_noise=0.2, drift_per_inch=0.001,
                                 turn_scale=0.02, turn_noise=0.01, heading_noise=0.005)
    est = CEstimator(world, sensor, CEstimatorConfig(odometry=bounds))
    rng = np.random.default_rng(11)
    X = np.array([90.0, 71.0, 0.4])
    prior = Consensus(Ellipsoid.ball(X[:2] + 1.0, 3.0), AngleInterval(0.41, 0.03))
    cmd = MotionCommand(0.1, 5.0)
    res = est.estimate(prior, sensor.measure(world, X, rng), delay=cmd)
    expected = maintain(res.consensus, cmd, bounds)
    np.testing.assert_allclose(res.propagated.location.shape, expected.location.shape)
    assert res.current is res.propagated
    with pytest.raises(ConfigError, match="odometry"):
        CEstimator(world, sensor).estimate(prior, sensor.measure(world, X, rng), delay=cmd)


def test_result_object_and_validation(world: WorldMap, sensor: LaserSensor) -> None:
    rng = np.random.default_rng(12)
    X = np.array([90.0, 71.0, 0.4])
    prior = Consensus(Ellipsoid.ball(X[:2], 3.0), AngleInterval(0.4, 0.03))
    est = CEstimator(world, sensor)
    scan = sensor.measure(world, X, rng)
    res = est.estimate(prior, scan)
    assert res.status is EstimationStatus.UPDATED
    with pytest.raises(dataclasses.FrozenInstanceError):
        res.status = EstimationStatus.INCONSISTENT  # type: ignore[misc]
    segs = [c.segment for c in res.constraints]
    assert segs == sorted(segs)
    t = res.timings
    assert min(t.prediction, t.assignment, t.fitting, t.fusion) >= 0.0
    assert t.total >= t.prediction + t.assignment + t.fitting + t.fusion - 1e-9
    assert res.hypothesis.shape == (3,) and prior.contains(res.hypothesis)
    bad = dataclasses.replace(scan, angles=scan.angles[:-1], ranges=scan.ranges[:-1],
                              valid=scan.valid[:-1], true_segment=scan.true_segment[:-1])
    with pytest.raises(ValidationError, match="scan"):
        est.estimate(prior, bad)
    with pytest.raises(ValidationError, match="consensus"):
        est.estimate("prior", scan)  # type: ignore[arg-type]
    with pytest.raises(ConfigError, match="method"):
        CEstimatorConfig(method="kalman")
    with pytest.raises(ConfigError, match="max_rejected"):
        CEstimatorConfig(max_rejected=-1)


def test_plots_draw_the_result(world: WorldMap, sensor: LaserSensor) -> None:
    import io

    import matplotlib.pyplot as plt

    from setfusion.estimator.cycle_plots import plot_orientation, plot_strips

    rng = np.random.default_rng(13)
    X = np.array([90.0, 71.0, 0.4])
    prior = Consensus(Ellipsoid.ball(X[:2] + 0.5, 3.0), AngleInterval(0.41, 0.03))
    scan = sensor.measure(world, X, rng)
    res = CEstimator(world, sensor).estimate(prior, scan)
    fig, (a1, a2) = plt.subplots(1, 2)
    plot_strips(res, a1, true_pose=X, half=25.0)
    plot_orientation(res, a2)
    assert res.constraints and len(a1.patches) == len(res.constraints)  # one band per strip
    dashed = [ln for ln in a1.get_lines() if ln.get_linestyle() == "--"]
    assert len(dashed) == 1  # the maintained ellipse
    assert len(a2.get_lines()) == len(res.constraints) + 2
    buf = io.BytesIO()
    fig.savefig(buf, format="png")
    assert buf.tell() > 1000
    plt.close(fig)


@pytest.mark.parametrize("method", ["sdp", "exact"])
def test_solver_fault_falls_back_to_a_certified_method(world: WorldMap, sensor: LaserSensor,
                                                       method: str,
                                                       monkeypatch: pytest.MonkeyPatch) -> None:
    import setfusion.estimator.cestimator as ce
    from setfusion.errors import SolverError

    real_fuse = ce.fuse
    calls: list[str] = []

    def failing_fuse(ellipsoid: Ellipsoid, strips: list, *, method: str,
                     on_solver_error: str) -> object:
        calls.append(method)
        assert on_solver_error == "raise"  # the estimator runs its own fallback chain
        if method in ("sdp", "exact"):
            raise SolverError(f"injected {method} failure")
        return real_fuse(ellipsoid, strips, method=method)

    monkeypatch.setattr(ce, "fuse", failing_fuse)
    est = CEstimator(world, sensor, CEstimatorConfig(method=method))
    ref = CEstimator(world, sensor)  # closed form: what the fallback must give
    rng = np.random.default_rng(7)
    X = _poses_in(world, "B", 1, rng)[0]
    prior = _prior(rng, X)
    scan = sensor.measure(world, X, rng)
    res = est.estimate(prior, scan)
    assert res.status.fused and res.consensus.contains(X)  # never aborted, still sound
    fb = res.solver_fallback
    assert fb is not None and fb.requested == method and fb.used == "closed_form"
    assert f"injected {method} failure" in fb.reason
    assert calls[0] == method and ("exact" in calls) == (method in ("sdp", "exact"))
    assert res.consensus.area == pytest.approx(ref.estimate(prior, scan).consensus.area,
                                                 rel=1e-12)
    assert ref.estimate(prior, scan).solver_fallback is None


def test_clip_shortcut_equals_the_full_clip_at_the_slab_edges() -> None:
    # adversary for the shallow-clip shortcut: ellipses whose extent along a slab's normal is
    # just inside, at and just outside the centred slab's half-width
    from setfusion.estimator.core import clip_to_slabs, workspace_record

    world = load_paper_map()
    est = CEstimator(world, paper_sensor())  # default: clip_to_workspace, the map's radius
    ws = workspace_record(world, True, None)
    assert ws.slab_a.shape[0] > 0
    c = np.array([90.0, 60.0])
    n_cut = 0
    for j in range(ws.slab_a.shape[0]):
        a = ws.slab_a[j]
        ac = float(a @ c)
        w = max(ws.slab_hi[j] - ac, ac - ws.slab_lo[j])
        angle = math.atan2(a[1], a[0])
        for rel in (1.0 - 1e-3, 1.0 - 1e-9, 1.0, 1.0 + 1e-9, 1.0 + 1e-7, 1.0 + 1e-3, 1.5, 2.0):
            E = Ellipsoid.from_axes(c, [w * rel / np.linalg.norm(a), 2.0], angle)
            cons = Consensus(E, AngleInterval(0.0, 0.1))
            take, shapes = clip_to_slabs(c[None], E.shape[None], ws)  # the full clip
            got = est.clip(cons)
            if take[0]:
                n_cut += 1
                np.testing.assert_array_equal(got.location.shape, shapes[0])
            else:
                assert got is cons
    assert n_cut > 0  # the slabs narrower than the ellipse are cut
