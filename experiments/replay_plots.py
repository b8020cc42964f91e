"""Figures of real logs: the map built from a log, and a replay's sets along the reference path.

Takes results as input; no algorithm imports this module.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import matplotlib.pyplot as plt
import numpy as np

from setfusion.plot_layout import outside_legend
from setfusion.world.plotting import plot_map
from setfusion.world.rosmap import INCHES_PER_METRE

from .plotting import draw_sets

__all__ = ["ESTIMATOR_COLORS", "MAX_SETS_DRAWN", "save_log_map_figure", "save_replay_figure"]

ESTIMATOR_COLORS = {"c_estimator": "tab:purple", "ekf": "tab:orange", "mcl": "tab:green"}
"""The colour of each estimator's sets."""
MAX_SETS_DRAWN = 60
"""At most this many sets per estimator are drawn (evenly spread along the replay)."""


def save_log_map_figure(path: Path, image: np.ndarray, resolution_m: float,
                        origin_m: tuple[float, float], poses: np.ndarray, *,
                        title: str = "") -> Path:
    """The occupancy grid (trinary image, top row first) and the reference positions used.

    Parameters
    ----------
    path : Path
        The PNG to write.
    image : ndarray of uint8, shape (H, W)
        ``map_server`` pixels: occupied 0, free 254, unknown 205.
    resolution_m : float
        Cell size (m).
    origin_m : (float, float)
        Lower-left corner of the lower-left cell (m).
    poses : ndarray, shape (N, 3)
        Reference poses of the scans used (inches).
    title : str
        The figure's title.
    """
    h, w = image.shape
    k = INCHES_PER_METRE
    x0, y0 = origin_m[0] * k, origin_m[1] * k
    cell = resolution_m * k
    fig, ax = plt.subplots(figsize=(8, 8 * h / max(w, 1) + 0.8))
    ax.imshow(image, cmap="gray", vmin=0, vmax=255, interpolation="nearest",
              extent=(x0, x0 + w * cell, y0, y0 + h * cell))
    if len(poses):
        ax.plot(poses[:, 0], poses[:, 1], ".", color="tab:red", ms=2, label="reference poses")
        outside_legend(ax, loc="below")
    ax.set_aspect("equal")
    ax.set_xlabel("x (in)")
    ax.set_ylabel("y (in)")
    ax.set_title(title, fontsize=10)
    fig.savefig(path, dpi=110, bbox_inches="tight")
    plt.close(fig)
    return path


def save_replay_figure(path: Path, world: Any, scans: Sequence[Any],
                       sets: Mapping[str, Sequence[Any]], *, title: str = "") -> Path:
    """The map, the reference trajectory and each estimator's location sets along it.

    Parameters
    ----------
    path : Path
        The PNG to write.
    world : WorldMap
        The map.
    scans : sequence of LogScan
        The scans replayed (their reference poses are drawn).
    sets : mapping of str to sequence of Ellipsoid or None
        Per estimator, its location set at each scan (``None`` where it gave none); at most
        :data:`MAX_SETS_DRAWN` of them are drawn, sets larger than a quarter of the map not at
        all (:func:`experiments.plotting.draw_sets` counts them in the legend).
    title : str
        The figure's title.
    """
    x0, y0, x1, y1 = world.boundary.bounds
    span = max(x1 - x0, y1 - y0)
    fig, ax = plt.subplots(figsize=(10, 10 * (y1 - y0) / max(x1 - x0, 1e-9) + 0.8))
    plot_map(world, ax, show_areas=False, show_configurations=False, show_names=False)
    refs = np.array([s.reference for s in scans if s.reference is not None])
    if len(refs):
        ax.plot(refs[:, 0], refs[:, 1], "-", color="tab:red", lw=0.8, zorder=6,
                label="reference trajectory")
    for name, seq in sets.items():
        idx = np.unique(np.linspace(0, len(seq) - 1, min(MAX_SETS_DRAWN, len(seq))).astype(int))
        draw_sets(ax, [seq[i] for i in idx], largest=0.25 * span, smallest=1.0,
                  color=ESTIMATOR_COLORS.get(name, "tab:blue"), label=f"{name} location set")
    ax.set_title(title, fontsize=10)
    outside_legend(ax, loc="below", ncols=2)
    fig.savefig(path, dpi=110, bbox_inches="tight")
    plt.close(fig)
    return path
