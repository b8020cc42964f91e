"""Leg certificates: a guaranteed clearance for one straight motion under bounded errors.

A leg is one command of the path tracker: from the set ``X₀ = ω × ε`` that contains the
robot's configuration (the consensus X̂, the maintained X̃, or at planning time the predicted
set), the robot turns in place by ``u`` and drives ``d`` (``MotionCommand.toward`` the next
waypoint, seen from the set's centre). With the odometry errors inside their declared bounds
(:class:`~setfusion.world.odometry.OdometryErrorBounds`) every position the robot's centre
takes during the leg lies in the *swept set*; a disk of the robot's radius ρ around any of
those positions is a possible robot disk. The certificate is

    clearance = min over the swept set of dist(centre, obstacles ∪ outside of the boundary) − ρ

bounded from below, and ``certified = clearance ≥ 0``: no possible robot disk on the leg meets
an obstacle or leaves the navigable surface (the toolkit's collision model,
:mod:`setfusion.world.collision`).

How the swept set is bounded (:func:`certify_motion`)
------------------------------------------------------
With errors ``e`` inside the bounds, the true drive has arc length ``s = d(1 + ε_d) + η_d
∈ [s₋, s₊]`` after the turn ``u(1 + ε_u) + η_u``, and the heading error may occur anywhere
along it (:mod:`setfusion.world.odometry`): at arc length ``σ`` the heading is
``θ(σ) = ψ₀ + κσ + η(σ)``, ``ψ₀ ∈ θ̂ + u ± w₀`` (``w₀ = w + |u|·turn_scale + turn_noise``),
``|κ| ≤ κ_max`` and ``η`` any measurable history with ``|η| ≤ ē`` (``heading_noise``). The
position after ``σ`` is ``t + D(σ)``, ``t ∈ ω``, ``D(σ) = ∫₀^σ u(θ(τ)) dτ`` (``u(φ) = (cos φ,
sin φ)``; for ``σ < 0`` the robot backs along the same headings). Every ``σ`` the drive passes
lies in ``[σ₋, σ₊] = [min(0, s₋), max(0, s₊)]``, cut into ``N`` pieces ``[a_k, b_k]`` of length
at most ``CertifyConfig.step`` (:func:`_arc_pieces`).

*Lemma (direction).* If ``κ_max|σ|/2 + 2ē ≤ π/2``, the direction of ``D(σ)`` (of ``−D(σ)``
when ``σ < 0``) lies in ``ψ₀ + κσ/2 ± ē``. Proof for ``σ > 0`` (``σ < 0`` is the same on
``[σ, 0]``): let ``A = ψ₀ + κσ/2 + ē``, the direction of ``D⁺ = ∫₀^σ u(ψ₀ + κτ + ē) dτ`` (an
arc). Every ``θ(τ) − A = κ(τ − σ/2) + η(τ) − ē`` lies in ``[−κ_max σ/2 − 2ē, κ_max σ/2]`` ⊂
``[−π/2, π/2]``, where ``sin`` is increasing, as does ``κ(τ − σ/2)``, so
``u(A) × D(σ) = ∫ sin(θ(τ) − A) dτ ≤ ∫ sin(ψ₀ + κτ + ē − A) dτ = u(A) × D⁺ = 0``;
likewise ``u(A − 2ē) × D(σ) ≥ 0``; and ``⟨D(σ), u(A − ē)⟩ = ∫ cos(θ(τ) − A + ē) dτ > 0``. A
vector in that open half-plane, not left of ``A`` and not right of ``A − 2ē``, has its direction
in ``[A − 2ē, A]``. ∎ Over ``ψ₀`` and ``κ`` the direction lies in ``θ̂ + u ± (w₀ + ē +
κ_max|σ|/2)``: the old model's (heading error after the drive) widened by ``ē``, which is
tight (``η ≡ ±ē`` is the heading error before the drive).

*Lemma (length).* Under the same condition ``|σ| ≥ |D(σ)| ≥ L(|σ|)``, ``L(σ) =
σ ∫₀¹ cos(κ_max σ t/2 + ē) dt = (2/κ_max)(sin(κ_max σ/2 + ē) − sin ē)`` (``σ cos ē`` for
``κ_max = 0``). Proof: ``|D| ≤ ∫|u| = |σ|``, and ``|D| ≥ ⟨D, u(ψ₀ + κσ/2)⟩ = ∫₀^σ cos(κ(τ −
σ/2) + η(τ)) dτ ≥ ∫₀^σ cos(κ_max|τ − σ/2| + ē) dτ = L(σ)`` (every argument in ``[0, π]``,
where ``cos`` decreases). ∎ ``L`` increases with ``σ`` (its derivative is
``cos(κ_max σ/2 + ē) > 0``), so on a piece with ``a_k > 0``, ``|D| ≥ L(a_k)``. With ``ē = 0``
``L(σ) = σ·sinc(κ_max σ/2)``, the old model's shortest chord.

*The piece's sector* (:func:`_piece_motion`). For piece ``k`` the estimator's maintenance
bound (:func:`setfusion.estimator.maintenance.displacement_set`, the old model's exact sector)
is applied to a *virtual* command with the declared bounds but ``turn_noise + ē`` (the
direction lemma) and ``distance_scale = 0``: its arc lengths are exactly ``[a'_k, b_k]``,
``a'_k = L(a_k)`` when ``a_k > 0`` (the length lemma; ``a'_k ≤ a_k``), else ``a'_k = a_k``
(``(u, (a'_k + b_k)/2)``, ``distance_noise = (b_k − a'_k)/2``; when the midpoint is negative,
``(u, 0)`` and ``distance_noise = max(|a_k|, |b_k|)``, a superset). Its annular sector ``S_k =
{ℓ·u(φ): ℓ ∈ [ℓ₋, ℓ₊], |φ − θ̂ − u| ≤ w₀ + ē + κ_max·max(|a'_k|, |b_k|)/2}`` has
``ℓ₋ ≤ a'_k ≤ L(a_k)``, ``ℓ₊ = b_k``, and two opposite sectors holding 0 when ``a'_k < 0``;
by the lemmas it holds ``D(σ)`` for every ``σ ∈ [a_k, b_k]``, every start heading in ``ε`` and
every heading history. When the lemmas' condition fails (``κ_max·σ̄/2 + 2ē > π/2``,
``σ̄ = max(|a_k|, |b_k|)``) or the sector's own (``κ_max σ̄ ≥ π``), only ``|D| ≤ σ̄`` is used
(a disk). ``S_k`` lies in the convex hull of
:func:`~setfusion.estimator.maintenance.sector_polygon_points` (arcs replaced by circumscribed
polylines). The positions of piece ``k`` therefore lie in ``ω ⊕ conv(S_k)``, and ``∪_k ω ⊕
conv(S_k)`` contains the whole swept set — including the positions *between* two sub-steps,
since the pieces cover ``[σ₋, σ₊]`` without gaps. A turn in place sweeps no new area (synchro
drive).

*Distance.* ``ω`` is replaced by the affine image of a polygon circumscribing the unit disk (it
contains ``ω``), and the Minkowski sum of two convex polygons is the convex hull of the sums of
their vertices, so each piece's set ``K_k`` is a convex polygon containing ``ω ⊕ S_k``.
Shapely's distance from ``K_k`` to the forbidden region (obstacles ∪ the complement of the
boundary) is a lower bound of the distance from the true positions;
:data:`~setfusion.tolerances.CERTIFY_CLEARANCE_TOL` is subtracted for round-off.

*The set on arrival* is the maintenance (:func:`~setfusion.estimator.maintenance.maintain`)
of the command under the same widened bounds (:func:`drive_bounds`: ``turn_noise + ē``, and
``distance_noise`` grown by ``s₋ − L(s₋)`` so that the shortest arc is ``L(s₋)``): by the two
lemmas its sector holds ``D(s)`` for every history, and its heading interval, ``θ̂ + u ± (w₀ +
ē + κ_max s̄' + ē)``, holds ``θ₃``. (The localizers' own maintenance uses the declared bounds:
``docs/certified_motion.md``, "Heading error anywhere along the drive".)
"""

