"""Set types of bounded-error estimation: ellipsoids, strips, intervals and angle intervals.

Conventions (used everywhere in the toolkit)
--------------------------------------------
* Scalar measures of a set are properties: ``volume``, ``area``, ``width``, ``halfwidth`` of an
  interval; what needs an argument is a method (``Ellipsoid.halfwidth(direction)``,
  ``support(direction)``).
* An ellipsoid is ``E(c, P) = {x : (x - c)ᵀ P⁻¹ (x - c) ≤ 1}`` with ``P`` symmetric positive
  definite, the *shape* matrix. The paper's matrix Ẽ in relation (4) is ``P⁻¹`` (with κ = 1);
  it is an information-like matrix, not a covariance.
* A strip (slab) is ``{x : lo ≤ aᵀx ≤ hi}``; ``lo = -inf`` or ``hi = +inf`` gives a half-space.
  The paper's ``|Aᵀx − b| ≤ 1`` (relation (2)) is the same set with ``a = A``, ``lo = b − 1``,
  ``hi = b + 1``; see :meth:`Strip.from_paper`.
* An interval is ``[lo, hi]`` on the real line; an angle interval ``[θ − w, θ + w]`` lives on
  the circle (relations (3), (5)).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from operator import attrgetter

import numpy as np
from numba import njit

from ._typing import ArrayLike, BoolArray, FloatArray, Matrix, Vector
from .errors import ShapeError, ValidationError
from .tolerances import ANGLE_TOL, CONTAINS_TOL, SYMMETRY_RTOL
from .validation import (
    check_finite_scalar,
    check_same_dim,
    check_shape,
    check_spd,
)

TWO_PI = 2.0 * math.pi

def wrap_angle(theta: ArrayLike) -> FloatArray:
    """Wrap angles to ``[-π, π)``."""
    t = np.asarray(theta, dtype=np.float64)
    return np.mod(t + math.pi, TWO_PI) - math.pi


def _norm(a: FloatArray) -> float:
    """Euclidean norm without overflow or underflow of the squares (scaled by ``max|aᵢ|``)."""
    m = float(np.max(np.abs(a)))
    return 0.0 if m == 0.0 else m * float(np.linalg.norm(a / m))


def _unit_ball_volume(n: int) -> float:
    return math.pi ** (n / 2.0) / math.gamma(n / 2.0 + 1.0)


def _as_points(points: ArrayLike, n: int, name: str = "points") -> tuple[FloatArray, bool]:
    """Return points as an (m, n) array and whether the input was a single point."""
    arr = np.asarray(points, dtype=np.float64)
    if arr.ndim == 1:
        if arr.shape[0] != n:
            raise ShapeError(f"{name}: expected shape ({n},) or (m, {n}), found {arr.shape}")
        return arr[None, :], True
    if arr.ndim != 2 or arr.shape[1] != n:
        raise ShapeError(f"{name}: expected shape ({n},) or (m, {n}), found {arr.shape}")
    return arr, False


class Ellipsoid:
    """The ellipsoid ``E(c, P) = {x : (x − c)ᵀ P⁻¹ (x − c) ≤ 1}``.

    Parameters
    ----------
    center : array_like, shape (n,)
        Centre ``c`` (the consensus x̂ of the paper).
    shape : array_like, shape (n, n)
        Symmetric positive-definite shape matrix ``P`` (the paper's Ẽ⁻¹ with κ = 1).

    Notes
    -----
    Validation (finite, matching sizes, symmetric within
    :data:`~setfusion.tolerances.SYMMETRY_RTOL`, positive definite within
    :data:`~setfusion.tolerances.PD_RTOL`) happens here, once; the shape is stored symmetrized.
    Immutable: :attr:`center` and :attr:`shape` are read-only attributes over read-only
    arrays, and no other attribute can be set (slots).
    Paper: relation (4), ω̃ : (x − x̃)ᵀ Ẽ (x − x̃) ≤ κ.
    """

    __slots__ = ("_center", "_shape", "_factor", "_information", "__weakref__")
    _center: Vector
    _shape: Matrix
    _factor: Matrix  # the Cholesky factor
    _information: Matrix  # P⁻¹, computed on first use

    def __init__(self, center: ArrayLike, shape: ArrayLike) -> None:
        c = check_shape(center, (None,), "center")
        if c.shape[0] == 0:
            raise ShapeError("center: expected shape (n,) with n >= 1, found (0,)")
        P = check_spd(shape, "shape", n=c.shape[0])
        c = c.copy()
        L: Matrix = np.linalg.cholesky(P).astype(np.float64, copy=False)
        for arr in (c, P, L):
            arr.setflags(write=False)
        self._center = c
        self._shape = P
        self._factor = L

    center = property(attrgetter("_center"), doc="Centre ``c``, shape (n,), read-only.")
    shape = property(attrgetter("_shape"), doc="Shape matrix ``P``, shape (n, n), read-only.")

    # ----------------------------------------------------------------- constructors
    @classmethod
    def from_trusted(cls, center: FloatArray, shape: FloatArray, chol: FloatArray) -> Ellipsoid:
        """Build from arrays already known valid, skipping every check of the constructor.

        For the toolkit's own kernels only (the fusion modules), whose outputs are valid by
        construction: ``center`` (n,) and ``shape`` (n, n) read-only float64 arrays, ``shape``
        exactly symmetric and positive definite (within :data:`~setfusion.tolerances.PD_RTOL`)
        and ``chol`` its lower-triangular Cholesky factor, read-only. Nothing is checked or
        copied (the eigen-decomposition of :func:`~setfusion.validation.check_spd` is what it
        saves): arguments that break these conditions give a wrong ellipsoid, not an error.
        User code builds ellipsoids with the constructor or :meth:`from_factor`.
        """
        E = object.__new__(cls)
        E._center = center
        E._shape = shape
        E._factor = chol
        return E

    @classmethod
    def from_factor(cls, center: ArrayLike, shape: ArrayLike, chol: ArrayLike) -> Ellipsoid:
        """Rebuild an ellipsoid exactly from its centre, shape and Cholesky factor.

        The inverse of reading ``center``, ``shape`` and :meth:`cholesky` (a checkpoint): the
        three arrays are stored bit for bit, so every later computation with the ellipsoid
        (containment, volume, fusion) repeats the original's exactly, whichever way its factor
        was first computed.

        Raises
        ------
        ValidationError
            ``shape`` fails the constructor's checks, or ``chol`` is not lower triangular with
            a positive diagonal, or ``chol cholᵀ`` differs from ``shape`` by more than
            :data:`~setfusion.tolerances.SYMMETRY_RTOL` relative to ``max |shape|``.
        """
        E = cls(center, shape)
        L = check_shape(chol, (E.n, E.n), "chol").copy()
        if np.any(np.triu(L, 1) != 0.0) or not np.all(np.diag(L) > 0.0):
            raise ValidationError("chol: expected a lower-triangular factor with a positive "
                                  f"diagonal, found {L.tolist()}")
        scale = max(1.0, float(np.max(np.abs(E.shape))))
        gap = float(np.max(np.abs(L @ L.T - E.shape))) / scale  # ‖L Lᵀ − P‖_max / max|P|
        if gap > SYMMETRY_RTOL:
            raise ValidationError(f"chol: expected the Cholesky factor of shape (relative gap "
                                  f"<= {SYMMETRY_RTOL:g}), found a gap of {gap:.3g}")
        L.setflags(write=False)
        E._factor = L
        return E

    def cholesky(self) -> Matrix:
        """The lower-triangular factor ``L`` of the shape, ``P = L Lᵀ`` (read-only)."""
        return self._factor

    def __reduce__(self) -> tuple[object, tuple[object, ...]]:
        # a copy holds the same floats, bit for bit (from_factor checks and stores them)
        return (Ellipsoid.from_factor, (self.center, self.shape, self.cholesky()))

    @classmethod
    def ball(cls, center: ArrayLike, radius: float) -> Ellipsoid:
        """The Euclidean ball of the given radius."""
        c = check_shape(center, (None,), "center")
        r = check_finite_scalar(radius, "radius")
        if r <= 0:
            raise ValidationError(f"radius: expected a number > 0, found {r}")
        return cls(c, (r * r) * np.eye(c.shape[0]))

    @classmethod
    def from_axes(cls, center: ArrayLike, semi_axes: ArrayLike, angle: float = 0.0) -> Ellipsoid:
        """A planar ellipse from its semi-axes ``(a, b)`` and the angle of the first axis."""
        ax = check_shape(semi_axes, (2,), "semi_axes")
        if (ax <= 0).any():
            raise ValidationError(f"semi_axes: expected two numbers > 0, found {ax.tolist()}")
        t = check_finite_scalar(angle, "angle")
        R = np.array([[math.cos(t), -math.sin(t)], [math.sin(t), math.cos(t)]])
        return cls(center, R @ np.diag(ax**2) @ R.T)

    # ----------------------------------------------------------------- basic facts
    @property
    def n(self) -> int:
        """Dimension of the space."""
        return int(self.center.shape[0])

    @property
    def information(self) -> Matrix:
        """``P⁻¹`` (the paper's Ẽ), computed on first use (read-only)."""
        try:
            return self._information
        except AttributeError:  # the first use: compute and keep it
            Linv = np.linalg.inv(self.cholesky())
            info = Linv.T @ Linv
            info.setflags(write=False)
            self._information = info
            return info

    @property
    def volume(self) -> float:
        """Volume ``V_n · √det P`` (area when n = 2)."""
        return _unit_ball_volume(self.n) * float(np.prod(np.diag(self.cholesky())))

    @property
    def area(self) -> float:
        """Area of a planar ellipse (π √det P)."""
        if self.n != 2:
            raise ShapeError(f"area: expected a 2-D ellipsoid, found dimension {self.n}")
        return self.volume

    def semi_axes(self) -> tuple[FloatArray, FloatArray]:
        """Semi-axis lengths (ascending) and the matching unit axes (columns)."""
        w, V = np.linalg.eigh(self.shape)
        return np.sqrt(np.maximum(w, 0.0)), V

    def halfwidth(self, direction: ArrayLike) -> float | FloatArray:
        """Half-width ``√(aᵀPa)`` along direction(s) ``a`` (not normalized)."""
        d, single = _as_points(direction, self.n, "direction")
        hw = np.sqrt(np.einsum("ij,jk,ik->i", d, self.shape, d))
        return float(hw[0]) if single else hw

    # ----------------------------------------------------------------- queries
    def quad_form(self, points: ArrayLike) -> float | FloatArray:
        """``(x − c)ᵀ P⁻¹ (x − c)`` for one point (n,) or many (m, n)."""
        X, single = _as_points(points, self.n)
        Z = np.linalg.solve(self.cholesky(), (X - self.center).T)  # L⁻¹ (x − c)
        q = np.einsum("ij,ij->j", Z, Z)
        return float(q[0]) if single else q

    def contains(self, points: ArrayLike, tol: float = CONTAINS_TOL) -> bool | BoolArray:
        """Membership ``(x − c)ᵀP⁻¹(x − c) ≤ 1 + tol`` (vectorized)."""
        q = self.quad_form(points)
        return bool(q <= 1.0 + tol) if np.ndim(q) == 0 else np.asarray(q) <= 1.0 + tol

    def support(self, direction: ArrayLike) -> float | FloatArray:
        """Support function ``h(d) = dᵀc + √(dᵀPd)`` for one (n,) or many (m, n) directions."""
        d, single = _as_points(direction, self.n, "direction")
        h = d @ self.center + np.sqrt(np.einsum("ij,jk,ik->i", d, self.shape, d))
        return float(h[0]) if single else h

    def boundary_points(self, num: int = 64) -> FloatArray:
        """``num`` points on the boundary of a planar ellipse, shape (num, 2)."""
        if self.n != 2:
            raise ShapeError(f"boundary_points: expected a 2-D ellipsoid, found dimension {self.n}")
        if int(num) < 3:
            raise ValidationError(f"num: expected an integer >= 3, found {num}")
        t = np.linspace(0.0, TWO_PI, int(num), endpoint=False)
        U = np.stack([np.cos(t), np.sin(t)])
        return (self.center[:, None] + self.cholesky() @ U).T

    def sample(self, rng: np.random.Generator, num: int, *, boundary: bool = False) -> FloatArray:
        """Uniform samples inside (or on the boundary of) the ellipsoid, shape (num, n)."""
        g = rng.standard_normal((int(num), self.n))
        g /= np.linalg.norm(g, axis=1, keepdims=True)
        if not boundary:
            g *= rng.random((int(num), 1)) ** (1.0 / self.n)
        return self.center + g @ self.cholesky().T

    # ----------------------------------------------------------------- maps
    def affine_map(self, A: ArrayLike, b: ArrayLike | None = None) -> Ellipsoid:
        """Image ``{Ax + b : x ∈ E}`` = ``E(Ac + b, A P Aᵀ)``; ``A`` (m, n) with full row rank."""
        M = check_shape(A, (None, self.n), "A")
        off = np.zeros(M.shape[0]) if b is None else check_shape(b, (M.shape[0],), "b")
        return Ellipsoid(M @ self.center + off, M @ self.shape @ M.T)

    def translate(self, offset: ArrayLike) -> Ellipsoid:
        """The ellipsoid moved by ``offset``."""
        d = check_shape(offset, (self.n,), "offset")
        return Ellipsoid(self.center + d, self.shape)

    def scaled(self, factor: float) -> Ellipsoid:
        """Same centre, every semi-axis multiplied by ``factor`` (> 0)."""
        f = check_finite_scalar(factor, "factor")
        if f <= 0:
            raise ValidationError(f"factor: expected a number > 0, found {f}")
        return Ellipsoid(self.center, (f * f) * self.shape)

    def __repr__(self) -> str:
        return f"Ellipsoid(center={self.center.tolist()}, shape={self.shape.tolist()})"


@dataclass(frozen=True, eq=False)
class Strip:
    """The strip (slab) ``{x : lo ≤ aᵀx ≤ hi}``; a half-space when ``lo`` or ``hi`` is infinite.

    Parameters
    ----------
    normal : array_like, shape (n,)
        Normal ``a`` (any nonzero length; it is not normalized).
    lo, hi : float
        Bounds on ``aᵀx``, ``lo < hi``; ``lo = -inf`` or ``hi = +inf`` (not both).

    Notes
    -----
    Paper: relation (2), ``C′ᵢ : |Aᵀx − b| ≤ 1`` (see :meth:`from_paper`). A strip of zero width
    is rejected: a bounded-error constraint always has a positive error bound.
    """

    normal: Vector
    lo: float
    hi: float

    def __init__(self, normal: ArrayLike, lo: float, hi: float) -> None:
        a = check_shape(normal, (None,), "normal")
        if a.shape[0] == 0:
            raise ShapeError("normal: expected shape (n,) with n >= 1, found (0,)")
        if not np.any(a != 0.0):
            raise ValidationError(f"normal: expected a nonzero vector, found {a.tolist()}")
        lo_f = check_finite_scalar(lo, "lo", allow_inf=True)
        hi_f = check_finite_scalar(hi, "hi", allow_inf=True)
        if lo_f == math.inf:
            raise ValidationError("lo: expected a number < +inf, found inf")
        if hi_f == -math.inf:
            raise ValidationError("hi: expected a number > -inf, found -inf")
        if math.isinf(lo_f) and math.isinf(hi_f):
            raise ValidationError("lo, hi: expected at least one finite bound, found both infinite")
        if not lo_f < hi_f:
            raise ValidationError(
                f"lo, hi: expected lo < hi (a strip of positive width), found lo={lo_f}, hi={hi_f}"
            )
        a = a.copy()
        a.setflags(write=False)
        object.__setattr__(self, "normal", a)
        object.__setattr__(self, "lo", lo_f)
        object.__setattr__(self, "hi", hi_f)

    @classmethod
    def from_trusted(cls, normal: FloatArray, lo: float, hi: float) -> Strip:
        """Build from values already known valid, skipping every check of the constructor.

        For the toolkit's own kernels only (the estimators' constraint builders), whose
        outputs satisfy the constructor's checks by construction: ``normal`` a read-only,
        nonzero, finite float64 array, ``lo < hi`` floats, not both infinite (the caller tests
        what its kernel does not guarantee). Nothing is checked or copied: arguments that
        break these conditions give a wrong strip, not an error. User code builds strips with
        the constructor.
        """
        s = object.__new__(cls)
        object.__setattr__(s, "normal", normal)
        object.__setattr__(s, "lo", lo)
        object.__setattr__(s, "hi", hi)
        return s

    @classmethod
    def from_paper(cls, A: ArrayLike, b: float) -> Strip:
        """The paper's strip ``|Aᵀx − b| ≤ 1`` (relation (2))."""
        bb = check_finite_scalar(b, "b")
        return cls(A, bb - 1.0, bb + 1.0)

    @classmethod
    def centered(cls, normal: ArrayLike, offset: float, halfwidth: float) -> Strip:
        """``{x : |aᵀx − offset| ≤ halfwidth}`` with ``halfwidth > 0``."""
        o = check_finite_scalar(offset, "offset")
        w = check_finite_scalar(halfwidth, "halfwidth")
        if w <= 0:
            raise ValidationError(f"halfwidth: expected a number > 0, found {w}")
        return cls(normal, o - w, o + w)

    @classmethod
    def half_space(cls, normal: ArrayLike, hi: float) -> Strip:
        """The half-space ``{x : aᵀx ≤ hi}``."""
        return cls(normal, -math.inf, hi)

    @property
    def n(self) -> int:
        """Dimension of the space."""
        return int(self.normal.shape[0])

    @property
    def is_half_space(self) -> bool:
        """Whether one side is unbounded."""
        return math.isinf(self.lo) or math.isinf(self.hi)

    @property
    def width(self) -> float:
        """Euclidean width ``(hi − lo)/‖a‖`` (inf for a half-space)."""
        return (self.hi - self.lo) / _norm(self.normal)

    def normalized(self) -> Strip:
        """The same set with a unit normal."""
        s = _norm(self.normal)
        return Strip(self.normal / s, self.lo / s, self.hi / s)

    def values(self, points: ArrayLike) -> float | FloatArray:
        """``aᵀx`` for one or many points."""
        X, single = _as_points(points, self.n)
        v = X @ self.normal
        return float(v[0]) if single else v

    def contains(self, points: ArrayLike, tol: float = CONTAINS_TOL) -> bool | BoolArray:
        """Membership ``lo − tol·s ≤ aᵀx ≤ hi + tol·s`` with ``s = ‖a‖`` (vectorized)."""
        v = self.values(points)
        s = tol * _norm(self.normal)
        inside = (np.asarray(v) >= self.lo - s) & (np.asarray(v) <= self.hi + s)
        return bool(inside) if np.ndim(inside) == 0 else inside

    def __repr__(self) -> str:
        return f"Strip(normal={self.normal.tolist()}, lo={self.lo}, hi={self.hi})"


@dataclass(frozen=True)
class Interval:
    """A closed interval ``[lo, hi]`` of the real line, ``lo ≤ hi``, both finite."""

    lo: float
    hi: float

    def __post_init__(self) -> None:
        lo = check_finite_scalar(self.lo, "lo")
        hi = check_finite_scalar(self.hi, "hi")
        if lo > hi:
            raise ValidationError(f"lo, hi: expected lo <= hi, found lo={lo}, hi={hi}")
        object.__setattr__(self, "lo", lo)
        object.__setattr__(self, "hi", hi)

    @classmethod
    def centered(cls, center: float, halfwidth: float) -> Interval:
        """``[center − halfwidth, center + halfwidth]``, ``halfwidth ≥ 0``."""
        w = check_finite_scalar(halfwidth, "halfwidth")
        if w < 0:
            raise ValidationError(f"halfwidth: expected a number >= 0, found {w}")
        c = check_finite_scalar(center, "center")
        return cls(c - w, c + w)

    @property
    def center(self) -> float:
        """Midpoint."""
        return 0.5 * (self.lo + self.hi)

    @property
    def halfwidth(self) -> float:
        """Half the length."""
        return 0.5 * (self.hi - self.lo)

    @property
    def width(self) -> float:
        """Length ``hi − lo``."""
        return self.hi - self.lo

    def contains(self, x: ArrayLike, tol: float = CONTAINS_TOL) -> bool | BoolArray:
        """Membership (vectorized)."""
        v = np.asarray(x, dtype=np.float64)
        inside = (v >= self.lo - tol) & (v <= self.hi + tol)
        return bool(inside) if inside.ndim == 0 else inside

    def intersect(self, other: Interval) -> Interval | None:
        """The intersection, or ``None`` when empty."""
        lo, hi = max(self.lo, other.lo), min(self.hi, other.hi)
        return Interval(lo, hi) if lo <= hi else None


@njit(cache=True)
def arc_offset(center: float, c0: float) -> float:
    """``center − c₀`` brought to ``[−π, π]``: an arc's centre relative to the reference ``c₀``."""
    d = center - c0
    return d - TWO_PI * round(d / TWO_PI)  # the representative nearest 0 (mod 2π)


@njit(cache=True)
def intersect_arc(lo: float, hi: float, rel: float, half: float,
                  tol: float) -> tuple[float, float, bool]:
    """Relation (7) on arcs relative to ``c₀``: ``c₀ + [lo, hi]`` ∩ ``c₀ + rel ± half``.

    The one arc intersection of the toolkit (:meth:`AngleInterval.intersect`, the orientation
    fusion of :mod:`setfusion.fusion.orientation`, the estimation cycle). ``[lo, hi]`` is the
    current arc (``−π ≤ lo ≤ hi ≤ π``, or ``∓inf``: the whole circle), ``rel`` the constraint's
    centre relative to ``c₀`` (:func:`arc_offset`), ``half ≥ 0`` its half-width. Returns
    ``(lo', hi', ok)``; ``ok`` is False when the arcs miss each other by more than ``tol``, a
    meeting within ``tol`` gives the single angle ``lo' = hi'``. When they meet in two pieces
    (widths adding to more than 2π) the result is the smallest arc of ``[lo, hi]`` containing
    both (an outer bound).

    Notes
    -----
    Paper section 4.2, relation (7): ``ε̂ = [max(θᵢ − σθᵢ, θ̃ − σθ̃), min(θᵢ + σθᵢ, θ̃ + σθ̃)]``
    on each branch ``rel + 2πk`` of the constraint (``docs/theory.md``, "Orientation fusion").
    """
    if half >= math.pi:  # the constraint is the whole circle
        return lo, hi, True
    if not hi - lo < TWO_PI:  # the current arc is the whole circle: the constraint's
        return rel - half, rel + half, True
    new_lo = math.inf
    new_hi = -math.inf
    for k in range(3):
        shift = (0.0, -TWO_PI, TWO_PI)[k]  # the branch of rel, then its neighbours
        g_lo = rel - half + shift
        g_hi = rel + half + shift
        if g_lo > hi + tol or g_hi < lo - tol:
            continue  # this branch misses
        b_lo = max(lo, g_lo)  # max(θᵢ − σθᵢ, θ̃ − σθ̃)
        new_lo = min(new_lo, b_lo)
        new_hi = max(new_hi, max(b_lo, min(hi, g_hi)))  # min(θᵢ + σθᵢ, θ̃ + σθ̃), ≥ b_lo
    if new_lo > new_hi:
        return lo, hi, False
    return new_lo, new_hi, True


@dataclass(frozen=True)
class AngleInterval:
    """An arc ``[θ − w, θ + w]`` of the circle (radians), ``0 ≤ w``; ``w ≥ π`` is the circle.

    Notes
    -----
    Paper: relations (3) and (5), γᵢ = {θᵢ − σθᵢ, θᵢ + σθᵢ}, ε̃ = {θ̃ − σθ̃, θ̃ + σθ̃}. The centre
    is stored wrapped to ``[-π, π)``. Intersection is done on the circle (relation (7)).
    """

    center: float
    halfwidth: float

    def __post_init__(self) -> None:
        c = check_finite_scalar(self.center, "center")
        w = check_finite_scalar(self.halfwidth, "halfwidth")
        if w < 0:
            raise ValidationError(f"halfwidth: expected a number >= 0, found {w}")
        object.__setattr__(self, "center", float(wrap_angle(c)))
        object.__setattr__(self, "halfwidth", min(w, math.pi))

    @classmethod
    def from_trusted(cls, center: float, halfwidth: float) -> AngleInterval:
        """Build from finite floats with ``halfwidth ≥ 0``, skipping the constructor's checks.

        For the toolkit's own computations only (the estimators and :meth:`intersect`), whose
        values are finite with ``halfwidth ≥ 0`` by construction; a NaN, an infinity or a
        negative half-width gives a wrong arc, not an error. The centre is wrapped and the
        half-width capped as by the constructor (``%`` on floats is ``np.mod``). User code
        builds arcs with the constructor or :meth:`from_bounds`.
        """
        a = object.__new__(cls)
        object.__setattr__(a, "center", (center + math.pi) % TWO_PI - math.pi)
        object.__setattr__(a, "halfwidth", min(halfwidth, math.pi))
        return a

    @classmethod
    def from_bounds(cls, lo: float, hi: float) -> AngleInterval:
        """The arc from ``lo`` counter-clockwise to ``hi`` (``hi ≥ lo`` on the real line)."""
        lo_f, hi_f = check_finite_scalar(lo, "lo"), check_finite_scalar(hi, "hi")
        if hi_f < lo_f:
            raise ValidationError(f"lo, hi: expected lo <= hi, found lo={lo_f}, hi={hi_f}")
        return cls(0.5 * (lo_f + hi_f), 0.5 * (hi_f - lo_f))

    @property
    def is_full(self) -> bool:
        """Whether the arc is the whole circle."""
        return self.halfwidth >= math.pi

    @property
    def lo(self) -> float:
        """Start of the arc (``center − halfwidth``, not wrapped)."""
        return self.center - self.halfwidth

    @property
    def hi(self) -> float:
        """End of the arc (``center + halfwidth``, not wrapped)."""
        return self.center + self.halfwidth

    @property
    def width(self) -> float:
        """Arc length ``2w``."""
        return 2.0 * self.halfwidth

    def contains(self, theta: ArrayLike, tol: float = ANGLE_TOL) -> bool | BoolArray:
        """Membership on the circle (vectorized)."""
        d = np.abs(wrap_angle(np.asarray(theta, dtype=np.float64) - self.center))
        inside = d <= self.halfwidth + tol
        return bool(inside) if np.ndim(inside) == 0 else inside

    def intersect(self, other: AngleInterval, tol: float = ANGLE_TOL) -> AngleInterval | None:
        """Intersection on the circle (relation (7), :func:`intersect_arc`), or ``None``.

        When the two arcs meet in two pieces (possible only if their widths add to more than
        2π), the smallest arc containing both pieces is returned: an outer bound, as
        set-membership fusion requires.
        """
        if other.is_full:
            return self
        if self.is_full:
            return other
        w = self.halfwidth
        lo, hi, ok = intersect_arc(-w, w, arc_offset(other.center, self.center),
                                   other.halfwidth, tol)
        if not ok:
            return None
        return AngleInterval.from_trusted(self.center + 0.5 * (lo + hi), 0.5 * (hi - lo))


def check_compatible(ellipsoid: Ellipsoid, strip: Strip, name: str = "strip") -> None:
    """Raise a :class:`ShapeError` if the strip and the ellipsoid differ in dimension."""
    check_same_dim(ellipsoid.n, strip.n, name)


def as_strip_list(ellipsoid: Ellipsoid, strips: Strip | Sequence[Strip]) -> list[Strip]:
    """Validate ``ellipsoid`` and ``strips`` (one :class:`Strip` or a sequence) and return a list.

    Raises
    ------
    ValidationError
        ``ellipsoid`` is not an :class:`Ellipsoid`, or an element of ``strips`` is not a
        :class:`Strip`.
    ShapeError
        A strip's dimension differs from the ellipsoid's.
    """
    if not isinstance(ellipsoid, Ellipsoid):
        raise ValidationError(
            f"ellipsoid: expected an Ellipsoid, found {type(ellipsoid).__name__}"
        )
    if isinstance(strips, Strip):
        items = [strips]
    else:
        try:
            items = list(strips)
        except TypeError as exc:
            raise ValidationError(
                f"strips: expected a Strip or a sequence of Strip, found {type(strips).__name__}"
            ) from exc
    for i, s in enumerate(items):
        if not isinstance(s, Strip):
            raise ValidationError(f"strips[{i}]: expected a Strip, found {type(s).__name__}")
        check_compatible(ellipsoid, s, f"strips[{i}]")
    return items
