"""Plots of fusion results (the only module of ``setfusion`` that imports matplotlib).

Functions take results as input and return a :class:`matplotlib.figure.Figure`; they use the
object-oriented API (no pyplot state), so they work headless.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import TYPE_CHECKING, Any

import numpy as np
from matplotlib.figure import Figure

from .fusion.reference import ReferenceProblem
from .fusion.result import FusionResult
from .sets import Ellipsoid

if TYPE_CHECKING:  # pragma: no cover
    from matplotlib.axes import Axes

__all__ = [
    "METHOD_COLORS",
    "plot_case_geometry",
    "plot_ellipse",
    "sample_region",
]

METHOD_COLORS = {"closed_form": "tab:blue", "sequential": "tab:cyan", "deller": "tab:purple",
           "sdp": "tab:orange", "exact": "tab:green"}
"""The colour of each fusion method in every fusion figure."""


def _new_axes(ax: Axes | None, figsize: tuple[float, float]) -> tuple[Figure, Axes]:
    if ax is not None:
        fig = ax.get_figure()
        if not isinstance(fig, Figure):  # a SubFigure
            fig = fig.figure  # type: ignore[union-attr]
        return fig, ax
    fig = Figure(figsize=figsize, constrained_layout=True)
    return fig, fig.add_subplot(1, 1, 1)


def plot_ellipse(ax: Axes, ellipse: Ellipsoid, **kwargs: Any) -> None:
    """Draw the boundary of a planar ellipse on ``ax`` (kwargs go to ``ax.plot``)."""
    pts = ellipse.boundary_points(256)
    pts = np.vstack([pts, pts[:1]])
    ax.plot(pts[:, 0], pts[:, 1], **kwargs)


def sample_region(
    case: ReferenceProblem, num: int, seed: int = 0, *, within: Ellipsoid | None = None
) -> np.ndarray:
    """Uniform points of ``prior ∩ strips``, shape (k, 2), by rejection.

    ``num`` uniform samples of ``within`` (an ellipse known to contain the region, e.g. a sound
    fusion result; default the prior) are kept when they lie in the prior and every strip.
    """
    rng = np.random.default_rng(seed)
    X = (within if within is not None else case.ellipsoid).sample(rng, int(num))
    keep = np.asarray(case.ellipsoid.contains(X, tol=0.0))
    for s in case.strips:
        keep &= np.asarray(s.contains(X, tol=0.0))
    return X[keep]


def plot_case_geometry(
    case: ReferenceProblem,
    results: Mapping[str, FusionResult],
    *,
    n_samples: int = 20000,
    seed: int = 0,
    ax: Axes | None = None,
) -> Figure:
    """Prior, strips, sampled true region and every method's ellipse for one case.

    Parameters
    ----------
    case : ReferenceProblem
        The problem (2-D).
    results : mapping of str to FusionResult
        Method name → its result on ``case``.
    n_samples : int
        Samples for the rejection sampling of the region (drawn in the smallest result
        ellipse, which contains the region for every sound method).
    seed : int
        Seed of the sampling.
    ax : Axes, optional
        Where to draw; a new figure otherwise.
    """
    fig, ax = _new_axes(ax, (6.0, 6.0))
    E = case.ellipsoid
    plot_ellipse(ax, E, color="0.3", lw=1.2, label="prior")
    bounds = [r.ellipsoid for r in results.values() if r.ellipsoid is not None]
    smallest = min(bounds, key=lambda e: e.volume) if bounds else None
    pts = sample_region(case, n_samples, seed, within=smallest)
    if pts.shape[0]:
        ax.scatter(pts[:, 0], pts[:, 1], s=1.0, color="0.6", alpha=0.5, label="true region",
                   rasterized=True)
    c = E.center
    R = 1.3 * float(np.sqrt(np.max(np.linalg.eigvalsh(E.shape))))
    t = np.linspace(-2 * R, 2 * R, 2)
    label: str | None = "strip edges"
    for s in case.strips:
        a = s.normal / np.linalg.norm(s.normal)
        d = np.array([-a[1], a[0]])
        for bound in (s.lo, s.hi):
            if not math.isfinite(bound):
                continue
            b = bound / np.linalg.norm(s.normal)
            p0 = a * b + d * float(d @ c)  # the point of the line closest to the prior centre
            line = p0[None, :] + t[:, None] * d[None, :]
            ax.plot(line[:, 0], line[:, 1], color="0.5", lw=0.8, ls="--", label=label)
            label = None
    for name, res in results.items():
        if res.ellipsoid is not None:
            area = res.ellipsoid.area
            plot_ellipse(ax, res.ellipsoid, color=METHOD_COLORS.get(name, None), lw=1.6,
                         label=f"{name} (area {area:.4g})")
    ax.set_xlim(c[0] - R, c[0] + R)
    ax.set_ylim(c[1] - R, c[1] + R)
    ax.set_aspect("equal")
    ax.set_title(f"{case.name} (M = {case.n_strips})")
    ax.legend(loc="upper right", fontsize=7)
    return fig
