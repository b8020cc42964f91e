"""Small structured records that carry the estimation cycle's inputs into its compiled kernels.

The cycle's kernels (:mod:`setfusion.estimator.core`, the gate of
:mod:`setfusion.estimator.matching`) take a handful of named tuples instead of dozens of
positional arrays: numba compiles a ``NamedTuple`` of arrays and scalars as a typed record, so
a record built once per map (:class:`SegmentTable`, :class:`WorkspacePrior`), once per
configuration (:class:`LineParams`) or once per consensus (:class:`GateState`) travels through
every kernel unchanged. The same records serve the C-estimator's online cycle and the batched
prediction of the SUF field, which is what makes the two one computation.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import njit

from .._numba import kernel_array
from .._typing import FloatArray
from ..world.laser import LaserSensor
from ..world.maps import WorldMap
from .lines import LineBoundConfig

__all__ = [
    "GateState",
    "LaserRecord",
    "LineParams",
    "SegmentTable",
    "WorkspacePrior",
    "gate_state",
    "laser_record",
    "line_params",
    "segment_table",
    "workspace_prior",
]


class SegmentTable(NamedTuple):
    """The map's segments as the kernels read them (K rows).

    Attributes
    ----------
    p0, p1 : ndarray, shape (K, 2)
        End points (free space on the right of ``p0 → p1``).
    bb_lo, bb_hi : ndarray, shape (K, 2)
        Bounding boxes (for culling in the gate).
    alpha : ndarray, shape (K,)
        αₘ, the outward normal's angle.
    r : ndarray, shape (K,)
        rₘ, the line's signed distance (``n(αₘ)ᵀX = rₘ`` on the segment).
    """

    p0: FloatArray
    p1: FloatArray
    bb_lo: FloatArray
    bb_hi: FloatArray
    alpha: FloatArray
    r: FloatArray


class WorkspacePrior(NamedTuple):
    """The workspace prior ``C = {Ax ≤ b}`` and its centred-slab form (empty arrays: no prior).

    Attributes
    ----------
    A : ndarray, shape (m, 2)
        Outward normals of the half-planes of ``C``.
    b : ndarray, shape (m,)
        Their offsets.
    slab_a : ndarray, shape (s, 2)
        Normals of the antiparallel pairs of ``C`` merged into slabs ``lo ≤ aᵀx ≤ hi``.
    slab_lo, slab_hi : ndarray, shape (s,)
        The slabs' bounds.
    """

    A: FloatArray
    b: FloatArray
    slab_a: FloatArray
    slab_lo: FloatArray
    slab_hi: FloatArray


class LaserRecord(NamedTuple):
    """The laser as the cycle's kernels read it: beam directions and position on the robot.

    Attributes
    ----------
    bearings : ndarray, shape (B,)
        ``β̃ᵢ = βᵢ + m_θ``: each beam's direction in the robot frame (``βᵢ`` the nominal bearing
        in the laser's frame, ``m_θ`` the mount's heading).
    mount_x, mount_y : float
        The laser's position ``m = (m_x, m_y)`` in the robot frame (in).

    Notes
    -----
    A return ``(ρᵢ, βᵢ)`` is the point ``ρᵢu(β̃ᵢ)`` relative to the laser and ``m + ρᵢu(β̃ᵢ)`` in
    the robot frame; the lines are fitted to the first (their normal points at the laser), the
    strips are on the robot's position (``docs/theory.md``, "Line bounds" and "The gate").
    """

    bearings: FloatArray
    mount_x: float
    mount_y: float


class LineParams(NamedTuple):
    """Line-fitting parameters (from ``LineBoundConfig`` and ``CEstimatorConfig``)."""

    min_points: int
    pairs_per_end: int
    max_pair_sine: float
    robust: int
    trim_threshold: float
    max_trim_fraction: float


class GateState(NamedTuple):
    """The consensus as the gate reads it: ``E(c, P)`` and the arc ``θ ± w``.

    Attributes
    ----------
    cx, cy : float
        Centre ``c`` of the location ellipse.
    theta : float
        Centre of the orientation arc.
    p00, p01, p11 : float
        Shape ``P`` (symmetrized).
    q00, q01, q11 : float
        ``Q = P⁻¹``.
    a_max : float
        Largest semi-axis of ``E``.
    chord : float
        ``2 sin(w/2)`` (``w`` capped at π).
    direction_halfwidth : float
        ``min(w + ε_β, π)`` for the directed gate; negative: no beam-direction test.
    """

    cx: float
    cy: float
    theta: float
    p00: float
    p01: float
    p11: float
    q00: float
    q01: float
    q11: float
    a_max: float
    chord: float
    direction_halfwidth: float


def line_params(lines: LineBoundConfig, trim_threshold: float,
                max_trim_fraction: float) -> LineParams:
    """The :class:`LineParams` of a line-bound configuration and the trimming parameters."""
    return LineParams(int(lines.min_points), int(lines.pairs_per_end),
                      float(lines.max_pair_sine), int(lines.robust_points),
                      float(trim_threshold), float(max_trim_fraction))


def laser_record(sensor: LaserSensor) -> LaserRecord:
    """The :class:`LaserRecord` of ``sensor`` (``β̃ = β + m_θ``; writeable C arrays)."""
    mx, my, mt = sensor.mount
    return LaserRecord(kernel_array(sensor.beam_angles + mt), float(mx), float(my))


def segment_table(world: WorldMap) -> SegmentTable:
    """The :class:`SegmentTable` of ``world``."""
    seg = world.segments
    p0 = np.ascontiguousarray(seg.p0, dtype=np.float64)
    p1 = np.ascontiguousarray(seg.p1, dtype=np.float64)
    return SegmentTable(p0, p1, np.minimum(p0, p1), np.maximum(p0, p1),
                        np.ascontiguousarray(seg.normal_angle, dtype=np.float64),
                        np.ascontiguousarray(seg.distance, dtype=np.float64))


def workspace_prior(A: FloatArray | None, b: FloatArray | None,
                    slabs: tuple[tuple[FloatArray, float, float], ...] = ()) -> WorkspacePrior:
    """A :class:`WorkspacePrior` from half-planes ``Ax ≤ b`` and slabs (None: no prior)."""
    if A is None or b is None:
        A2 = np.zeros((0, 2))
        b2 = np.zeros(0)
    else:
        A2 = np.ascontiguousarray(A, dtype=np.float64).reshape(-1, 2)
        b2 = np.ascontiguousarray(b, dtype=np.float64).reshape(-1)
    sa = np.ascontiguousarray([s[0] for s in slabs], dtype=np.float64).reshape(-1, 2)
    slo = np.ascontiguousarray([s[1] for s in slabs], dtype=np.float64).reshape(-1)
    shi = np.ascontiguousarray([s[2] for s in slabs], dtype=np.float64).reshape(-1)
    return WorkspacePrior(A2, b2, sa, slo, shi)


@njit(cache=True)
def gate_state(cx: float, cy: float, theta: float, p00: float, p01: float, p11: float,
               halfwidth: float, bearing_bound: float) -> GateState:
    """The :class:`GateState` of a consensus ``E(c, P) × [θ ± w]`` (the one builder).

    ``P = [[p00, p01], [p01, p11]]`` (symmetrized by the caller); ``bearing_bound`` is ε_β for
    the directed gate (negative: no beam-direction test). The estimator's gate
    (:func:`~.matching.gate_points`) and the batched pass of :mod:`setfusion.estimator.core`
    both build it here.
    """
    det = p00 * p11 - p01 * p01
    w = min(halfwidth, math.pi)
    tr2 = 0.5 * (p00 + p11)
    a_max = math.sqrt(tr2 + math.sqrt(0.25 * (p00 - p11) ** 2 + p01 * p01))  # √λ_max(P)
    h = min(w + bearing_bound, math.pi) if bearing_bound >= 0.0 else -1.0  # min(w + ε_β, π)
    return GateState(cx, cy, theta, p00, p01, p11, p11 / det, -p01 / det, p00 / det,  # Q = P⁻¹
                     a_max, 2.0 * math.sin(0.5 * w), h)
