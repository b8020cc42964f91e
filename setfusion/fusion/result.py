"""Result objects of fusion: status, the fused set, timing and (where one exists) a certificate.

Shape follows qpsolvers: a problem is solved into a result that certifies itself.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass
from operator import attrgetter

import numpy as np

from .._typing import FloatArray
from ..errors import InfeasibleError
from ..sets import Ellipsoid


class FusionStatus(enum.Enum):
    """Outcome of fusing a set with constraints.

    Attributes
    ----------
    REDUCED
        The fused set is strictly smaller than the prior.
    UNCHANGED
        No constraint reduces the prior (each strip contains it, or cuts too shallowly for
        the minimum-volume ellipsoid to change); the result is the prior itself.
    TANGENT
        The intersection is a single point or lies in a ball too small to carry an ellipsoid
        (measure zero to the working precision): :attr:`FusionResult.point` holds the point and
        :attr:`FusionResult.radius` the radius of a ball around it that contains the
        intersection (``0.0`` when it is exactly a point).
    EMPTY
        The intersection is empty: the data are inconsistent with the prior.
    """

    REDUCED = "reduced"
    UNCHANGED = "unchanged"
    TANGENT = "tangent"
    EMPTY = "empty"


@dataclass(frozen=True)
class Certificate:
    """Evidence that a fused ellipsoid is (close to) the true minimum-volume outer bound.

    Attributes
    ----------
    max_violation : float
        ``max over the true region of q(x) − 1`` where ``q`` is the result's quadratic form:
        ≤ 0 means the result contains the region exactly; ``ε > 0`` means ``√(1+ε)`` times the
        result contains it.
    volume_lower, volume_upper : float
        A bracket on the optimal (minimum) volume: ``volume_lower ≤ optimum ≤ volume_upper``.
    iterations : int
        Cutting-plane iterations (0 for non-iterative methods).
    n_points : int
        Size of the point set of the last subproblem.
    solver_status : str
        Status string of the last conic solve.
    """

    max_violation: float
    volume_lower: float
    volume_upper: float
    iterations: int = 0
    n_points: int = 0
    solver_status: str = ""

    @property
    def relative_gap(self) -> float:
        """``(upper − lower)/upper``."""
        return (self.volume_upper - self.volume_lower) / self.volume_upper


class FusionResult:
    """The result of fusing an ellipsoid with strips.

    Parameters
    ----------
    status : FusionStatus
        See :class:`FusionStatus`.
    ellipsoid : Ellipsoid or None
        The fused outer bound; ``None`` when ``status`` is ``EMPTY`` or ``TANGENT``.
    method : str
        ``"closed_form"``, ``"deller"``, ``"sequential"``, ``"sdp"`` or ``"exact"``.
    solve_time : float
        Wall time in seconds.
    certificate : Certificate or None
        Present for methods that produce one (``"exact"``, ``"sdp"``).
    point : ndarray or None
        The single point of a ``TANGENT`` intersection.
    constraint_status : tuple of FusionStatus
        Per strip, in input order, what that strip did (for sequential methods: against the
        ellipsoid current at its turn; for joint methods: against the prior).
    message : str
        Human-readable detail (e.g. which strip made the set empty).
    radius : float or None
        For ``TANGENT``: the intersection lies in the ball of this radius around ``point``.
    rounding_pad : float or None
        Size of the outward rounding, where the method reports it (the n-D closed form and
        ``"deller"``): the relative growth of the result's thinnest semi-axis caused by the
        padding that makes it contain the exact intersection (``docs/rounding.md``).

    Notes
    -----
    Immutable: every parameter is a read-only attribute of the same name (assigning one, or
    any other attribute, raises ``AttributeError``); :meth:`replace` makes a changed copy.
    The fields are slots read through properties (as :class:`fractions.Fraction` keeps its
    numerator), not a frozen dataclass, whose per-field ``object.__setattr__`` makes building
    a result three times and :meth:`replace` twice as slow (the estimator builds several per
    cycle).
    """

    __slots__ = ("_status", "_ellipsoid", "_method", "_solve_time", "_certificate", "_point",
                 "_constraint_status", "_message", "_radius", "_rounding_pad", "__weakref__")

    def __init__(self, status: FusionStatus, ellipsoid: Ellipsoid | None, method: str,
                 solve_time: float = 0.0, certificate: Certificate | None = None,
                 point: FloatArray | None = None,
                 constraint_status: tuple[FusionStatus, ...] = (), message: str = "",
                 radius: float | None = None, rounding_pad: float | None = None) -> None:
        self._status = status
        self._ellipsoid = ellipsoid
        self._method = method
        self._solve_time = solve_time
        self._certificate = certificate
        self._point = point
        self._constraint_status = constraint_status
        self._message = message
        self._radius = radius
        self._rounding_pad = rounding_pad

    status = property(attrgetter("_status"), doc="See :class:`FusionStatus`.")
    ellipsoid = property(attrgetter("_ellipsoid"),
                         doc="The fused outer bound, or ``None`` (``EMPTY``, ``TANGENT``).")
    method = property(attrgetter("_method"), doc="The fusion method that produced the result.")
    solve_time = property(attrgetter("_solve_time"), doc="Wall time in seconds.")
    certificate = property(attrgetter("_certificate"),
                           doc="The optimality certificate, or ``None``.")
    point = property(attrgetter("_point"), doc="The point of a ``TANGENT`` result, or ``None``.")
    constraint_status = property(attrgetter("_constraint_status"),
                                 doc="Per strip, in input order, what that strip did.")
    message = property(attrgetter("_message"), doc="Human-readable detail.")
    radius = property(attrgetter("_radius"),
                      doc="For ``TANGENT``: radius of a ball around ``point`` holding the set.")
    rounding_pad = property(attrgetter("_rounding_pad"),
                            doc="Relative size of the outward rounding, where reported.")

    def replace(self, **changes: object) -> FusionResult:
        """A copy with the named fields changed (as :func:`dataclasses.replace`).

        Raises
        ------
        TypeError
            A name is not a field (the message names it).
        """
        values = {name: getattr(self, name) for name in _FIELDS}
        unknown = sorted(set(changes) - set(values))
        if unknown:
            raise TypeError(f"replace: expected field names among {list(_FIELDS)}, found "
                            f"{unknown}")
        values.update(changes)
        return FusionResult(**values)

    def __repr__(self) -> str:
        inner = ", ".join(f"{name}={getattr(self, name)!r}" for name in _FIELDS)
        return f"FusionResult({inner})"

    def __eq__(self, other: object) -> bool:
        if type(other) is not FusionResult:
            return NotImplemented
        return all(_same(getattr(self, n), getattr(other, n)) for n in _FIELDS)

    __hash__ = None  # type: ignore[assignment]  # equal results compare arrays: unhashable

    def __reduce__(self) -> tuple[object, tuple[object, ...]]:
        return (FusionResult, tuple(getattr(self, name) for name in _FIELDS))

    @property
    def is_empty(self) -> bool:
        """Whether the intersection is empty."""
        return self.status is FusionStatus.EMPTY

    @property
    def volume(self) -> float | None:
        """Volume (area in 2-D) of the fused ellipsoid, ``0.0`` if tangent, ``None`` if empty."""
        if self.ellipsoid is not None:
            return self.ellipsoid.volume
        return 0.0 if self.status is FusionStatus.TANGENT else None

    def require_ellipsoid(self) -> Ellipsoid:
        """Return the fused ellipsoid; raise :class:`~setfusion.errors.InfeasibleError` if none."""
        if self.ellipsoid is None:
            raise InfeasibleError(
                f"fusion result has no ellipsoid: status {self.status.value} ({self.message})"
            )
        return self.ellipsoid


_FIELDS: tuple[str, ...] = ("status", "ellipsoid", "method", "solve_time", "certificate",
                           "point", "constraint_status", "message", "radius", "rounding_pad")


def _same(a: object, b: object) -> bool:
    """Field equality of two results: arrays element by element, anything else by ``==``."""
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        return (isinstance(a, np.ndarray) and isinstance(b, np.ndarray)
                and a.shape == b.shape and bool(np.array_equal(a, b)))
    return bool(a == b)