from __future__ import annotations

import dataclasses
import math
import time
import weakref
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
import shapely

from setfusion._typing import ArrayLike, FloatArray
from setfusion.errors import ValidationError
from setfusion.estimator.maintenance import displacement_set, maintain, sector_polygon_points
from setfusion.estimator.state import Consensus
from setfusion.sets import Ellipsoid
from setfusion.tolerances import CERTIFY_CLEARANCE_TOL
from setfusion.validation import check_finite_scalar, check_instance, check_positive, check_shape
from setfusion.world.odometry import MotionCommand, OdometryErrorBounds

if TYPE_CHECKING:
    from setfusion.world.maps import WorldMap

__all__ = [
    "CertifyConfig",
    "ForbiddenRegion",
    "LegCertificate",
    "certify_leg",
    "certify_motion",
    "drive_bounds",
    "ellipse_polygon",
    "shortest_chord",
    "swept_polygon",
]


@dataclass(frozen=True)
class CertifyConfig:
    """Parameters of a leg certificate.

    Attributes
    ----------
    step : float
        Largest arc length (in) of one sub-step of the sweep. Only the tightness depends on it
        (each sub-step's set covers its whole piece of the arc), never the soundness. A piece's
        polygon is the hull of its ends, so the loss from one piece is of the order of the
        lateral spread ``step·sin(w_D)``: small, as ``w_D`` is a few hundredths of a radian.
    polygon_sides : int
        Sides of the polygon circumscribing the start ellipse ``ω`` (loss of at most a factor
        ``1/cos(π/n)`` on its radii: 0.5 % for 32).
    criterion : {"volume", "trace"}
        Minkowski-sum criterion of the maintenance (as the tracker's localizer uses).
    """

    step: float = 6.0
    polygon_sides: int = 32
    criterion: str = "volume"

    def __post_init__(self) -> None:
        check_positive(self.step, "step")
        if int(self.polygon_sides) != self.polygon_sides or self.polygon_sides < 8:
            raise ValidationError(
                f"polygon_sides: expected an integer >= 8, found {self.polygon_sides!r}")
        if self.criterion not in ("volume", "trace"):
            raise ValidationError(
                f"criterion: expected 'volume' or 'trace', found {self.criterion!r}")


