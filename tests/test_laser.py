"""The laser: beam layout, bounded errors, no-return beams, validation."""

from __future__ import annotations

import math

import numpy as np
import pytest

from setfusion.errors import ShapeError, ValidationError
from setfusion.world import LaserSensor, cast_scan, load_paper_map, paper_sensor


def test_beam_angles_full_circle_and_partial_fov() -> None:
    full = LaserSensor(n_beams=8)
    np.testing.assert_allclose(full.beam_angles, -math.pi + math.pi / 4 * np.arange(8))
    assert full.beam_step == pytest.approx(math.pi / 4)
    part = LaserSensor(n_beams=5, fov=math.pi)
    np.testing.assert_allclose(part.beam_angles, [-math.pi / 2, -math.pi / 4, 0, math.pi / 4,
                                                  math.pi / 2])
    np.testing.assert_allclose(LaserSensor(n_beams=1, fov=1.0).beam_angles, [0.0])


def test_declared_bounds_include_the_bias() -> None:
    s = LaserSensor(range_error=0.5, range_bias=-0.2, bearing_error=0.01, bearing_bias=0.003)
    assert s.range_bound == pytest.approx(0.7)
    assert s.bearing_bound == pytest.approx(0.013)


def test_paper_sensor_documented_defaults() -> None:
    s = paper_sensor()
    assert (s.n_beams, s.fov, s.max_range) == (360, 2 * math.pi, 60.0)
    assert s.range_error == 0.5
    assert s.bearing_error == pytest.approx(math.radians(0.25))
    assert s.range_bias == 0.0 and s.bearing_bias == 0.0


def test_ideal_scan_and_batch_agree_with_the_caster() -> None:
    w = load_paper_map()
    s = paper_sensor()
    poses = np.array([[17.0, 23.0, 0.0], [90.0, 71.0, 1.0], [160.0, 60.0, -2.0]])
    R, S = s.ideal_scans(w, poses)
    r0, s0 = cast_scan(w, poses, s.beam_angles, 60.0)
    np.testing.assert_array_equal(R, r0)
    np.testing.assert_array_equal(S, s0)
    for p in range(3):
        scan = s.ideal_scan(w, poses[p])
        np.testing.assert_array_equal(scan.ranges, R[p])
        np.testing.assert_array_equal(scan.valid, np.isfinite(R[p]))
        pts = scan.points()
        assert pts.shape == (scan.n_valid, 2)
        np.testing.assert_allclose(np.hypot(pts[:, 0], pts[:, 1]), R[p][scan.valid])
        # no-return beams: marked invalid, range inf, no segment
        assert np.isinf(scan.ranges[~scan.valid]).all()
        assert (scan.true_segment[~scan.valid] == -1).all()
    assert (~s.ideal_scan(w, poses[0]).valid).any()  # open map: some beams see nothing


def test_measure_with_zero_errors_is_the_ideal_scan() -> None:
    w = load_paper_map()
    s = LaserSensor(max_range=60.0)
    q = np.array([60.0, 23.0, 0.4])
    np.testing.assert_array_equal(s.measure(w, q, np.random.default_rng(0)).ranges,
                                  s.ideal_scan(w, q).ranges)


def test_measured_errors_stay_within_the_declared_bounds_and_fill_them() -> None:
    w = load_paper_map()
    s = LaserSensor(max_range=60.0, range_error=0.5, bearing_error=math.radians(0.5),
                    range_bias=0.1, bearing_bias=math.radians(-0.1))
    q = np.array([70.0, 23.0, 0.2])
    errs = []
    for seed in range(20):
        scan = s.measure(w, q, np.random.default_rng(seed))
        # Replay the same draws: bearing errors first, then range errors (documented order).
        rng = np.random.default_rng(seed)
        e_beta = rng.uniform(-s.bearing_error, s.bearing_error, s.n_beams) + s.bearing_bias
        e_r = rng.uniform(-s.range_error, s.range_error, s.n_beams) + s.range_bias
        true_r, _ = cast_scan(w, q, s.beam_angles + e_beta, s.max_range)
        np.testing.assert_array_equal(scan.valid, np.isfinite(true_r))
        v = scan.valid
        err = scan.ranges[v] - true_r[v]
        np.testing.assert_allclose(err, e_r[v], atol=1e-12)
        assert np.all(np.abs(err) <= s.range_bound + 1e-12)
        assert np.all(np.abs(e_beta) <= s.bearing_bound + 1e-15)
        errs.append(err)
    allerr = np.concatenate(errs)
    # uniform in [bias − 0.5, bias + 0.5]: the sample fills the interval
    assert allerr.min() < 0.1 - 0.49 and allerr.max() > 0.1 + 0.49
    assert abs(allerr.mean() - 0.1) < 0.02


def test_range_bias_alone_shifts_every_valid_range() -> None:
    w = load_paper_map()
    s = LaserSensor(max_range=60.0, range_bias=0.3)
    q = np.array([100.0, 23.0, 0.0])
    scan = s.measure(w, q, np.random.default_rng(1))
    ideal = s.ideal_scan(w, q)
    np.testing.assert_allclose(scan.ranges[ideal.valid], ideal.ranges[ideal.valid] + 0.3)


@pytest.mark.parametrize(
    ("kwargs", "expected"),
    [
        ({"max_range": -1.0}, "max_range: expected a number > 0"),
        ({"max_range": math.nan}, "max_range: expected a finite number"),
        ({"range_error": -0.1}, "range_error: expected a number >= 0"),
        ({"bearing_error": -0.1}, "bearing_error: expected a number >= 0"),
        ({"n_beams": 0}, "n_beams: expected an integer >= 1"),
        ({"n_beams": 2.5}, "n_beams: expected an integer >= 1"),
        ({"fov": 7.0}, r"fov: expected a number in \(0, 2π\]"),
        ({"range_bias": math.inf}, "range_bias: expected a finite number"),
    ],
)
def test_bad_sensor_parameters(kwargs, expected) -> None:
    with pytest.raises(ValidationError, match=expected):
        LaserSensor(**kwargs)


def test_bad_pose_and_rng() -> None:
    w = load_paper_map()
    s = paper_sensor()
    with pytest.raises(ValidationError, match="pose: expected finite values"):
        s.ideal_scan(w, [10.0, math.nan, 0.0])
    with pytest.raises(ShapeError, match=r"pose: expected shape \(3,\)"):
        s.measure(w, [10.0, 10.0], np.random.default_rng(0))
    with pytest.raises(ValidationError, match="rng: expected a numpy Generator"):
        s.measure(w, [50.0, 23.0, 0.0], 42)
