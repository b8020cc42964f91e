"""The consensus on the robot configuration: a location ellipse and an orientation arc.

Paper names (section 3): the actual configuration ``X``, the consensus ``X̂`` estimated by the
C-estimator, the maintained consensus ``X̃`` (``X̂`` moved by odometry) and the odometer
reading ``X̌``. As in the paper's section 4.2 the uncertainty set in the configuration space is
approximated by its projections: an ellipse ω on the ground plane (relation (4)) and an
interval ε on the orientation axis (relation (5)); their product is the set the estimator
guarantees to contain ``X``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .._typing import ArrayLike, BoolArray, Pose
from ..errors import ShapeError, ValidationError
from ..sets import AngleInterval, Ellipsoid
from ..tolerances import ANGLE_TOL, CONTAINS_TOL
from ..validation import check_positive, check_shape

__all__ = ["Consensus"]


@dataclass(frozen=True)
class Consensus:
    """Location set ω (a planar ellipse) × orientation set ε (an arc).

    Parameters
    ----------
    location : Ellipsoid
        The 2-D ellipse ``ω : (x − x̂)ᵀP⁻¹(x − x̂) ≤ 1`` containing the position (in).
    orientation : AngleInterval
        The arc ``ε = [θ̂ − σθ, θ̂ + σθ]`` containing the heading (rad).

    Notes
    -----
    Paper: relations (4) and (5); ``Consensus`` stands for ``X̂`` (after an estimation) or
    ``X̃`` (after maintenance) depending on where it comes from.
    """

    location: Ellipsoid
    orientation: AngleInterval

    def __post_init__(self) -> None:
        if not isinstance(self.location, Ellipsoid):
            raise ValidationError(
                f"location: expected an Ellipsoid, found {type(self.location).__name__}"
            )
        if self.location.n != 2:
            raise ShapeError(f"location: expected a 2-D ellipse, found dimension {self.location.n}")
        if not isinstance(self.orientation, AngleInterval):
            raise ValidationError(
                f"orientation: expected an AngleInterval, found {type(self.orientation).__name__}"
            )

    @classmethod
    def around(cls, pose: ArrayLike, radius: float, theta_halfwidth: float) -> Consensus:
        """A disk of ``radius`` around ``pose[:2]`` × ``[θ − w, θ + w]``."""
        q = check_shape(pose, (3,), "pose")
        r = check_positive(radius, "radius")
        w = check_positive(theta_halfwidth, "theta_halfwidth", strict=False)
        return cls(Ellipsoid.ball(q[:2], r), AngleInterval(float(q[2]), w))

    @property
    def pose(self) -> Pose:
        """The consensus configuration ``(x̂, ŷ, θ̂)`` (centres of the two sets)."""
        return np.array([self.location.center[0], self.location.center[1],
                         self.orientation.center])

    @property
    def max_semi_axis(self) -> float:
        """Largest semi-axis of the location ellipse (in)."""
        return float(self.location.semi_axes()[0][-1])

    def contains(
        self, poses: ArrayLike, *, tol: float = CONTAINS_TOL, angle_tol: float = ANGLE_TOL
    ) -> bool | BoolArray:
        """Whether pose(s) ``(x, y, θ)`` lie in location × orientation (vectorized)."""
        q = np.asarray(poses, dtype=np.float64)
        single = q.ndim == 1
        q2 = check_shape(q[None, :] if single else q, (None, 3), "poses")
        inside = np.asarray(self.location.contains(q2[:, :2], tol)) & np.asarray(
            self.orientation.contains(q2[:, 2], angle_tol))
        return bool(inside[0]) if single else inside

    @property
    def area(self) -> float:
        """Area of the location ellipse (in²)."""
        return self.location.area

    def __repr__(self) -> str:
        c = self.pose
        return (f"Consensus(x={c[0]:.4g}, y={c[1]:.4g}, theta={c[2]:.4g}, "
                f"area={self.area:.4g}, theta_halfwidth={self.orientation.halfwidth:.4g}, "
                f"max_semi_axis={self.max_semi_axis:.4g})")