@dataclass(frozen=True)
class LegCertificate:
    """The outcome of certifying one straight motion.

    Attributes
    ----------
    certified : bool
        ``min_clearance ≥ 0``: no robot disk the errors allow touches an obstacle or leaves the
        navigable surface during the motion.
    min_clearance : float
        Guaranteed clearance (in): a lower bound of the distance from any possible robot disk
        on the leg to the forbidden region (negative, at least ``−robot_radius``, when the
        swept set may touch it).
    command : MotionCommand
        The certified command (turn, then drive).
    start : Consensus
        The set the robot starts from.
    end : Consensus or None
        The maintained set on arrival (:func:`~setfusion.estimator.maintenance.maintain` of
        ``start`` over ``command``), for chaining legs; ``None`` unless asked for.
    pieces : tuple of ndarray
        Vertices (m_k, 2) of the convex sub-step polygons ``K_k`` whose union contains every
        position of the robot's centre during the motion.
    clearances : ndarray, shape (N,)
        Guaranteed clearance of each sub-step set (robot radius subtracted).
    robot_radius : float
        ρ (in).
    seconds : float
        Wall time of the certificate.
    """

    certified: bool
    min_clearance: float
    command: MotionCommand
    start: Consensus
    end: Consensus | None
    pieces: tuple[FloatArray, ...]
    clearances: FloatArray
    robot_radius: float
    seconds: float

    @property
    def critical_step(self) -> int:
        """Index of the sub-step set closest to the forbidden region."""
        return int(np.argmin(self.clearances))

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready summary (no timings)."""
        return {
            "certified": bool(self.certified),
            "min_clearance": float(self.min_clearance),
            "turn": float(self.command.turn),
            "distance": float(self.command.distance),
            "n_substeps": len(self.pieces),
            "critical_step": self.critical_step,
        }


class ForbiddenRegion:
    """Obstacles ∪ the outside of the boundary of a map, as one prepared shapely geometry.

    Parameters
    ----------
    world : WorldMap
        The map.

    Notes
    -----
    Built once per map (:meth:`of` caches it); leaving the boundary is a collision whether or
    not the laser sees the boundary (:mod:`setfusion.world.collision`).
    """

    _cache: weakref.WeakKeyDictionary[Any, ForbiddenRegion] = weakref.WeakKeyDictionary()

    def __init__(self, world: WorldMap) -> None:
        x0, y0, x1, y1 = world.boundary.bounds
        pad = max(x1 - x0, y1 - y0) + 1.0
        outside = shapely.box(x0 - pad, y0 - pad, x1 + pad, y1 + pad).difference(world.boundary)
        self.geometry = shapely.union_all([outside, *world.obstacles])
        shapely.prepare(self.geometry)

    @classmethod
    def of(cls, world: WorldMap) -> ForbiddenRegion:
        """The (cached) forbidden region of ``world``."""
        region = cls._cache.get(world)
        if region is None:
            region = cls(world)
            cls._cache[world] = region
        return region

    def distance(self, polygons: Any) -> FloatArray:
        """Distance of each polygon to the region (0 where they meet), shape (m,)."""
        return np.asarray(shapely.distance(polygons, self.geometry), dtype=np.float64)


def ellipse_polygon(ellipse: Ellipsoid, sides: int = 32) -> FloatArray:
    """Vertices (sides, 2) of a polygon that contains the planar ``ellipse``.

    The regular polygon circumscribing the unit disk (vertices at radius ``1/cos(π/n)``) is
    mapped by ``x ↦ c + L x`` (``P = L Lᵀ``); an affine map keeps the containment.
    """
    n = int(sides)
    t = (np.arange(n) + 0.5) * (2.0 * math.pi / n)
    r = 1.0 / math.cos(math.pi / n)  # circumradius of the n-gon circumscribing the unit disk
    U = r * np.stack([np.cos(t), np.sin(t)])
    L = np.linalg.cholesky(ellipse.shape)  # P = L Lᵀ
    return (ellipse.center[:, None] + L @ U).T  # c + L x


def _arc_pieces(command: MotionCommand, bounds: OdometryErrorBounds,
                step: float) -> list[tuple[float, float]]:
    """Pieces ``[a_k, b_k]`` covering ``[min(0, s₋), max(0, s₊)]`` (module docstring)."""
    d = command.distance
    s_lo = d * (1.0 - bounds.distance_scale) - bounds.distance_noise  # s₋
    s_hi = d * (1.0 + bounds.distance_scale) + bounds.distance_noise  # s₊
    lo, hi = min(0.0, s_lo), max(0.0, s_hi)  # σ ∈ [σ₋, σ₊]
    n = max(1, math.ceil((hi - lo) / step))
    edges = lo + (hi - lo) * np.arange(n + 1) / n
    edges[-1] = hi
    return [(float(a), float(b)) for a, b in zip(edges[:-1], edges[1:], strict=True)]


def _lemmas_hold(bounds: OdometryErrorBounds, reach: float) -> bool:
    """The lemmas' condition ``κ_max·σ̄/2 + 2ē ≤ π/2`` (module docstring)."""
    return 0.5 * bounds.drift_per_inch * reach + 2.0 * bounds.heading_noise <= 0.5 * math.pi


