"""Stage-by-stage figures of one C-estimator cycle (the paper's sections 3 and 4.1-4.2).

Each function draws one stage of a finished cycle (an
:class:`~setfusion.estimator.cestimator.EstimationResult` and its scan) on a matplotlib ``Axes``
and returns it; :func:`plot_cycle_stages` puts the six stages on one figure and
:func:`plot_line_bounds` draws every fitted line with its guaranteed bounds. Legends are placed
outside the axes so that they never cover the data. Nothing here computes anything an
algorithm needs; no algorithm imports this module.

Notes
-----
Paper, section 4.1 (steps 1-3: hypotheses over X̃, predicted scans, the mapping 𝓕 of scan points
to map segments), section 4.2 (lines with bounded errors, the strips of relation (2), the
orientation intervals of relation (3), the fusion of relations (6)-(7)).
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.figure import Figure

from .._typing import ArrayLike, FloatArray
from ..plot_layout import outside_legend
from ..world.plotting import plot_map
from .matching import PointCode

if TYPE_CHECKING:
    from matplotlib.axes import Axes

    from ..sets import Ellipsoid
    from ..world.laser import Scan
    from ..world.maps import WorldMap
    from .cestimator import EstimationResult
    from .state import Consensus

__all__ = [
    "plot_assignment",
    "plot_consensus",
    "plot_cycle_stages",
    "plot_fused_set",
    "plot_hypotheses",
    "plot_line_bounds",
    "plot_orientation",
    "plot_scans",
    "plot_strips",
    "segment_color",
]

# no greys, olive or brown: those mark the points the gate did not keep
_SEGMENT_COLORS = ("tab:blue", "tab:orange", "tab:green", "tab:red", "tab:purple", "tab:cyan",
                   "gold", "navy", "limegreen", "magenta")

_CODE_STYLE = {
    PointCode.OFF_SEGMENT: ("+", "tab:olive", "off segment (beyond the gate)"),
    PointCode.AMBIGUOUS: ("x", "0.45", "ambiguous (two segments in the gate)"),
    PointCode.TRIMMED: ("1", "tab:brown", "trimmed (outlier of its line)"),
    PointCode.UNEXPLAINED: ("X", "k", "unexplained (no segment reachable)"),
    PointCode.UNASSIGNED: ("d", "0.25", "unassigned (no predicted return)"),
}
# marker size and edge width of each code (crosses must read as crosses, not dots)
_CODE_SIZE = {PointCode.OFF_SEGMENT: (5.0, 1.0), PointCode.AMBIGUOUS: (5.0, 1.0),
              PointCode.TRIMMED: (6.0, 1.0), PointCode.UNEXPLAINED: (7.0, 0.0),
              PointCode.UNASSIGNED: (4.0, 1.0)}


def segment_color(segment: int) -> Any:
    """The colour of a map segment, the same in every stage's panel."""
    return _SEGMENT_COLORS[int(segment) % len(_SEGMENT_COLORS)]


def _axes(ax: Axes | None, figsize: tuple[float, float] = (6.0, 5.0)) -> Axes:
    if ax is None:
        _, ax = plt.subplots(figsize=figsize)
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


def _world_points(pose: FloatArray, scan: Scan) -> FloatArray:
    """The scan's returns (robot frame, its mount applied) placed in the world at ``pose``."""
    q = scan.points()  # m + R(m_θ)ρu(β)
    c, s = math.cos(pose[2]), math.sin(pose[2])
    return pose[:2] + q @ np.array([[c, s], [-s, c]])  # t + R(θ)q


def _zoom(ax: Axes, center: ArrayLike, half: float) -> None:
    c = np.asarray(center, dtype=np.float64)
    ax.set_xlim(c[0] - half, c[0] + half)
    ax.set_ylim(c[1] - half, c[1] + half)
    ax.set_aspect("equal")


