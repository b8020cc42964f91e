"""Animation of a run: one frame per waypoint visit (takes results as input).

Each frame shows the map, the legs swept so far (the robot's disk swept along its true
trajectory), the robot's disk and heading at its true pose, the estimated pose and its
location set at the waypoint, and the estimated poses of the earlier visits. A collision ends
the animation with the disk at the contact, a safe halt with the disk where the monitor
stopped the robot. The figure follows the map's aspect ratio, and a long run is sampled
evenly (at most :data:`GIF_MAX_FRAMES` frames). Written as a GIF with matplotlib's
``PillowWriter`` (:func:`animate_run`), or as the HTML of a notebook's JavaScript player
(:func:`run_animation_html`).

Notes
-----
Paper section 3 (Figure 1: the set X̂ computed at a waypoint, maintained while driving) and
section 5 (the runs).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import matplotlib.colors
import matplotlib.pyplot as plt
import numpy as np
import shapely
from matplotlib.animation import FuncAnimation, PillowWriter
from matplotlib.patches import Circle
from matplotlib.patches import Polygon as MplPolygon

from setfusion.errors import ValidationError
from setfusion.plot_layout import outside_legend
from setfusion.world.plotting import plot_map

from .records import TrackerResult

__all__ = ["GIF_MAX_FRAMES", "animate_run", "frame_plan", "frame_trajectory_ends",
           "gif_figsize", "run_animation", "run_animation_html"]

GIF_MAX_FRAMES = 200
"""Most frames a GIF holds: a longer run is sampled evenly over its whole length (the first
and the last frame always included), not cut after its first visits."""

MAP_INCHES = 8.0
"""The longer side of the GIF's map panel (in): the figure follows the map's aspect ratio."""

LEGEND_INCHES = 3.2
"""Width of the legend column right of the map panel (in)."""


def frame_trajectory_ends(result: TrackerResult) -> list[int]:
    """Per waypoint visit, the index into ``result.trajectory`` of the pose it sensed at.

    The tracker appends the robot's pose after every command and senses on arrival, so visit
    ``i``'s true pose is a trajectory entry; entries are matched in order. A collision adds a
    last frame at the contact pose, a safe halt one at the pose where the monitor stopped the
    robot (the trajectory's last entry either way).
    """
    traj = result.trajectory
    ends, k = [], 0
    for r in result.records:
        while k < traj.shape[0] and not np.allclose(traj[k], r.true_pose, atol=1e-9):
            k += 1
        if k == traj.shape[0]:
            raise ValidationError(
                f"result: expected every visit's true pose on the trajectory, found visit "
                f"(leg {r.leg}, waypoint {r.waypoint}) missing"
            )
        ends.append(k)
    if result.collision is not None and traj.shape[0]:
        ends.append(traj.shape[0] - 1)
    elif result.status == "halted_safely" and traj.shape[0]:
        ends.append(traj.shape[0] - 1)  # where the monitor stopped the robot
    return ends


def frame_plan(n_frames: int, max_frames: int = GIF_MAX_FRAMES) -> list[int]:
    """Indices of the frames a GIF shows: all of them, or ``max_frames`` sampled evenly.

    Parameters
    ----------
    n_frames : int
        Frames of the whole run (:func:`frame_trajectory_ends`).
    max_frames : int
        At most this many (≥ 2 when ``n_frames`` ≥ 2).

    Returns
    -------
    list of int
        Increasing indices into ``range(n_frames)``, the first and the last included.
    """
    if max_frames < 1:
        raise ValidationError(f"max_frames: expected an integer >= 1, found {max_frames}")
    if n_frames <= max_frames:
        return list(range(n_frames))
    if max_frames == 1:
        return [n_frames - 1]
    return [int(round(k)) for k in np.linspace(0, n_frames - 1, max_frames)]


def gif_figsize(bounds: tuple[float, float, float, float]) -> tuple[float, float]:
    """Figure size (in) of a GIF of a map with ``bounds`` (x0, y0, x1, y1).

    The map panel's longer side is :data:`MAP_INCHES` and its other side follows the map's
    aspect ratio; a column of :data:`LEGEND_INCHES` on the right holds the legend, and
    margins hold the title and the axis labels.
    """
    x0, y0, x1, y1 = bounds
    w, h = max(x1 - x0, 1e-9), max(y1 - y0, 1e-9)
    scale = MAP_INCHES / max(w, h)
    map_w, map_h = max(w * scale, 2.0), max(h * scale, 2.0)
    return map_w + LEGEND_INCHES + 1.0, map_h + 1.0


def _swept(traj: np.ndarray, radius: float) -> shapely.Geometry:
    if traj.shape[0] < 2:
        return shapely.Point(traj[0, 0], traj[0, 1]).buffer(radius)
    return shapely.LineString(traj[:, :2]).buffer(radius)


def _patches_of(geom: shapely.Geometry, **kwargs: Any) -> list[MplPolygon]:
    polys = [geom] if isinstance(geom, shapely.Polygon) else list(getattr(geom, "geoms", []))
    return [MplPolygon(np.asarray(p.exterior.coords), closed=True, **kwargs) for p in polys
            if isinstance(p, shapely.Polygon) and not p.is_empty]


def run_animation(
    world: Any, result: TrackerResult, robot_radius: float, *, fps: int = 3,
    max_frames: int = GIF_MAX_FRAMES, title: str = "",
) -> FuncAnimation:
    """The animation of a run, one frame per waypoint visit (not yet rendered).

    The figure follows the map's aspect ratio (:func:`gif_figsize`); a run of more than
    ``max_frames`` frames is sampled evenly over its whole length (:func:`frame_plan`). A
    collision or a safe halt ends it with the robot's disk where it stopped.
    :func:`animate_run` writes it as a GIF, :func:`run_animation_html` as the HTML of a
    notebook's player.

    Parameters
    ----------
    world : WorldMap
        The map.
    result : TrackerResult
        The run.
    robot_radius : float
        Radius of the robot's disk (in).
    fps : int
        Frames per second.
    max_frames : int
        At most this many frames, sampled evenly from the first to the last (default
        :data:`GIF_MAX_FRAMES`).
    title : str
        Title prefix.

    Returns
    -------
    matplotlib.animation.FuncAnimation
        The animation; its figure is open until the caller closes it (``plt.close``).
    """
    if not robot_radius > 0:
        raise ValidationError(f"robot_radius: expected a number > 0, found {robot_radius}")
    every = frame_trajectory_ends(result)
    if not every:
        raise ValidationError("result: expected at least one waypoint visit, found none")
    shown = frame_plan(len(every), max_frames)
    traj = result.trajectory
    x0, y0, x1, y1 = world.boundary.bounds
    pad = 0.05 * max(x1 - x0, y1 - y0)
    fw, fh = gif_figsize((x0 - pad, y0 - pad, x1 + pad, y1 + pad))
    fig, ax = plt.subplots(figsize=(fw, fh))
    # the map panel, then the legend column (outside_legend puts it right of the axes)
    fig.subplots_adjust(left=0.8 / fw, right=(fw - LEGEND_INCHES - 0.2) / fw,
                        bottom=0.6 / fh, top=1.0 - 0.4 / fh)
    w = result.waypoints
    n_visits = len(result.records)

    def draw(j: int) -> None:
        i = shown[j]  # the frame of the whole run shown as the j-th
        ax.clear()
        plot_map(world, ax, show_names=False, robot_radius=0.0)
        ax.plot(w[:, 0], w[:, 1], "o--", color="tab:green", lw=0.8, ms=3, label="waypoints")
        k = every[i]
        for p in _patches_of(_swept(traj[: k + 1], robot_radius), facecolor="tab:orange",
                             alpha=0.18, edgecolor="none", zorder=2):
            ax.add_patch(p)
        ax.fill([], [], color="tab:orange", alpha=0.3, label="swept legs")
        ax.plot(traj[: k + 1, 0], traj[: k + 1, 1], color="tab:red", lw=0.8,
                label="true trajectory")
        q = traj[k]
        stopped = i >= n_visits  # the last frame of a collision or a safe halt
        collided = stopped and result.collision is not None
        colour = "red" if collided else "darkorange" if stopped else "tab:red"
        face = matplotlib.colors.to_rgba(colour, 0.35 if stopped else 0.12)
        ax.add_patch(Circle((q[0], q[1]), robot_radius, facecolor=face, edgecolor=colour,
                            lw=2.0 if stopped else 1.2,
                            zorder=6, label="robot at the collision" if collided
                            else "robot halted safely" if stopped else "robot (true pose)"))
        ax.plot([q[0], q[0] + robot_radius * np.cos(q[2])],
                [q[1], q[1] + robot_radius * np.sin(q[2])], color=colour, lw=1.5, zorder=7)
        visits = result.records[: min(i + 1, n_visits)]
        est = np.array([r.estimated.pose for r in visits])
        ax.plot(est[:, 0], est[:, 1], "+", color="tab:purple", ms=6, zorder=7,
                label="estimated poses")
        r = visits[-1]
        e = r.estimated.pose
        ax.plot([e[0], e[0] + 0.7 * robot_radius * np.cos(e[2])],
                [e[1], e[1] + 0.7 * robot_radius * np.sin(e[2])], color="tab:purple", lw=1.5,
                zorder=8, label="estimated heading")
        loc = r.estimated.location
        if loc is not None and not stopped:
            b = loc.boundary_points(64)
            ax.fill(b[:, 0], b[:, 1], color="tab:purple", alpha=0.25, zorder=7,
                    label="estimated set")
        ax.set_xlim(x0 - pad, x1 + pad)
        ax.set_ylim(y0 - pad, y1 + pad)
        what = (f"collision on leg {result.collision.leg}" if collided and result.collision
                else f"halted safely on leg {result.where.get('leg', '?')}" if stopped
                else f"leg {r.leg}, waypoint {r.waypoint}, drift {r.drift:.2f} in"
                + (f", set's largest semi-axis {loc.semi_axes()[0][-1]:.2g} in" if loc is not None
                   else ""))
        ax.set_title(f"{title + ': ' if title else ''}{what}")
        outside_legend(ax, fontsize=7)

    return FuncAnimation(fig, draw, frames=len(shown), interval=1000.0 / fps, repeat=False)


def animate_run(
    path: str | Path, world: Any, result: TrackerResult, robot_radius: float, *,
    fps: int = 3, max_frames: int = GIF_MAX_FRAMES, title: str = "", dpi: int = 80,
) -> Path:
    """Write a GIF of a run, one frame per waypoint visit; returns its path.

    The frames are :func:`run_animation`'s (sized to the map, sampled to at most
    ``max_frames``, ending where a collision or a safe halt stopped the robot).

    Parameters
    ----------
    path : str or Path
        The GIF to write.
    world : WorldMap
        The map.
    result : TrackerResult
        The run.
    robot_radius : float
        Radius of the robot's disk (in).
    fps : int
        Frames per second.
    max_frames : int
        At most this many frames, sampled evenly from the first to the last (default
        :data:`GIF_MAX_FRAMES`).
    title : str
        Title prefix.
    dpi : int
        Resolution.
    """
    anim = run_animation(world, result, robot_radius, fps=fps, max_frames=max_frames,
                         title=title)
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    try:
        anim.save(str(out), writer=PillowWriter(fps=fps), dpi=dpi)
    finally:
        plt.close(anim._fig)  # type: ignore[attr-defined]
    return out


def run_animation_html(
    world: Any, result: TrackerResult, robot_radius: float, *, fps: int = 3,
    max_frames: int = 40, title: str = "", dpi: int = 60,
) -> str:
    """The HTML of a JavaScript player of the run (``FuncAnimation.to_jshtml``).

    What a notebook shows inline (``IPython.display.HTML``): the frames of
    :func:`run_animation`, each an embedded PNG, with play, step and speed controls. The
    figure is closed afterwards, so a notebook does not also show its last frame as a still.

    Parameters
    ----------
    world : WorldMap
        The map.
    result : TrackerResult
        The run.
    robot_radius : float
        Radius of the robot's disk (in).
    fps : int
        Frames per second.
    max_frames : int
        At most this many frames (default 40: the HTML holds every frame, so its size grows
        with their number).
    title : str
        Title prefix.
    dpi : int
        Resolution of the frames.

    Returns
    -------
    str
        The player's HTML.
    """
    anim = run_animation(world, result, robot_radius, fps=fps, max_frames=max_frames,
                         title=title)
    fig = anim._fig  # type: ignore[attr-defined]
    try:
        fig.set_dpi(dpi)
        return str(anim.to_jshtml(fps=fps, default_mode="once"))
    finally:
        plt.close(fig)