def shortest_chord(sigma: float, bounds: OdometryErrorBounds) -> float:
    """``L(σ)``: the least ``|D(σ)|`` over heading histories and curvatures (module docstring).

    ``L(σ) = σ ∫₀¹ cos(κ_max σ t/2 + ē) dt = (2/κ_max)(sin(κ_max σ/2 + ē) − sin ē)``, for
    ``σ ≥ 0`` under the lemmas' condition (``σ cos ē`` for ``κ_max = 0``).

    Notes
    -----
    The length lemma (``docs/certified_motion.md``, "Why it is a sound outer bound", step 4).
    """
    e, half = bounds.heading_noise, 0.5 * bounds.drift_per_inch * sigma  # ē, h = κ_max σ/2
    if half == 0.0:
        return sigma * math.cos(e)
    # (2/κ)(sin(h + ē) − sin ē) = σ cos(h/2 + ē)·sin(h/2)/(h/2): no cancellation for small h
    return sigma * math.cos(0.5 * half + e) * math.sin(0.5 * half) / (0.5 * half)


def _piece_motion(command: MotionCommand, bounds: OdometryErrorBounds, a: float,
                  b: float) -> tuple[MotionCommand, OdometryErrorBounds]:
    """Virtual command and bounds whose sector holds ``D(σ)``, ``σ ∈ [a, b]`` (module docstring).

    ``turn_noise + ē`` (direction lemma) and arc lengths ``[a', b]``, ``a' = L(a)`` if
    ``a > 0`` (length lemma), else ``a' = a``.
    """
    wide = dataclasses.replace(bounds, distance_scale=0.0,
                               turn_noise=bounds.turn_noise + bounds.heading_noise)
    lo = shortest_chord(a, bounds) if a > 0.0 else a  # a'
    mid = 0.5 * (lo + b)
    if mid >= 0.0:  # d = (a' + b)/2, η = (b − a')/2: s ∈ [a', b] exactly
        return (MotionCommand(command.turn, mid),
                dataclasses.replace(wide, distance_noise=0.5 * (b - lo)))
    reach = max(abs(a), abs(b))  # d = 0, η = max(|a|, |b|): s ∈ [−reach, reach] ⊇ [a, b]
    return MotionCommand(command.turn, 0.0), dataclasses.replace(wide, distance_noise=reach)