def _set_half(result: EstimationResult, pad: float = 1.5) -> float:
    """Half-size of a window around X̃ that shows all of it with a margin."""
    E = result.prior.location
    ext = max(E.halfwidth([1.0, 0.0]), E.halfwidth([0.0, 1.0]))
    return pad * float(ext)


def plot_hypotheses(result: EstimationResult, ax: Axes | None = None, *,
                    true_pose: ArrayLike | None = None) -> Axes:
    """Stage 1: the N hypotheses spread over X̃, coloured by their score (in).

    Hypotheses that share a position (several headings at one point) are drawn as one dot,
    coloured by the best score among them; the title counts the positions and headings drawn.
    The chosen hypothesis (lowest robust score between its predicted scan and the measured
    one) is the square; the true pose (simulation) the star.
    """
    ax = _axes(ax)
    H = result.match.hypotheses
    scores = np.asarray(result.match.scores, dtype=np.float64)
    xy, inverse = np.unique(np.round(H[:, :2], 9), axis=0, return_inverse=True)
    inverse = np.asarray(inverse).ravel()
    best = np.full(len(xy), np.inf)
    np.minimum.at(best, inverse, scores)
    per_position = np.bincount(inverse, minlength=len(xy))
    plot_consensus(result.prior, ax, color="tab:blue", ls="--", lw=1.2, label="maintained X̃",
                   heading_length=0.6 * _set_half(result))
    sc = ax.scatter(xy[:, 0], xy[:, 1], c=best, s=22, cmap="viridis_r",
                    edgecolors="k", linewidths=0.3, zorder=5,
                    label="hypothesis positions (best score)")
    ax.figure.colorbar(sc, ax=ax, shrink=0.8, label="score (in)")
    ax.plot(*result.hypothesis[:2], "s", ms=9, mfc="none", mec="tab:red", mew=1.8, zorder=6,
            label="chosen hypothesis")
    if true_pose is not None:
        t = np.asarray(true_pose, dtype=np.float64)
        ax.plot(t[0], t[1], "*", color="k", ms=11, zorder=7, label="true pose")
    _zoom(ax, result.prior.location.center, _set_half(result))
    ax.set_xlabel("x (in)")
    ax.set_ylabel("y (in)")
    if per_position.min() == per_position.max():
        count = f"{len(xy)} positions × {per_position[0]} headings = {H.shape[0]} hypotheses"
    else:
        count = f"{H.shape[0]} hypotheses at {len(xy)} positions"
    ax.set_title(f"1. {count} over X̃")
    return ax


def plot_scans(world: WorldMap, result: EstimationResult, scan: Scan, predicted: Scan,
               ax: Axes | None = None, *, window: float | None = None) -> Axes:
    """Stage 2: the measured scan and the chosen hypothesis' predicted scan, in the world.

    Both are placed with the chosen hypothesis, so where they differ the hypothesis is off.
    ``predicted`` is the sensor's ideal scan at :attr:`~.cestimator.EstimationResult.hypothesis`.
    """
    ax = _axes(ax)
    plot_map(world, ax, show_configurations=False, show_areas=False, show_names=False)
    q = np.asarray(result.hypothesis, dtype=np.float64)
    for s, color, ms, label in ((predicted, "tab:blue", 2.5, "predicted scan"),
                                (scan, "tab:red", 2.0, "measured scan")):
        W = _world_points(q, s)
        ax.plot(W[:, 0], W[:, 1], ".", color=color, ms=ms, zorder=6, label=label)
    ax.plot(q[0], q[1], "s", color="tab:red", ms=5, zorder=7, label="chosen hypothesis")
    if window is not None:
        _zoom(ax, q[:2], window)
    ax.set_title("2. predicted vs measured scan")
    return ax


