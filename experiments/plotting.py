"""Figures of experiment runs (takes results as input; no algorithm imports this module).

* :func:`plot_run_map` — the map, the path and its waypoints, the true trajectory, the
  estimated location sets at the waypoints (diamonds, in map units, for sets too small to
  see) and the robot's disk at a collision or a safe halt; the legend outside the map;
* :func:`plot_drift` — drift at every visited waypoint, leg by leg;
* :func:`plot_drift_components` — the x and y components of the drift;
* :func:`plot_sweep` — per-leg drift statistics of a sweep;
* :func:`plot_robustness` — heat maps of where each of the paper's claims holds.

Notes
-----
Paper: section 5 (Figure 3: the workspace and the two paths; Table 1: the drift).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.patches import Polygon as MplPolygon

from setfusion.plot_layout import outside_legend
from setfusion.world.plotting import plot_map

from .records import TrackerResult

SMALL_SET_FRACTION = 0.006
"""A set whose largest semi-axis is under this fraction of the map's size (about 1 in on the
paper's 180 in map) is drawn as a marker: as an ellipse it would be an invisible dot."""

MAX_WAYPOINT_LABELS = 40
"""Waypoint numbers are written on the run map only for paths of at most this many
waypoints (past that they pile up over the path)."""


def draw_sets(
    ax: Axes, sets: Sequence[Any], *, largest: float, smallest: float,
    color: str = "tab:purple", label: str = "estimated location set",
) -> tuple[int, int]:
    """Draw location ellipsoids; tiny ones as markers, huge ones not at all.

    Returns ``(n_small, n_skipped)``; every kind drawn gets one legend entry.
    """
    small, skipped, drawn = [], 0, 0
    for loc in sets:
        if loc is None:
            continue
        a_max = float(loc.semi_axes()[0][-1])
        if a_max > largest:
            skipped += 1  # a set larger than a fraction of the map would hide it
            continue
        if a_max < smallest:
            small.append(np.asarray(loc.center, dtype=float)[:2])
            continue
        b = loc.boundary_points(48)
        ax.fill(b[:, 0], b[:, 1], color=color, alpha=0.15, lw=0, zorder=5)
        ax.plot(np.r_[b[:, 0], b[0, 0]], np.r_[b[:, 1], b[0, 1]], color=color, lw=0.6,
                zorder=5, label=label if drawn == 0 else None)
        drawn += 1
    for i, c in enumerate(small):
        # a diamond in map units whose half-diagonal is the threshold: it covers no more than
        # a set at the threshold would, so it scales with the map and never hides the path
        ax.add_patch(MplPolygon(c + smallest * _DIAMOND, closed=True, facecolor="none",
                                edgecolor=color, lw=0.9, zorder=7,
                                label=None if i else f"{label} smaller than {smallest:.2g} in "
                                "(diamond of that size)"))
    if skipped:
        total = sum(loc is not None for loc in sets)
        ax.plot([], [], color=color, lw=0.5, ls=":",
                label=f"{label}: {skipped} of {total} sets larger than {largest:.0f} in "
                      "(not drawn)")
    return len(small), skipped


_DIAMOND = np.array([[1.0, 0.0], [0.0, 1.0], [-1.0, 0.0], [0.0, -1.0]])


def draw_halt(ax: Axes, pose: Any, radius: float | None, where: Mapping[str, int]) -> None:
    """The robot's disk where the safety monitor halted it, with a stop marker at its centre.

    Parameters
    ----------
    ax : Axes
        Where to draw.
    pose : array_like, shape (3,)
        The robot's true pose at the halt (the trajectory's last entry).
    radius : float or None
        The robot's radius; without one only the marker is drawn.
    where : mapping
        The run's ``where`` (``leg`` and ``waypoint`` it was heading for).
    """
    from matplotlib.patches import Circle

    p = np.asarray(pose, dtype=float)
    text = (f"halted safely (leg {where.get('leg', '?')}, toward waypoint "
            f"{where.get('waypoint', '?')})")
    if radius:
        ax.add_patch(Circle((p[0], p[1]), radius, facecolor=(1.0, 0.55, 0.0, 0.25),
                            edgecolor="darkorange", lw=1.5, zorder=8, label=text))
        ax.plot(p[0], p[1], "8", color="darkorange", ms=6, zorder=9)
    else:
        ax.plot(p[0], p[1], "8", color="darkorange", ms=9, zorder=9, label=text)


