"""Distance fields of an occupancy grid, with sound bounds at every continuous point.

Convention. An occupancy grid is two boolean arrays ``occupied`` and ``free`` of shape
``(H, W)``; **row 0 is the lowest y** (the grid frame's ``v`` grows with the row index, ``u``
with the column index), cells are squares of side ``resolution`` (inches), and ``origin`` is the
map-frame position (inches) of the lower-left corner of cell ``(0, 0)``, the grid rotated by
``yaw`` about it (ROS ``map_server``'s origin pose). Cell ``(r, c)`` has its centre at
``o + R(yaw)·((c + ½)·res, (r + ½)·res)``. (ROS images have row 0 at the *top*:
:meth:`DistanceField.from_occupancy_grid` flips them.)

The fields. Each marked cell (occupied, or free) stands for a set of *seed* points: its centre
(``seeds="centres"``), or the ``s × s`` centres of its sub-cells when it is divided ``s`` times
per side (``seeds="cells"``: the cell's area sampled at spacing ``h = res/s``). ``D_occ(p)`` is
the distance from ``p`` to the nearest occupied seed, ``D_free(p)`` to the nearest free one
(``+∞`` when there is none). Every point of a marked cell lies within
:attr:`DistanceField.seed_gap` of one of its seeds — ``res/√2`` for centres, ``h/√2`` for
sub-cell centres — which is the part of a map error that comes from the raster. Both fields
are tabulated *exactly* (scipy's exact Euclidean distance transform) at the points of a
lattice of spacing ``h`` (the sub-cell centres; with ``seeds="centres"`` and odd ``s`` the cell
centres are lattice points).

Lemma (bounds at any point). ``D`` is 1-Lipschitz (a minimum of 1-Lipschitz functions
``p ↦ |p − c_j|``). Let ``ℓ(p)`` be the lattice point nearest ``p`` after clamping to the
lattice (inside the grid the lattice point of the sub-cell holding ``p``; outside, the lattice
point nearest the clamped position). Then for every ``p``

    D(ℓ(p)) − |p − ℓ(p)|  ≤  D(p)  ≤  D(ℓ(p)) + |p − ℓ(p)|.

Proof: the triangle inequality ``|D(p) − D(ℓ)| ≤ |p − ℓ|`` — it holds for any lattice point
``ℓ``, nearest or not, so clamping is sound; the nearest one only makes the bound tight:
``|p − ℓ(p)| ≤ h/√2`` inside the grid. ∎

Rounding. The tabulated values and the offset ``|p − ℓ(p)|`` are computed in float64 with a
relative error of a few units of ``2⁻⁵³`` of the magnitudes involved (coordinates, distances);
both bounds are widened by :func:`lattice_slack`, :data:`FIELD_SLACK_RTOL`
``× (|p_x| + |p_y| + scale)``, ``scale``
the sum of the grid's extent, the origin's magnitude and the largest finite tabulated distance,
which dominates those errors by more than two orders of magnitude. Notes in
``docs/qrelaxed.md``, "The distance field".
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, NamedTuple

import numpy as np
from numba import njit
from scipy.ndimage import distance_transform_edt

from .._numba import kernel_array
from .._typing import ArrayLike, BoolArray, FloatArray
from ..errors import ShapeError, ValidationError
from ..validation import check_finite_scalar, check_positive, check_shape

if TYPE_CHECKING:
    from .rosmap import OccupancyGrid

__all__ = ["FIELD_SLACK_RTOL", "MAX_LATTICE_POINTS", "DistanceField", "FieldTable",
           "lattice_lookup", "lattice_slack"]

FIELD_SLACK_RTOL: float = 1e-12
"""Relative slack of the field's bounds: ``≥ 300 × 32·2⁻⁵³``, 32 units of rounding being a
generous count of the operations between the inputs and a bound (frame change, lattice index,
offset, the tabulated square root)."""

MAX_LATTICE_POINTS: int = 40_000_000
"""Largest lattice (``H·W·s²`` points, two float64 tables: 640 MB) a field may tabulate."""


class FieldTable(NamedTuple):
    """The tabulated fields as the compiled kernels read them.

    Attributes
    ----------
    to_occupied, to_free : ndarray, shape (H·s, W·s)
        ``D_occ`` and ``D_free`` (inches) at the lattice points, row 0 lowest.
    origin_x, origin_y : float
        Map-frame position of the grid's lower-left corner (inches).
    cos_yaw, sin_yaw : float
        The grid frame's rotation.
    step, inv_step : float
        Lattice spacing ``h = resolution/s`` (inches) and ``1/h``.
    scale : float
        Magnitude scale of the rounding slack (see the module docstring).
    """

    to_occupied: FloatArray
    to_free: FloatArray
    origin_x: float
    origin_y: float
    cos_yaw: float
    sin_yaw: float
    step: float
    inv_step: float
    scale: float


@njit(cache=True, nogil=True)
def lattice_lookup(values: FloatArray, table: FieldTable, px: float,
                   py: float) -> tuple[float, float]:
    """``(D(ℓ(p)), |p − ℓ(p)|²)`` for a map-frame point ``p`` and one table's values.

    ``values`` is ``table.to_occupied`` or ``table.to_free``. With ``off = √(|p − ℓ(p)|²)``
    the field's bounds at ``p`` are ``value − off ≤ D(p) ≤ value + off`` (the lemma of the
    module docstring), before the rounding slack, which the caller adds
    (:func:`lattice_slack`). The square is returned so that a caller comparing
    ``value − off`` with a threshold may compare squares instead of taking a root.
    """
    dx = px - table.origin_x
    dy = py - table.origin_y
    u = (table.cos_yaw * dx + table.sin_yaw * dy) * table.inv_step  # R(−yaw)(p − o) / h
    v = (table.cos_yaw * dy - table.sin_yaw * dx) * table.inv_step
    j = int(min(max(np.floor(u), 0.0), values.shape[1] - 1.0))  # ℓ: (j + ½, i + ½)·h, clamped
    i = int(min(max(np.floor(v), 0.0), values.shape[0] - 1.0))
    ou = (u - (j + 0.5)) * table.step  # p − ℓ(p), grid frame
    ov = (v - (i + 0.5)) * table.step
    return values[i, j], ou * ou + ov * ov


@njit(cache=True, nogil=True)
def lattice_slack(table: FieldTable, px: float, py: float) -> float:
    """The rounding slack of :func:`lattice_lookup`'s bounds at ``p`` (module docstring)."""
    return FIELD_SLACK_RTOL * (abs(px) + abs(py) + table.scale)


