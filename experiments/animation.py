"""Animation of a run: one frame per waypoint visit (takes results as input).

Each frame shows the map, the legs swept so far (the robot's disk swept along its true
trajectory), the robot's disk and heading at its true pose, the estimated pose and its
location set at the waypoint, and the estimated poses of the earlier visits. A collision ends
the animation with the disk at the contact. Written as a GIF with matplotlib's
``PillowWriter``.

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

__all__ = ["animate_run", "frame_trajectory_ends"]


def frame_trajectory_ends(result: TrackerResult) -> list[int]:
    """Per waypoint visit, the index into ``result.trajectory`` of the pose it sensed at.

    The tracker appends the robot's pose after every command and senses on arrival, so visit
    ``i``'s true pose is a trajectory entry; entries are matched in order. A collision adds a
    last frame at the contact pose (the trajectory's last entry).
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
    return ends


def _swept(traj: np.ndarray, radius: float) -> shapely.Geometry:
    if traj.shape[0] < 2:
        return shapely.Point(traj[0, 0], traj[0, 1]).buffer(radius)
    return shapely.LineString(traj[:, :2]).buffer(radius)


def _patches_of(geom: shapely.Geometry, **kwargs: Any) -> list[MplPolygon]:
    polys = [geom] if isinstance(geom, shapely.Polygon) else list(getattr(geom, "geoms", []))
    return [MplPolygon(np.asarray(p.exterior.coords), closed=True, **kwargs) for p in polys
            if isinstance(p, shapely.Polygon) and not p.is_empty]


def animate_run(
    path: str | Path, world: Any, result: TrackerResult, robot_radius: float, *,
    fps: int = 3, max_frames: int = 200, title: str = "", dpi: int = 80,
) -> Path:
    """Write a GIF of a run, one frame per waypoint visit; returns its path.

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
        At most this many frames (the first visits are kept).
    title : str
        Title prefix.
    dpi : int
        Resolution.
    """
    if not robot_radius > 0:
        raise ValidationError(f"robot_radius: expected a number > 0, found {robot_radius}")
    ends = frame_trajectory_ends(result)[:max_frames]
    if not ends:
        raise ValidationError("result: expected at least one waypoint visit, found none")
    traj = result.trajectory
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig, ax = plt.subplots(figsize=(11, 6))
    fig.subplots_adjust(left=0.07, right=0.76)  # room for the legend right of the map
    x0, y0, x1, y1 = world.boundary.bounds
    pad = 0.05 * max(x1 - x0, y1 - y0)
    w = result.waypoints
    n_visits = len(result.records)

    def draw(i: int) -> None:
        ax.clear()
        plot_map(world, ax, show_names=False, robot_radius=0.0)
        ax.plot(w[:, 0], w[:, 1], "o--", color="tab:green", lw=0.8, ms=3, label="waypoints")
        k = ends[i]
        for p in _patches_of(_swept(traj[: k + 1], robot_radius), facecolor="tab:orange",
                             alpha=0.18, edgecolor="none", zorder=2):
            ax.add_patch(p)
        ax.fill([], [], color="tab:orange", alpha=0.3, label="swept legs")
        ax.plot(traj[: k + 1, 0], traj[: k + 1, 1], color="tab:red", lw=0.8,
                label="true trajectory")
        q = traj[k]
        collided = i >= n_visits
        colour = "red" if collided else "tab:red"
        face = matplotlib.colors.to_rgba(colour, 0.35 if collided else 0.12)
        ax.add_patch(Circle((q[0], q[1]), robot_radius, facecolor=face, edgecolor=colour,
                            lw=2.0 if collided else 1.2,
                            zorder=6, label="robot at the collision" if collided
                            else "robot (true pose)"))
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
        if loc is not None and not collided:
            b = loc.boundary_points(64)
            ax.fill(b[:, 0], b[:, 1], color="tab:purple", alpha=0.25, zorder=7,
                    label="estimated set")
        ax.set_xlim(x0 - pad, x1 + pad)
        ax.set_ylim(y0 - pad, y1 + pad)
        what = (f"collision on leg {result.collision.leg}" if collided and result.collision
                else f"leg {r.leg}, waypoint {r.waypoint}, drift {r.drift:.2f} in"
                + (f", set's largest semi-axis {loc.semi_axes()[0][-1]:.2g} in" if loc is not None
                   else ""))
        ax.set_title(f"{title + ': ' if title else ''}{what}")
        outside_legend(ax, fontsize=7)

    anim = FuncAnimation(fig, draw, frames=len(ends), interval=1000.0 / fps, repeat=False)
    anim.save(str(out), writer=PillowWriter(fps=fps), dpi=dpi)
    plt.close(fig)
    return out
