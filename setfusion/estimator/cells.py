"""Cell sets: sets of poses as unions of the cells of a regular grid over ``(x, y, θ)``.

The beam set's global start carries one (:mod:`setfusion.estimator.beams`;
``docs/real_data.md``, "The global start"). A set of poses spread over a building, several
places with any heading, is held exactly at the grid's resolution: no hull of boxes, no
merging, so it shrinks scan after scan as the scans cut it, where a bound of merged boxes grows.

The grid
--------
Cell ``(i, j, k)`` of the grid ``(x₀, y₀, c, n_x, n_y, n_θ)`` is the box

    [x₀ + i·c, x₀ + (i + 1)·c] × [y₀ + j·c, y₀ + (j + 1)·c] × [−π + k·c_θ, −π + (k + 1)·c_θ],

``c_θ = 2π/n_θ``. The face between two neighbours is computed by the same float expression on
both sides, so the cells cover the grid's box with no gap, and the heading cells cover a full
turn. A cell set is a boolean array over the grid; the set is the union of its live cells.

The operations, each sound
--------------------------
*Cover* (:meth:`CellGrid.cover`). The cells marked for a box ``B`` are those with

    ⌊(x_lo − x₀)/c − η⌋ ≤ i ≤ ⌊(x_hi − x₀)/c + η⌋,  likewise ``j``,
    ⌊(θ_lo + π)/c_θ − η⌋ ≤ k ≤ ⌊(θ_hi + π)/c_θ + η⌋  (modulo ``n_θ``; all when ``n_θ`` or more),

``η = 10⁻⁹``. A pose ``p`` of ``B`` lies in cell ``⌊(p − x₀)/c⌋`` of each axis (its float
quotient errs by a few ulps of a number below ``2²⁰``, far less than ``η``), and ``x_lo ≤ p ≤
x_hi`` puts that index in the range. A heading is taken modulo 2π, as the cells are. The part
of ``B`` outside the grid's box is dropped: the grid is built over the search region, which
holds the pose by assumption. ∎

*Moving by odometry.* Each live cell is a box; the box lemma
(:func:`setfusion.estimator.beams.propagate_boxes`) gives a box holding every ``X ⊕ u``, and
the cover of those boxes holds them.

*Cutting by a scan* (:func:`cut`). Each live cell is one box of the q-relaxed test
(:func:`setfusion.fusion.qrelaxed.qrelaxed_paving`, the cells as leaves): a discarded cell
holds no pose of ``S_q``. Blocks of ``b × b × b`` cells are tested first; a discarded block
holds no pose of ``S_q`` either, so its cells are dropped untested, and an inner block (wholly
inside ``S_q``) keeps its live cells untested. A kept box is identified with its cell by its
centre, which lies half a cell from every face.

*Bounding* (:meth:`CellSet.bound`). The minimum-area ellipse of the live cells' corners — of the
first and last live cell of each row ``j``, which have the same convex hull — × the smallest
arc holding the heading cells that have a live cell. Both hold every live cell, so the bound
holds the set.

Notes
-----
Paper, section 3 (the consensus holds the pose); ``docs/qrelaxed.md`` for the test of a box.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass

import numpy as np
from numba import njit

from .._typing import ArrayLike, BoolArray, FloatArray, IntArray
from ..errors import ValidationError
from ..fusion.qrelaxed import BoxKind, PavingResult, arc_hull, paving_bound
from ..sets import TWO_PI
from ..validation import check_positive, check_shape
from .state import Consensus

__all__ = ["CellGrid", "CellSet", "CutResult", "Test", "cut"]

COVER_SLACK = 1e-9
"""``η`` of the cover (in cells): far above the rounding of a cell index's quotient."""

MAX_CELLS = 1 << 28
"""Most cells in a grid (a boolean array of 256 MiB)."""

_MAX_SIDE = 1 << 20  # most cells along one axis: keeps the quotients' rounding below η
_CHUNK = 1 << 20  # cells per box array handed to a test or the box lemma
_LEAF_RTOL = 1e-6  # a cell's box is a leaf of the test: its sides are below (1 + this) × c


