"""Occupancy grids from laser scans at known poses, with ray-carved free space.

Each beam of a scan taken at the robot pose p is cast from the laser's pose ``L = p ⊕ mount``
along ``θ_L + β``. A returned beam of range ρ ends at ``E = L + ρ (cos, sin)(θ_L + β)``: the
cell holding E gets a **hit**, and every cell the beam crosses before it a **miss**. A beam
without return ends at the cap ``no_return_free_m`` (it says the space it crossed is free as far
as that, and nothing about a surface): misses only. The cells crossed are those of the integer
line from the laser's cell to the end's cell, one per step along its longer axis (Bresenham's
digital line; the end cell excluded), so a beam counts at most once in a cell.

A cell is then (:meth:`OccupancyCounts.trinary`)

* unknown when no beam reached it (``hits + misses = 0``);
* occupied when ``hits / (hits + misses) ≥ occupied_ratio`` (default 0.25: beams that graze a
  wall cell miss it far more often than they end in it);
* free otherwise.

The grid is written in ROS ``map_server`` format (:meth:`OccupancyCounts.write_ros_map`):
``map.pgm`` (binary PGM, occupied 0, free 254, unknown 205, the top row first) and ``map.yaml``
(``image``, ``mode: trinary``, ``resolution`` in metres, ``origin`` the lower-left corner of
the lower-left cell, ``negate: 0``, ``occupied_thresh: 0.65``, ``free_thresh: 0.196``), which
:func:`setfusion.world.rosmap.read_occupancy` reads back (205 is ``p = 0.196…``, neither free nor
occupied there: unknown). Scans are in inches, the grid in metres
(:data:`~setfusion.world.rosmap.INCHES_PER_METRE`).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

import numpy as np

from .._typing import ArrayLike, FloatArray, IntArray
from ..errors import ValidationError
from ..validation import as_float_array, check_positive
from .laser import Scan
from .odometry import compose_pose
from .rosmap import INCHES_PER_METRE, MAX_PIXELS

__all__ = ["OCCUPIED", "FREE", "UNKNOWN", "OccupancyCounts", "build_occupancy", "split_indices"]

OCCUPIED, FREE, UNKNOWN = 0, 254, 205
"""The trinary pixel values of ``map_server`` images."""
_CHUNK_CELLS = 4_000_000  # cells traversed per batch of scans (bounds the temporary arrays)


def split_indices(n: int, split: Literal["even", "odd", "all"]) -> IntArray:
    """The positions ``0 … n − 1`` a split selects: even, odd or all of them."""
    if split not in ("even", "odd", "all"):
        raise ValidationError(f"split: expected 'even', 'odd' or 'all', found {split!r}")
    start, step = {"even": (0, 2), "odd": (1, 2), "all": (0, 1)}[split]
    return np.arange(start, n, step, dtype=np.int64)


@dataclass(frozen=True, eq=False)
class OccupancyCounts:
    """Hit and miss counts of a grid (module docstring).

    Attributes
    ----------
    hits, misses : ndarray of int64, shape (H, W)
        Per cell, in image order: row 0 is the top row (largest y), column 0 the left.
    resolution : float
        Cell size (metres).
    origin : (float, float)
        Map-frame position (metres) of the lower-left corner of the lower-left cell.
    scans_used : int
        Scans that went into the counts.
    """

    hits: IntArray
    misses: IntArray
    resolution: float
    origin: tuple[float, float]
    scans_used: int

    def trinary(self, occupied_ratio: float = 0.25) -> np.ndarray:
        """The ``map_server`` image (uint8, (H, W)): occupied 0, free 254, unknown 205."""
        if not 0.0 < occupied_ratio <= 1.0:
            raise ValidationError(
                f"occupied_ratio: expected a number in (0, 1], found {occupied_ratio}")
        seen = self.hits + self.misses
        img = np.full(self.hits.shape, UNKNOWN, dtype=np.uint8)
        img[seen > 0] = FREE
        img[(self.hits > 0) & (self.hits >= occupied_ratio * seen)] = OCCUPIED  # h/(h+m) ≥ r
        return img

    def write_ros_map(self, directory: str | Path, *, occupied_ratio: float = 0.25) -> Path:
        """Write ``map.yaml`` and ``map.pgm`` into ``directory`` (made if needed); the YAML path."""
        from PIL import Image

        out = Path(directory)
        out.mkdir(parents=True, exist_ok=True)
        Image.fromarray(self.trinary(occupied_ratio), mode="L").save(out / "map.pgm")
        yaml_path = out / "map.yaml"
        yaml_path.write_text(
            "image: map.pgm\n"
            "mode: trinary\n"
            f"resolution: {self.resolution!r}\n"
            f"origin: [{self.origin[0]!r}, {self.origin[1]!r}, 0.0]\n"
            "negate: 0\n"
            "occupied_thresh: 0.65\n"
            "free_thresh: 0.196\n", encoding="utf-8")
        return yaml_path


def _beam_ends(scans: Sequence[Scan], poses: FloatArray, cap: float,
               ) -> tuple[FloatArray, FloatArray, np.ndarray]:
    """Laser positions (B, 2), beam ends (B, 2) and whether each beam returned (inches)."""
    starts, ends, hit = [], [], []
    for scan, pose in zip(scans, poses, strict=True):
        laser = compose_pose(pose, np.asarray(scan.mount))  # L = p ⊕ mount
        a = laser[2] + scan.angles  # θ_L + β
        rho = np.where(scan.valid, scan.ranges, cap)  # no return: free up to the cap
        ends.append(laser[:2] + rho[:, None] * np.stack([np.cos(a), np.sin(a)], axis=1))
        starts.append(np.broadcast_to(laser[:2], (a.shape[0], 2)))
        hit.append(scan.valid)
    return np.concatenate(starts), np.concatenate(ends), np.concatenate(hit)


def build_occupancy(
    scans: Sequence[Scan],
    poses: ArrayLike,
    *,
    resolution_m: float = 0.05,
    split: Literal["even", "odd", "all"] = "all",
    no_return_free_m: float = 5.0,
) -> OccupancyCounts:
    """Count hits and misses of scans taken at known robot poses (module docstring).

    Parameters
    ----------
    scans : sequence of Scan
        The scans (inches), in the log's order: ``split`` selects by position.
    poses : array_like, shape (len(scans), 3)
        The robot's pose at each scan (inches, radians); a row with NaN has no pose and its
        scan is not used.
    resolution_m : float
        Cell size (metres, > 0).
    split : {"even", "odd", "all"}
        Which scans to use, by position (:func:`split_indices`).
    no_return_free_m : float
        How far a beam without return carves free space (metres, ≥ 0).

    Raises
    ------
    ValidationError
        Bad arguments, no scan to use, or a grid of more than
        :data:`~setfusion.world.rosmap.MAX_PIXELS` cells.
    """
    p = as_float_array(poses, "poses")
    if p.shape != (len(scans), 3):
        raise ValidationError(
            f"poses: expected shape ({len(scans)}, 3) (one per scan), found {p.shape}")
    res_m = check_positive(resolution_m, "resolution_m")
    cap = check_positive(no_return_free_m, "no_return_free_m", strict=False) * INCHES_PER_METRE
    chosen = [int(i) for i in split_indices(len(scans), split) if np.isfinite(p[i]).all()]
    if not chosen:
        raise ValidationError(f"scans: expected at least one scan with a pose in split "
                              f"{split!r}, found none")
    cell = res_m * INCHES_PER_METRE  # inches per cell
    start, end, hit = _beam_ends([scans[i] for i in chosen], p[chosen], cap)
    lo = np.minimum(start.min(axis=0), end.min(axis=0))
    hi = np.maximum(start.max(axis=0), end.max(axis=0))
    origin = np.floor(lo / cell) - 1.0  # one cell of margin, on the cell lattice
    shape = (np.floor(hi / cell) + 2.0 - origin).astype(np.int64)  # (W, H)
    w, h = int(shape[0]), int(shape[1])
    if w * h > MAX_PIXELS:
        raise ValidationError(
            f"resolution_m: the scans span {w * res_m:.1f} x {h * res_m:.1f} m, expected at "
            f"most {MAX_PIXELS} cells, found {w} x {h}: use a coarser resolution")
    c0 = (np.floor(start / cell) - origin).astype(np.int64)  # cells (column, row from bottom)
    c1 = (np.floor(end / cell) - origin).astype(np.int64)
    hits = np.bincount(c1[hit, 1] * w + c1[hit, 0], minlength=w * h)
    misses = np.zeros(w * h, dtype=np.int64)
    d = c1 - c0
    steps = np.max(np.abs(d), axis=1)  # n = max(|Δc|, |Δr|): one cell per step
    bounds = np.searchsorted(np.cumsum(steps), np.arange(_CHUNK_CELLS, steps.sum() + 1,
                                                         _CHUNK_CELLS))
    for lo_b, hi_b in zip(np.r_[0, bounds], np.r_[bounds, len(steps)], strict=True):
        n = steps[lo_b:hi_b]
        beam = np.repeat(np.arange(lo_b, hi_b), n)
        k = np.arange(beam.shape[0]) - np.repeat(np.cumsum(n) - n, n)  # k = 0 … n − 1
        frac = k / steps[beam]
        col = c0[beam, 0] + np.floor(frac * d[beam, 0] + 0.5).astype(np.int64)  # c₀ + [k Δc/n]
        row = c0[beam, 1] + np.floor(frac * d[beam, 1] + 0.5).astype(np.int64)
        misses += np.bincount(row * w + col, minlength=w * h)
    flip = (slice(None, None, -1), slice(None))  # rows from the bottom -> image rows
    return OccupancyCounts(hits.reshape(h, w)[flip].copy(), misses.reshape(h, w)[flip].copy(),
                           res_m, (float(origin[0] * res_m), float(origin[1] * res_m)),
                           len(chosen))
