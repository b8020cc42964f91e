"""Bad input raises the toolkit's errors, with messages naming the argument, expected and found."""

from __future__ import annotations

import math

import numpy as np
import pytest

from setfusion import (
    AngleInterval,
    Ellipsoid,
    Interval,
    SetFusionError,
    ShapeError,
    Strip,
    ValidationError,
)
from setfusion.validation import (
    check_finite_scalar,
    check_positive,
    check_same_dim,
    check_shape,
    check_spd,
)


# ------------------------------------------------------------------------- ellipsoid shape
def test_non_symmetric_shape() -> None:
    with pytest.raises(ValidationError,
                       match=r"shape: expected a symmetric matrix.*found asymmetry"):
        Ellipsoid([0.0, 0.0], [[1.0, 0.5], [0.0, 1.0]])


def test_indefinite_shape() -> None:
    with pytest.raises(ValidationError,
                       match=r"shape: expected a positive-definite matrix.*found eigenvalues"):
        Ellipsoid([0.0, 0.0], [[1.0, 2.0], [2.0, 1.0]])
    with pytest.raises(ValidationError, match=r"shape: expected a positive-definite"):
        Ellipsoid([0.0, 0.0], [[1.0, 0.0], [0.0, 0.0]])  # singular
    with pytest.raises(ValidationError, match=r"shape: expected a positive-definite"):
        Ellipsoid([0.0, 0.0], -np.eye(2))


def test_nan_and_inf_shape_and_center() -> None:
    with pytest.raises(ValidationError, match=r"shape: expected finite values, found NaN"):
        Ellipsoid([0.0, 0.0], [[1.0, math.nan], [math.nan, 1.0]])
    with pytest.raises(ValidationError, match=r"shape: expected finite values, found inf"):
        Ellipsoid([0.0, 0.0], [[math.inf, 0.0], [0.0, 1.0]])
    with pytest.raises(ValidationError, match=r"center: expected finite values, found NaN"):
        Ellipsoid([math.nan, 0.0], np.eye(2))


def test_wrongly_sized_shape() -> None:
    with pytest.raises(ShapeError, match=r"shape: expected shape \(2, 2\), found \(3, 3\)"):
        Ellipsoid([0.0, 0.0], np.eye(3))
    with pytest.raises(ShapeError, match=r"shape: expected shape \(2, 2\), found \(2, 3\)"):
        Ellipsoid([0.0, 0.0], np.ones((2, 3)))
    with pytest.raises(ShapeError, match=r"center: expected shape \(n,\), found \(2, 1\)"):
        Ellipsoid([[0.0], [0.0]], np.eye(2))
    with pytest.raises(ShapeError, match=r"center: expected shape \(n,\) with n >= 1"):
        Ellipsoid(np.zeros(0), np.zeros((0, 0)))
    with pytest.raises(ValidationError, match=r"shape: expected a real numeric array"):
        Ellipsoid([0.0, 0.0], [["a", "b"], ["c", "d"]])


def test_constructor_argument_checks() -> None:
    with pytest.raises(ValidationError, match=r"radius: expected a number > 0, found -1.0"):
        Ellipsoid.ball([0.0, 0.0], -1.0)
    with pytest.raises(ValidationError, match=r"semi_axes: expected two numbers > 0"):
        Ellipsoid.from_axes([0.0, 0.0], [1.0, 0.0])
    with pytest.raises(ValidationError, match=r"factor: expected a number > 0"):
        Ellipsoid.ball([0.0, 0.0], 1.0).scaled(0.0)
    with pytest.raises(ShapeError,
                       match=r"points: expected shape \(2,\) or \(m, 2\), found \(3,\)"):
        Ellipsoid.ball([0.0, 0.0], 1.0).contains([1.0, 2.0, 3.0])
    with pytest.raises(ShapeError, match=r"offset: expected shape \(2,\), found \(3,\)"):
        Ellipsoid.ball([0.0, 0.0], 1.0).translate([1.0, 2.0, 3.0])
    with pytest.raises(ValidationError, match=r"num: expected an integer >= 3, found 2"):
        Ellipsoid.ball([0.0, 0.0], 1.0).boundary_points(2)


# -------------------------------------------------------------------------------- strips
def test_zero_normal() -> None:
    with pytest.raises(ValidationError,
                       match=r"normal: expected a nonzero vector, found \[0.0, 0.0\]"):
        Strip([0.0, 0.0], 0.0, 1.0)
    with pytest.raises(ShapeError, match=r"normal: expected shape \(n,\) with n >= 1"):
        Strip(np.zeros(0), 0.0, 1.0)


