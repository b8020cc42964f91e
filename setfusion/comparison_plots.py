"""Figures of a fusion-method comparison: solve times, and the worst case of a method.

Functions take a :class:`~setfusion.comparison.ComparisonTable` (and its cases) and draw on a
matplotlib ``Axes`` (created when ``ax`` is None), legends outside the data. No algorithm
imports this module.

Notes
-----
Paper, section 4.2 (relation (6): the minimum-volume ellipsoid of an ellipsoid and M strips)
and the Appendix (its M = 1 closed form).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import TYPE_CHECKING

import matplotlib.pyplot as plt
import numpy as np

from .errors import ValidationError
from .plot_layout import outside_legend
from .plotting import plot_case_geometry

if TYPE_CHECKING:
    from matplotlib.axes import Axes

    from .comparison import ComparisonRow, ComparisonTable
    from .fusion.reference import ReferenceProblem

__all__ = ["plot_solve_times", "plot_worst_case", "worst_row"]

_COLORS = {"closed_form": "tab:blue", "sequential": "tab:cyan", "deller": "tab:purple",
           "sdp": "tab:orange", "exact": "tab:green"}


def plot_solve_times(table: ComparisonTable, ax: Axes | None = None) -> Axes:
    """Median (marker) and range (bar) of each method's wall time per call, by M (log scale)."""
    if ax is None:
        _, ax = plt.subplots(figsize=(7.0, 4.0))
    Ms = sorted({r.n_strips for r in table.rows})
    k = len(table.methods)
    width = 0.8 / max(1, k)
    for j, m in enumerate(table.methods):
        for i, M in enumerate(Ms):
            ts = [r.time_ms for r in table.rows if r.method == m and r.n_strips == M]
            if not ts:
                continue
            x = i + (j - (k - 1) / 2) * width
            med = float(np.median(ts))
            ax.vlines(x, min(ts), max(ts), color=_COLORS.get(m), lw=2, alpha=0.5)
            ax.plot(x, med, "o", color=_COLORS.get(m), label=m if i == 0 else None)
    ax.set_yscale("log")
    ax.set_xticks(range(len(Ms)), [f"M = {M}" for M in Ms])
    ax.set_ylabel("wall time per call (ms)")
    ax.set_title("Solve time (median and range over the cases)")
    ax.grid(axis="y", which="major", color="0.9")
    outside_legend(ax)
    return ax


def worst_row(table: ComparisonTable, method: str) -> ComparisonRow:
    """The row of ``method`` with the largest finite area ratio against the baseline."""
    rows = [r for r in table.rows if r.method == method and math.isfinite(r.ratio)]
    if not rows:
        raise ValidationError(f"method: expected a method with finite ratios in the table, "
                              f"found none for {method!r}")
    return max(rows, key=lambda r: r.ratio)


def plot_worst_case(table: ComparisonTable, cases: Sequence[ReferenceProblem], method: str,
                    ax: Axes | None = None, *, n_samples: int = 6000) -> Axes:
    """The case where ``method`` is furthest from the baseline, every method's ellipse on it.

    Drawn by :func:`setfusion.plotting.plot_case_geometry` (prior, strips, the sampled true
    region), with the legend moved outside and the title naming the ratio.
    """
    if ax is None:
        _, ax = plt.subplots(figsize=(6.0, 5.0))
    row = worst_row(table, method)
    case = next(c for c in cases if c.name == row.case)
    res = {m: table.results[(case.name, m)] for m in table.methods
           if (case.name, m) in table.results}
    plot_case_geometry(case, res, ax=ax, n_samples=n_samples)
    # zoom on the results (the prior can be much larger than the region)
    ells = [r.ellipsoid for r in res.values() if r.ellipsoid is not None]
    if ells:
        lo = np.min([e.center - [e.halfwidth([1, 0]), e.halfwidth([0, 1])] for e in ells], 0)
        hi = np.max([e.center + [e.halfwidth([1, 0]), e.halfwidth([0, 1])] for e in ells], 0)
        c, half = 0.5 * (lo + hi), 0.65 * float(np.max(hi - lo))
        ax.set_xlim(c[0] - half, c[0] + half)
        ax.set_ylim(c[1] - half, c[1] + half)
    ax.set_title(f"worst case of {method}: {case.name}\n(M = {case.n_strips}, "
                 f"area {row.ratio:.2f}× the {table.baseline} one)", fontsize=10)
    outside_legend(ax, loc="below", ncols=2)
    return ax
