"""Figures that explain the planner: the waypoint rule Δε > W along a path, field variants.

Functions take planner results (:class:`~planning.suf.PlannedPath`,
:class:`~planning.suf.SufField`) and draw on a matplotlib ``Axes`` (created when ``ax`` is
None), returning it; legends are placed outside the data. No algorithm imports this module.

Notes
-----
Paper, section 3: "the distance separating two new estimations is chosen so that
Δε > W^{t+Δt}"; the rule and its set reading are documented in :mod:`planning.waypoints`.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import TYPE_CHECKING

import matplotlib.pyplot as plt
import numpy as np

from setfusion.plot_layout import outside_legend

from .plotting import plot_field
from .waypoints import drift_growth, turn_error

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

    from setfusion.world.maps import WorldMap
    from setfusion.world.odometry import OdometryErrorBounds

    from .suf import PlannedPath, SufField

__all__ = ["plot_field_grid", "plot_waypoint_rule"]

_REASON_LABEL = {"start": "start", "goal": "goal", "drift_exceeds_uncertainty": "Δε > W",
                 "leg_end": "leg end (collision)"}


def plot_waypoint_rule(
    planned: PlannedPath, suf: SufField, odometry: OdometryErrorBounds,
    ax: Axes | None = None, *, uncertainty: str = "min_semi_axis", overshoot: float = 12.0,
    title: str = "",
) -> Axes:
    """Δε from each waypoint and W along the path, against arc length: where the rule fires.

    W (black) is the field component the rule reads (``uncertainty``, default the smallest
    semi-axis of the predicted fused set) at the path's samples. Each coloured curve is Δε
    (:func:`planning.waypoints.drift_growth`, with the heading uncertainty on leaving the
    waypoint: the field's σθ plus :func:`planning.waypoints.turn_error` of the turn) from one
    waypoint onward, drawn ``overshoot`` inches past the next one. A waypoint marked Δε > W
    sits where its curve has crossed W (within the rule's window, at the lowest W); one
    marked "leg end" is where a longer straight leg would collide.
    """
    if ax is None:
        _, ax = plt.subplots(figsize=(10.0, 3.8))
    wp = planned.waypoints
    q = wp.samples
    s = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(q, axis=0).T))])  # arc length
    W = np.asarray(suf.component2d(uncertainty)(q), dtype=np.float64)
    TH = np.asarray(suf.component2d("theta_halfwidth")(q), dtype=np.float64)
    ax.plot(s, W, color="k", lw=1.4, label=f"W ({uncertainty.replace('_', ' ')})", zorder=5)
    cmap = plt.get_cmap("tab10")
    top = float(np.nanmax(W))
    for k in range(wp.n - 1):
        a, b = int(wp.indices[k]), int(wp.indices[k + 1])
        stop = int(np.searchsorted(s, s[b] + overshoot, side="right"))
        j = np.arange(a + 1, max(a + 2, min(stop, q.shape[0])))
        vec = q[j] - q[a]
        dist = np.hypot(vec[:, 0], vec[:, 1])
        turn = np.angle(np.exp(1j * (np.arctan2(vec[:, 1], vec[:, 0]) - wp.waypoints[k, 2])))
        de = drift_growth(dist, odometry, TH[a] + turn_error(turn, odometry))  # Δε
        ax.plot(s[j], de, color=cmap(k % 10), lw=1.2, label="Δε from waypoint k" if k == 0
                else None)
        top = max(top, float(de[: b - a].max()) if b > a else top)
    for k in range(wp.n):
        x = float(wp.arclength[k])
        ax.axvline(x, color="0.75", lw=0.8, zorder=1)
        ax.annotate(f"{k}: {_REASON_LABEL.get(wp.reasons[k], wp.reasons[k])}", (x, 1.0),
                    xycoords=("data", "axes fraction"), rotation=90, fontsize=7,
                    va="top", ha="right", xytext=(-2, -2), textcoords="offset points")
    ax.set_ylim(0.0, 1.35 * top)
    ax.set_xlim(0.0, float(s[-1]) + 2.0)
    ax.set_xlabel("arc length along the path (in)")
    ax.set_ylabel("in")
    ax.set_title(title or f"waypoint rule along the path (λ = {planned.lam:g}): {wp.n} waypoints")
    outside_legend(ax)
    return ax


def plot_field_grid(
    fields: Mapping[str, SufField], world: WorldMap, *, ncols: int = 2,
    theta: float | None = None, share_scale: bool = True,
) -> Figure:
    """One heat map per field (min over θ unless ``theta``), titled by the mapping's keys.

    With ``share_scale`` the colour scales are shared among the fields of the same measure,
    so that panels are comparable.
    """
    n = len(fields)
    nrows = -(-n // ncols)
    fig, axs = plt.subplots(nrows, ncols, figsize=(6.4 * ncols, 3.9 * nrows),
                            layout="constrained", squeeze=False)
    vmax: dict[str, float] = {}
    if share_scale:
        for f in fields.values():
            v = float(np.nanmax(f.values))
            vmax[f.measure] = max(vmax.get(f.measure, 0.0), v)
    for ax, (name, f) in zip(axs.ravel(), fields.items(), strict=False):
        plot_field(f, ax, theta=theta, world=world, vmax=vmax.get(f.measure))
        ax.set_title(name, fontsize=10)
    for ax in axs.ravel()[n:]:
        ax.set_axis_off()
    return fig