def plot_assignment(world: WorldMap, result: EstimationResult, scan: Scan,
                    ax: Axes | None = None, *, window: float | None = None,
                    label_segments: bool = True) -> Axes:
    """Stage 3: the mapping 𝓕 — each accepted point in the colour of its map segment.

    Points the gate did not keep are drawn with their :class:`PointCode`'s marker (off the
    segment, ambiguous, trimmed, unexplained). Points are placed with the new consensus.
    """
    ax = _axes(ax)
    plot_map(world, ax, show_configurations=False, show_areas=False, show_names=False)
    q = result.consensus.pose
    ok = np.isfinite(scan.ranges)
    W = _world_points(np.asarray(q), scan)
    codes = np.asarray(result.match.codes)[ok]
    assigned = np.asarray(result.match.assigned)[ok]
    acc = codes == PointCode.ACCEPTED
    segs = sorted({int(k) for k in assigned[acc]})
    m = world.segments
    for k in segs:
        color = segment_color(k)
        sel = acc & (assigned == k)
        ax.plot([m.p0[k, 0], m.p1[k, 0]], [m.p0[k, 1], m.p1[k, 1]], color=color, lw=3.5,
                alpha=0.6, solid_capstyle="butt", zorder=4)
        ax.plot(W[sel, 0], W[sel, 1], ".", color=color, ms=3, zorder=6)
        if label_segments:
            mid = 0.5 * (m.p0[k] + m.p1[k])
            ax.annotate(str(k), mid, fontsize=9, color="k", zorder=8, fontweight="bold",
                        textcoords="offset points", xytext=(4, 4),
                        bbox={"boxstyle": "round,pad=0.15", "fc": "white", "ec": color,
                              "lw": 1.2, "alpha": 0.9})
    ax.plot([], [], ".", color="tab:gray", label=f"accepted points ({int(acc.sum())}, "
                                                  f"{len(segs)} segments)")
    for code, (marker, color, label) in _CODE_STYLE.items():
        sel = codes == code
        if sel.any():
            ms, mew = _CODE_SIZE[code]
            ax.plot(W[sel, 0], W[sel, 1], marker, color=color, ms=ms, mew=mew, zorder=7,
                    ls="none", label=f"{label}: {int(sel.sum())}")
    if window is not None:
        _zoom(ax, np.asarray(q)[:2], window)
    ax.set_title("3. assignment of points to segments")
    return ax


def _strip_band(ax: Axes, normal: FloatArray, lo: float, hi: float, center: FloatArray,
                half: float, **kwargs: Any) -> None:
    a = np.asarray(normal, dtype=np.float64)
    na = float(np.linalg.norm(a))
    a, lo, hi = a / na, lo / na, hi / na
    t = np.array([-a[1], a[0]])
    L = 3.0 * half
    c0 = center - float(a @ center) * a
    P = np.array([c0 + lo * a - L * t, c0 + lo * a + L * t, c0 + hi * a + L * t,
                  c0 + hi * a - L * t])
    ax.fill(P[:, 0], P[:, 1], **kwargs)


def plot_strips(result: EstimationResult, ax: Axes | None = None, *,
                true_pose: ArrayLike | None = None, half: float | None = None) -> Axes:
    """Stage 4: each line's strip C′ (relation (2)) over X̃, and the fused X̂ (relation (6)).

    Strips are translucent bands in their segment's colour (one-sided strips, e.g. a
    workspace slab, are not drawn); the view is a window of half-size ``half`` around X̃.
    """
    ax = _axes(ax)
    c = np.asarray(result.prior.location.center, dtype=np.float64)
    h = _set_half(result) if half is None else float(half)
    for con in result.constraints:
        s = con.strip
        if not (math.isfinite(s.lo) and math.isfinite(s.hi)):
            continue
        color = segment_color(con.segment)
        width = (s.hi - s.lo) / float(np.linalg.norm(s.normal))
        _strip_band(ax, s.normal, s.lo, s.hi, c, h, color=color, alpha=0.25, lw=0,
                    label=f"strip of segment {con.segment} (width {width:.2f} in)")
    plot_consensus(result.prior, ax, color="tab:blue", ls="--", lw=1.2, label="maintained X̃",
                   heading_length=0.5 * h)
    plot_consensus(result.consensus, ax, color="tab:green", lw=2.0, label="fused X̂",
                   heading_length=0.5 * h)
    if true_pose is not None:
        t = np.asarray(true_pose, dtype=np.float64)
        ax.plot(t[0], t[1], "*", color="k", ms=11, zorder=7, label="true pose")
    _zoom(ax, c, h)
    ax.set_xlabel("x (in)")
    ax.set_ylabel("y (in)")
    ax.set_title("4. strips C′ and the fused set")
    return ax