@dataclass(frozen=True)
class CellGrid:
    """A regular grid over ``(x, y, θ)`` (module docstring).

    Attributes
    ----------
    x0, y0 : float
        The grid's lower corner (in).
    cell : float
        The side of a cell in ``x`` and ``y`` (in, > 0).
    nx, ny, nt : int
        Cells along ``x``, ``y`` and the heading; the heading cells are ``2π/nt`` wide from
        ``−π``.
    """

    x0: float
    y0: float
    cell: float
    nx: int
    ny: int
    nt: int

    def __post_init__(self) -> None:
        for name in ("x0", "y0"):
            v = getattr(self, name)
            if not math.isfinite(v):
                raise ValidationError(f"{name}: expected a finite number, found {v!r}")
        check_positive(self.cell, "cell")
        for name in ("nx", "ny", "nt"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or not 1 <= v <= _MAX_SIDE:
                raise ValidationError(f"{name}: expected an integer in [1, {_MAX_SIDE}], "
                                      f"found {v!r}")
        n = self.nx * self.ny * self.nt
        if n > MAX_CELLS:
            raise ValidationError(f"cells: expected at most {MAX_CELLS} cells, found "
                                  f"{self.nx} × {self.ny} × {self.nt} = {n}; use larger cells")

    @classmethod
    def over(cls, box: ArrayLike, cell: float, cell_theta: float) -> CellGrid:
        """The grid of cells of side ``cell`` and about ``cell_theta`` covering ``box``.

        ``box`` is ``(x_lo, x_hi, y_lo, y_hi)`` (in); the heading cells are ``2π/n`` wide with
        ``n = max(1, round(2π/cell_theta))``.
        """
        b = check_shape(box, (4,), "box")
        c = check_positive(cell, "cell")
        ct = check_positive(cell_theta, "cell_theta")
        if not (np.isfinite(b).all() and b[1] > b[0] and b[3] > b[2]):
            raise ValidationError(f"box: expected finite x_lo < x_hi, y_lo < y_hi, found "
                                  f"{b.tolist()}")
        nx = max(1, math.ceil((b[1] - b[0]) / c))
        ny = max(1, math.ceil((b[3] - b[2]) / c))
        nt = max(1, round(TWO_PI / ct))
        return cls(float(b[0]), float(b[2]), float(c), int(nx), int(ny), int(nt))

    @property
    def cell_theta(self) -> float:
        """The heading side of a cell, ``2π/nt`` (rad)."""
        return TWO_PI / self.nt

    @property
    def shape(self) -> tuple[int, int, int]:
        """``(nx, ny, nt)``."""
        return (self.nx, self.ny, self.nt)

    def boxes(self, flat: IntArray, block: int = 1) -> FloatArray:
        """The boxes ``(M, 6)`` of cells (``block = 1``) or of blocks of ``block³`` cells.

        ``flat`` indexes the grid of cells, or with ``block > 1`` the grid of blocks
        (``⌈n/block⌉`` along each axis; a block at the grid's edge reaches past it).
        """
        shape = self.shape if block == 1 else self.block_shape(block)
        i, j, k = np.unravel_index(np.asarray(flat, dtype=np.int64), shape)
        c, ct = self.cell, self.cell_theta
        return np.stack([self.x0 + (block * i) * c, self.x0 + (block * (i + 1)) * c,
                         self.y0 + (block * j) * c, self.y0 + (block * (j + 1)) * c,
                         -math.pi + (block * k) * ct, -math.pi + (block * (k + 1)) * ct], axis=1)

    def block_shape(self, block: int) -> tuple[int, int, int]:
        """Blocks of ``block³`` cells along each axis."""
        return (-(-self.nx // block), -(-self.ny // block), -(-self.nt // block))

    def index_of(self, boxes: FloatArray, block: int = 1) -> IntArray:
        """The flat index of the cell (or block) whose own box each row of ``boxes`` is."""
        c, ct = block * self.cell, block * self.cell_theta
        shape = self.shape if block == 1 else self.block_shape(block)
        i = np.floor((0.5 * (boxes[:, 0] + boxes[:, 1]) - self.x0) / c).astype(np.int64)
        j = np.floor((0.5 * (boxes[:, 2] + boxes[:, 3]) - self.y0) / c).astype(np.int64)
        k = np.floor((0.5 * (boxes[:, 4] + boxes[:, 5]) + math.pi) / ct).astype(np.int64)
        return np.ravel_multi_index((i, j, k), shape)

    def cover(self, boxes: FloatArray, out: BoolArray) -> None:
        """Mark in ``out`` (``shape``) each cell meeting a row of ``boxes`` (module docstring)."""
        if boxes.shape[0]:
            _cover(np.ascontiguousarray(boxes, dtype=np.float64), self.x0, self.y0, self.cell,
                   self.cell_theta, out)


@njit(cache=True, nogil=True)
def _cover(boxes: FloatArray, x0: float, y0: float, c: float, ct: float,
           out: BoolArray) -> None:  # pragma: no cover - compiled
    nx, ny, nt = out.shape
    eta = COVER_SLACK
    for r in range(boxes.shape[0]):
        i0 = max(0, int(math.floor((boxes[r, 0] - x0) / c - eta)))  # ⌊(x_lo − x₀)/c − η⌋
        i1 = min(nx - 1, int(math.floor((boxes[r, 1] - x0) / c + eta)))  # ⌊(x_hi − x₀)/c + η⌋
        j0 = max(0, int(math.floor((boxes[r, 2] - y0) / c - eta)))
        j1 = min(ny - 1, int(math.floor((boxes[r, 3] - y0) / c + eta)))
        k0 = int(math.floor((boxes[r, 4] + math.pi) / ct - eta))
        k1 = int(math.floor((boxes[r, 5] + math.pi) / ct + eta))
        if k1 - k0 + 1 >= nt:  # a full turn: every heading cell
            k0 = 0
            k1 = nt - 1
        for i in range(i0, i1 + 1):
            for j in range(j0, j1 + 1):
                for k in range(k0, k1 + 1):
                    out[i, j, k % nt] = True  # headings modulo 2π (Python's % on ints)


@dataclass(frozen=True, eq=False)  # an array: compared by identity
class CellSet:
    """The union of the live cells of a grid (module docstring).

    Attributes
    ----------
    grid : CellGrid
        The grid.
    live : ndarray of bool, shape ``grid.shape``
        The live cells (read-only).
    """

    grid: CellGrid
    live: BoolArray

    def __post_init__(self) -> None:
        if self.live.shape != self.grid.shape or self.live.dtype != np.bool_:
            raise ValidationError(f"live: expected a bool array of shape {self.grid.shape}, "
                                  f"found {self.live.dtype} {self.live.shape}")
        self.live.setflags(write=False)

    @classmethod
    def full(cls, grid: CellGrid) -> CellSet:
        """Every cell of ``grid``."""
        return cls(grid, np.ones(grid.shape, dtype=np.bool_))

    @classmethod
    def covering(cls, grid: CellGrid, boxes: Iterable[FloatArray]) -> CellSet:
        """The cells meeting any of the boxes (given in chunks)."""
        out = np.zeros(grid.shape, dtype=np.bool_)
        for b in boxes:
            grid.cover(b, out)
        return cls(grid, out)

    @property
    def count(self) -> int:
        """Live cells."""
        return int(np.count_nonzero(self.live))

    def chunks(self, size: int = _CHUNK) -> Iterator[FloatArray]:
        """The live cells' boxes, ``size`` at a time."""
        flat = np.flatnonzero(self.live)
        for s in range(0, flat.shape[0], size):
            yield self.grid.boxes(flat[s:s + size])

    def contains(self, pose: ArrayLike) -> bool:
        """Whether ``pose = (x, y, θ)`` lies in a live cell (a cell's faces belong to it)."""
        p = check_shape(pose, (3,), "pose")
        g = self.grid
        ranges = []
        for v, lo, side, n in ((p[0], g.x0, g.cell, g.nx), (p[1], g.y0, g.cell, g.ny),
                               ((p[2] + math.pi) % TWO_PI - math.pi, -math.pi, g.cell_theta,
                                g.nt)):
            u = (v - lo) / side
            ranges.append(range(max(0, math.floor(u - COVER_SLACK)),
                                min(n - 1, math.floor(u + COVER_SLACK)) + 1))
        return any(self.live[i, j, k] for i in ranges[0] for j in ranges[1] for k in ranges[2])

    def bound(self) -> Consensus:
        """Ellipse × arc holding every live cell (module docstring; at least one cell)."""
        g = self.grid
        rows = np.any(self.live, axis=2)  # (nx, ny): the footprint
        js = np.flatnonzero(rows.any(axis=0))
        if js.shape[0] == 0:
            raise ValidationError("cells: expected at least one live cell, found none")
        first = np.argmax(rows[:, js], axis=0)  # per row j, its first and last live i
        last = g.nx - 1 - np.argmax(rows[::-1, js], axis=0)
        i = np.concatenate([first, last])
        j = np.concatenate([js, js])
        c = g.cell
        xy = np.stack([g.x0 + i * c, g.x0 + (i + 1) * c, g.y0 + j * c, g.y0 + (j + 1) * c,
                       np.zeros(i.shape), np.zeros(i.shape)], axis=1)
        ks = np.flatnonzero(np.any(self.live, axis=(0, 1)))
        ct = g.cell_theta
        arc = arc_hull(-math.pi + ks * ct, -math.pi + (ks + 1) * ct)
        return Consensus(paving_bound(xy).location, arc)


def _cells_of(blocks: BoolArray, block: int, shape: tuple[int, int, int]) -> BoolArray:
    """The cells of the marked blocks (``block³`` cells each), clipped to the grid."""
    cells = blocks.repeat(block, axis=0).repeat(block, axis=1).repeat(block, axis=2)
    return cells[:shape[0], :shape[1], :shape[2]]


@dataclass(frozen=True)
class CutResult:
    """What a scan's test left of a cell set (:func:`cut`).

    Attributes
    ----------
    cells : CellSet
        The live cells that the test did not discard.
    evaluations : int
        Boxes tested (blocks and cells).
    fewest_bad : int or None
        The fewest bad beams at a pose the tests certified
        (:attr:`setfusion.fusion.qrelaxed.PavingResult.fewest_bad`), over every test.
    """

    cells: CellSet
    evaluations: int
    fewest_bad: int | None


Test = Callable[[FloatArray, float, float], PavingResult]
"""A box test: ``test(boxes, min_xy, min_theta)``, the q-relaxed paving of the boxes."""


def cut(cells: CellSet, test: Test, block: int = 4) -> CutResult:
    """The live cells of ``cells`` that ``test`` does not discard (module docstring).

    ``test`` is called with box arrays and the leaf sizes that make each box a leaf (one
    evaluation each): first the blocks of ``block³`` cells holding a live cell, then the live
    cells of the blocks it kept but did not find inner.
    """
    g = cells.grid
    live = cells.live
    evaluations = 0
    fewest: int | None = None

    def run(boxes: FloatArray, side: float, side_theta: float) -> PavingResult:
        nonlocal evaluations, fewest
        res = test(boxes, side * (1.0 + _LEAF_RTOL), side_theta * (1.0 + _LEAF_RTOL))
        evaluations += res.evaluations
        if res.fewest_bad is not None and (fewest is None or res.fewest_bad < fewest):
            fewest = res.fewest_bad
        return res

    kept = np.zeros(g.shape, dtype=np.bool_)
    if block > 1:
        bs = g.block_shape(block)
        padded = np.zeros(tuple(n * block for n in bs), dtype=np.bool_)
        padded[:g.nx, :g.ny, :g.nt] = live
        occupied = padded.reshape(bs[0], block, bs[1], block, bs[2], block).any(axis=(1, 3, 5))
        open_blocks = np.zeros(bs, dtype=np.bool_)
        inner = np.zeros(bs, dtype=np.bool_)
        flat = np.flatnonzero(occupied)
        for s in range(0, flat.shape[0], _CHUNK):
            res = run(g.boxes(flat[s:s + _CHUNK], block), block * g.cell,
                      block * g.cell_theta)
            if res.kept:
                idx = g.index_of(res.boxes, block)
                is_inner = res.kinds == BoxKind.INNER  # every pose of it is in S_q
                inner.flat[idx[is_inner]] = True
                open_blocks.flat[idx[~is_inner]] = True
        kept |= _cells_of(inner, block, g.shape) & live
        todo = _cells_of(open_blocks, block, g.shape) & live
    else:
        todo = live
    flat = np.flatnonzero(todo)
    for s in range(0, flat.shape[0], _CHUNK):
        res = run(g.boxes(flat[s:s + _CHUNK]), g.cell, g.cell_theta)
        if res.kept:
            kept.flat[g.index_of(res.boxes)] = True
    return CutResult(CellSet(g, kept), evaluations, fewest)
