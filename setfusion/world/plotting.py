"""Plots of the world: the map with its areas, the robot, a scan, paths.

Every function draws given results on a matplotlib ``Axes`` (created when ``ax`` is None) and
returns it; nothing here computes anything an algorithm needs, and no algorithm imports this
module.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.patches import Circle
from matplotlib.patches import Polygon as MplPolygon

from .._typing import ArrayLike

if TYPE_CHECKING:
    from matplotlib.axes import Axes

    from .laser import Scan
    from .maps import WorldMap

__all__ = ["MAX_OBSTACLE_LABELS", "plot_map", "plot_robot", "plot_scan"]

_AREA_COLORS = ("#cfe8ff", "#ffe3c4", "#d9f2d0", "#f2d0ec")

MAX_OBSTACLE_LABELS = 36
"""Obstacle names are drawn only on maps with at most this many obstacles: past a few dozen
(a building's SLAM map has about a hundred, many of them specks) the labels pile up into
unreadable clusters that hide the map."""


def _axes(ax: Axes | None) -> Axes:
    if ax is None:
        _, ax = plt.subplots(figsize=(9, 6.4))
    return ax


def plot_map(
    world: WorldMap,
    ax: Axes | None = None,
    *,
    show_areas: bool = True,
    show_configurations: bool = True,
    show_normals: bool = False,
    show_names: bool = True,
    robot_radius: float | None = None,
    max_names: int | None = MAX_OBSTACLE_LABELS,
) -> Axes:
    """Draw the boundary, the obstacles, the named areas and configurations.

    Parameters
    ----------
    world : WorldMap
        The map.
    ax : Axes, optional
        Where to draw.
    show_areas, show_configurations, show_normals, show_names : bool
        What to draw; normals are the outward normals of the visible segments.
    robot_radius : float, optional
        Draw the robot's disk at each configuration (default: the map's ``robot_radius``).
    max_names : int or None, optional
        With ``show_names``, obstacle names are drawn only when the map has at most this many
        obstacles (default :data:`MAX_OBSTACLE_LABELS`; ``None``: always).
    """
    ax = _axes(ax)
    label_obstacles = show_names and (max_names is None or len(world.obstacles) <= max_names)
    if show_areas:
        for i, (name, area) in enumerate(world.areas.items()):
            xy = np.asarray(area.exterior.coords)
            ax.add_patch(MplPolygon(xy, closed=True, facecolor=_AREA_COLORS[i % 4],
                                    edgecolor="none", alpha=0.7, zorder=0))
            c = area.representative_point()
            ax.text(c.x, c.y, f"area {name}", fontsize=11, color="0.35", ha="center",
                    va="center", zorder=1, style="italic")
    bxy = np.asarray(world.boundary.exterior.coords)
    ax.plot(bxy[:, 0], bxy[:, 1], color="k", lw=1.5 if world.boundary_visible else 1.0,
            ls="-" if world.boundary_visible else "--", zorder=2,
            label="boundary (wall)" if world.boundary_visible else "boundary (not a wall)")
    for name, poly, seen in zip(world.obstacle_names, world.obstacles, world.obstacle_visible,
                                strict=True):
        xy = np.asarray(poly.exterior.coords)
        # an obstacle the laser cannot see (visible: false) is hatched and light
        ax.add_patch(MplPolygon(xy, closed=True, facecolor="0.45" if seen else "0.85",
                                edgecolor="k", lw=1.0, hatch=None if seen else "///",
                                ls="-" if seen else "--", zorder=3))
        if label_obstacles:
            c = poly.representative_point()
            # on a dark box: a name wider than its obstacle stays readable over any background
            ax.text(c.x, c.y, name, fontsize=7, color="w" if seen else "k", ha="center",
                    va="center", zorder=4, clip_on=True,
                    bbox={"boxstyle": "round,pad=0.15", "lw": 0,
                          "fc": "0.3" if seen else "0.92", "alpha": 0.85})
    if show_normals and len(world.segments):
        seg = world.segments
        mid = 0.5 * (seg.p0 + seg.p1)
        n = seg.normal
        ax.quiver(mid[:, 0], mid[:, 1], n[:, 0], n[:, 1], color="tab:red", scale=30,
                  width=0.003, zorder=5)
    if show_configurations:
        radius = robot_radius if robot_radius is not None else world.robot_radius
        for name, q in world.configurations.items():
            plot_robot(ax, q, radius or 0.0, color="tab:green")
            ax.annotate(name, (q[0], q[1]), xytext=(4, 4), textcoords="offset points",
                        fontsize=12, weight="bold", color="tab:green", zorder=7)
    ax.set_aspect("equal")
    x0, y0, x1, y1 = world.boundary.bounds
    pad = 0.03 * max(x1 - x0, y1 - y0)
    ax.set_xlim(x0 - pad, x1 + pad)
    ax.set_ylim(y0 - pad, y1 + pad)
    ax.set_xlabel("x (in)")
    ax.set_ylabel("y (in)")
    ax.set_title(f"map '{world.name}'")
    return ax


def plot_robot(ax: Axes, pose: ArrayLike, radius: float, **kwargs: Any) -> Axes:
    """Draw a disk robot at ``pose`` (x, y, θ) with a heading tick."""
    q = np.asarray(pose, dtype=np.float64)
    color = kwargs.pop("color", "tab:blue")
    if radius > 0:
        ax.add_patch(Circle((q[0], q[1]), radius, facecolor="none", edgecolor=color, lw=1.2,
                            zorder=6, **kwargs))
    r = radius if radius > 0 else 3.0
    ax.plot([q[0], q[0] + r * np.cos(q[2])], [q[1], q[1] + r * np.sin(q[2])], color=color,
            lw=1.5, zorder=6)
    ax.plot(q[0], q[1], "o", color=color, ms=3, zorder=6)
    return ax


def plot_scan(
    ax: Axes, pose: ArrayLike, scan: Scan, *, rays: bool = True, **kwargs: Any
) -> Axes:
    """Draw a scan taken from ``pose``: its valid points in the world frame (and the rays)."""
    q = np.asarray(pose, dtype=np.float64)
    pts = scan.points()
    c, s = np.cos(q[2]), np.sin(q[2])
    world_pts = q[:2] + pts @ np.array([[c, s], [-s, c]])  # R(θ)·p, row form
    color = kwargs.pop("color", "tab:red")
    if rays and len(world_pts):
        segs = np.stack([np.broadcast_to(q[:2], world_pts.shape), world_pts], axis=1)
        from matplotlib.collections import LineCollection

        ax.add_collection(LineCollection(list(segs), colors=color, linewidths=0.3, alpha=0.25,
                                         zorder=5))
    ax.plot(world_pts[:, 0], world_pts[:, 1], ".", color=color, ms=2.5, zorder=6, **kwargs)
    return ax