def draw_collision(ax: Axes, pose: Any, radius: float | None, leg: int) -> None:
    """The robot's disk where it touched an obstacle or left the workspace (and its centre)."""
    from matplotlib.patches import Circle

    p = np.asarray(pose, dtype=float)
    if radius:
        ax.add_patch(Circle((p[0], p[1]), radius, facecolor=(1.0, 0.0, 0.0, 0.25),
                            edgecolor="red", lw=1.5, zorder=8,
                            label=f"robot at the collision (leg {leg})"))
        ax.plot(p[0], p[1], "x", color="red", ms=6, zorder=9)
    else:
        ax.plot(p[0], p[1], "rX", ms=12, zorder=9, label=f"collision (leg {leg})")


def plot_run_map(
    world: Any, result: TrackerResult, *, ax: Axes | None = None, title: str = "",
    max_sets: int = 60, max_set_fraction: float = 0.25, robot_radius: float | None = None,
) -> Figure:
    """The map with the path, the true trajectory and the estimated sets.

    The last ``max_sets`` estimated location sets are drawn, except those whose largest
    semi-axis exceeds ``max_set_fraction`` of the map's size (they would cover it); sets under
    :data:`SMALL_SET_FRACTION` of the map's size are drawn as diamonds of that size (in map
    units, so they scale with the map). A collision shows the robot's disk (``robot_radius``,
    default the map's), a safe halt the disk where the monitor stopped the robot (status
    ``halted_safely``, at ``where``). Waypoint numbers are written for paths of at most
    :data:`MAX_WAYPOINT_LABELS` waypoints. The legend sits outside the map.
    """
    if ax is None:
        fig, ax = plt.subplots(figsize=(11, 6.5))
    else:
        fig = ax.get_figure()  # type: ignore[assignment]
    plot_map(world, ax, show_names=False, robot_radius=0.0)
    w = result.waypoints
    ax.plot(w[:, 0], w[:, 1], "o--", color="tab:green", lw=1, ms=4, label="path / waypoints",
            zorder=6)
    for i, p in enumerate(w if len(w) <= MAX_WAYPOINT_LABELS else []):
        ax.annotate(str(i + 1), (p[0], p[1]), fontsize=7, color="tab:green",
                    textcoords="offset points", xytext=(-8, -10))
    traj = result.trajectory
    if traj.size:
        ax.plot(traj[:, 0], traj[:, 1], color="tab:red", lw=0.8, alpha=0.8,
                label="true trajectory", zorder=6)
    x0, y0, x1, y1 = world.boundary.bounds
    size = max(x1 - x0, y1 - y0)
    draw_sets(ax, [r.estimated.location for r in result.records[-max_sets:]],
              largest=max_set_fraction * size, smallest=SMALL_SET_FRACTION * size)
    if result.collision is not None:
        radius = robot_radius if robot_radius is not None else getattr(world, "robot_radius",
                                                                       None)
        draw_collision(ax, result.collision.true_pose, radius, result.collision.leg)
    elif result.status == "halted_safely" and traj.size:
        radius = robot_radius if robot_radius is not None else getattr(world, "robot_radius",
                                                                       None)
        draw_halt(ax, traj[-1], radius, result.where)
    pad = 0.08 * size
    ax.set_xlim(x0 - pad, x1 + pad)  # the map, not the (possibly huge) sets, sets the view
    ax.set_ylim(y0 - pad, y1 + pad)
    ax.set_title(title or f"{result.localizer}: {result.status}")
    outside_legend(ax, fontsize=7)
    return fig


def _leg_axis(result: TrackerResult) -> tuple[np.ndarray, list[int]]:
    visits = np.arange(len(result.records))
    recs = result.records
    starts = [i for i, r in enumerate(recs) if i == 0 or r.leg != recs[i - 1].leg]
    return visits, starts


def plot_drift(result: TrackerResult, *, ax: Axes | None = None, title: str = "") -> Figure:
    """Drift (in) at every visited waypoint, legs separated by vertical lines."""
    if ax is None:
        fig, ax = plt.subplots(figsize=(9, 3.5))
    else:
        fig = ax.get_figure()  # type: ignore[assignment]
    visits, starts = _leg_axis(result)
    ax.plot(visits, result.drifts(), "o-", ms=3, lw=1, color="tab:red")
    for s in starts:
        ax.axvline(s - 0.5, color="0.8", lw=0.8)
    _mark_stop(ax, result)
    ax.set_xlabel("waypoint visit (legs separated by lines)")
    ax.set_ylabel("drift (in)")
    ax.set_title(title or "drift per leg")
    return fig


