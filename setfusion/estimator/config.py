"""The C-estimator's configuration, shared by the estimator, its prediction and the shared core.

Its own module so that the cycle's core (:mod:`setfusion.estimator.core`) and the prediction
(:mod:`setfusion.estimator.prediction`) read the configuration without importing the estimator
that consumes them.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from ..errors import ConfigError
from ..validation import check_finite_scalar
from ..world.odometry import IncrementBounds, OdometryErrorBounds
from .lines import LineBoundConfig
from .matching import MatchingConfig

__all__ = ["CEstimatorConfig"]

_METHODS = ("closed_form", "sdp", "exact", "sequential", "deller")


@dataclass(frozen=True)
class CEstimatorConfig:
    """Configuration of the C-estimator.

    Parameters
    ----------
    lines : LineBoundConfig
        Line bounds (``min_points`` etc.; shared with the prediction path).
    matching : MatchingConfig
        Hypotheses and score.
    method : str
        Location fusion: ``"closed_form"`` (sequential parallel cuts, default), ``"sdp"``,
        ``"exact"`` (or ``"sequential"``, ``"deller"``), see :func:`setfusion.fusion.api.fuse`.
    max_rejected : int or None
        q of the q-relaxed fusion: at most this many inconsistent constraints are dropped
        (None: no cap), see the module docstring.
    trim_threshold : float
        Outlier trimming of a line: a point whose TLS residual exceeds this many ``dᵢ`` is
        removed (repeatedly).
    max_trim_fraction : float
        At most this fraction of a line's points may be trimmed; a line needing more is
        rejected as inconsistent.
    max_unexplained : float or None
        If more than this fraction of the returns fit no map segment for any pose of X̃
        (:attr:`PointCode.UNEXPLAINED`; a correct scan has none apart from outliers), the scan
        is declared inconsistent with X̃ and nothing is fused (None: no such test).
    odometry : OdometryErrorBounds, IncrementBounds or None
        Needed only for the estimation delay (``estimate(..., delay=...)``): the bounds of
        its commands, or of its increments
        (:func:`~setfusion.estimator.maintenance.maintain`).
    clip_to_workspace : bool
        Use the prior knowledge that the robot's centre lies in the navigable surface eroded
        by ``robot_radius`` (a robot whose disk left the surface has collided), as the convex
        half-planes ``C`` of :func:`setfusion.estimator.constraints.workspace_strips`: a fused
        X̂ is cut by ``C``'s slabs centred on its centre
        (:meth:`~.cestimator.CEstimator.clip`; sound, keeps the centre, a shallow cut changes
        nothing; it bounds the extent along a direction the scans never constrain) and the
        gate's facing test uses the exact support of ``X̃ ∩ C``
        (:func:`~.matching.facing_segments`), so a location set that extends beyond the
        surface along an unobservable direction does not make the back of an edge "visible".
        Default True.
    robot_radius : float or None
        Radius (in) by which the surface is eroded for ``clip_to_workspace``; None: the map's
        ``robot_radius`` (0 if the map has none).
    directed_gate : bool
        In the gate, a point's candidate segments are also restricted to those whose front
        its beam can hit (the true beam direction lies in ``θ̂ + βᵢ ± (w + ε_β)`` and a ray
        hits the front of segment k only if ``n_kᵀu < 0``; :func:`~.matching.front_hittable`).
        Sound; it removes the ambiguity of points near an edge whose end faces some pose of
        X̃ faces but no beam of this direction can hit. Default True. (With
        ``clip_to_workspace=False`` and ``directed_gate=False`` the gate is the one mirrored
        by :mod:`setfusion.estimator.prediction`.)
    keep_prior : bool
        The new consensus's ellipse is the least-trace ellipse holding the fused ellipse ∩
        X̃'s (:func:`setfusion.fusion.pencil.intersection_bound`; both hold the pose): where the
        fused set is longer than X̃ along a strip (the minimum-volume bound of a thin cut is up
        to √2 times longer), X̃'s extent is kept (``docs/theory.md``, "Keeping the prior").
        Default False: the paper's fused ellipse.
    """

    lines: LineBoundConfig = field(default_factory=LineBoundConfig)
    matching: MatchingConfig = field(default_factory=MatchingConfig)
    method: str = "closed_form"
    max_rejected: int | None = None
    trim_threshold: float = 1.5
    max_trim_fraction: float = 0.25
    max_unexplained: float | None = 0.3
    odometry: OdometryErrorBounds | IncrementBounds | None = None
    clip_to_workspace: bool = True
    robot_radius: float | None = None
    directed_gate: bool = True
    keep_prior: bool = False

    def __post_init__(self) -> None:
        if not isinstance(self.lines, LineBoundConfig):
            raise ConfigError(f"lines: expected a LineBoundConfig, found {self.lines!r}")
        if not isinstance(self.matching, MatchingConfig):
            raise ConfigError(f"matching: expected a MatchingConfig, found {self.matching!r}")
        if self.method not in _METHODS:
            raise ConfigError(f"method: expected one of {_METHODS}, found {self.method!r}")
        if self.max_rejected is not None and (
            int(self.max_rejected) != self.max_rejected or self.max_rejected < 0
        ):
            raise ConfigError(
                f"max_rejected: expected an integer >= 0 or None, found {self.max_rejected!r}"
            )
        t = check_finite_scalar(self.trim_threshold, "trim_threshold")
        if t < 1.0:
            raise ConfigError(f"trim_threshold: expected a number >= 1, found {t}")
        f = check_finite_scalar(self.max_trim_fraction, "max_trim_fraction")
        if not 0.0 <= f < 1.0:
            raise ConfigError(f"max_trim_fraction: expected a number in [0, 1), found {f}")
        if self.max_unexplained is not None:
            u = check_finite_scalar(self.max_unexplained, "max_unexplained")
            if not 0.0 <= u < 1.0:
                raise ConfigError(f"max_unexplained: expected a number in [0, 1) or None, "
                                  f"found {u}")
        if self.odometry is not None and not isinstance(self.odometry, OdometryErrorBounds
                                                        | IncrementBounds):
            raise ConfigError(f"odometry: expected OdometryErrorBounds or IncrementBounds, "
                              f"found {self.odometry!r}")
        if not isinstance(self.clip_to_workspace, bool):
            raise ConfigError(f"clip_to_workspace: expected true or false, found "
                              f"{self.clip_to_workspace!r}")
        if not isinstance(self.directed_gate, bool):
            raise ConfigError(f"directed_gate: expected true or false, found "
                              f"{self.directed_gate!r}")
        if self.robot_radius is not None:
            rr = check_finite_scalar(self.robot_radius, "robot_radius")
            if rr < 0.0:
                raise ConfigError(f"robot_radius: expected a number >= 0 or None, found {rr}")
