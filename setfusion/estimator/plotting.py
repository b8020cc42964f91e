"""Plots of C-estimator results: the scan, the fitted lines, the strips, prior and fused sets.

Every function draws given results on a matplotlib ``Axes`` (created when ``ax`` is None) and
returns it. Nothing here computes anything an algorithm needs; no algorithm imports this module.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.collections import LineCollection

from .._typing import ArrayLike
from ..world.plotting import plot_map, plot_robot
from .matching import PointCode

if TYPE_CHECKING:
    from matplotlib.axes import Axes

    from ..sets import Ellipsoid
    from ..world.laser import Scan
    from ..world.maps import WorldMap
    from .cestimator import EstimationResult
    from .state import Consensus

__all__ = ["plot_consensus", "plot_estimation", "plot_orientation"]


def _axes(ax: Axes | None) -> Axes:
    if ax is None:
        _, ax = plt.subplots(figsize=(8, 6))
    return ax


def _ellipse(ax: Axes, E: Ellipsoid, **kwargs: Any) -> None:
    pts = E.boundary_points(128)
    pts = np.vstack([pts, pts[:1]])
    ax.plot(pts[:, 0], pts[:, 1], **kwargs)


def plot_consensus(consensus: Consensus, ax: Axes | None = None, *, label: str | None = None,
                   heading_length: float = 6.0, **kwargs: Any) -> Axes:
    """Draw a consensus: its ellipse and the ends of its orientation arc as a wedge."""
    ax = _axes(ax)
    color = kwargs.pop("color", "tab:blue")
    _ellipse(ax, consensus.location, color=color, label=label, **kwargs)
    c = consensus.location.center
    o = consensus.orientation
    for a, ls in ((o.center, "-"), (o.lo, ":"), (o.hi, ":")):
        ax.plot([c[0], c[0] + heading_length * math.cos(a)],
                [c[1], c[1] + heading_length * math.sin(a)], ls, color=color, lw=1.0)
    return ax


def plot_estimation(
    world: WorldMap,
    result: EstimationResult,
    scan: Scan | None = None,
    ax: Axes | None = None,
    *,
    true_pose: ArrayLike | None = None,
    window: float | None = None,
    show_hypotheses: bool = True,
) -> Axes:
    """Draw one estimation cycle on the map.

    Parameters
    ----------
    world : WorldMap
        The map.
    result : EstimationResult
        The cycle's result.
    scan : Scan, optional
        The scan; its points are drawn placed with the new consensus configuration, colored by
        their :class:`~setfusion.estimator.matching.PointCode` (accepted / rejected).
    ax : Axes, optional
        Where to draw.
    true_pose : array_like, optional
        The true configuration (simulation), drawn as a robot.
    window : float, optional
        Half-size (in) of a zoom window around the prior; default: the whole map.
    show_hypotheses : bool
        Draw the matching hypotheses.
    """
    ax = _axes(ax)
    plot_map(world, ax, show_configurations=False)
    prior, new = result.prior, result.consensus
    q = new.pose
    c, s = math.cos(q[2]), math.sin(q[2])
    R = np.array([[c, -s], [s, c]])
    if scan is not None:
        ok = np.isfinite(scan.ranges)
        r, b = scan.ranges[ok], scan.angles[ok]
        W = q[:2] + np.stack([r * np.cos(b), r * np.sin(b)], 1) @ R.T
        codes = result.match.codes[ok]
        acc = codes == PointCode.ACCEPTED
        ax.plot(W[~acc, 0], W[~acc, 1], "x", color="0.5", ms=3, label="rejected points",
                zorder=7)
        ax.plot(W[acc, 0], W[acc, 1], ".", color="tab:red", ms=3, label="accepted points",
                zorder=7)
    # fitted lines, drawn in the world through the new consensus configuration
    segs = []
    for con in result.constraints:
        f = con.line
        n = np.array([math.cos(f.phi), math.sin(f.phi)])
        t = np.array([-n[1], n[0]])
        foot = f.p * n
        m = world.segments
        ends = np.stack([m.p0[con.segment], m.p1[con.segment]])
        # span: the map segment's extent projected on the robot-frame line
        local = (ends - q[:2]) @ R
        span = np.sort(local @ t)
        a, b = foot + span[0] * t, foot + span[1] * t
        segs.append([q[:2] + R @ a, q[:2] + R @ b])
    if segs:
        ax.add_collection(LineCollection(segs, colors="tab:purple", linewidths=1.5, zorder=8,
                                         label="fitted lines"))
    # strips: two parallel lines each, over a window around the prior
    half = window if window is not None else 3.0 * prior.max_semi_axis + 10.0
    c0 = prior.location.center
    for con in result.constraints:
        a = con.strip.normal / np.linalg.norm(con.strip.normal)
        t = np.array([-a[1], a[0]])
        for v in (con.strip.lo, con.strip.hi):
            base = c0 + (v - a @ c0) * a
            p0, p1 = base - half * t, base + half * t
            ax.plot([p0[0], p1[0]], [p0[1], p1[1]], "--", color="tab:orange", lw=0.8,
                    zorder=8)
    if show_hypotheses:
        H = result.match.hypotheses
        ax.plot(H[:, 0], H[:, 1], ".", color="0.6", ms=2, zorder=8, label="hypotheses")
        ax.plot(*result.hypothesis[:2], "s", color="tab:gray", ms=4, zorder=9,
                label="chosen hypothesis")
    plot_consensus(prior, ax, color="tab:blue", ls="--", lw=1.2, label="maintained X̃")
    plot_consensus(new, ax, color="tab:green", lw=1.8, label="fused X̂")
    if true_pose is not None:
        plot_robot(ax, np.asarray(true_pose, dtype=np.float64), 0.0, color="k")
    if window is not None:
        ax.set_xlim(c0[0] - window, c0[0] + window)
        ax.set_ylim(c0[1] - window, c0[1] + window)
    ax.legend(loc="upper right", fontsize=7)
    ax.set_title(f"C-estimator: {result.status.value}, {len(result.constraints)} constraints, "
                 f"{len(result.rejected)} rejected")
    return ax


def plot_orientation(result: EstimationResult, ax: Axes | None = None) -> Axes:
    """Draw the orientation intervals: the prior arc, each line's γ and the fused arc (rad)."""
    ax = _axes(ax)
    c = result.prior.orientation.center

    def bar(y: float, center: float, hw: float, **kw: Any) -> None:
        rel = math.remainder(center - c, 2 * math.pi)
        ax.plot([rel - hw, rel + hw], [y, y], lw=4, solid_capstyle="butt", **kw)

    bar(0, c, result.prior.orientation.halfwidth, color="tab:blue")
    labels = ["maintained"]
    for i, con in enumerate(result.constraints, start=1):
        bar(i, con.orientation.center, con.orientation.halfwidth, color="tab:orange")
        labels.append(f"segment {con.segment}")
    k = len(result.constraints) + 1
    bar(k, result.consensus.orientation.center, result.consensus.orientation.halfwidth,
        color="tab:green")
    labels.append("fused")
    ax.set_yticks(range(k + 1), labels)
    ax.set_xlabel("θ − θ̃ (rad)")
    ax.set_title("orientation fusion (relation (7))")
    return ax
