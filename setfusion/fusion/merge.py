"""Intersect parallel strips before an ellipsoidal fusion.

Why. The intersection of strips with parallel (or antiparallel) normals is itself a strip, and
computing it is exact, whereas fusing them one after the other is not: the minimum-area ellipse
of ``E ∩ {strip}`` for a thin strip is ~√2 times longer along the strip than ``E`` (the
minimum-area ellipse of a thin rectangle), so two parallel strips fused sequentially cost that
factor twice (×2 per cycle) where their intersection, fused once, costs it once (×√2). In the
paper map's corridor (area A) the laser sees two x-parallel walls (normals +y and −y) at every
pose, so this matters at every cycle.

The merge. Strips are grouped in input order: the first strip ``r`` of a group is its
*representative*; a later strip ``k`` joins it when its unit normal is parallel or antiparallel
to ``r``'s, ``|sin ∠(a_r, a_k)| ≤ angle_tol``. Strip ``k`` is expressed in ``a_r``::

    λ = sign(a_rᵀa_k)·‖a_r‖/‖a_k‖,   D = a_r − λ a_k            (so a_rᵀx = λ a_kᵀx + Dᵀx)
    λ a_kᵀx ∈ [λ lo_k, λ hi_k]  (λ > 0)   or   [λ hi_k, λ lo_k]  (λ < 0: lo/hi swap)
    Dᵀx ∈ [Dᵀc − √(DᵀPD), Dᵀc + √(DᵀPD)]   for x ∈ E(c, P)

and the group's interval is the intersection of its members' intervals. When ``a_k = ±a_r``
exactly, ``D = 0``, ``|λ| = 1`` and the merge is exact. Otherwise the term ``Dᵀx`` (of size
``≤ ‖a_r‖·angle_tol`` times the ellipse's extent) widens the interval so that the merged strip
still contains ``E ∩ strips`` (sound over the ellipse; a few ulps are added for the rounding of
the conversion). This widening needs the ellipse; without one (``ellipsoid=None``) only strips
whose normals are exactly equal or opposite vectors are merged.

Two members whose intervals are disjoint make the intersection empty (an inconsistency): the
result is then ``empty`` and names the two input strips (the one with the largest lower bound
and the one with the smallest upper bound). A group whose interval degenerates to a single value
(``lo = hi``, the strips touching) is stored one ulp wider on each side (a strip has positive
width), which still contains it.

:func:`merge_parallel_strips` works on :class:`~setfusion.sets.Strip` objects (any dimension);
:func:`merge_parallel_strips_batch` on the arrays of
:func:`~setfusion.fusion.closed_form.sequential_cuts_batch` (2-D, many ellipses at once, the
same arithmetic, compiled).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numba import njit

from .._numba import kernel_array
from .._typing import ArrayLike, BoolArray, FloatArray, IntArray
from ..errors import ShapeError, ValidationError
from ..sets import Ellipsoid, Strip
from ..tolerances import PARALLEL_STRIP_TOL
from .result import FusionResult, FusionStatus

__all__ = [
    "MergedStripArrays",
    "MergedStrips",
    "merge_parallel_strips",
    "merge_parallel_strips_batch",
]

_ROUND_PAD = 4.0 * np.finfo(np.float64).eps  # relative rounding pad of a converted bound


_FAST_PATH_MARGIN = 1e-9
"""Margin on cos² in the no-parallel-pair fast path: pairs within it of the tolerance take the
full (exact) merge, so rounding in ``U @ Uᵀ`` can never skip a merge the kernel would make."""


# ----------------------------------------------------------------------------- kernel
@njit(cache=True)
def _merge_row(A, lo, hi, active, c, P, use_ellipse, tol, out_lo, out_hi, out_active,
               group, pair):  # pragma: no cover - compiled
    """Merge the strips ``lo ≤ A[j]ᵀx ≤ hi`` of one row (see the module docstring).

    Writes the merged bounds at each representative's index (``out_active`` False for the
    members merged into an earlier strip), ``group[j]`` = the representative of strip j (−1 if
    inactive), and on emptiness ``pair`` = the two disjoint strips. Returns True when empty.
    """
    M, n = A.shape
    for j in range(M):
        group[j] = -1
        out_active[j] = False
        out_lo[j] = lo[j]
        out_hi[j] = hi[j]
    pair[0] = -1
    pair[1] = -1
    for r in range(M):
        if not active[r] or group[r] >= 0:
            continue
        group[r] = r
        out_active[r] = True
        nr = 0.0
        for i in range(n):
            nr += A[r, i] * A[r, i]
        nr = math.sqrt(nr)  # ‖a_r‖
        g_lo = lo[r]
        g_hi = hi[r]
        i_lo = r
        i_hi = r
        for k in range(r + 1, M):
            if not active[k] or group[k] >= 0:
                continue
            nk = 0.0
            dot = 0.0
            for i in range(n):
                nk += A[k, i] * A[k, i]
                dot += A[r, i] * A[k, i]
            nk = math.sqrt(nk)
            cos = dot / (nr * nk)  # a_rᵀa_k / (‖a_r‖‖a_k‖)
            s2 = 0.0
            for i in range(n):
                t = A[k, i] / nk - cos * A[r, i] / nr  # u_k − cos·u_r
                s2 += t * t
            if math.sqrt(s2) > tol:  # |sin ∠(a_r, a_k)| > tol: not parallel
                continue
            sgn = 1.0 if cos > 0.0 else -1.0
            same = True  # a_k = ±a_r exactly?
            for i in range(n):
                if A[k, i] != sgn * A[r, i]:
                    same = False
            if not same and not use_ellipse:
                continue
            lam = sgn if same else sgn * nr / nk  # λ = sign·‖a_r‖/‖a_k‖
            if lam > 0.0:
                k_lo = lam * lo[k]  # λ a_kᵀx ∈ [λ lo_k, λ hi_k]
                k_hi = lam * hi[k]
            else:
                k_lo = lam * hi[k]  # λ < 0: the bounds swap
                k_hi = lam * lo[k]
            if not same:
                off = 0.0
                q = 0.0
                for i in range(n):
                    d_i = A[r, i] - lam * A[k, i]  # D = a_r − λ a_k
                    off += d_i * c[i]
                    for j in range(n):
                        q += d_i * P[i, j] * (A[r, j] - lam * A[k, j])
                w = math.sqrt(max(q, 0.0))  # √(DᵀPD)
                if math.isfinite(k_lo):  # + Dᵀx ≥ Dᵀc − √(DᵀPD), with a rounding pad
                    k_lo = k_lo + off - w - _ROUND_PAD * (abs(k_lo) + abs(off) + w)
                if math.isfinite(k_hi):
                    k_hi = k_hi + off + w + _ROUND_PAD * (abs(k_hi) + abs(off) + w)
            group[k] = r
            if k_lo > g_lo:
                g_lo = k_lo
                i_lo = k
            if k_hi < g_hi:
                g_hi = k_hi
                i_hi = k
        if g_lo > g_hi:  # disjoint parallel strips
            pair[0] = min(i_lo, i_hi)
            pair[1] = max(i_lo, i_hi)
            return True
        if g_lo == g_hi:  # touching: one ulp either side (a strip has positive width)
            g_lo = np.nextafter(g_lo, -np.inf)
            g_hi = np.nextafter(g_hi, np.inf)
        out_lo[r] = g_lo
        out_hi[r] = g_hi
    return False


@njit(cache=True)
def _merge_batch(A, lo, hi, active, C, P, use_ellipse, tol, out_lo, out_hi, out_active, group,
                 pair, empty):  # pragma: no cover - compiled
    # use_ellipse is an argument, not the constant True: a literal would compile a second
    # _merge_row beside the one merge_parallel_strips calls
    for b in range(A.shape[0]):
        empty[b] = _merge_row(A[b], lo[b], hi[b], active[b], C[b], P[b], use_ellipse, tol,
                              out_lo[b], out_hi[b], out_active[b], group[b], pair[b])


# ----------------------------------------------------------------------------- results
@dataclass(frozen=True)
class MergedStrips:
    """Parallel strips intersected (result of :func:`merge_parallel_strips`).

    Attributes
    ----------
    strips : tuple of Strip
        The merged strips, in the order of their first member (each has its first member's
        normal); empty when :attr:`empty`.
    groups : tuple of tuple of int
        For each merged strip, the indices of the input strips it came from (ascending).
    n_input : int
        Number of input strips.
    empty : bool
        Two parallel strips are disjoint (within the ellipse, when one was given): their
        intersection, hence the fused set, is empty.
    disjoint : tuple of (int, int) or None
        The two disjoint input strips when :attr:`empty`, else None.
    widened : bool
        Whether some interval was widened to cover non-identical normals (see the module
        docstring); False means the merge is exact.
    """

    strips: tuple[Strip, ...]
    groups: tuple[tuple[int, ...], ...]
    n_input: int
    empty: bool = False
    disjoint: tuple[int, int] | None = None
    widened: bool = False

    @property
    def merged(self) -> bool:
        """Whether some strips were merged (fewer strips than inputs)."""
        return self.empty or len(self.strips) < self.n_input

    @property
    def group_of(self) -> tuple[int, ...]:
        """For each input strip, the index of the merged strip that contains it."""
        out = [-1] * self.n_input
        for g, members in enumerate(self.groups):
            for i in members:
                out[i] = g
        return tuple(out)

    def describe(self) -> str:
        """The non-trivial groups, e.g. ``"merged strip 0 = input strips (0, 2)"``."""
        return "; ".join(f"merged strip {g} = input strips {tuple(m)}"
                         for g, m in enumerate(self.groups) if len(m) > 1)

    def expand(self, result: FusionResult) -> FusionResult:
        """Map a fusion of :attr:`strips` back to the input strips.

        ``constraint_status`` becomes one entry per input strip (each gets its group's status)
        and the message lists the merged groups (the inner message numbers merged strips).
        """
        if not self.merged:
            return result
        if len(result.constraint_status) != len(self.groups):
            raise ValidationError(
                f"result: expected {len(self.groups)} constraint statuses (one per merged "
                f"strip), found {len(result.constraint_status)}")
        status = tuple(result.constraint_status[g] for g in self.group_of)
        msg = f"{result.message} ({self.describe()})" if self.describe() else result.message
        return result.replace(constraint_status=status, message=msg)

    def empty_result(self, method: str, solve_time: float = 0.0) -> FusionResult:
        """The EMPTY fusion result of disjoint parallel strips (every input strip EMPTY)."""
        if not self.empty or self.disjoint is None:
            raise ValidationError("empty_result: expected an empty merge, found a non-empty one")
        i, j = self.disjoint
        return FusionResult(FusionStatus.EMPTY, None, method, solve_time,
                            constraint_status=(FusionStatus.EMPTY,) * self.n_input,
                            message=f"strip {i} and strip {j} are parallel and disjoint")


@dataclass(frozen=True, eq=False)
class MergedStripArrays:
    """Batched merge (result of :func:`merge_parallel_strips_batch`), B rows of M strips.

    Attributes
    ----------
    lo, hi : ndarray, shape (B, M)
        Merged bounds at each group's representative (the first member); other entries keep
        the input bounds but are inactive.
    active : ndarray of bool, shape (B, M)
        Representatives of the merged groups (feed to ``sequential_cuts_batch`` with the
        unchanged normals).
    group : ndarray of int64, shape (B, M)
        Representative column of each input strip (−1 where inactive).
    empty : ndarray of bool, shape (B,)
        Rows where two parallel strips are disjoint (``active`` is then all False).
    disjoint : ndarray of int64, shape (B, 2)
        The two disjoint columns of an empty row (−1 otherwise).
    """

    lo: FloatArray
    hi: FloatArray
    active: BoolArray
    group: IntArray
    empty: BoolArray
    disjoint: IntArray


# ----------------------------------------------------------------------------- API
def _check_tol(angle_tol: float) -> float:
    t = float(angle_tol)
    if not (math.isfinite(t) and 0.0 <= t < 1.0):
        raise ValidationError(f"angle_tol: expected a number in [0, 1), found {angle_tol!r}")
    return t


def merge_parallel_strips(
    strips: Sequence[Strip],
    *,
    ellipsoid: Ellipsoid | None = None,
    angle_tol: float = PARALLEL_STRIP_TOL,
) -> MergedStrips:
    """Intersect the parallel (or antiparallel) strips of a list.

    Parameters
    ----------
    strips : sequence of Strip
        The constraints, all of one dimension n.
    ellipsoid : Ellipsoid, optional
        The prior the strips will be fused with. With it, strips whose normals are parallel
        within ``angle_tol`` but not exactly equal/opposite are merged too, the interval
        widened so that the merged strip contains ``ellipsoid ∩ strips``. Without it only
        exactly equal or opposite normals are merged (exact).
    angle_tol : float
        ``|sin|`` of the largest angle between two unit normals counted as parallel, default
        :data:`~setfusion.tolerances.PARALLEL_STRIP_TOL`.

    Returns
    -------
    MergedStrips
        The merged strips, their groups of input indices, and the EMPTY flag with the two
        disjoint strips.

    Raises
    ------
    ValidationError
        An element is not a Strip, or ``angle_tol`` is not in [0, 1).
    ShapeError
        The strips (or the ellipsoid) differ in dimension.

    Notes
    -----
    The merged strips are then fused with the prior by relation (6) / its sequential
    closed form (paper §4.2); the intersection of parallel strips is exact, so fusing it once
    replaces two lossy sequential steps by one.
    """
    tol = _check_tol(angle_tol)
    items = list(strips)
    for i, s in enumerate(items):
        if not isinstance(s, Strip):
            raise ValidationError(f"strips[{i}]: expected a Strip, found {type(s).__name__}")
    M = len(items)
    if M == 0:
        return MergedStrips((), (), 0)
    n = items[0].n
    for i, s in enumerate(items):
        if s.n != n:
            raise ShapeError(f"strips[{i}]: expected dimension {n} (strips[0]'s), found {s.n}")
    if ellipsoid is not None:
        if not isinstance(ellipsoid, Ellipsoid):
            raise ValidationError(
                f"ellipsoid: expected an Ellipsoid or None, found {type(ellipsoid).__name__}")
        if ellipsoid.n != n:
            raise ShapeError(f"ellipsoid: expected dimension {n} (the strips'), "
                             f"found {ellipsoid.n}")
    A = np.ascontiguousarray(np.stack([s.normal for s in items]))
    # fast path: no two normals parallel within the tolerance, nothing to merge
    # (|sin θᵢⱼ|² = 1 − cos²θᵢⱼ > tol² for every pair i ≠ j)
    U = A / np.linalg.norm(A, axis=1, keepdims=True)
    cos2 = np.square(U @ U.T)
    np.fill_diagonal(cos2, 0.0)
    if float(cos2.max(initial=0.0)) < 1.0 - tol * tol - _FAST_PATH_MARGIN:
        return MergedStrips(tuple(items), tuple((i,) for i in range(M)), M)
    lo = np.array([s.lo for s in items])
    hi = np.array([s.hi for s in items])
    c = ellipsoid.center if ellipsoid is not None else np.zeros(n)
    P = ellipsoid.shape if ellipsoid is not None else np.eye(n)
    out_lo = np.empty(M)
    out_hi = np.empty(M)
    out_act = np.empty(M, dtype=np.bool_)
    group = np.empty(M, dtype=np.int64)
    pair = np.empty(2, dtype=np.int64)
    empty = _merge_row(A, lo, hi, np.ones(M, dtype=np.bool_), kernel_array(c), kernel_array(P),
                       ellipsoid is not None, tol, out_lo, out_hi,
                       out_act, group, pair)
    if empty:
        return MergedStrips((), (), M, True, (int(pair[0]), int(pair[1])))
    reps = np.flatnonzero(out_act).tolist()
    groups = tuple(tuple(np.flatnonzero(group == r).tolist()) for r in reps)
    merged: list[Strip] = []
    widened = False
    for r, members in zip(reps, groups, strict=True):
        if len(members) == 1:
            merged.append(items[r])
            continue
        merged.append(Strip(items[r].normal, float(out_lo[r]), float(out_hi[r])))
        widened = widened or any(
            not (np.array_equal(items[k].normal, items[r].normal)
                 or np.array_equal(items[k].normal, -items[r].normal)) for k in members)
    return MergedStrips(tuple(merged), groups, M, widened=widened)


def merge_parallel_strips_batch(
    centers: ArrayLike,
    shapes: ArrayLike,
    normals: ArrayLike,
    lo: ArrayLike,
    hi: ArrayLike,
    active: ArrayLike,
    *,
    angle_tol: float = PARALLEL_STRIP_TOL,
) -> MergedStripArrays:
    """:func:`merge_parallel_strips` of B rows of strips, each against its own ellipse.

    Parameters
    ----------
    centers : array_like, shape (B, n)
        Ellipse centres (the priors the strips will be fused with).
    shapes : array_like, shape (B, n, n)
        Their shape matrices.
    normals : array_like, shape (B, M, n)
        Strip normals (nonzero where active).
    lo, hi : array_like, shape (B, M)
        Strip bounds (read only where active).
    active : array_like of bool, shape (B, M)
        Which strips each row has.
    angle_tol : float
        As in :func:`merge_parallel_strips`.

    Returns
    -------
    MergedStripArrays
        Merged bounds and the new ``active`` mask, to pass to
        :func:`~setfusion.fusion.closed_form.sequential_cuts_batch` with the same normals.

    Notes
    -----
    Not validated beyond shapes (the fusion that follows validates the strips); the same
    compiled arithmetic as :func:`merge_parallel_strips` with an ellipse, row by row.
    """
    tol = _check_tol(angle_tol)
    A = kernel_array(normals)
    if A.ndim != 3:
        raise ShapeError(f"normals: expected shape (B, M, n), found {A.shape}")
    B, M, n = A.shape
    C = kernel_array(centers)  # writeable C arrays: one compiled signature
    P = kernel_array(shapes)
    L = kernel_array(lo)
    H = kernel_array(hi)
    act = np.ascontiguousarray(active)
    for name, arr, shp in (("centers", C, (B, n)), ("shapes", P, (B, n, n)), ("lo", L, (B, M)),
                           ("hi", H, (B, M)), ("active", act, (B, M))):
        if arr.shape != shp:
            raise ShapeError(f"{name}: expected shape {shp}, found {arr.shape}")
    if act.dtype != np.bool_:
        raise ValidationError(f"active: expected a boolean array, found dtype {act.dtype}")
    act = kernel_array(act, np.bool_)
    out_lo = np.empty((B, M))
    out_hi = np.empty((B, M))
    out_act = np.empty((B, M), dtype=np.bool_)
    group = np.empty((B, M), dtype=np.int64)
    pair = np.empty((B, 2), dtype=np.int64)
    empty = np.empty(B, dtype=np.bool_)
    _merge_batch(A, L, H, act, C, P, True, tol, out_lo, out_hi, out_act, group, pair, empty)
    out_act[empty] = False
    return MergedStripArrays(out_lo, out_hi, out_act, group, empty, pair)