def plot_fused_set(result: EstimationResult, ax: Axes | None = None, *,
                   true_pose: ArrayLike | None = None, pad: float = 1.6) -> Axes:
    """Stage 6: the fused X̂ close up, with its semi-axes, area and the true pose."""
    ax = _axes(ax)
    new = result.consensus
    E = new.location
    ext = float(max(E.halfwidth([1.0, 0.0]), E.halfwidth([0.0, 1.0])))
    axes_, _ = E.semi_axes()
    plot_consensus(new, ax, color="tab:green", lw=2.0, heading_length=pad * ext,
                   label=f"X̂: semi-axes {axes_[0]:.2f}, {axes_[-1]:.2f} in; "
                         f"θ ± {math.degrees(new.orientation.halfwidth):.2f}°")
    ax.plot(*E.center, "+", color="tab:green", ms=10)
    if true_pose is not None:
        t = np.asarray(true_pose, dtype=np.float64)
        inside = new.contains(t)
        ax.plot(t[0], t[1], "*", color="k", ms=11, zorder=7,
                label=f"true pose ({'inside' if inside else 'OUTSIDE'} X̂)")
    _zoom(ax, E.center, pad * float(ext))
    ax.set_xlabel("x (in)")
    ax.set_ylabel("y (in)")
    ax.set_title(f"6. fused X̂: {result.status.value}")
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


def plot_cycle_stages(world: WorldMap, result: EstimationResult, scan: Scan, predicted: Scan,
                      *, true_pose: ArrayLike | None = None,
                      scan_window: float = 50.0) -> Figure:
    """The six stages of one cycle on one figure (3 rows × 2 columns, legends beside).

    1 hypotheses over X̃; 2 predicted vs measured scan; 3 the assignment of points to segments;
    4 the strips and the fused set; 5 the orientation intervals (relation (7)); 6 the fused set
    close up.
    """
    fig, axs = plt.subplots(3, 2, figsize=(13.0, 16.0), layout="constrained")
    plot_hypotheses(result, axs[0, 0], true_pose=true_pose)
    outside_legend(axs[0, 0], loc="below", ncols=2)
    plot_scans(world, result, scan, predicted, axs[0, 1], window=scan_window)
    outside_legend(axs[0, 1], loc="below", ncols=3)
    plot_assignment(world, result, scan, axs[1, 0], window=scan_window)
    outside_legend(axs[1, 0], loc="below", ncols=1)
    plot_strips(result, axs[1, 1], true_pose=true_pose)
    outside_legend(axs[1, 1], loc="below", ncols=2)
    plot_orientation(result, axs[2, 0])
    axs[2, 0].set_title("5. " + axs[2, 0].get_title())
    plot_fused_set(result, axs[2, 1], true_pose=true_pose)
    outside_legend(axs[2, 1], loc="below", ncols=1)
    return fig