@njit(cache=True, nogil=True)
def _bounds_batch(values: FloatArray, table: FieldTable, pts: FloatArray, lo: FloatArray,
                  hi: FloatArray) -> None:
    """``lo[k] ≤ D(pts[k]) ≤ hi[k]`` for every row (the lemma's two bounds)."""
    for k in range(pts.shape[0]):
        d, off2 = lattice_lookup(values, table, pts[k, 0], pts[k, 1])
        off = math.sqrt(off2) + lattice_slack(table, pts[k, 0], pts[k, 1])
        lo[k] = max(0.0, d - off)  # D(ℓ) − |p − ℓ|, and D ≥ 0
        hi[k] = d + off  # D(ℓ) + |p − ℓ|


def _check_mask(value: ArrayLike, name: str) -> BoolArray:
    arr = np.asarray(value)
    if arr.dtype != np.bool_:
        raise ValidationError(f"{name}: expected a boolean array, found dtype {arr.dtype}")
    if arr.ndim != 2 or min(arr.shape) < 1:
        raise ShapeError(f"{name}: expected shape (H, W) with H, W >= 1, found {arr.shape}")
    return arr


def _tabulate(mask: BoolArray, s: int, step: float, whole_cells: bool) -> FloatArray:
    """Exact distance from every lattice point to the nearest seed of a ``True`` cell."""
    h, w = mask.shape
    if not mask.any():
        return np.full((h * s, w * s), math.inf)
    if whole_cells:  # every sub-cell centre of a marked cell is a seed
        seeds = ~np.repeat(np.repeat(mask, s, axis=0), s, axis=1)
    else:
        seeds = np.ones((h * s, w * s), dtype=bool)  # EDT: distance to the nearest False point
        seeds[s // 2::s, s // 2::s][mask] = False  # the cell centres are lattice points (s odd)
    out: FloatArray = distance_transform_edt(seeds, sampling=step).astype(np.float64)
    return out


class DistanceField:
    """Distances to an occupancy grid's occupied and free cell centres, bounded everywhere.

    Parameters
    ----------
    occupied, free : ndarray of bool, shape (H, W)
        The occupied and the free cells, **row 0 the lowest y** (module docstring). A cell may
        be neither (unknown); it may not be both.
    resolution : float
        Cell size (inches, > 0).
    origin : (float, float)
        Map-frame position of the lower-left corner of cell ``(0, 0)`` (inches).
    yaw : float
        Rotation of the grid about ``origin`` (radians; 0 for an axis-aligned grid).
    subdivision : int
        ``s ≥ 1`` (odd with ``seeds="centres"``): the fields are tabulated on an ``s × s``
        lattice per cell, so the bounds' looseness ``|p − ℓ(p)|`` is at most
        ``resolution/(s√2)`` inside the grid.
    seeds : {"centres", "cells"}
        What a marked cell stands for: its centre, or its whole area sampled at the lattice
        (module docstring); :attr:`seed_gap` is then ``resolution/√2`` or
        ``resolution/(s√2)``.

    Raises
    ------
    ShapeError, ValidationError
        Naming the argument: a mask that is not a 2-D boolean array, masks of different shapes,
        a cell both occupied and free, a bad resolution, origin, yaw or subdivision, or a
        lattice of more than :data:`MAX_LATTICE_POINTS` points.

    Notes
    -----
    The lemma of the module docstring; ``docs/qrelaxed.md``, "The distance field".
    """

    def __init__(self, occupied: ArrayLike, free: ArrayLike, resolution: float,
                 origin: ArrayLike, *, yaw: float = 0.0, subdivision: int = 1,
                 seeds: str = "centres") -> None:
        occ = _check_mask(occupied, "occupied")
        fr = _check_mask(free, "free")
        if fr.shape != occ.shape:
            raise ShapeError(f"free: expected the shape of occupied {occ.shape}, found {fr.shape}")
        both = int(np.count_nonzero(occ & fr))
        if both:
            raise ValidationError(
                f"occupied, free: expected no cell both occupied and free, found {both}")
        res = check_positive(resolution, "resolution")
        o = check_shape(origin, (2,), "origin")
        yw = check_finite_scalar(yaw, "yaw")
        if seeds not in ("centres", "cells"):
            raise ValidationError(f"seeds: expected 'centres' or 'cells', found {seeds!r}")
        whole = seeds == "cells"
        if isinstance(subdivision, bool) or not isinstance(subdivision, int | np.integer) or (
                subdivision < 1 or (not whole and subdivision % 2 == 0)):
            what = "an integer >= 1" if whole else "an odd integer >= 1 (seeds 'centres')"
            raise ValidationError(f"subdivision: expected {what}, found {subdivision!r}")
        s = int(subdivision)
        h, w = occ.shape
        if h * w * s * s > MAX_LATTICE_POINTS:
            raise ValidationError(
                f"subdivision: expected at most {MAX_LATTICE_POINTS} lattice points, found "
                f"{h} x {w} cells x {s}^2 = {h * w * s * s}")
        self.occupied: BoolArray = occ.copy()
        self.free: BoolArray = fr.copy()
        self.resolution = res
        self.origin = (float(o[0]), float(o[1]))
        self.yaw = yw
        self.subdivision = s
        self.seeds = seeds
        step = res / s
        to_occ = _tabulate(occ, s, step, whole)
        to_free = _tabulate(fr, s, step, whole)
        finite = [float(t.max()) for t in (to_occ, to_free) if np.isfinite(t).all()]
        scale = (abs(o[0]) + abs(o[1]) + (h + w) * res + max(finite, default=0.0))
        for t in (to_occ, to_free):
            t.setflags(write=False)
        self.table = FieldTable(kernel_array(to_occ), kernel_array(to_free), float(o[0]),
                                float(o[1]), math.cos(yw), math.sin(yw), step, 1.0 / step,
                                float(scale))

    @classmethod
    def from_occupancy_grid(cls, grid: OccupancyGrid, *, subdivision: int = 1,
                            seeds: str = "centres") -> DistanceField:
        """The field of a ROS map read by :func:`setfusion.world.rosmap.read_occupancy`.

        Parameters
        ----------
        grid : OccupancyGrid
            Metres, image row 0 at the top; its cells are free or not free.
        subdivision, seeds
            As for the constructor.

        Returns
        -------
        DistanceField
            In inches, rows flipped (row 0 lowest). Every cell that is not known free counts as
            occupied: ``OccupancyGrid`` keeps unknown and occupied together. That is sound for
            the q-relaxed test (more occupied centres only make ``D_occ`` smaller, so every
            beam consistent with the true map stays consistent), at the cost of accepting
            endpoints in unknown space.
        """
        from .rosmap import INCHES_PER_METRE, OccupancyGrid

        if not isinstance(grid, OccupancyGrid):
            raise ValidationError(
                f"grid: expected an OccupancyGrid, found {type(grid).__name__}")
        free = grid.free[::-1, :]  # image row 0 is the top; ours is the bottom
        ox, oy, yaw = grid.origin
        return cls(~free, free.copy(), grid.resolution * INCHES_PER_METRE,
                   (ox * INCHES_PER_METRE, oy * INCHES_PER_METRE), yaw=yaw,
                   subdivision=subdivision, seeds=seeds)

    @property
    def shape(self) -> tuple[int, int]:
        """``(H, W)``, the grid's cells."""
        return (int(self.occupied.shape[0]), int(self.occupied.shape[1]))

    @property
    def seed_gap(self) -> float:
        """The farthest a point of a marked cell lies from its nearest seed (inches).

        ``resolution/√2`` (seeds ``"centres"``) or ``resolution/(s√2)`` (``"cells"``): a map
        error ``ε_map`` for a surface inside an occupied cell is at least this.
        """
        return (self.resolution / self.subdivision if self.seeds == "cells"
                else self.resolution) / math.sqrt(2.0)

    def extent(self) -> tuple[float, float, float, float]:
        """``(x_min, x_max, y_min, y_max)``: the map-frame bounding box of the grid (inches)."""
        h, w = self.shape
        c, s = self.table.cos_yaw, self.table.sin_yaw
        corners = np.array([[0.0, 0.0], [w, 0.0], [0.0, h], [w, h]]) * self.resolution
        xs = self.origin[0] + c * corners[:, 0] - s * corners[:, 1]  # o + R(yaw)(u, v)
        ys = self.origin[1] + s * corners[:, 0] + c * corners[:, 1]
        pad = FIELD_SLACK_RTOL * self.table.scale  # the corners' rounding
        return (float(xs.min()) - pad, float(xs.max()) + pad, float(ys.min()) - pad,
                float(ys.max()) + pad)

    def _bounds(self, values: FloatArray, points: ArrayLike) -> tuple[FloatArray, FloatArray]:
        p = check_shape(points, (None, 2), "points")
        p = kernel_array(p)
        lo = np.empty(p.shape[0])
        hi = np.empty(p.shape[0])
        _bounds_batch(values, self.table, p, lo, hi)
        return lo, hi

    def occupied_bounds(self, points: ArrayLike) -> tuple[FloatArray, FloatArray]:
        """Sound bounds ``lo ≤ D_occ(p) ≤ hi`` at map-frame points (inches), shape (N, 2).

        ``lo`` is clipped at 0; ``+∞`` both when the grid has no occupied cell.
        """
        return self._bounds(self.table.to_occupied, points)

    def free_bounds(self, points: ArrayLike) -> tuple[FloatArray, FloatArray]:
        """Sound bounds ``lo ≤ D_free(p) ≤ hi`` at map-frame points (inches), shape (N, 2)."""
        return self._bounds(self.table.to_free, points)

    def __repr__(self) -> str:
        h, w = self.shape
        return (f"DistanceField({h} x {w} cells of {self.resolution:g} in, origin "
                f"{self.origin}, yaw {self.yaw:g}, subdivision {self.subdivision}, "
                f"seeds {self.seeds!r})")
