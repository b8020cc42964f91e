"""Figures of a fusion-method comparison: area ratios, solve times, the worst case of a method.

Functions take a :class:`~setfusion.comparison.ComparisonTable` (and its cases) and draw on a
matplotlib ``Axes`` (created when ``ax`` is None), legends outside the data;
:func:`save_comparison_figures` writes the figures of ``python -m experiments fusion-compare``.

Notes
-----
Paper, section 4.2 (relation (6): the minimum-volume ellipsoid of an ellipsoid and M strips)
and the Appendix (its M = 1 closed form).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import matplotlib.pyplot as plt
import numpy as np

from setfusion.errors import ValidationError
from setfusion.plot_layout import outside_legend
from setfusion.plotting import METHOD_COLORS, plot_case_geometry

if TYPE_CHECKING:
    from matplotlib.axes import Axes

    from setfusion.comparison import ComparisonRow, ComparisonTable
    from setfusion.fusion.reference import ReferenceProblem

__all__ = ["plot_ratio_distributions", "plot_solve_times", "plot_worst_case",
           "save_comparison_figures", "worst_row"]


def plot_ratio_distributions(table: ComparisonTable, ax: Axes | None = None) -> Axes:
    """Distribution of area / baseline area per method and M (box plots with the points).

    Each method's boxes, whiskers and median lines are drawn in its colour
    (:data:`~setfusion.plotting.METHOD_COLORS`).
    """
    if ax is None:
        _, ax = plt.subplots(figsize=(7.0, 4.0))
    methods = [m for m in table.methods if m != table.baseline]
    Ms = sorted({r.n_strips for r in table.rows})
    width = 0.8 / max(1, len(methods))
    rng = np.random.default_rng(0)
    for j, m in enumerate(methods):
        data, pos = [], []
        for i, M in enumerate(Ms):
            vals = [r.ratio for r in table.rows
                    if r.method == m and r.n_strips == M and math.isfinite(r.ratio)]
            if vals:
                data.append(vals)
                pos.append(i + (j - (len(methods) - 1) / 2) * width)
        if not data:
            continue
        color = METHOD_COLORS.get(m)
        bp = ax.boxplot(data, positions=pos, widths=0.8 * width, showfliers=False,
                        patch_artist=True, medianprops={"color": color, "lw": 1.8})
        for patch in bp["boxes"]:
            patch.set_facecolor("none")
            patch.set_edgecolor(color)
        for part in ("whiskers", "caps"):
            for line in bp[part]:
                line.set_color(color)
        for p, vals in zip(pos, data, strict=True):
            jitter = rng.uniform(-0.25, 0.25, len(vals)) * width
            ax.scatter(p + jitter, vals, s=6, color=color, alpha=0.7)
        ax.plot([], [], color=color, label=m)
    ax.axhline(1.0, color="0.4", lw=0.8, ls=":")
    ax.set_xticks(range(len(Ms)), [f"M = {M}" for M in Ms])
    ax.set_ylabel(f"area / {table.baseline} area")
    ax.set_title("Fused-ellipse area relative to the exact minimum-area ellipse")
    ax.legend(fontsize=8)
    return ax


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
            ax.vlines(x, min(ts), max(ts), color=METHOD_COLORS.get(m), lw=2, alpha=0.5)
            ax.plot(x, float(np.median(ts)), "o", color=METHOD_COLORS.get(m),
                    label=m if i == 0 else None)
    ax.set_yscale("log")
    ax.set_xticks(range(len(Ms)), [f"M = {M}" for M in Ms])
    ax.set_ylabel("wall time per call (ms)")
    ax.set_title("Solve time (median and range over the cases)")
    ax.grid(axis="y", which="major", color="0.9")
    outside_legend(ax)
    return ax


def worst_row(table: ComparisonTable, method: str | None = None) -> ComparisonRow:
    """The row with the largest finite area ratio, of ``method`` (None: of any non-baseline).

    Raises
    ------
    ValidationError
        No such row has a finite ratio.
    """
    rows = [r for r in table.rows if math.isfinite(r.ratio)
            and (r.method == method if method is not None else r.method != table.baseline)]
    if not rows:
        raise ValidationError(f"method: expected a method with finite ratios in the table, "
                              f"found none for {method!r}")
    return max(rows, key=lambda r: r.ratio)


def plot_worst_case(table: ComparisonTable, cases: Sequence[ReferenceProblem],
                    method: str | None = None, ax: Axes | None = None, *,
                    n_samples: int = 6000) -> Axes:
    """The case where ``method`` (None: any method) is furthest from the baseline.

    Every method's ellipse on it, drawn by :func:`setfusion.plotting.plot_case_geometry`
    (prior, strips, the sampled true region), with the legend moved outside and the title
    naming the ratio.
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
    ax.set_title(f"worst case of {row.method}: {case.name}\n(M = {case.n_strips}, "
                 f"area {row.ratio:.2f}× the {table.baseline} one)", fontsize=10)
    outside_legend(ax, loc="below", ncols=2)
    return ax


def save_comparison_figures(table: ComparisonTable, cases: Sequence[ReferenceProblem],
                            out_dir: Path) -> list[Path]:
    """Write ``ratios.png`` and ``geometry.png`` (the case where a method is worst).

    Returns the written paths.
    """
    figures: dict[str, Any] = {"ratios.png": plot_ratio_distributions(table).figure}
    if cases and any(math.isfinite(r.ratio) for r in table.rows if r.method != table.baseline):
        figures["geometry.png"] = plot_worst_case(table, cases).figure
    paths = []
    for name, fig in figures.items():
        paths.append(Path(out_dir) / name)
        fig.savefig(paths[-1], dpi=130, bbox_inches="tight")
        plt.close(fig)
    return paths