def test_lo_not_below_hi() -> None:
    with pytest.raises(ValidationError, match=r"lo, hi: expected lo < hi .*found lo=2.0, hi=1.0"):
        Strip([1.0, 0.0], 2.0, 1.0)
    with pytest.raises(ValidationError, match=r"lo, hi: expected lo < hi .*found lo=1.0, hi=1.0"):
        Strip([1.0, 0.0], 1.0, 1.0)
    with pytest.raises(ValidationError, match=r"halfwidth: expected a number > 0"):
        Strip.centered([1.0, 0.0], 0.0, 0.0)


def test_nan_and_infinite_bounds() -> None:
    with pytest.raises(ValidationError, match=r"lo: expected a finite number, found nan"):
        Strip([1.0, 0.0], math.nan, 1.0)
    with pytest.raises(ValidationError, match=r"hi: expected a finite number, found nan"):
        Strip([1.0, 0.0], 0.0, math.nan)
    with pytest.raises(ValidationError, match=r"lo: expected a number < \+inf, found inf"):
        Strip([1.0, 0.0], math.inf, math.inf)
    with pytest.raises(ValidationError, match=r"hi: expected a number > -inf, found -inf"):
        Strip([1.0, 0.0], -1.0, -math.inf)
    with pytest.raises(ValidationError, match=r"lo, hi: expected at least one finite bound"):
        Strip([1.0, 0.0], -math.inf, math.inf)
    with pytest.raises(ValidationError, match=r"normal: expected finite values, found NaN"):
        Strip([math.nan, 1.0], 0.0, 1.0)
    with pytest.raises(ValidationError, match=r"b: expected a finite number"):
        Strip.from_paper([1.0, 0.0], math.inf)


def test_interval_checks() -> None:
    with pytest.raises(ValidationError, match=r"lo, hi: expected lo <= hi, found lo=2.0, hi=1.0"):
        Interval(2.0, 1.0)
    with pytest.raises(ValidationError, match=r"lo: expected a finite number, found nan"):
        Interval(math.nan, 1.0)
    with pytest.raises(ValidationError, match=r"halfwidth: expected a number >= 0, found -0.1"):
        AngleInterval(0.0, -0.1)
    with pytest.raises(ValidationError, match=r"center: expected a finite number, found inf"):
        AngleInterval(math.inf, 0.1)
    with pytest.raises(ValidationError, match=r"lo, hi: expected lo <= hi"):
        AngleInterval.from_bounds(1.0, 0.0)


# ---------------------------------------------------------------------- validation helpers
def test_validation_helpers() -> None:
    assert check_shape([1.0, 2.0], (None,), "x").shape == (2,)
    with pytest.raises(ShapeError, match=r"x: expected shape \(n, 3\), found \(2, 2\)"):
        check_shape(np.eye(2), (None, 3), "x")
    assert check_shape([math.inf], (1,), "x", allow_inf=True)[0] == math.inf
    with pytest.raises(ValidationError, match=r"x: expected finite values, found NaN"):
        check_shape([math.nan], (1,), "x", allow_inf=True)
    assert check_finite_scalar(np.float32(2.5), "y") == 2.5
    with pytest.raises(ValidationError, match=r"y: expected a real number, found 'z'"):
        check_finite_scalar("z", "y")  # type: ignore[arg-type]
    assert check_positive(0.0, "z", strict=False) == 0.0
    with pytest.raises(ValidationError, match=r"z: expected a number > 0, found 0.0"):
        check_positive(0.0, "z")
    with pytest.raises(ValidationError, match=r"z: expected a number >= 0, found -1.0"):
        check_positive(-1.0, "z", strict=False)
    with pytest.raises(ShapeError, match=r"w: expected dimension 2, found 3"):
        check_same_dim(2, 3, "w")
    # symmetrized copy within the tolerance; the original is untouched
    M = np.array([[2.0, 1.0 + 1e-12], [1.0, 2.0]])
    S = check_spd(M, "M")
    assert S[0, 1] == S[1, 0] and M[0, 1] != M[1, 0]
    with pytest.raises(ShapeError, match=r"M: expected shape \(3, 3\), found \(2, 2\)"):
        check_spd(M, "M", n=3)
    with pytest.raises(ShapeError, match=r"M: expected a square"):
        check_spd(np.ones((2, 3)), "M")
    # very ill-conditioned (ratio 1e-16 < PD_RTOL = 1e-14) is rejected, 1e-12 accepted
    with pytest.raises(ValidationError, match=r"M: expected a positive-definite"):
        check_spd(np.diag([1.0, 1e-16]), "M")
    check_spd(np.diag([1.0, 1e-12]), "M")


def test_errors_are_builtin_subclasses() -> None:
    with pytest.raises(ValueError, match="normal"):
        Strip([0.0, 0.0], 0.0, 1.0)
    with pytest.raises(SetFusionError):
        Ellipsoid([0.0], [[-1.0]])
