"""Input validation, in one place.

Every public constructor and function validates through these helpers, so every error message
has the same shape: the argument's name, what was expected and what was found.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from ._typing import ArrayLike, FloatArray
from .errors import ShapeError, ValidationError
from .tolerances import PD_RTOL, SYMMETRY_RTOL


def _fmt_shape(shape: Sequence[int | None]) -> str:
    return "(" + ", ".join("n" if s is None else str(s) for s in shape) + (
        ",)" if len(shape) == 1 else ")"
    )


def as_float_array(value: ArrayLike, name: str) -> FloatArray:
    """Convert ``value`` to a float64 array, naming ``name`` on failure.

    Real integer and float arrays are accepted; complex, boolean, string, date and other
    non-numeric input is refused (never cast: numpy would drop an imaginary part silently).
    Object arrays are accepted only if every element converts to a real float.
    """
    raw = value if isinstance(value, np.ndarray) else None
    if raw is None:
        try:
            raw = np.asarray(value)
        except (TypeError, ValueError) as exc:
            raise ValidationError(
                f"{name}: expected a real numeric array, found {value!r}") from exc
    if raw.dtype.kind not in "fiuO":
        raise ValidationError(
            f"{name}: expected a real numeric array, found dtype {raw.dtype} in {value!r}")
    try:
        arr = np.asarray(raw, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise ValidationError(f"{name}: expected a real numeric array, found {value!r}") from exc
    return arr


def check_shape(
    value: ArrayLike, shape: Sequence[int | None], name: str, *, allow_inf: bool = False
) -> FloatArray:
    """Return ``value`` as a float array of the given shape, finite unless ``allow_inf``.

    Parameters
    ----------
    value : array_like
        The argument.
    shape : sequence of int or None
        Expected shape; ``None`` matches any length.
    name : str
        Argument name used in messages.
    allow_inf : bool
        Accept ±inf (never NaN).

    Raises
    ------
    ShapeError
        "``name``: expected (n, n), found (2, 3)".
    ValidationError
        On NaN or (unless ``allow_inf``) infinite entries.
    """
    arr = as_float_array(value, name)
    ok = arr.ndim == len(shape) and all(
        s is None or s == d for s, d in zip(shape, arr.shape, strict=False)
    )
    if not ok:
        raise ShapeError(f"{name}: expected shape {_fmt_shape(shape)}, found {arr.shape}")
    if np.isnan(arr).any():
        raise ValidationError(f"{name}: expected finite values, found NaN in {arr.tolist()}")
    if not allow_inf and np.isinf(arr).any():
        raise ValidationError(f"{name}: expected finite values, found inf in {arr.tolist()}")
    return arr


def check_finite_scalar(value: float, name: str, *, allow_inf: bool = False) -> float:
    """Return ``value`` as a float; reject NaN (and inf unless ``allow_inf``).

    Complex, boolean and string values are refused (``True`` is not the number 1 here).
    """
    if isinstance(value, (bool, np.bool_, complex, np.complexfloating, str, bytes)):
        raise ValidationError(f"{name}: expected a real number, found {value!r}")
    try:
        x = float(value)
    except (TypeError, ValueError) as exc:
        raise ValidationError(f"{name}: expected a real number, found {value!r}") from exc
    if math.isnan(x) or (not allow_inf and math.isinf(x)):
        raise ValidationError(f"{name}: expected a finite number, found {x}")
    return x


def check_positive(value: float, name: str, *, strict: bool = True) -> float:
    """Return ``value`` if it is finite and ``> 0`` (``≥ 0`` when not ``strict``)."""
    x = check_finite_scalar(value, name)
    if (strict and x <= 0.0) or (not strict and x < 0.0):
        relation = "> 0" if strict else ">= 0"
        raise ValidationError(f"{name}: expected a number {relation}, found {x}")
    return x


def check_spd(
    value: ArrayLike,
    name: str,
    *,
    n: int | None = None,
    symmetry_rtol: float = SYMMETRY_RTOL,
    pd_rtol: float = PD_RTOL,
) -> FloatArray:
    """Validate a symmetric positive-definite matrix and return its symmetrized copy.

    Parameters
    ----------
    value : array_like
        Candidate matrix, shape (n, n).
    name : str
        Argument name used in messages.
    n : int, optional
        Required dimension.
    symmetry_rtol : float
        Accepted relative asymmetry, see :data:`setfusion.tolerances.SYMMETRY_RTOL`.
    pd_rtol : float
        Smallest accepted eigenvalue ratio, see :data:`setfusion.tolerances.PD_RTOL`.

    Raises
    ------
    ShapeError
        Not square (or not n x n).
    ValidationError
        NaN/inf, not symmetric, or not positive definite (the message gives the eigenvalues).
    """
    arr = check_shape(value, (n, n), name)
    if arr.shape[0] != arr.shape[1]:
        raise ShapeError(f"{name}: expected a square (n, n) matrix, found {arr.shape}")
    if arr.shape[0] == 0:
        raise ShapeError(f"{name}: expected (n, n) with n >= 1, found {arr.shape}")
    scale = max(1.0, float(np.max(np.abs(arr))))
    asym = float(np.max(np.abs(arr - arr.T))) / scale
    if asym > symmetry_rtol:
        raise ValidationError(
            f"{name}: expected a symmetric matrix (relative asymmetry <= {symmetry_rtol:g}), "
            f"found asymmetry {asym:.3g}"
        )
    sym = 0.5 * (arr + arr.T)
    eig = np.linalg.eigvalsh(sym)
    if eig[0] <= pd_rtol * max(eig[-1], 0.0) or eig[-1] <= 0.0:
        raise ValidationError(
            f"{name}: expected a positive-definite matrix (eigenvalue ratio > {pd_rtol:g}), "
            f"found eigenvalues {np.array2string(eig, precision=4)}"
        )
    return sym


def check_same_dim(n_expected: int, n_found: int, name: str) -> None:
    """Raise a :class:`ShapeError` unless the dimensions match."""
    if n_expected != n_found:
        raise ShapeError(f"{name}: expected dimension {n_expected}, found {n_found}")


def check_instance(value: object, cls: type, name: str, *, article: bool = True) -> None:
    """Raise a :class:`ValidationError` unless ``value`` is a ``cls``.

    The message reads ``"{name}: expected a {cls}, found {type}"`` (``article=False`` drops the
    "a", for plural-sounding names such as ``OdometryErrorBounds``).
    """
    if not isinstance(value, cls):
        what = f"a {cls.__name__}" if article else cls.__name__
        raise ValidationError(f"{name}: expected {what}, found {type(value).__name__}")
