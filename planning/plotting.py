"""Plots of the planner's results: the field as heat maps, the paths and their waypoints.

Every function takes results (:class:`~planning.suf.SufField`, :class:`~planning.suf.PaperPaths`
…) and draws them on a matplotlib ``Axes`` (created when ``ax`` is None), returning it. The map
is drawn by :func:`setfusion.world.plotting.plot_map`. No algorithm imports this module.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.patches import Circle

from setfusion.world.plotting import plot_map

from .field import measure_unit

if TYPE_CHECKING:
    from matplotlib.axes import Axes

    from setfusion.world.maps import WorldMap

    from .suf import PaperPaths, PlannedPath, SufField

__all__ = ["plot_field", "plot_leg_certificate", "plot_paper_paths", "plot_planned_path"]


def _axes(ax: Axes | None) -> Axes:
    if ax is None:
        _, ax = plt.subplots(figsize=(9, 6.4))
    return ax


def plot_field(
    suf: SufField,
    ax: Axes | None = None,
    *,
    theta: float | None = None,
    world: WorldMap | None = None,
    cmap: str = "viridis",
    vmax: float | None = None,
    colorbar: bool = True,
) -> Axes:
    """Heat map of the field: the slice at heading ``theta`` or, if None, the min over θ.

    Parameters
    ----------
    suf : SufField
        The field.
    ax : Axes, optional
        Where to draw.
    theta : float, optional
        Heading (rad) of the slice (nearest grid heading); None: ``min_θ f``.
    world : WorldMap, optional
        Draw the map on top.
    cmap : str
        Colormap.
    vmax : float, optional
        Colour scale maximum.
    colorbar : bool
        Add a colour bar.
    """
    ax = _axes(ax)
    if theta is None:
        img = suf.min_over_theta()
        title = f"SUF {suf.measure}: min over θ"
    else:
        k = suf.index_of((suf.xs[0], suf.ys[0], theta))[2]
        img = np.where(suf.free, suf.values[:, :, k], np.nan)
        title = f"SUF {suf.measure}: θ = {math.degrees(suf.thetas[k]):.0f}°"
    dx, dy = suf.xs[1] - suf.xs[0], suf.ys[1] - suf.ys[0]
    extent = (suf.xs[0] - dx / 2, suf.xs[-1] + dx / 2, suf.ys[0] - dy / 2, suf.ys[-1] + dy / 2)
    im = ax.imshow(img.T, origin="lower", extent=extent, cmap=cmap, vmax=vmax,
                   interpolation="nearest", zorder=1)
    if colorbar:
        ax.figure.colorbar(im, ax=ax, shrink=0.8,
                           label=f"{suf.measure} ({measure_unit(suf.measure)})")
    if world is not None:
        plot_map(world, ax, show_areas=False)
    ax.set_title(title)
    ax.set_aspect("equal")
    return ax


def plot_planned_path(
    ax: Axes, planned: PlannedPath, *, label: str, color: str, radius: float | None = None,
    show_graph: bool = True, end_offset: tuple[float, float] = (0.0, -12.0), **kwargs: Any,
) -> Axes:
    """Draw a planned path (final, and the graph path dashed), its waypoints numbered.

    The numbers of the first and last waypoint (the start and the goal, which the map labels)
    are set ``end_offset`` points (default: below) from their points so that they do not cover
    those labels.
    """
    if show_graph and planned.refinement is not None and planned.refinement.accepted:
        g = planned.graph.points
        ax.plot(g[:, 0], g[:, 1], "--", color=color, lw=0.8, alpha=0.6, zorder=5,
                label=f"{label}: graph path before refinement")
    p = planned.path
    ax.plot(p[:, 0], p[:, 1], "-", color=color, lw=1.6, zorder=6,
            label=f"{label}: {planned.length:.0f} in, {planned.waypoints.n} waypoints", **kwargs)
    w = planned.waypoints.waypoints
    ax.plot(w[:, 0], w[:, 1], "s", color=color, ms=5, mec="k", mew=0.6, zorder=7)
    for i, (x, y, _) in enumerate(w):
        end = i in (0, len(w) - 1)
        ax.annotate(str(i), (x, y), textcoords="offset points",
                    xytext=end_offset if end else (4, 4), ha="center" if end else "left",
                    va="top" if end else "baseline", fontsize=8, color=color, zorder=8,
                    fontweight="bold" if end else "normal")
    if radius is not None:
        for x, y, _ in w:
            ax.add_patch(Circle((x, y), radius, fill=False, ec=color, lw=0.5, alpha=0.5,
                                zorder=6))
    return ax


def plot_paper_paths(
    world: WorldMap, paths: PaperPaths, ax: Axes | None = None, *, field: bool = True,
    radius: bool = False,
) -> Axes:
    """Both paper paths and their waypoints on the map (over the min-over-θ field)."""
    ax = _axes(ax)
    if field:
        plot_field(paths.field, ax, colorbar=True)
    plot_map(world, ax, show_areas=not field)
    r = paths.field.robot_radius if radius else None
    plot_planned_path(ax, paths.shortest, label="a (λ = 0)", color="tab:red", radius=r,
                      end_offset=(-7.0, -12.0))
    plot_planned_path(ax, paths.suf, label=f"b (λ = {paths.suf.lam:g})", color="w"
                      if field else "tab:blue", radius=r, end_offset=(7.0, -12.0))
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.12), ncol=2, fontsize=8)  # below the map
    ax.set_title("Paths a (shortest) and b (SUF) with their waypoints")
    return ax


def plot_leg_certificate(
    world: WorldMap,
    certificate: Any,
    ax: Axes | None = None,
    *,
    title: str | None = None,
) -> Axes:
    """A leg certificate on the map: swept set, the robot disk dilation, the clearance.

    Parameters
    ----------
    world : WorldMap
        The map.
    certificate : planning.certify.LegCertificate
        The certificate to draw: its sub-step polygons (their union contains every position
        of the robot's centre during the leg), that union dilated by the robot's radius (every
        possible robot disk), and a segment from the critical polygon to the nearest point of
        the forbidden region, labelled with the guaranteed clearance.
    ax : Axes, optional
        Where to draw.
    title : str, optional
        Title (default: certified or not, and the clearance).

    Notes
    -----
    ``docs/certified_motion.md`` derives the bound.
    """
    import shapely
    from shapely.ops import nearest_points

    from .certify import ForbiddenRegion, swept_polygon

    ax = _axes(ax)
    plot_map(world, ax, show_areas=False)  # area tints would read as the swept sets' colours
    swept = swept_polygon(certificate)
    dilated = swept.buffer(certificate.robot_radius)
    layers: tuple[tuple[Any, dict[str, Any]], ...] = (
        (dilated, {"facecolor": "tab:orange", "alpha": 0.25, "label": "swept set ⊕ robot disk"}),
        (swept, {"facecolor": "tab:blue", "alpha": 0.6, "label": "swept set of centres"}))
    for geom, kw in layers:
        parts = getattr(geom, "geoms", [geom])
        for k, g in enumerate(parts):
            x, y = g.exterior.xy
            ax.fill(x, y, edgecolor="none", **(kw if k == 0 else {**kw, "label": None}))
    crit = shapely.Polygon(certificate.pieces[certificate.critical_step])
    a, b = nearest_points(crit, ForbiddenRegion.of(world).geometry)
    ax.plot([a.x, b.x], [a.y, b.y], "k-", lw=1.2, label="distance to the nearest obstacle")
    ax.annotate(f"clearance {certificate.min_clearance:.2f} in", (b.x, b.y), fontsize=8)
    start = certificate.start.location.center
    end = start + certificate.command.distance * np.array(
        [math.cos(certificate.start.orientation.center + certificate.command.turn),
         math.sin(certificate.start.orientation.center + certificate.command.turn)])
    ax.plot([start[0], end[0]], [start[1], end[1]], "k--", lw=0.8, label="commanded leg")
    verdict = "certified" if certificate.certified else "not certified"
    ax.set_title(title or f"leg {verdict}: guaranteed clearance "
                 f"{certificate.min_clearance:.2f} in")
    ax.legend(loc="upper right", fontsize=7)
    ax.set_aspect("equal")
    return ax