def plot_line_bounds(result: EstimationResult, scan: Scan, *, ncols: int = 3,
                     world: WorldMap | None = None,
                     true_pose: ArrayLike | None = None) -> Figure:
    """Every fitted line with its guaranteed bounds, one panel per line (robot frame).

    Horizontal axis: position along the fitted line (in). Vertical axis: signed distance from
    the fitted line (in). Dots: the accepted points of the segment; the shaded band: every
    line (φ, p) inside the guaranteed box ``[φ₋, φ₊] × [p₋, p₊]`` (relations (2)-(3)), so the
    true line lies somewhere inside it. With ``world`` and ``true_pose`` (a simulation) the
    true wall — the map segment seen from the true pose — is drawn too (black dashes).
    """
    cons = list(result.constraints)
    n = max(1, len(cons))
    nrows = math.ceil(n / ncols)
    fig, axs = plt.subplots(nrows, ncols, figsize=(4.3 * ncols, 2.8 * nrows),
                            layout="constrained", squeeze=False)
    ok = np.isfinite(scan.ranges)
    r, b = np.where(ok, scan.ranges, 0.0), scan.angles + scan.mount[2]
    P = np.stack([r * np.cos(b), r * np.sin(b)], axis=1)  # ρu(β + m_θ): the lines' frame
    codes = np.asarray(result.match.codes)
    assigned = np.asarray(result.match.assigned)
    frame = None
    if world is not None and true_pose is not None:
        tp = np.asarray(true_pose, dtype=np.float64)
        c, sn = math.cos(tp[2]), math.sin(tp[2])
        R = np.array([[c, -sn], [sn, c]])
        frame = (tp[:2] + R @ np.asarray(scan.mount[:2], dtype=np.float64), R)
    for ax, con in zip(axs.ravel(), cons, strict=False):
        f = con.line
        n_hat = np.array([math.cos(f.phi), math.sin(f.phi)])
        t_hat = np.array([-n_hat[1], n_hat[0]])
        sel = ok & (codes == PointCode.ACCEPTED) & (assigned == con.segment)
        pts = P[sel]
        t = pts @ t_hat
        s = pts @ n_hat - f.p
        tt = np.linspace(t.min() - 2.0, t.max() + 2.0, 60) if t.size else np.linspace(-1, 1, 3)
        lo = np.full_like(tt, np.inf)
        hi = np.full_like(tt, -np.inf)
        for phi in np.linspace(f.phi_lo, f.phi_hi, 7):
            d = phi - f.phi
            for p in (f.p_lo, f.p_hi):
                off = (p - tt * math.sin(d)) / math.cos(d) - f.p  # offset of line (φ, p)
                lo, hi = np.minimum(lo, off), np.maximum(hi, off)
        ax.fill_between(tt, lo, hi, color="tab:purple", alpha=0.25, lw=0,
                        label="lines within the bounds")
        ax.axhline(0.0, color="tab:purple", lw=1.2, label="TLS fit")
        ax.plot(t, s, ".", color=segment_color(con.segment), ms=3, label="points")
        if frame is not None and world is not None:
            origin, R = frame
            ends = np.stack([world.segments.p0[con.segment], world.segments.p1[con.segment]])
            q = (ends - origin) @ R                     # the wall's ends in the lines' frame
            qt, qs = q @ t_hat, q @ n_hat - f.p
            # the wall over the panel's span (a straight line: interpolate at tt's ends)
            if abs(qt[1] - qt[0]) > 1e-12:
                a = np.clip(tt[[0, -1]], min(qt), max(qt))
                ws = qs[0] + (a - qt[0]) * (qs[1] - qs[0]) / (qt[1] - qt[0])
                ax.plot(a, ws, color="k", ls="--", lw=1.1, zorder=6,
                        label="true wall (from the true pose)")
        ax.set_title(f"segment {con.segment}: {f.n_points} points, "
                     f"φ ± {math.degrees(0.5 * (f.phi_hi - f.phi_lo)):.2f}° (fused), "
                     f"p ± {0.5 * (f.p_hi - f.p_lo):.2f} in", fontsize=9)
        ax.set_xlabel("along the line (in)", fontsize=8)
        ax.set_ylabel("offset (in)", fontsize=8)
        ax.tick_params(labelsize=7)
    for ax in axs.ravel()[len(cons):]:
        ax.set_axis_off()
    if cons:
        h, lab = axs.ravel()[0].get_legend_handles_labels()
        fig.legend(h, lab, loc="outside lower center", ncols=3, fontsize=9, frameon=False)
    return fig
