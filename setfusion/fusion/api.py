"""The single entry point of location fusion: ``fuse(ellipsoid, strips, method=...)``.

The conic methods (``sdp``, ``exact``) are imported on first use, so importing this module
(and the C-estimator, which calls :func:`fuse`) does not import cvxpy.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from typing import Any

from ..errors import SolverError, ValidationError
from ..sets import Ellipsoid, Strip, as_strip_list
from .closed_form import parallel_cut, sequential_cuts
from .deller import deller_update, sequential_deller
from .merge import merge_parallel_strips
from .result import FusionResult, FusionStatus

__all__ = ["METHODS", "fuse"]

METHODS: tuple[str, ...] = ("closed_form", "sequential", "deller", "sdp", "exact")
"""Accepted values of ``method``:

* ``"closed_form"`` — one strip: the exact parallel cut; several: :func:`sequential_cuts`;
* ``"sequential"`` — :func:`sequential_cuts` (parallel cuts in order, each re-clipped);
* ``"deller"`` — the paper's Appendix form, corrected and clipped, applied strip after strip;
* ``"sdp"`` — the joint S-procedure SDP of relation (6) (a relaxation for M ≥ 2);
* ``"exact"`` — the true minimum-area ellipse with a certificate (2-D only).
"""


def fuse(
    ellipsoid: Ellipsoid,
    strips: Strip | Sequence[Strip],
    method: str = "closed_form",
    *,
    merge_parallel: bool = True,
    on_solver_error: str = "fallback",
    **options: Any,
) -> FusionResult:
    """Fuse an ellipsoid (the consensus ω̃) with strip constraints (the C′ᵢ).

    Parameters
    ----------
    ellipsoid : Ellipsoid
        Prior location set.
    strips : Strip or sequence of Strip
        Constraints; a single :class:`Strip` is accepted. An empty sequence returns the prior
        (``UNCHANGED``).
    method : str
        One of :data:`METHODS`.
    merge_parallel : bool
        Intersect parallel (or antiparallel) strips first
        (:func:`setfusion.fusion.merge.merge_parallel_strips` with this ellipsoid), default
        True: exact, and for the sequential methods much tighter (two parallel strips fused one
        after the other cost the ellipse ~√2 twice along the strips, their intersection once).
        ``constraint_status`` is still one entry per input strip (each strip gets its merged
        group's status); disjoint parallel strips give ``EMPTY`` naming both.
    on_solver_error : {"fallback", "raise"}
        What a conic solver failure (a :class:`~setfusion.errors.SolverError` of ``"sdp"`` or
        ``"exact"``) does: ``"fallback"`` (default) returns the certified sequential closed
        form instead, its ``message`` starting with "solver failure" and its
        ``certificate.solver_status`` the failed solver's status; ``"raise"`` re-raises the
        error (for a caller with its own fallback chain). The closed-form methods call no
        solver.
    **options
        Passed to the underlying function (e.g. ``tol`` for ``"exact"``, ``backend`` for
        ``"sdp"``, ``clip`` for ``"deller"``).

    Returns
    -------
    FusionResult
        ``.status``, ``.ellipsoid`` (None when empty or tangent), ``.solve_time``, and
        ``.certificate`` for ``"sdp"`` and ``"exact"``.

    Raises
    ------
    ValidationError
        Unknown ``method`` or ``on_solver_error``, ``"exact"`` with a non-planar ellipsoid, or
        bad arguments.
    SolverError
        Only with ``on_solver_error="raise"``.

    Notes
    -----
    Paper §4.2: relation (6) (``"sdp"``, ``"exact"``), its M = 1 solution in the Appendix
    (``"closed_form"``, ``"deller"``), and sequential application for M > 1.
    """
    if not isinstance(method, str) or method not in METHODS:
        raise ValidationError(f"method: expected one of {', '.join(map(repr, METHODS))}, "
                              f"found {method!r}")
    if on_solver_error not in ("fallback", "raise"):
        raise ValidationError(f"on_solver_error: expected 'fallback' or 'raise', found "
                              f"{on_solver_error!r}")
    items = as_strip_list(ellipsoid, strips)
    if method == "exact" and ellipsoid.n != 2:
        raise ValidationError(
            f"method: 'exact' needs a 2-D ellipsoid, found dimension {ellipsoid.n} "
            "(use 'sdp' or 'closed_form')")
    if not items:
        return FusionResult(FusionStatus.UNCHANGED, ellipsoid, method, 0.0,
                            message="no strips")
    if merge_parallel and len(items) > 1:
        t0 = time.perf_counter()
        merged = merge_parallel_strips(items, ellipsoid=ellipsoid)
        if merged.empty:
            return merged.empty_result(method, time.perf_counter() - t0)
        if merged.merged:
            return merged.expand(_dispatch(ellipsoid, list(merged.strips), method, options,
                                           on_solver_error))
    return _dispatch(ellipsoid, items, method, options, on_solver_error)


def _dispatch(ellipsoid: Ellipsoid, items: list[Strip], method: str,
              options: dict[str, Any], on_solver_error: str) -> FusionResult:
    """Call the method's function on validated, non-empty ``items``."""
    if method == "closed_form":
        if len(items) == 1:
            return parallel_cut(ellipsoid, items[0], **options)
        return sequential_cuts(ellipsoid, items, **options)
    if method == "sequential":
        return sequential_cuts(ellipsoid, items, **options)
    if method == "deller":
        if len(items) == 1:
            return deller_update(ellipsoid, items[0], **options)
        return sequential_deller(ellipsoid, items, **options)
    # imported on use: cvxpy takes ~1 s to import
    from .exact import exact_fusion
    from .joint import sequential_fallback
    from .sdp import sdp_fusion

    t0 = time.perf_counter()
    try:
        return (sdp_fusion if method == "sdp" else exact_fusion)(ellipsoid, items, **options)
    except SolverError as exc:
        if on_solver_error == "raise":
            raise
        return sequential_fallback(ellipsoid, items, method, t0, None, f"solver failure ({exc})",
                                   solver_status=exc.status or "solver_error")
