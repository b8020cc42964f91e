"""Exact 2-D fusion: the minimum-area (Löwner–John) ellipse of ellipse ∩ strips, with a certificate.

The region ``R = E(c, P) ∩ strips`` is convex; in the prior's normalized coordinates
``z = L⁻¹(x − c)`` it is the unit disk cut by half-planes ``nₖᵀz ≤ βₖ`` (each strip, clipped to
the disk, gives up to two). Its boundary is made of arcs of the unit circle and segments of the
strip lines, and the minimum-area ellipse of ``R`` (affine-equivariant, so it can be computed in
``z``) is found by cutting planes (``docs/theory.md``, "The exact 2-D method and its
certificate"):

(a) the minimum-area ellipse of a finite point set ``S ⊂ R`` (:func:`~setfusion.fusion.mvee.mvee`,
    a log-det program on cvxpy + Clarabel);
(b) exact separation: the point of ``R`` maximizing the candidate's quadratic form
    ``f(z) = (z − c)ᵀQ(z − c)``. ``f`` is convex, so its maximum over ``R`` is attained at an
    extreme point of ``R``: a vertex or a point of an arc (never inside a segment). On the
    circle ``z = (cos φ, sin φ)``, ``f`` is the trigonometric polynomial
    ``A cos 2φ + B sin 2φ + C cos φ + D sin φ + E`` whose critical points are the roots on the
    unit circle of a quartic in ``w = e^{iφ}``; they are computed by ``numpy.roots`` (companion
    matrix) and polished by Newton's method on ``f′``; the arc endpoints and a coarse grid on each
    arc are added as a guard against a failed root. ``f`` is evaluated at these points as
    ``(z − c)ᵀQ(z − c)`` (the trigonometric form cancels terms of size ``‖Q‖(1 + |c|)²``), so the
    maximum is exact up to a rounding error that :func:`outward_rounded` bounds.

The worst boundary points are added to ``S`` and (a) is repeated until
``max_R f ≤ 1 + tol``. The returned ellipse is the last candidate inflated by
``√(1 + max(0, max_violation))``: it contains ``R``. Its area is ``volume_upper`` ≥ the optimum,
and the dual bound of the last point-set MVEE (the points lie in ``R``, so their MVEE is no
larger than the optimum) is ``volume_lower``.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from .._typing import BoolArray, FloatArray
from ..errors import SolverError, ValidationError
from ..sets import Ellipsoid, Strip, as_strip_list
from ..tolerances import (
    CUT_TOL,
    EMPTY_RADIUS_TOL,
    EXACT_ARC_STEP,
    EXACT_CERT_TOL,
    EXACT_DEGENERATE_AREA,
    EXACT_DUPLICATE_POINT_TOL,
    EXACT_INSIDE_SLACK,
    EXACT_MAX_PAD,
    EXACT_NEWTON_TOL,
    EXACT_PARALLEL_TOL,
    EXACT_POLY_COEF_RTOL,
    EXACT_SEGMENT_TOL,
    FULL_CIRCLE_TOL,
    UNCHANGED_VOLUME_RTOL,
    ZERO_GUARD,
)
from .eft import UNIT_ROUNDOFF
from .joint import (
    NormalizedProblem,
    chebyshev_radius,
    confirm_empty,
    normalize,
    screen,
    sequential_fallback,
)
from .mvee import mvee
from .result import Certificate, FusionResult, FusionStatus

__all__ = [
    "RegionBoundary",
    "exact_fusion",
    "half_planes",
    "outward_rounded",
    "region_boundary",
    "separation",
]

TWO_PI = 2.0 * math.pi
_GRID_PER_ARC = 16  # guard grid of the separation (see the module docstring)
_NEWTON_STEPS = 8


@dataclass(frozen=True)
class RegionBoundary:
    """Boundary of ``R = {‖z‖ ≤ 1} ∩ {nₖᵀz ≤ βₖ}`` in normalized coordinates.

    Attributes
    ----------
    arcs : ndarray, shape (A, 2)
        Arcs of the unit circle in ``R``, as angle intervals ``[φ₀, φ₁]``, ``φ₀ < φ₁ ≤ φ₀ + 2π``.
    segments : ndarray, shape (S, 2, 2)
        Segments of the lines ``nₖᵀz = βₖ`` on the boundary (endpoints).
    vertices : ndarray, shape (V, 2)
        The extreme points that are not interior to an arc: segment and arc endpoints.
    kind : str
        ``"region"`` (nonempty interior), ``"point"`` (degenerates to a point) or ``"empty"``.
    point : ndarray or None
        The point when ``kind == "point"``.
    """

    arcs: FloatArray
    segments: FloatArray
    vertices: FloatArray
    kind: str
    point: FloatArray | None = None

    def sample(self, step: float = EXACT_ARC_STEP) -> FloatArray:
        """Return the vertices plus interior points of each arc every ``step`` radians (≥ 2)."""
        pts = [self.vertices]
        for a0, a1 in self.arcs:
            k = max(2, math.ceil((a1 - a0) / step))
            phi = a0 + (a1 - a0) * np.arange(1, k + 1) / (k + 1)
            pts.append(np.column_stack([np.cos(phi), np.sin(phi)]))
        return np.concatenate(pts, axis=0)

    def polygon(self, num: int = 400) -> FloatArray:
        """Boundary points in counter-clockwise order (for plots and area checks)."""
        total = float(sum(a1 - a0 for a0, a1 in self.arcs))
        pts = [self.vertices]
        for a0, a1 in self.arcs:
            k = max(2, int(num * (a1 - a0) / max(total, ZERO_GUARD)))
            phi = np.linspace(a0, a1, k)
            pts.append(np.column_stack([np.cos(phi), np.sin(phi)]))
        P = np.concatenate(pts, axis=0)
        centre = P.mean(axis=0)
        order = np.argsort(np.arctan2(P[:, 1] - centre[1], P[:, 0] - centre[0]))
        return P[order]


def half_planes(
    normals: FloatArray, lo: FloatArray, hi: FloatArray
) -> tuple[FloatArray, FloatArray]:
    """Half-planes ``nₖᵀz ≤ βₖ`` of clipped strips ``lo ≤ uᵀz ≤ hi`` (edges with ``|β| < 1`` only).

    An edge clipped to ±1 is tangent to (or outside) the disk and does not cut it.
    """
    N, B = [], []
    for u, a_lo, a_hi in zip(normals, lo, hi, strict=True):
        if a_hi < 1.0:
            N.append(u)  # uᵀz ≤ α₊
            B.append(a_hi)
        if a_lo > -1.0:
            N.append(-u)  # −uᵀz ≤ −α₋
            B.append(-a_lo)
    return np.asarray(N, dtype=np.float64).reshape(-1, 2), np.asarray(B, dtype=np.float64)


def region_boundary(
    normals: FloatArray, beta: FloatArray, *, segment_tol: float = EXACT_SEGMENT_TOL
) -> RegionBoundary:
    """Arcs, segments and vertices of ``unit disk ∩ {nₖᵀz ≤ βₖ}`` (unit ``nₖ``, ``|βₖ| < 1``).

    Parameters
    ----------
    normals : ndarray, shape (H, 2)
        Unit outward normals.
    beta : ndarray, shape (H,)
        Offsets.
    segment_tol : float
        Minimum parameter length of a boundary segment,
        :data:`~setfusion.tolerances.EXACT_SEGMENT_TOL`.

    Returns
    -------
    RegionBoundary
        ``kind`` is decided exactly from the pieces: a nonempty arc or segment is a witness of a
        nonempty region; none means empty (or a single point).

    Notes
    -----
    Arcs: the circle point at angle φ satisfies half-plane k iff ``cos(φ − φₖ) ≤ βₖ``; the
    breakpoints ``φₖ ± arccos βₖ`` split the circle, and a piece between consecutive
    breakpoints is in ``R`` iff its midpoint is. Segments: on the line ``z = βₖnₖ + s·n⊥ₖ``,
    ``|s| ≤ √(1 − βₖ²)`` and every other half-plane ``j`` gives ``s·(nⱼᵀn⊥ₖ) ≤ βⱼ − βₖnⱼᵀnₖ``.
    """
    H = normals.shape[0]
    if H == 0:
        return RegionBoundary(np.array([[0.0, TWO_PI]]), np.zeros((0, 2, 2)), np.zeros((0, 2)),
                              "region")

    def inside(Z: FloatArray) -> BoolArray:
        return np.all(Z @ normals.T <= beta + EXACT_INSIDE_SLACK, axis=1)

    # arcs
    phi_k = np.arctan2(normals[:, 1], normals[:, 0])  # φₖ
    delta = np.arccos(np.clip(beta, -1.0, 1.0))  # arccos βₖ
    brk = np.mod(np.concatenate([phi_k + delta, phi_k - delta]), TWO_PI)
    brk = np.unique(brk)
    ends = np.append(brk[1:], brk[0] + TWO_PI)
    mids = 0.5 * (brk + ends)
    ok = inside(np.column_stack([np.cos(mids), np.sin(mids)]))
    arcs: list[list[float]] = []
    if bool(ok.all()):
        arcs.append([float(brk[0]), float(brk[0]) + TWO_PI])  # no half-plane binds on the circle
    elif bool(ok.any()):
        first_bad = int(np.flatnonzero(~ok)[0])
        for step in range(1, ok.size + 1):  # start after a bad piece: merges never wrap
            i = (first_bad + step) % ok.size
            if not ok[i]:
                continue
            a0, a1 = float(brk[i]), float(ends[i])
            if arcs and arcs[-1][1] == a0:
                arcs[-1][1] = a1  # merge pieces split by a breakpoint of a non-binding edge
            elif arcs and arcs[-1][1] == a0 + TWO_PI:
                arcs[-1][1] = a1 + TWO_PI
            elif arcs and arcs[-1][1] - TWO_PI == a0:
                arcs[-1][1] = a1 + TWO_PI
            else:
                arcs.append([a0, a1])
    arcs_arr = np.asarray(arcs, dtype=np.float64).reshape(-1, 2)
    # segments
    segs: list[FloatArray] = []
    near_point: FloatArray | None = None
    for k in range(H):
        nk, bk = normals[k], beta[k]
        perp = np.array([-nk[1], nk[0]])  # n⊥ₖ
        half = math.sqrt(max(0.0, 1.0 - bk * bk))
        s_lo, s_hi = -half, half
        feasible = True
        for j in range(H):
            if j == k:
                continue
            cj = float(normals[j] @ perp)  # nⱼᵀn⊥ₖ
            rj = float(beta[j] - bk * (normals[j] @ nk))  # βⱼ − βₖnⱼᵀnₖ
            if abs(cj) <= EXACT_PARALLEL_TOL:
                if rj < -EXACT_INSIDE_SLACK:
                    feasible = False
                    break
            elif cj > 0.0:
                s_hi = min(s_hi, rj / cj)
            else:
                s_lo = max(s_lo, rj / cj)
        if not feasible:
            continue
        if s_hi - s_lo > segment_tol:
            segs.append(np.array([bk * nk + s_lo * perp, bk * nk + s_hi * perp]))
        elif s_hi - s_lo >= -segment_tol and near_point is None:
            near_point = bk * nk + 0.5 * (s_lo + s_hi) * perp
    segs_arr = np.asarray(segs, dtype=np.float64).reshape(-1, 2, 2)
    if arcs_arr.shape[0] == 0 and segs_arr.shape[0] == 0:
        if near_point is not None:
            return RegionBoundary(arcs_arr, segs_arr, near_point[None, :], "point", near_point)
        return RegionBoundary(arcs_arr, segs_arr, np.zeros((0, 2)), "empty")
    verts = [segs_arr.reshape(-1, 2)]
    if arcs_arr.shape[0]:
        full = arcs_arr[:, 1] - arcs_arr[:, 0] >= TWO_PI - FULL_CIRCLE_TOL
        a = arcs_arr[~full].ravel()
        verts.append(np.column_stack([np.cos(a), np.sin(a)]))
    V = np.concatenate(verts, axis=0)
    if V.shape[0]:  # drop duplicates (shared endpoints), keeping the unrounded coordinates
        _keys, first = np.unique(np.round(V, 12), axis=0, return_index=True)
        V = V[np.sort(first)]
    return RegionBoundary(arcs_arr, segs_arr, V, "region")


def _trig_coefficients(center: FloatArray, Q: FloatArray) -> tuple[float, ...]:
    """``f(φ) = A cos2φ + B sin2φ + C cosφ + D sinφ + E`` for ``f(z) = (z − c)ᵀQ(z − c)``."""
    q11, q12, q22 = Q[0, 0], Q[0, 1], Q[1, 1]
    g = Q @ center  # Qc
    A = 0.5 * (q11 - q22)  # zᵀQz = (q11+q22)/2 + (q11−q22)/2·cos2φ + q12·sin2φ
    B = q12
    C = -2.0 * g[0]  # −2(Qc)ᵀz
    D = -2.0 * g[1]
    E = 0.5 * (q11 + q22) + float(center @ g)  # + cᵀQc
    return A, B, C, D, E


def _critical_angles(A: float, B: float, C: float, D: float) -> FloatArray:
    """Angles where ``f′(φ) = −2A sin2φ + 2B cos2φ − C sinφ + D cosφ = 0`` (Newton-polished).

    With ``w = e^{iφ}``, ``w²·f′ = (B + iA)w⁴ + (D + iC)/2·w³ + (D − iC)/2·w + (B − iA)``; the
    critical points are the arguments of its roots on the unit circle.
    """
    coeffs = np.array([B + 1j * A, 0.5 * (D + 1j * C), 0.0, 0.5 * (D - 1j * C), B - 1j * A])
    if np.all(np.abs(coeffs) <= ZERO_GUARD):
        return np.zeros(0)
    nz = np.flatnonzero(np.abs(coeffs) > EXACT_POLY_COEF_RTOL * np.abs(coeffs).max())
    roots = np.roots(coeffs[nz[0]: nz[-1] + 1]) if nz[-1] > nz[0] else np.zeros(0)
    raw = np.angle(roots) if roots.size else np.zeros(0)
    phi = raw.copy()
    for _ in range(_NEWTON_STEPS):
        d1 = -2 * A * np.sin(2 * phi) + 2 * B * np.cos(2 * phi) - C * np.sin(phi) + D * np.cos(phi)
        d2 = -4 * A * np.cos(2 * phi) - 4 * B * np.sin(2 * phi) - C * np.cos(phi) - D * np.sin(phi)
        safe = np.abs(d2) > ZERO_GUARD
        step = np.where(safe, d1 / np.where(safe, d2, 1.0), 0.0)
        phi = phi - step  # Newton on f′
        if np.all(np.abs(step) <= EXACT_NEWTON_TOL):
            break
    return np.concatenate([raw, phi])


def _polished(phi: FloatArray, center: FloatArray, Q: FloatArray) -> FloatArray:
    """Newton steps toward ``f′(φ) = 0`` with ``f′``, ``f″`` evaluated from ``z − c``.

    ``f′ = 2(z − c)ᵀQz′`` and ``f″ = 2z′ᵀQz′ − 2(z − c)ᵀQz`` (``z′ = (−sin φ, cos φ)``): unlike the
    trigonometric form, whose terms of size ``‖Q‖(1 + |c|)²`` cancel, these locate the maximum
    of a thin candidate's ``f`` to the working precision.
    """
    for _ in range(_NEWTON_STEPS):
        z = np.column_stack([np.cos(phi), np.sin(phi)])
        zp = np.column_stack([-np.sin(phi), np.cos(phi)])
        g = (z - center) @ Q  # Q(z − c)
        d1 = 2.0 * np.einsum("ij,ij->i", g, zp)  # f′
        d2 = 2.0 * np.einsum("ij,jk,ik->i", zp, Q, zp) - 2.0 * np.einsum("ij,ij->i", g, z)  # f″
        safe = np.abs(d2) > ZERO_GUARD
        phi = phi - np.where(safe, d1 / np.where(safe, d2, 1.0), 0.0)
    return phi


def separation(
    boundary: RegionBoundary, center: FloatArray, shape: FloatArray
) -> tuple[float, FloatArray, FloatArray]:
    """Maximum of ``f(z) = (z − c)ᵀP⁻¹(z − c)`` over the region, and the worst points.

    Parameters
    ----------
    boundary : RegionBoundary
        The region (kind ``"region"``).
    center, shape : ndarray
        The candidate ellipse ``E(c, P)`` in normalized coordinates.

    Returns
    -------
    fmax : float
        ``max_R f`` (the candidate contains ``R`` iff ``fmax ≤ 1``).
    worst : ndarray, shape (k, 2)
        Per arc, its maximizer; plus the worst vertex (the points to add to the cutting set).
    values : ndarray, shape (k,)
        ``f`` at ``worst``.
    """
    Q = np.linalg.inv(shape)
    Q = 0.5 * (Q + Q.T)
    A, B, C, D, _E = _trig_coefficients(center, Q)

    worst_pts: list[FloatArray] = []
    worst_vals: list[float] = []
    if boundary.vertices.shape[0]:
        dV = boundary.vertices - center
        fv = np.einsum("ij,jk,ik->i", dV, Q, dV)
        j = int(np.argmax(fv))
        worst_pts.append(boundary.vertices[j])
        worst_vals.append(float(fv[j]))
    if boundary.arcs.shape[0]:
        crit = _critical_angles(A, B, C, D)
        for a0, a1 in boundary.arcs:
            rel = np.mod(crit - a0, TWO_PI)
            cand = a0 + rel[rel <= a1 - a0]  # critical angles on this arc
            grid = np.linspace(a0, a1, _GRID_PER_ARC)
            phis = np.concatenate([cand, grid])
            phis = np.concatenate([phis, np.clip(_polished(phis, center, Q), a0, a1)])
            dZ = np.column_stack([np.cos(phis), np.sin(phis)]) - center
            vals = np.einsum("ij,jk,ik->i", dZ, Q, dZ)  # f = (z − c)ᵀQ(z − c), directly
            j = int(np.argmax(vals))
            worst_pts.append(np.array([math.cos(phis[j]), math.sin(phis[j])]))
            worst_vals.append(float(vals[j]))
    vals_arr = np.asarray(worst_vals)
    return float(vals_arr.max()), np.asarray(worst_pts), vals_arr


def outward_rounded(
    norm: NormalizedProblem,
    index: Sequence[int],
    strips: Sequence[Strip],
    normals: FloatArray,
    beta: FloatArray,
    candidate: Ellipsoid,
    fmax: float,
    *,
    max_pad: float = EXACT_MAX_PAD,
) -> Ellipsoid | None:
    """The candidate, inflated to contain the exact region of the given doubles, in ``x``.

    Parameters
    ----------
    norm : NormalizedProblem
        The normalized problem (computed in floating point).
    index : sequence of int
        The strips that cut the prior.
    strips : sequence of Strip
        The given strips (all of them; ``index`` selects).
    normals, beta : ndarray
        The region's half-planes ``nₖᵀz ≤ βₖ`` in ``z`` (as computed).
    candidate : Ellipsoid
        The last point-set ellipse, in ``z``.
    fmax : float
        Its separation maximum over the computed region.
    max_pad : float
        Largest accepted relative inflation of the semi-axes,
        :data:`~setfusion.tolerances.EXACT_MAX_PAD`; beyond it None is returned.

    Returns
    -------
    Ellipsoid or None
        ``E(c⁺, P⁺)`` in ``x``, or None when the padding would exceed ``max_pad``.

    Notes
    -----
    ``docs/rounding.md``, section "The joint methods: checked certificates". (1) The computed
    region differs from the exact one by the rounding of the normalization: the Cholesky factor
    (the exact prior is ``{zᵀ(I − L⁻¹ΔPL⁻ᵀ)z ≤ 1}`` with ``|ΔP| ≤ γ₃|L||Lᵀ|``, so it lies in the
    disk of radius ``1 + e₀``, ``e₀ = 8u(n + 1)·max Pᵢᵢ/λ_min(P)``) and of each half-plane
    (offset error ``8u((|lo| + |hi| + |a|ᵀ|c|)/τ + |α| + 1)``, normal error
    ``8un‖|Lᵀ||a|‖/τ`` for ``|z| ≤ 1``): the separation is repeated on the region widened by
    these amounts, which contains the exact one. (2) The separation's own evaluation error is
    ``≤ 16u((1 + |c|)/s_min + κ)`` relative (``s_min``, ``κ``, ``|c|``: the candidate's
    thinnest semi-axis, condition number and centre's norm; ``f`` is evaluated as
    ``(z − c)ᵀQ(z − c)``). (3) The map ``x = c + Lz`` is padded as the closed form is: the shape by
    ``β = 4n·u·‖|L||P_z||L|ᵀ‖``, the centre by the factor ``(1 + d/√λ_lo)²``.
    """
    u = UNIT_ROUNDOFF
    n = norm.n
    P = norm.prior.shape
    L = norm.chol
    c = norm.prior.center
    lam = np.linalg.eigvalsh(P)
    if not lam[0] > 0.0:
        return None
    e0 = 8.0 * u * (n + 1) * float(np.max(np.diag(P))) / float(lam[0])  # prior distortion
    e_line = 0.0
    for i in index:
        tau = float(norm.taus[i])
        a = np.asarray(strips[i].normal, dtype=np.float64)
        a_abs = np.abs(a)
        world_edges = sum(abs(v) for v in (strips[i].lo, strips[i].hi) if math.isfinite(v))
        edges = [v for v in (norm.alpha_lo[i], norm.alpha_hi[i]) if math.isfinite(v)]
        e_off = 8.0 * u * ((world_edges + float(a_abs @ np.abs(c))) / tau
                           + max((abs(v) for v in edges), default=0.0) + 1.0)
        e_dir = 8.0 * u * n * float(np.linalg.norm(np.abs(L.T) @ a_abs)) / tau
        e_line = max(e_line, e_off + e_dir)
    rho = 1.0 + e0  # widened disk radius
    beta_w = (beta + e_line) / rho
    keep = beta_w < 1.0  # a widened half-plane that no longer cuts the disk is dropped
    bnd_w = region_boundary(normals[keep], beta_w[keep])
    cz, Sz = candidate.center, candidate.shape
    fmax_w = fmax
    if bnd_w.kind == "region":
        fmax_w, _w, _v = separation(bnd_w, cz / rho, Sz / (rho * rho))
    ev = np.linalg.eigvalsh(Sz)
    s_min = math.sqrt(float(ev[0]))
    e_eval = 16.0 * u * ((1.0 + float(np.linalg.norm(cz))) / s_min + float(ev[-1] / ev[0]))
    f_final = max(fmax, fmax_w, 1.0) * (1.0 + e_eval)
    Pz = f_final * Sz  # contains the exact region in z (to the bound above)
    shape = L @ Pz @ L.T
    shape = 0.5 * (shape + shape.T)
    centre = c + L @ cz
    beta_s = 4.0 * n * u * float(np.linalg.norm(np.abs(L) @ np.abs(Pz) @ np.abs(L).T, 2))
    Q = shape + beta_s * np.eye(n)  # ⪰ the exact L P_z Lᵀ
    d = 2.0 * u * (float(np.sum(np.abs(centre))) + float(np.sum(np.abs(L) @ np.abs(cz))))
    lam_lo = max(beta_s, float(np.linalg.eigvalsh(Q)[0]) * (1.0 - 64.0 * u))
    grow = (1.0 + d / math.sqrt(lam_lo)) ** 2 * (1.0 + 4.0 * u)  # (1 + s)² for the centre
    pad = math.sqrt(f_final / max(fmax, 1.0) * grow * (1.0 + beta_s / lam_lo)) - 1.0
    if not pad <= max_pad:
        return None
    return Ellipsoid(centre, grow * Q)


def exact_fusion(
    ellipsoid: Ellipsoid,
    strips: Strip | Sequence[Strip],
    *,
    tol: float = EXACT_CERT_TOL,
    max_iter: int = 50,
    cut_tol: float = CUT_TOL,
    unchanged_rtol: float = UNCHANGED_VOLUME_RTOL,
    degenerate_area: float = EXACT_DEGENERATE_AREA,
) -> FusionResult:
    """Compute the minimum-area ellipse containing ``ellipse ∩ strips`` (2-D), certified.

    Parameters
    ----------
    ellipsoid : Ellipsoid
        Prior ellipse (dimension 2).
    strips : Strip or sequence of Strip
        Constraints (half-spaces allowed). M = 0 gives ``UNCHANGED``.
    tol : float
        Stop when the worst point of the region has quadratic form ≤ 1 + tol,
        :data:`~setfusion.tolerances.EXACT_CERT_TOL`.
    max_iter : int
        Cutting-plane iteration cap; on reaching it the (inflated, hence still containing)
        last candidate is returned and the message says so.
    cut_tol : float
        Slack on normalized edges, :data:`~setfusion.tolerances.CUT_TOL`.
    unchanged_rtol : float
        ``UNCHANGED`` (the prior returned) when the result is not smaller than the prior by
        this relative margin, :data:`~setfusion.tolerances.UNCHANGED_VOLUME_RTOL`.
    degenerate_area : float
        A region whose area (normalized units, the prior is the unit disk) is at most this has
        empty interior: the sequential closed-form bound is returned (see
        :func:`~setfusion.fusion.joint.sequential_fallback`),
        :data:`~setfusion.tolerances.EXACT_DEGENERATE_AREA`.

    Returns
    -------
    FusionResult
        Method ``"exact"``. ``certificate``: ``max_violation`` (of the last candidate, before
        the inflation by ``√(1 + max(0, max_violation))`` that gives the returned ellipse),
        ``volume_lower`` (dual bound of the last point-set MVEE ≤ optimum), ``volume_upper``
        (area of the returned ellipse ≥ optimum), ``iterations``, ``n_points``,
        ``solver_status``.

    Raises
    ------
    ValidationError
        The ellipsoid is not 2-D, or ``tol``/``max_iter`` are not positive.
    SolverError
        The MVEE solver failed, or the vertex computation and the feasibility check disagree
        on emptiness (``fuse`` returns the sequential closed form instead, by default).

    Notes
    -----
    ``docs/theory.md``, section "The exact 2-D method and its certificate" (the true
    minimum-area ellipse; the paper's §4.2 "exact ellipse minimizing S() can be solved by
    numerical methods"). Empty regions are found from the boundary pieces, cross-checked by a
    feasibility SOCP, and declared ``EMPTY`` only once a Farkas certificate passes an exact
    check (:func:`~setfusion.fusion.joint.confirm_empty`; ``docs/rounding.md``, section "The
    joint methods: checked certificates").
    """
    t0 = time.perf_counter()
    items = as_strip_list(ellipsoid, strips)
    if ellipsoid.n != 2:
        raise ValidationError(
            f"ellipsoid: expected dimension 2 for the exact fusion, found {ellipsoid.n}")
    if not tol > 0.0:
        raise ValidationError(f"tol: expected a number > 0, found {tol}")
    if int(max_iter) < 1:
        raise ValidationError(f"max_iter: expected an integer >= 1, found {max_iter}")
    norm = normalize(ellipsoid, items)
    scr = screen(norm, items, "exact", t0, cut_tol=cut_tol)
    if scr.final is not None:
        return scr.final
    cs = scr.constraint_status
    idx = list(scr.active)
    lo, hi = norm.clipped(idx)
    N, beta = half_planes(norm.normals[idx], lo, hi)

    def result(status: FusionStatus, E: Ellipsoid | None, *, cert: Certificate | None = None,
               point: FloatArray | None = None, message: str = "") -> FusionResult:
        return FusionResult(status=status, ellipsoid=E, method="exact",
                            solve_time=time.perf_counter() - t0, certificate=cert, point=point,
                            constraint_status=cs, message=message)

    bnd = region_boundary(N, beta)
    if bnd.kind != "region":
        r, _z, _st = chebyshev_radius(norm.normals[idx], lo, hi)  # independent confirmation
        if r > 10.0 * EMPTY_RADIUS_TOL:
            raise SolverError(
                f"exact fusion: the boundary computation found no region but the feasibility "
                f"SOCP finds an inscribed disk of radius {r:.3g}")
        if bnd.kind == "point" and bnd.point is not None:
            # a single point to the working precision: the closed form gives a ball (or a
            # tiny ellipse) certified to contain the region, see docs/rounding.md
            return sequential_fallback(ellipsoid, items, "exact", t0, cs,
                                       "the region is a single point to working precision")
        return confirm_empty(ellipsoid, items, norm, "exact", t0, cs,
                             f"strips {idx} have no common point in the ellipsoid")
    if bnd.arcs.shape[0] == 1 and bnd.arcs[0, 1] - bnd.arcs[0, 0] >= TWO_PI - FULL_CIRCLE_TOL:
        return result(FusionStatus.UNCHANGED, ellipsoid, message="no strip cuts the ellipse")
    pts = bnd.sample()
    poly = bnd.polygon()
    x, y = poly[:, 0], poly[:, 1]
    area_z = 0.5 * abs(float(x @ np.roll(y, -1) - y @ np.roll(x, -1)))  # shoelace
    if area_z <= degenerate_area:
        return sequential_fallback(ellipsoid, items, "exact", t0, cs,
                                   f"the region has (numerically) empty interior (area "
                                   f"{area_z:.3g} in normalized units)")
    it = 1
    try:
        res = mvee(pts)  # (a) the point-set MVEE
    except ValidationError:
        return sequential_fallback(ellipsoid, items, "exact", t0, cs, "the region has empty "
                                   "interior (its boundary points do not span the plane)")
    fmax, worst, vals = separation(bnd, res.ellipsoid.center, res.ellipsoid.shape)  # (b)
    while fmax > 1.0 + tol and it < int(max_iter):
        new = worst[vals > 1.0 + tol]
        dist = np.min(np.linalg.norm(new[:, None, :] - pts[None, :, :], axis=2), axis=1)
        new = new[dist > EXACT_DUPLICATE_POINT_TOL]
        if new.shape[0] == 0:
            break  # the worst points are already in the set: solver accuracy limit
        pts = np.concatenate([pts, new], axis=0)
        it += 1
        res = mvee(pts)
        fmax, worst, vals = separation(bnd, res.ellipsoid.center, res.ellipsoid.shape)
    converged = fmax <= 1.0 + tol
    viol = fmax - 1.0
    Ez = res.ellipsoid
    fused = outward_rounded(norm, idx, items, N, beta, Ez, fmax)
    if fused is None:
        return sequential_fallback(ellipsoid, items, "exact", t0, cs,
                                   f"the region (area {area_z:.3g} in normalized units) is too "
                                   f"thin for float64 to resolve its optimum")
    vol_up = fused.volume
    vol_lo = min(res.volume_lower * norm.volume_factor, vol_up)
    cert = Certificate(max_violation=viol, volume_lower=vol_lo, volume_upper=vol_up,
                       iterations=it, n_points=int(pts.shape[0]), solver_status=res.status)
    msg = "" if converged else (
        f"not converged to tol {tol:g} in {it} iterations (max violation {viol:.3g}); "
        "the returned ellipse is inflated to contain the region")
    if vol_up >= ellipsoid.volume * (1.0 - unchanged_rtol):
        return result(FusionStatus.UNCHANGED, ellipsoid, cert=cert,
                      message="the minimum-area ellipse is the prior itself")
    return result(FusionStatus.REDUCED, fused, cert=cert, message=msg)