def _mark_stop(ax: Axes, result: TrackerResult) -> None:
    """A vertical line after the last visit of a run that collided or halted safely."""
    if result.status not in ("collided", "halted_safely"):
        return
    where = result.where
    what = "collided" if result.status == "collided" else "halted safely"
    ax.axvline(len(result.records) - 0.5, color="red" if result.collided else "darkorange",
               lw=1.5, ls="--", label=f"{what} (leg {where.get('leg', '?')}, toward waypoint "
               f"{where.get('waypoint', '?')})")
    ax.legend(fontsize=8, loc="upper left")


def plot_drift_components(
    result: TrackerResult, *, ax: Axes | None = None, title: str = ""
) -> Figure:
    """|x| and |y| components of the drift at every visited waypoint."""
    if ax is None:
        fig, ax = plt.subplots(figsize=(9, 3.5))
    else:
        fig = ax.get_figure()  # type: ignore[assignment]
    visits, starts = _leg_axis(result)
    dx = np.array([abs(r.drift_x) for r in result.records])
    dy = np.array([abs(r.drift_y) for r in result.records])
    ax.plot(visits, dx, "o-", ms=3, lw=1, label="|x| component")
    ax.plot(visits, dy, "s-", ms=3, lw=1, label="|y| component")
    for s in starts:
        ax.axvline(s - 0.5, color="0.8", lw=0.8)
    _mark_stop(ax, result)
    ax.set_xlabel("waypoint visit (legs separated by lines)")
    ax.set_ylabel("drift component (in)")
    ax.set_title(title or "x and y components of the drift")
    ax.legend(fontsize=8)
    return fig


def plot_sweep(
    per_leg: Mapping[str, Sequence[Sequence[float]]], *, ax: Axes | None = None,
    title: str = "",
) -> Figure:
    """Mean (and range) of the per-leg maximum drift over seeds, one line per test."""
    if ax is None:
        fig, ax = plt.subplots(figsize=(8, 4))
    else:
        fig = ax.get_figure()  # type: ignore[assignment]
    for name, legs in per_leg.items():
        means = [float(np.mean(v)) if len(v) else np.nan for v in legs]
        lo = [float(np.min(v)) if len(v) else np.nan for v in legs]
        hi = [float(np.max(v)) if len(v) else np.nan for v in legs]
        x = np.arange(1, len(legs) + 1)
        ax.plot(x, means, "o-", ms=3, label=name)
        ax.fill_between(x, lo, hi, alpha=0.15)
    ax.set_xlabel("leg")
    ax.set_ylabel("max drift in the leg (in)")
    ax.set_title(title or "drift per leg over seeds")
    ax.legend(fontsize=8)
    return fig


def save_run_figures(
    out_dir: Path, world: Any, result: TrackerResult, *, title: str = "", fmt: str = "png",
    robot_radius: float | None = None,
) -> dict[str, Path]:
    """Write the three figures of a run; returns their paths."""
    out_dir.mkdir(parents=True, exist_ok=True)
    paths = {
        "map": out_dir / f"map.{fmt}",
        "drift": out_dir / f"drift.{fmt}",
        "drift_components": out_dir / f"drift_components.{fmt}",
    }
    makers = {
        "map": lambda: plot_run_map(world, result, title=title, robot_radius=robot_radius),
        "drift": lambda: plot_drift(result, title=f"{title}: drift" if title else ""),
        "drift_components": lambda: plot_drift_components(
            result, title=f"{title}: drift components" if title else ""
        ),
    }
    for key, make in makers.items():
        fig = make()
        fig.tight_layout()
        fig.savefig(paths[key], dpi=110, bbox_inches="tight")
        plt.close(fig)
    return paths