def drive_bounds(command: MotionCommand, bounds: OdometryErrorBounds) -> OdometryErrorBounds:
    """Bounds whose maintenance of ``command`` holds every heading history (module docstring).

    ``turn_noise + ē``, and ``distance_noise`` grown by ``s₋ − L(s₋)`` when ``s₋ > 0``; when
    the lemmas' condition fails, ``turn_noise = π`` and ``s₋ ≤ 0`` (every direction, every
    length up to ``s₊``).

    Notes
    -----
    The localizers' maintenance still uses the declared bounds (``docs/certified_motion.md``,
    "Heading error anywhere along the drive").
    """
    d = command.distance
    s_lo = d * (1.0 - bounds.distance_scale) - bounds.distance_noise  # s₋
    s_hi = d * (1.0 + bounds.distance_scale) + bounds.distance_noise  # s₊
    if not _lemmas_hold(bounds, max(abs(s_lo), abs(s_hi))):
        return dataclasses.replace(bounds, turn_noise=math.pi,
                                   distance_noise=bounds.distance_noise + max(s_lo, 0.0))
    grow = s_lo - shortest_chord(s_lo, bounds) if s_lo > 0.0 else 0.0  # s₋ − L(s₋)
    return dataclasses.replace(bounds, turn_noise=bounds.turn_noise + bounds.heading_noise,
                               distance_noise=bounds.distance_noise + grow)


def _check_inputs(world: Any, start: Any, bounds: Any, radius: float) -> float:
    from setfusion.world.maps import WorldMap

    check_instance(world, WorldMap, "world")
    check_instance(start, Consensus, "start")
    check_instance(bounds, OdometryErrorBounds, "bounds", article=False)
    return check_positive(radius, "radius")


