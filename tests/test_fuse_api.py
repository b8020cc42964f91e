"""The single entry point ``fuse(ellipsoid, strips, method=...)``."""

from __future__ import annotations

import numpy as np
import pytest

from setfusion import Ellipsoid, FusionStatus, ShapeError, Strip, ValidationError, parallel_cut
from setfusion.fusion.api import METHODS, fuse
from setfusion.fusion.closed_form import sequential_cuts
from setfusion.fusion.reference import random_cases, reference_problems

DISK = Ellipsoid([0.0, 0.0], np.eye(2))


def test_every_method_agrees_with_closed_form_on_one_strip() -> None:
    for case in random_cases(31, 5, [1]):
        ref = parallel_cut(case.ellipsoid, case.strips[0])
        for method in METHODS:
            r = fuse(case.ellipsoid, case.strips[0], method=method)
            assert r.status is ref.status, method
            if ref.status is FusionStatus.REDUCED:
                rel = 1e-10 if method in ("closed_form", "sequential", "deller") else 1e-6
                assert r.volume == pytest.approx(ref.volume, rel=rel), method


def test_single_strip_and_sequence_give_the_same_result() -> None:
    s = Strip([0.3, 1.0], -0.4, 0.7)
    for method in METHODS:
        a = fuse(DISK, s, method=method)
        b = fuse(DISK, [s], method=method)
        assert a.status is b.status
        assert np.allclose(a.ellipsoid.shape, b.ellipsoid.shape, atol=1e-9)


def test_no_strips_is_unchanged_for_every_method() -> None:
    for method in METHODS:
        r = fuse(DISK, [], method=method)
        assert r.status is FusionStatus.UNCHANGED and r.ellipsoid is DISK


def test_closed_form_with_several_strips_is_sequential_cuts() -> None:
    for case in random_cases(32, 3, [3]):
        a = fuse(case.ellipsoid, case.strips, method="closed_form")
        b = sequential_cuts(case.ellipsoid, case.strips)
        assert a.status is b.status
        assert np.allclose(a.ellipsoid.shape, b.ellipsoid.shape, rtol=0, atol=0)


def test_sequential_deller_equals_sequential_parallel_cuts() -> None:
    # the corrected, clipped Deller form equals the parallel cut strip by strip
    # (docs/theory.md, "The corrected appendix")
    for case in random_cases(33, 5, [2, 4]):
        a = fuse(case.ellipsoid, case.strips, method="deller")
        b = fuse(case.ellipsoid, case.strips, method="sequential")
        assert a.status is b.status
        assert a.method == "deller"
        assert a.volume == pytest.approx(b.volume, rel=1e-9)
        assert np.allclose(a.ellipsoid.center, b.ellipsoid.center, atol=1e-8)
        assert a.constraint_status == b.constraint_status


def test_sequential_deller_empty_and_tangent() -> None:
    r = fuse(DISK, [Strip([1.0, 0.0], -0.5, 0.5), Strip([1.0, 0.0], 1.5, 2.0)], method="deller")
    assert r.status is FusionStatus.EMPTY and "strip 1" in r.message
    r = fuse(DISK, [Strip([0.0, 1.0], 1.0, np.inf), Strip([1.0, 0.0], -0.5, 0.5)],
             method="deller")
    assert r.status is FusionStatus.TANGENT and np.allclose(r.point, [0.0, 1.0])
    r = fuse(DISK, [Strip([0.0, 1.0], 1.0, np.inf), Strip([1.0, 0.0], 0.5, 0.9)],
             method="deller")
    assert r.status is FusionStatus.EMPTY


def test_reference_problems_through_fuse() -> None:
    for p in reference_problems():
        for method in ("sdp", "exact"):
            r = fuse(p.ellipsoid, p.strips, method=method)
            assert r.status is p.expected_status, (p.name, method)
        if p.n_strips == 1:
            r = fuse(p.ellipsoid, p.strips, method="closed_form")
            assert r.status is p.expected_status, p.name
            if p.expected_area is not None:
                assert r.volume == pytest.approx(p.expected_area, rel=2e-8)


def test_certificates_present_for_joint_methods() -> None:
    case = random_cases(34, 1, [3])[0]
    for method in ("sdp", "exact"):
        r = fuse(case.ellipsoid, case.strips, method=method)
        assert r.certificate is not None
        assert r.certificate.volume_lower <= r.certificate.volume_upper
        assert r.solve_time > 0.0


def test_options_are_passed_through() -> None:
    case = random_cases(35, 1, [2])[0]
    loose = fuse(case.ellipsoid, case.strips, method="exact", tol=1e-3)
    assert loose.certificate.max_violation <= 1e-3
    with pytest.raises(ValidationError, match="backend"):
        fuse(case.ellipsoid, case.strips, method="sdp", backend="nope")