def save_paper_figure(path: Path, results: Mapping[str, TrackerResult]) -> Path:
    """Largest drift per leg of each of the paper's tests, one figure (collisions marked)."""
    fig, ax = plt.subplots(figsize=(8, 4))
    for name, result in results.items():
        per_leg: dict[int, float] = {}
        for r in result.records:
            per_leg[r.leg] = max(per_leg.get(r.leg, 0.0), r.drift)
        legs = sorted(per_leg)
        (line,) = ax.plot(legs, [per_leg[k] for k in legs], "o-", ms=4, label=name)
        if result.collision is not None:
            ax.plot(result.collision.leg, per_leg.get(result.collision.leg, 0.0), "X",
                    color=line.get_color(), ms=11)
    ax.set_xlabel("leg")
    ax.set_ylabel("largest drift in the leg (in)")
    ax.set_title("The paper's four tests: drift per leg (X: collision)")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def save_sweep_figure(path: Path, digests: Sequence[Any]) -> Path:
    """Per-leg maximum drift over seeds, per config, from sweep digests."""
    per: dict[str, list[list[float]]] = {}
    for d in digests:
        legs = per.setdefault(d.name, [])
        for k, v in enumerate(d.leg_max_drift):
            while len(legs) <= k:
                legs.append([])
            legs[k].append(v)
    fig = plot_sweep(per)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def save_plan_figure(path: Path, world: Any, field: Any, planned: Any, *, title: str = "") -> Path:
    """Heat map of the field (min over θ) with the planned path and its numbered waypoints.

    Parameters
    ----------
    path : Path
        The image file (its suffix picks the format).
    world : setfusion.world.maps.WorldMap
        The map.
    field : planning.suf.SufField
        The field the path was planned on.
    planned : planning.suf.PlannedPath
        The planned path.
    title : str
        Figure title.
    """
    from planning.plotting import plot_field, plot_planned_path
    from setfusion.world.plotting import plot_map

    fig, ax = plt.subplots(figsize=(10, 6.4))
    plot_field(field, ax, colorbar=True)
    plot_map(world, ax, show_areas=False)
    plot_planned_path(ax, planned, label=f"λ = {planned.lam:g}", color="tab:red",
                      radius=field.robot_radius)
    ax.legend(loc="upper left", bbox_to_anchor=(1.15, 1.0), fontsize=8, framealpha=0.9)
    ax.set_title(title or "Planned path and waypoints over the SUF field (min over θ)")
    fig.tight_layout()
    fig.savefig(path, dpi=130)
    plt.close(fig)
    return path


def plot_robustness(data: Mapping[str, Any]) -> Figure:
    """Heat maps of a robustness study: per knob, the fraction of seeds where each claim holds.

    Parameters
    ----------
    data : mapping
        The content of ``robustness.json`` (``experiments.robustness.run_robustness``): one
        panel per varied knob, claims as rows, the knob's values as columns (the calibrated
        value's column label is starred).
    """
    cells = data["cells"]
    claims = list(cells[0]["claims"])
    names = [n for n in data["knobs"] if any(c["varied"] == n for c in cells)]
    if not names:
        names = list(data["knobs"])[:1]
    fig, axes = plt.subplots(1, len(names), figsize=(3.2 * len(names) + 3.5, 0.45 * len(claims)
                                                      + 2.0), squeeze=False)
    image = None
    for j, (ax, name) in enumerate(zip(axes[0], names, strict=True)):
        row = sorted((c for c in cells if c["varied"] in (name, None)),
                     key=lambda c: c["knobs"][name])
        grid = np.array([[c["claims"][k] for c in row] for k in claims])
        image = ax.imshow(grid, vmin=0.0, vmax=1.0, cmap="RdYlGn", aspect="auto")
        calibrated = data["knobs"][name]["calibrated"]
        ax.set_xticks(range(len(row)))
        ax.set_xticklabels([f"{c['knobs'][name]:g}" + ("*" if c["knobs"][name] == calibrated
                                                       else "") for c in row])
        unit = data["knobs"][name]["unit"]
        ax.set_xlabel(f"{name}" + (f" ({unit})" if unit else ""))
        ax.set_yticks(range(len(claims)))
        ax.set_yticklabels(claims if j == 0 else [""] * len(claims), fontsize=8)
        for (i, k), v in np.ndenumerate(grid):
            ax.text(k, i, f"{v:.2f}", ha="center", va="center", fontsize=7)
    if image is not None:
        fig.colorbar(image, ax=axes[0].tolist(), label="fraction of seeds where the claim holds")
    fig.suptitle(f"Claims over {len(data['seeds'])} seeds per cell (* calibrated value)")
    return fig


def save_robustness_figure(path: Path, data: Mapping[str, Any]) -> Path:
    """Write :func:`plot_robustness` to ``path``."""
    fig = plot_robustness(data)
    fig.savefig(path, dpi=110, bbox_inches="tight")
    plt.close(fig)
    return path