def certify_motion(
    world: WorldMap,
    start: Consensus,
    command: MotionCommand,
    bounds: OdometryErrorBounds,
    radius: float,
    *,
    config: CertifyConfig | None = None,
    end_set: bool = False,
) -> LegCertificate:
    """Certify one command from the set ``start`` (module docstring).

    Parameters
    ----------
    world : WorldMap
        The map (obstacles and boundary).
    start : Consensus
        A set that contains the robot's configuration before the command.
    command : MotionCommand
        Turn in place, then drive straight.
    bounds : OdometryErrorBounds
        Declared odometry error bounds (the certificate holds when the errors respect them).
    radius : float
        Robot disk radius ρ (in).
    config : CertifyConfig, optional
        Sweep resolution and polygon sides.
    end_set : bool
        Also compute the maintained set on arrival (``LegCertificate.end``).

    Returns
    -------
    LegCertificate
        ``certified`` and the guaranteed ``min_clearance``, the sub-step polygons.

    Notes
    -----
    Sound outer bound: every position of the robot's centre during the motion, for any start
    in ``start`` and any errors within ``bounds``, lies in some sub-step polygon ``K_k``; the
    polygon's distance to the forbidden region is therefore at most the true one (the
    derivation is in the module docstring and in ``docs/certified_motion.md``). The
    maintenance is the paper's section 3 ``X̃^{t+τ} = X̂^t + ΔX̃^{t,t+τ}``, its displacement
    bound applied to each piece of the arc.
    """
    t0 = time.perf_counter()
    rho = _check_inputs(world, start, bounds, radius)
    if not isinstance(command, MotionCommand):
        raise ValidationError(f"command: expected a MotionCommand, found {type(command).__name__}")
    cfg = CertifyConfig() if config is None else config
    crit: Any = cfg.criterion
    omega = ellipse_polygon(start.location, cfg.polygon_sides)  # polygon ⊇ ω
    pieces: list[FloatArray] = []
    for a, b in _arc_pieces(command, bounds, cfg.step):
        cmd_k, bounds_k = _piece_motion(command, bounds, a, b)
        ds = displacement_set(start.orientation, cmd_k, bounds_k)
        reach = max(abs(a), abs(b))  # σ̄
        if ds.disk_radius is not None or not _lemmas_hold(bounds, reach):  # only |D| ≤ σ̄
            disp = ellipse_polygon(Ellipsoid.ball(np.zeros(2), reach), cfg.polygon_sides)
        else:
            disp = sector_polygon_points(ds)  # conv ⊇ S_k
        sums = (omega[:, None, :] + disp[None, :, :]).reshape(-1, 2)  # ω ⊕ conv(S_k) vertices
        pieces.append(np.asarray(shapely.convex_hull(shapely.multipoints(sums)).exterior.coords))
    dist = ForbiddenRegion.of(world).distance(shapely.polygons(list(pieces))
                                               if len({p.shape for p in pieces}) == 1
                                               else [shapely.Polygon(p) for p in pieces])
    clear = dist - rho - CERTIFY_CLEARANCE_TOL  # dist(K_k, forbidden) − ρ, rounded down
    end = (maintain(start, command, drive_bounds(command, bounds), criterion=crit)
           if end_set else None)
    m = float(clear.min())
    return LegCertificate(certified=m >= 0.0, min_clearance=m, command=command, start=start,
                          end=end, pieces=tuple(pieces), clearances=clear, robot_radius=rho,
                          seconds=time.perf_counter() - t0)


def certify_leg(
    world: WorldMap,
    start: Consensus,
    target: ArrayLike,
    bounds: OdometryErrorBounds,
    radius: float,
    *,
    pose: ArrayLike | None = None,
    config: CertifyConfig | None = None,
    end_set: bool = False,
) -> LegCertificate:
    """Certify the straight leg to ``target`` commanded from ``pose`` (default the set's centre).

    Parameters
    ----------
    world, start, bounds, radius, config, end_set
        As in :func:`certify_motion`.
    target : array_like, shape (2,)
        The next waypoint.
    pose : array_like, shape (3,), optional
        The configuration the robot navigates from (its estimate); default ``start.pose``.

    Returns
    -------
    LegCertificate
        For ``MotionCommand.toward(pose, target)``.
    """
    _check_inputs(world, start, bounds, radius)
    q = start.pose if pose is None else check_shape(pose, (3,), "pose")
    t = check_shape(target, (2,), "target")
    for i, v in enumerate(t):
        check_finite_scalar(v, f"target[{i}]")
    return certify_motion(world, start, MotionCommand.toward(q, t), bounds, radius,
                          config=config, end_set=end_set)


def swept_polygon(certificate: LegCertificate) -> Any:
    """The union of the sub-step polygons: a shapely geometry containing the swept centres."""
    return shapely.union_all([shapely.Polygon(p) for p in certificate.pieces])