def test_bad_method_is_a_clear_error() -> None:
    with pytest.raises(ValidationError) as info:
        fuse(DISK, Strip([1.0, 0.0], -0.5, 0.5), method="kalman")
    msg = str(info.value)
    assert "method" in msg and "'kalman'" in msg and "'closed_form'" in msg and "'exact'" in msg
    with pytest.raises(ValidationError, match="method"):
        fuse(DISK, Strip([1.0, 0.0], -0.5, 0.5), method=3)  # type: ignore[arg-type]


def test_exact_needs_two_dimensions() -> None:
    E3 = Ellipsoid(np.zeros(3), np.eye(3))
    with pytest.raises(ValidationError, match="method.*dimension 3"):
        fuse(E3, Strip([1.0, 0.0, 0.0], -0.5, 0.5), method="exact")
    assert fuse(E3, Strip([1.0, 0.0, 0.0], -0.5, 0.5), method="sdp").status is (
        FusionStatus.REDUCED)


def test_bad_arguments_name_themselves() -> None:
    with pytest.raises(ShapeError, match=r"strips\[1\].*dimension 2.*found 3"):
        fuse(DISK, [Strip([1.0, 0.0], -0.5, 0.5), Strip([1.0, 0.0, 0.0], -0.5, 0.5)])
    with pytest.raises(ValidationError, match=r"strips\[0\].*Strip"):
        fuse(DISK, [(1.0, 0.0)])  # type: ignore[list-item]
    with pytest.raises(ValidationError, match="ellipsoid.*Ellipsoid"):
        fuse(np.eye(2), Strip([1.0, 0.0], -0.5, 0.5))  # type: ignore[arg-type]
    with pytest.raises(ValidationError, match="strips"):
        fuse(DISK, 5)  # type: ignore[arg-type]


_RESULT_FIELDS = ("status", "ellipsoid", "method", "solve_time", "certificate", "point",
                  "constraint_status", "message", "radius", "rounding_pad")


def test_results_and_ellipsoids_are_immutable_copyable_and_compare_by_value():
    import copy
    import pickle

    from setfusion.fusion.result import FusionResult, FusionStatus
    from setfusion.sets import Ellipsoid, Strip

    E = Ellipsoid([1.0, 2.0], [[4.0, 1.0], [1.0, 3.0]])
    r = parallel_cut(E, Strip([1.0, 0.5], 0.0, 2.5))
    assert r.status is FusionStatus.REDUCED
    F = r.ellipsoid
    # no field can be reassigned and no attribute added, on either object
    for obj, names in ((r, _RESULT_FIELDS + ("extra",)),
                       (F, ("center", "shape", "extra"))):
        for name in names:
            with pytest.raises(AttributeError):
                setattr(obj, name, None)
    assert not F.center.flags.writeable and not F.shape.flags.writeable
    assert not F.information.flags.writeable and not F.cholesky().flags.writeable
    # the dataclass interface it replaces: replace(), value equality, repr, no hash
    s = r.replace(message="changed")
    assert s.message == "changed" and s.ellipsoid is F and s != r
    assert s.replace(message=r.message) == r
    with pytest.raises(TypeError, match="found \\['nope'\\]"):
        r.replace(nope=1)
    assert repr(r).startswith("FusionResult(status=<FusionStatus.REDUCED")
    with pytest.raises(TypeError):
        hash(r)
    t = FusionResult(FusionStatus.TANGENT, None, "closed_form", point=np.array([1.0, 2.0]))
    assert t == t.replace() and t != t.replace(point=np.array([1.0, 2.5]))
    assert t != t.replace(point=None)
    # pickle and deepcopy keep every float bit for bit (the factor too)
    planar = Ellipsoid.from_factor([1.0, -2.0], [[4.0, 0.5], [0.5, 1.0]],
                                   [[2.0, 0.0], [0.25, 0.9375 ** 0.5]])
    for obj in (r, t):
        for back in (pickle.loads(pickle.dumps(obj)), copy.deepcopy(obj)):
            assert type(back) is FusionResult and back.status is obj.status
            assert back.message == obj.message and back.solve_time == obj.solve_time
            if obj.point is not None:
                np.testing.assert_array_equal(back.point, obj.point)
    for G in (F, planar, E):
        back = pickle.loads(pickle.dumps(G))
        assert type(back) is Ellipsoid
        assert back.center.tolist() == G.center.tolist()
        assert back.shape.tolist() == G.shape.tolist()
        assert back.cholesky().tolist() == G.cholesky().tolist()
        assert not back.center.flags.writeable and not back.shape.flags.writeable
