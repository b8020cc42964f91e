"""Write the tutorial notebooks of notebooks/ from the cells below (the single source of them).

``python notebooks/build_notebooks.py`` writes the notebooks without outputs;
``python notebooks/build_notebooks.py --execute`` also executes each one in place with nbclient
and stores its outputs (what a reader sees on any notebook viewer; widgets, which need a live
kernel, are dropped: :func:`drop_widget_state`). Run the latter after
changing a cell or the toolkit, and commit the notebooks. ``--only 03`` restricts either to
the notebooks whose name starts with the given prefix(es). The test suite re-executes every
notebook with nbmake (``pytest --nbmake notebooks/``).
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path
from textwrap import dedent

import nbformat
from nbformat.v4 import new_code_cell, new_markdown_cell, new_notebook

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent


def md(text: str) -> nbformat.NotebookNode:
    """A Markdown cell (text dedented)."""
    return new_markdown_cell(dedent(text).strip("\n"))


def code(text: str) -> nbformat.NotebookNode:
    """A code cell (text dedented)."""
    return new_code_cell(dedent(text).strip("\n"))


# ============================================================================ 01 fusion
NB01 = [
    md("""
    # 1. Set-membership fusion: closed form, Deller, SDP and exact

    The C-estimator's location step (paper, section 4.2) has to bound the intersection of an
    ellipse **E** (what the robot knows) and **M strips** (what one scan says: each fitted wall
    puts the robot between two parallel lines, relation (2)) by one new ellipse. The best such
    ellipse has the minimum area — relation (6). This notebook compares four ways of computing
    it, all behind one call, `setfusion.fuse(ellipse, strips, method=...)`:

    | method | what it is | exact when |
    |---|---|---|
    | `closed_form` | the minimum-area ellipse of E ∩ one strip (parallel cut); for M ≥ 2 strips one after the other | M = 1 |
    | `deller` | the paper's Appendix (the Fogel–Huang / Deller form, relations (8)–(12)), strip after strip; as printed the Appendix is garbled (the constant K of (11)–(12), the emptiness test, the clipping), this is the corrected form | M = 1 |
    | `sdp` | the S-procedure SDP of relation (6) on cvxpy + Clarabel, all strips at once | M = 1 (a *relaxation* for M ≥ 2) |
    | `exact` | the true minimum-area (Löwner–John) ellipse of E ∩ strips, by cutting planes, with a certificate | always (2-D) |

    Every method is *sound*: its ellipse contains E ∩ strips. They differ in how much larger
    than necessary it is, and in time. The code is in `setfusion/fusion/` (one module per
    method) and `setfusion/comparison.py` (the table below; `python -m experiments
    fusion-compare` writes it with more cases).
    """),
    code("""
    import math
    import matplotlib.pyplot as plt
    import numpy as np
    from IPython.display import Markdown, display

    import setfusion as sf
    from setfusion.comparison import compare_methods, random_cases
    from setfusion.fusion.reference import reference_problems
    from setfusion.plotting import plot_case_geometry
    from experiments.fusion_plots import (plot_ratio_distributions, plot_solve_times,
                                          plot_worst_case, worst_row)
    from setfusion.plot_layout import outside_legend

    METHODS = ('closed_form', 'deller', 'sdp', 'exact')
    """),
    md("""
    ## Reference problems: where the answer is known

    `setfusion.fusion.reference.reference_problems()` are problems whose minimum-area ellipse
    is known independently (a published value or a hand derivation; each problem's `source`
    says which): a disk cut by a half-plane, a rectangle inside a disk (whose Löwner–John
    ellipse has area 2πw₁w₂), strips that miss the ellipse (an **empty** intersection is a
    status, never an exception)… The table shows each method's status, area and ratio to the
    exact area; `expected area` is the independent value.
    """),
    code("""
    refs = reference_problems()
    ref_table = compare_methods(refs, METHODS)
    display(Markdown(ref_table.rows_markdown()))
    """),
    code("""
    # the joint methods meet the independent reference values (an oracle the code did not produce)
    for p in refs:
        for m in ('sdp', 'exact'):
            r = ref_table.results[(p.name, m)]
            if p.expected_area is not None and r.volume is not None:
                assert abs(r.volume - p.expected_area) <= 1e-3 * p.expected_area, (p.name, m)
            elif p.expected_area is None:
                assert r.status == p.expected_status, (p.name, m, r.status)
    rect = 'rectangle_in_disk_0.6x0.3'
    print('rectangle in a disk: sequential closed form / exact area =',
          round(ref_table.results[(rect, 'closed_form')].volume
                / ref_table.results[(rect, 'exact')].volume, 3))
    """),
    md("""
    **What to look at.** Each panel: the prior (grey), the strip edges (dashed), the true region
    E ∩ strips (sampled grey points) and each method's ellipse; ellipses that coincide hide
    each other (the corrected Deller form gives exactly the parallel cut, so purple covers
    blue; exact covers SDP where they agree). With one strip (left) all methods coincide: the
    parallel cut *is* the minimum-area ellipse. With two strips forming a
    rectangle (middle, right) the sequential methods cut once, then again, and end up larger
    than the exact ellipse, which touches the rectangle's corners.
    """),
    code("""
    names = ['disk_halfplane_y<=0.25', 'rectangle_in_disk_0.6x0.3', 'affine_rectangle']
    fig, axes = plt.subplots(1, 3, figsize=(15, 6.2), layout='constrained')
    for ax, name in zip(axes, names):
        case = next(p for p in refs if p.name == name)
        res = {m: ref_table.results[(name, m)] for m in METHODS}
        plot_case_geometry(case, res, ax=ax, n_samples=6000)
        ax.set_title(f'{name} (M = {case.n_strips})', fontsize=10)
        outside_legend(ax, loc='below', ncols=2)
    """),
    md("""
    ## Try it: slide the strips

    A unit-disk prior cut by M strips of the same half-width, each centred at the same offset
    along its normal, the normals `spread` degrees apart. `closed_form` (sequential cuts),
    `sdp` and `exact` fuse them; the title gives each area against exact's. The figure below is
    the default (two strips 60° apart); run the notebook and move the sliders under it to
    recompute it (each change solves one SDP and one exact problem, a fraction of a second).
    **What to look at.** With M = 1 the three coincide whatever the offset and width. With
    M ≥ 2 and narrow strips, the region is a small polygon: `exact` hugs its corners, the
    sequential cuts overshoot; widen the strips until they stop cutting the disk and every
    method returns the prior. An offset beyond 1 + width leaves nothing: every method reports
    `empty`.
    """),
    code("""
    import ipywidgets as widgets
    from setfusion.fusion.reference import ReferenceProblem

    FUSED = ('closed_form', 'sdp', 'exact')

    def slide_strips(offset=0.3, halfwidth=0.25, n_strips=2, spread=60.0):
        \"\"\"The unit disk cut by `n_strips` strips; each method's ellipse and its area ratio.\"\"\"
        prior = sf.Ellipsoid.ball([0.0, 0.0], 1.0)
        angles = np.radians(spread) * np.arange(n_strips)
        strips = tuple(sf.Strip.centered([math.cos(a), math.sin(a)], offset, halfwidth)
                       for a in angles)
        res = {m: sf.fuse(prior, list(strips), method=m) for m in FUSED}
        case = ReferenceProblem('slider', prior, strips, None, 'the sliders')
        fig, ax = plt.subplots(figsize=(7.5, 6.4), layout='constrained')
        plot_case_geometry(case, res, ax=ax, n_samples=3000)
        exact = res['exact'].volume
        ratio = {m: ('empty' if r.volume is None else f'{r.volume / exact:.2f}' if exact
                     else f'{r.volume:.2f}') for m, r in res.items()}
        ax.set_title(f'M = {n_strips}, offset {offset:.2f}, half-width {halfwidth:.2f}: area / '
                     'exact ' + ', '.join(f'{m} {v}' for m, v in ratio.items()), fontsize=9)
        outside_legend(ax, loc='below', ncols=3)
        plt.show()
        return res

    default = slide_strips()       # the stored figure: the sliders' default values
    assert all(default[m].status == default['exact'].status for m in FUSED)
    """),
    code("""
    controls = dict(
        offset=widgets.FloatSlider(value=0.3, min=0.0, max=1.2, step=0.05,
                                   description='offset'),
        halfwidth=widgets.FloatSlider(value=0.25, min=0.05, max=1.0, step=0.05,
                                      description='half-width'),
        n_strips=widgets.IntSlider(value=2, min=1, max=4, description='M'),
        spread=widgets.FloatSlider(value=60.0, min=10.0, max=90.0, step=5.0,
                                   description='spread (°)'))
    # the figure redrawn under the sliders at every change (its return value is not shown)
    display(widgets.VBox([widgets.HBox(list(controls.values())),
                          widgets.interactive_output(slide_strips, controls)]))
    """),
    md("""
    ## Random problems: how far from the minimum, and at what cost

    Seeded random problems (`random_cases(seed, n, M)`: a random ellipse and M strips with a
    nonempty common region). To keep this notebook under a minute we use **10 cases per M**,
    M = 1…4; `python -m experiments fusion-compare --cases 50` runs more. Ratios are area / exact
    area (1 is optimal); times are wall milliseconds per call after a warm-up that compiles
    the conic problems once.

    **The "max cert gap" column.** `sdp` and `exact` return, with their ellipse, a
    *certificate* (`setfusion.fusion.result.Certificate`): a bracket `volume_lower ≤ optimum ≤
    volume_upper` on the minimum area, where `volume_upper` is the returned ellipse's area.
    The column is the largest relative gap `(upper − lower) / upper` over the cases (`—`: the
    sequential methods return no certificate). For `exact` the lower bound is the dual bound of
    its cutting planes, so the gap is small: the ellipse is proven near-optimal. For `sdp` at
    M = 1 the lower bound is the parallel cut (the optimum), gap 0. For `sdp` at M ≥ 2 the only
    lower bound it has is the area of a disk inscribed in the region (the Chebyshev radius), far
    below the optimum, or 0 when that radius is not solved to optimality — so a gap near 1.0
    says *the SDP cannot prove how close it is*, not that it failed: its ellipse is still
    checked to contain the region (the certificate's `max_violation`), and its true distance
    from the optimum is the ratio column, measured against `exact`.
    """),
    code("""
    cases = random_cases(0, 10, [1, 2, 3, 4])
    table = compare_methods(cases, METHODS)
    display(Markdown(table.summary_markdown()))
    med = {m: [s.median_time_ms for s in table.summary if s.method == m] for m in METHODS}
    print('median wall time per call (ms), over M = 1..4:',
          {m: f'{min(v):.3g}–{max(v):.3g}' for m, v in med.items()})
    slowest_seq = max(max(med['closed_form']), max(med['deller']))
    print(f"conic / sequential median time: at least "
          f"{min(min(med['sdp']), min(med['exact'])) / slowest_seq:.0f}×")
    """),
    md("""
    **What to look at.** Left: each method's area ratio against exact, per M (boxes and every
    case as a dot). At M = 1 every method sits on 1 (all exact for one strip); `deller`
    repeats `closed_form` at every M (the same ellipse by another formula, at a similar cost).
    From M = 2 on the SDP's dots spread upward: the S-procedure is only a *relaxation* of
    relation (6), and can be far from the minimum. Right: solve times on a log scale, in
    milliseconds (the medians are printed above the figure): the sequential methods take a
    fraction of a millisecond, the conic methods many times longer (the ratio is printed).
    """),
    code("""
    fig, axes = plt.subplots(1, 2, figsize=(15, 4.6), layout='constrained')
    plot_ratio_distributions(table, ax=axes[0])
    outside_legend(axes[0], loc='below', ncols=4)
    plot_solve_times(table, ax=axes[1]);
    """),
    md("""
    ## Where the SDP relaxation is loose, and where sequential cuts lose

    The two cases below are picked by the data: the random case where `sdp` is furthest from
    exact, and the one where the sequential `closed_form` is. **What to look at.** Left: the
    SDP ellipse (orange) is sound — it contains the region — but much larger than the exact one
    (green): for M ≥ 2 the multipliers of the S-procedure cannot describe the intersection's
    shape. Right: cutting by one strip and then the next bounds each intermediate set; the
    first cut already commits to a shape that the second cannot undo.
    """),
    code("""
    fig, axes = plt.subplots(1, 2, figsize=(13, 6.8), layout='constrained')
    plot_worst_case(table, cases, 'sdp', ax=axes[0])
    plot_worst_case(table, cases, 'closed_form', ax=axes[1])
    for m in ('sdp', 'closed_form', 'deller'):
        w = worst_row(table, m)
        print(f'worst {m:12s}: {w.case} (M = {w.n_strips}) area ratio {w.ratio:.3f}')
    """),
    md("""
    ## The joint SDP can lose to sequential cuts

    Being joint does not make the SDP better than cutting strip after strip: it is a
    relaxation, and on some cases its ellipse is *larger* than the sequential closed form's.
    The cell lists, from the table above, every case where it is larger by more than 1 % (area
    ratios against exact), and the one where the SDP loses most.
    """),
    code("""
    by = {(r.case, r.method): r for r in table.rows}
    pairs = [(by[(c, 'sdp')], by[(c, 'closed_form')])
             for c in dict.fromkeys(r.case for r in table.rows)]
    losses = [(sd, cf) for sd, cf in pairs if math.isfinite(sd.ratio) and math.isfinite(cf.ratio)
              and sd.ratio > 1.01 * cf.ratio]
    n_multi = sum(1 for r in table.rows if r.method == 'sdp' and r.n_strips >= 2)
    print(f'sdp larger than closed_form (by > 1 %) in {len(losses)} of {n_multi} cases '
          f'with M ≥ 2')
    for sd, cf in losses:
        print(f'  {sd.case} (M = {sd.n_strips}): sdp {sd.ratio:.2f} × exact, '
              f'closed_form {cf.ratio:.2f} × exact')
    if losses:
        sd, cf = max(losses, key=lambda p: p[0].ratio / p[1].ratio)
        print(f'largest loss: {sd.case}, sdp {sd.ratio:.2f} against closed_form {cf.ratio:.2f}')
    """),
    md("""
    ## What it means for the estimator

    The C-estimator fuses a handful of strips per scan, every cycle, so it uses `closed_form`
    by default (a fraction of a millisecond per call) and can be switched to `sdp` or `exact`
    (`CEstimatorConfig(method=...)`). Notebook 4 runs whole experiments; the command
    `python -m experiments compare` compares the three over whole runs. Two things no
    sequential method can do, and the joint ones can: see that strips which each meet the
    ellipse miss each other inside it (a joint emptiness), and find the ellipse of the
    corners of a rectangle.
    """),
]

# ============================================================================ 02 cycle
NB02 = [
    md("""
    # 2. One C-estimator cycle, stage by stage

    The C-estimator (paper, sections 3 and 4) turns the maintained consensus **X̃** (an ellipse
    of positions × an arc of headings that contains the robot's configuration, kept by
    odometry) and one laser scan into a smaller consensus **X̂** that still contains it. One
    cycle has four stages (`setfusion/estimator/cestimator.py`):

    1. **prediction** — N configurations (hypotheses) are spread over X̃ and their scans are
       predicted from the map; the one whose prediction is nearest the measured scan is kept
       (section 4.1, steps 1–3);
    2. **assignment** — each measured point is assigned to the map segment it hit in that
       prediction (the mapping 𝓕); a sound gate keeps a point only if no other segment could
       have produced it from anywhere in X̃;
    3. **fitting** — per segment, a total-least-squares line with *guaranteed* bounds on its
       parameters (φ, p), from the sensor's error bounds (section 4.2);
    4. **fusion** — each line gives an orientation interval (relation (3)) and a strip of
       positions (relation (2)); the intervals are intersected on the circle (relation (7)),
       the strips fused with X̃'s ellipse (relation (6), notebook 1).

    We run it on the paper's map (`setfusion/world/maps/paper.yaml`, 180 × 120 in) with the
    paper's laser (`paper_sensor()`: 360 beams, 60 in range, ±0.5 in, ±0.25°), first in area B,
    where edges of many directions are seen.
    """),
    code("""
    import numpy as np
    import matplotlib.pyplot as plt

    from setfusion.estimator import CEstimator, Consensus, EstimationStatus
    from setfusion.estimator.cycle_plots import (plot_assignment, plot_cycle_stages,
                                                 plot_line_bounds, plot_strips)
    from setfusion.plot_layout import outside_legend
    from setfusion.world import Scan, load_paper_map, paper_sensor

    world, sensor = load_paper_map(), paper_sensor()
    estimator = CEstimator(world, sensor)
    rng = np.random.default_rng(7)

    def cycle(true_pose, offset, radius=3.0, halfwidth=0.03, scan=None):
        \"\"\"One cycle from a 3-in, ±1.7° consensus whose centre is `offset` from the truth.\"\"\"
        true_pose = np.asarray(true_pose, float)
        prior = Consensus.around(true_pose + np.asarray(offset), radius, halfwidth)
        assert prior.contains(true_pose)          # the cycle's precondition
        scan = sensor.measure(world, true_pose, rng) if scan is None else scan
        return prior, scan, estimator.estimate(prior, scan)

    def describe(name, res, true_pose):
        axes, _ = res.consensus.location.semi_axes()
        print(f'{name}: {res.status.value}; {len(res.constraints)} lines fused, '
              f'{len(res.rejected)} segments unused; area {res.prior.area:.1f} -> '
              f'{res.consensus.area:.2f} in²; semi-axes {np.round(axes, 2)} in; '
              f'true pose inside X̂: {res.consensus.contains(true_pose)}')

    true_b = np.array([90.0, 70.0, 0.2])
    prior_b, scan_b, res_b = cycle(true_b, (1.2, -0.8, 0.01))
    describe('area B', res_b, true_b)
    for r in res_b.rejected:
        print(f'  segment {r.segment} not used: {r.reason.value}')
    """),
    md("""
    ## The four stages, in six panels

    The figure shows the four stages above in six panels: stage 1 in panels 1–2, stage 2 in
    panel 3, stages 3–4 in panels 4–6 (the fitted lines themselves are the next figure).

    **What to look at.**
    1. The hypotheses fill X̃ (dashed circle). Each dot is one hypothesis *position*, which
       carries several headings (the title counts positions, headings and hypotheses), coloured
       by the best score among them — how far the predicted scan is from the measured one; the
       chosen one (red square) is near the true pose (star), not at it —
       the hypothesis only serves to assign points, precision comes from the lines.
    2. The predicted scan of the chosen hypothesis (blue) and the measured scan (red), both
       placed at that hypothesis: they overlap almost everywhere.
    3. The assignment: each accepted point has its segment's colour (segment numbers, boxed in
       that colour, on the map); points the gate did not keep are marked by why (ambiguous near a corner, trimmed as
       an outlier, beyond the gate).
    4. Each line's strip (a band in its segment's colour, width in the legend) and the fused
       ellipse X̂ (green) — the intersection of the bands inside X̃, bounded by an ellipse.
    5. The orientation intervals of the lines (orange) and of X̃ (blue), and their
       intersection (green), relative to X̃'s heading.
    6. X̂ close up, with the true pose inside it.
    """),
    code("""
    predicted_b = sensor.ideal_scan(world, res_b.hypothesis)   # stage 2's prediction
    fig = plot_cycle_stages(world, res_b, scan_b, predicted_b, true_pose=true_b,
                            scan_window=None)
    """),
    md("""
    ## Try it: another scan, another prior, other hypotheses

    The same cycle with its inputs as controls: where the robot is (area B as above, or the
    corridor of area A), which seeded scan it takes, the radius of X̃, how many rings of
    hypotheses stage 1 spreads over X̃ (0: only its centre; the default 2 rings are 6 and 12
    positions, ×3 headings) and the fusion method of stage 4 (notebook 1). The figure is the
    default; run the notebook and the controls under it recompute the cycle (a fraction of a
    second each). **What to look at.** Panel 1: more rings, more dots, and the chosen one
    (red square) moves; the fused set barely changes as long as the chosen hypothesis assigns
    the points right — precision comes from the lines. A larger X̃ makes the gate drop more
    points near corners (panel 3). In area A the fused set stays long in x whatever the
    controls.
    """),
    code("""
    from functools import lru_cache

    import ipywidgets as widgets
    from setfusion.estimator import CEstimatorConfig
    from setfusion.estimator.cycle_plots import plot_hypotheses, plot_orientation
    from setfusion.estimator.matching import MatchingConfig

    PLACES = {'area B': true_b, 'area A': np.array([90.0, 23.0, 0.0])}
    RINGS = (6, 12, 18)

    @lru_cache(maxsize=None)
    def estimator_for(n_rings, method):
        return CEstimator(world, sensor, CEstimatorConfig(
            method=method, matching=MatchingConfig(rings=RINGS[:n_rings])))

    def explore_cycle(place='area B', scan_seed=7, radius=3.0, n_rings=2,
                      method='closed_form'):
        \"\"\"One cycle from a `radius` consensus offset (1.2, -0.8) in from the truth; 4 panels.\"\"\"
        truth = PLACES[place]
        prior = Consensus.around(truth + np.array([1.2, -0.8, 0.01]), radius, 0.03)
        scan = sensor.measure(world, truth, np.random.default_rng(scan_seed))
        res = estimator_for(n_rings, method).estimate(prior, scan)
        describe(f'{place}, scan {scan_seed}, R = {radius:g} in, {n_rings} ring(s), {method}',
                 res, truth)
        fig, axs = plt.subplots(2, 2, figsize=(13, 11), layout='constrained')
        plot_hypotheses(res, axs[0, 0], true_pose=truth)
        plot_assignment(world, res, scan, axs[0, 1], window=50.0)
        plot_strips(res, axs[1, 0], true_pose=truth)
        plot_orientation(res, axs[1, 1])
        axs[1, 1].set_title('5. ' + axs[1, 1].get_title())
        for ax in (axs[0, 0], axs[0, 1], axs[1, 0]):
            outside_legend(ax, loc='below', ncols=2)
        plt.show()
        return res

    res_default = explore_cycle()   # the stored figure: the controls' default values
    assert res_default.consensus.contains(true_b)
    """),
    code("""
    controls = dict(
        place=widgets.Dropdown(options=list(PLACES), value='area B', description='place'),
        scan_seed=widgets.IntSlider(value=7, min=0, max=20, description='scan seed'),
        radius=widgets.FloatSlider(value=3.0, min=1.5, max=6.0, step=0.5, description='R (in)'),
        n_rings=widgets.IntSlider(value=2, min=0, max=3, description='rings'),
        method=widgets.Dropdown(options=['closed_form', 'sdp', 'exact'], value='closed_form',
                                description='fusion'))
    # the cycle recomputed and redrawn under the controls at every change
    display(widgets.VBox([widgets.HBox(list(controls.values())[:3]),
                          widgets.HBox(list(controls.values())[3:]),
                          widgets.interactive_output(explore_cycle, controls)]))
    """),
    md("""
    ## The lines and their guaranteed bounds

    One panel per fitted line, in the robot's frame, straightened: the horizontal axis runs
    along the fitted line, the vertical axis is the distance from it (note the scales: inches
    across, a fraction of an inch up). The band is every line (φ, p) allowed by the line's
    guaranteed bounds (with φ narrowed by the fused orientation, as the strip of relation (2)
    is computed), so the *true* wall lies inside the band: the black dashed line is that wall,
    the map segment seen from the true pose (known here because the scan is simulated). The
    points scatter by up to the
    sensor's ±0.5 in, more than the band is wide: the bounds come from the geometry of many
    points (section 4.2), not from any single one. Short lines (few points, a short span) get
    wide bands, hence wide strips in stage 4.
    """),
    code("""
    fig = plot_line_bounds(res_b, scan_b, world=world, true_pose=true_b)
    """),
    md("""
    ## Area A against area B: why area A cannot constrain x

    Now the same cycle in the corridor of area A (y = 23, path a of the paper): the only edges
    within range are the two bars' long edges, both **parallel to x**. Their strips are
    horizontal bands: they pin y (and θ) to a fraction of an inch, and say nothing about x.
    The minimum-area ellipse of a thin horizontal slice of the disk X̃ is long in x — about
    √2 times the slice's half-length, *longer* than X̃'s radius. (The estimator then cuts it
    by the workspace's slabs, sound prior knowledge that only matters when the x extent
    reaches the surface's size.) In area B the strips cross at many angles and pin both.

    **What to look at.** Top: the points and their segments (area B: edges of several
    directions on three obstacles; area A: the two bars' long edges only). Bottom: strips and fused sets on the same scale.
    """),
    code("""
    true_a = np.array([90.0, 23.0, 0.0])
    prior_a, scan_a, res_a = cycle(true_a, (1.2, -0.8, 0.01))
    describe('area A', res_a, true_a)
    cases = {'area B': (res_b, scan_b, true_b), 'area A': (res_a, scan_a, true_a)}
    for name, (res, scan, t) in cases.items():
        loc = res.consensus.location
        print(f'{name}: half-width along x {loc.halfwidth([1, 0]):.2f} in, '
              f'along y {loc.halfwidth([0, 1]):.2f} in')
    assert res_a.consensus.location.halfwidth([1, 0]) > 3 * res_a.consensus.location.halfwidth([0, 1])
    assert all(res.consensus.contains(t) for res, _, t in cases.values())

    fig, axes = plt.subplots(2, 2, figsize=(13, 11.5), layout='constrained')
    for j, (name, (res, scan, t)) in enumerate(cases.items()):
        plot_assignment(world, res, scan, axes[0, j], window=None)
        axes[0, j].set_title(f'{name}: points and segments')
        outside_legend(axes[0, j], loc='below', ncols=2)
        plot_strips(res, axes[1, j], true_pose=t, half=5.5)
        axes[1, j].set_title(f'{name}: strips and fused set ({res.consensus.area:.2f} in²)')
        outside_legend(axes[1, j], loc='below', ncols=2)
    """),
    md("""
    Over a run this matters (paper, section 5, test 3): no scan along path a constrains x, so
    waypoint after waypoint the x extent of the consensus follows the odometry errors; the
    robot's x drift grows until it leaves the surface at s or g. Notebook 3 shows the planner
    predicting exactly this (the Sensory Uncertainty Field is high in area A), notebook 4 the
    experiment.

    ## Rejecting a bad scan

    The guarantee holds if X̃ contains the configuration and the errors are within their
    bounds. When the evidence contradicts X̃ the estimator says so instead of fusing: here the
    scan is taken 15 in away from where X̃ says the robot is (a kidnapped robot, or a wrong
    odometry reading). Its points cannot come from the map for any pose of X̃ (they are
    *unexplained*), and the cycle returns the status `inconsistent` and leaves X̃ unchanged
    — it never returns an empty or a wrong set. A second case adds an unmapped obstacle (a
    person standing 20 in in front of the robot): the lines still fit the walls, the person's
    points are gated out and the cycle still fuses.
    """),
    code("""
    # (1) the scan is taken 15 in from X̃: nothing may be fused
    elsewhere = true_b + np.array([15.0, 0.0, 0.0])
    scan_far = sensor.measure(world, elsewhere, rng)
    prior_k = Consensus.around(true_b + np.array([1.2, -0.8, 0.01]), 3.0, 0.03)
    res_k = estimator.estimate(prior_k, scan_far)
    print('scan from 15 in away:', res_k.status.value, '| X̃ unchanged:',
          np.allclose(res_k.consensus.location.shape, prior_k.location.shape))
    assert not res_k.status.fused

    # (2) an unmapped obstacle: a 'person' in front of the robot shortens a few beams
    ranges = scan_b.ranges.copy()
    beams = np.abs(scan_b.angles) < np.radians(6)              # 13 beams straight ahead
    ranges[beams] = np.minimum(ranges[beams], 20.0 + rng.uniform(-0.5, 0.5, beams.sum()))
    scan_p = Scan(scan_b.angles, ranges, np.isfinite(ranges), scan_b.true_segment)
    res_p = estimator.estimate(prior_b, scan_p)
    describe('with a person in front', res_p, true_b)
    assert res_p.consensus.contains(true_b)

    fig, axes = plt.subplots(1, 2, figsize=(13, 6.2), layout='constrained')
    plot_assignment(world, res_k, scan_far, axes[0], window=None)
    axes[0].set_title(f'scan from 15 in away: {res_k.status.value}')
    plot_assignment(world, res_p, scan_p, axes[1], window=None)
    axes[1].set_title(f'an unmapped person in front: {res_p.status.value}')
    for ax in axes:
        outside_legend(ax, loc='below', ncols=2)
    """),
    md("""
    **What to look at.** Left: the scan placed at X̃'s centre does not fit the map — most
    points are bold black crosses (unexplained), and nothing is fused. Right: the person's points
    (ahead of the robot, 20 in away, where the map predicts no return) are left unassigned
    (dark diamonds) and the walls' lines are fused as before.
    """),
]

# ============================================================================ 03 SUF
NB03 = [
    md("""
    # 3. The Sensory Uncertainty Field and the paths it plans

    Takeda & Latombe's Sensory Uncertainty Field (SUF; the paper's section 2 and [7]) gives
    every configuration (x, y, θ) the uncertainty that localization *would* have if the robot
    sensed there. The planner then looks for a path that is short **and** goes where sensing
    is informative: it minimises J = length + λ ∫ f ds (`planning/suf.py`, `planning/graph.py`).

    Our estimator is set-membership, so the field is the **worst case**: at each grid
    configuration, the C-estimator's own prediction (`setfusion.estimator.predict_uncertainty`:
    the ideal scan → the estimator's line bounds → strips → fused with a nominal prior disk of
    radius R₀ = 3 in) gives the predicted fused set; the field value is its largest semi-axis
    (in inches) by default. The waypoints — where the robot stops to localize — follow the
    rule of section 3: an estimation is worth doing once the drift Δε added by odometry
    exceeds the uncertainty W of the estimate there, Δε > W (`planning/waypoints.py`).

    **Resolution.** The experiments' planner runs at 4 in × 4 in × 15° (the configs'
    `path.planner`), which this notebook uses (≈ 30 000 configurations, computed once and
    cached on disk); `python benchmarks/bench_suf.py` runs the 1 in × 1 in × 5° grid.
    The variants in the middle section use a coarser 6 in × 30° grid to stay fast.
    """),
    code("""
    import math
    import numpy as np
    import matplotlib.pyplot as plt
    from IPython.display import Markdown, display

    from experiments import load_config
    from experiments.runner import plan_config_path, plan_key, planner_config
    from planning import FieldMeasure, GridSpec, compute_suf_field
    from planning.suf import PaperPaths
    from planning.plotting import plot_field, plot_paper_paths
    from planning.field_plots import plot_field_grid, plot_waypoint_rule
    from setfusion.estimator import PriorModel
    from setfusion.plot_layout import outside_legend
    from setfusion.world import load_paper_map, paper_sensor

    world, sensor = load_paper_map(), paper_sensor()

    # path a exactly as test 3 plans it (2 in margin), path b as test 1 (8 in margin): the
    # runner's own planning call (no progress bar: nothing but the result is stored)
    quiet = {'output': {'figures': False}}
    cfg_a, cfg_b = load_config('test3', quiet), load_config('test1', quiet)
    store = {}
    _, info_a, path_a = plan_config_path(cfg_a, world, sensor, cache=store, progress=False)
    _, info_b, path_b = plan_config_path(cfg_b, world, sensor, cache=store, progress=False)
    entry_b = store[plan_key(cfg_b)]
    paths = PaperPaths(field=entry_b['field'], graph=entry_b['graph'], shortest=path_a,
                       suf=path_b, areas_visited={'shortest': tuple(info_a['areas_visited']),
                                                  'suf': tuple(info_b['areas_visited'])},
                       config=planner_config(cfg_b), timings={})
    odometry = planner_config(cfg_b).odometry
    suf = paths.field
    print(f'field: {suf.shape} grid, {suf.n_configurations} configurations, '
          f'{int(suf.free.sum())} free cells, measure {suf.measure}, '
          f'{suf.timings["total"]:.1f} s (from cache: {suf.from_cache})')
    """),
    md("""
    ## The field, per heading and its minimum over θ

    **What to look at.** Each panel is the field over the free cells (white: the robot's disk
    would touch an obstacle or leave the surface), in inches of worst-case position error.
    In the corridor of area A (y ≈ 10–36) the field is high whatever the heading: only
    x-parallel edges are in range, x stays at the prior's size (≈ 1.4 R₀, see notebook 2).
    In area B it is low: edges of many directions cross. The three headings give the same
    panel: the laser covers the full circle (see "Try it" below for one that does not). The
    synchro-drive robot turns in place, so the planner uses the minimum over θ (bottom right).
    """),
    code("""
    fig, axes = plt.subplots(2, 2, figsize=(13, 8.4), layout='constrained')
    vmax = float(np.nanmax(suf.values))
    for ax, deg in zip(axes.ravel()[:3], (0, 45, 90)):
        plot_field(suf, ax, theta=math.radians(deg), world=world, vmax=vmax)
    plot_field(suf, axes[1, 1], world=world, vmax=vmax);
    """),
    code("""
    fmin = suf.min_over_theta()
    in_a = suf.free & (suf.ys[None, :] < 36)
    in_b = suf.free & (suf.ys[None, :] > 50)
    print(f'min over θ: mean {np.nanmean(fmin[in_a]):.2f} in in area A (y < 36), '
          f'{np.nanmean(fmin[in_b]):.2f} in in area B (y > 50)')
    """),
    md("""
    ## Try it: the heading slice, and the laser's field of view

    With the paper's full-circle laser every slice above is the *same* field: its 360 beams
    are 1° apart and the grid's headings multiples of 15°, so turning the robot only permutes
    the beams. A laser with a partial field of view (notebook 6's lab has a 270° one) is blind
    behind the robot, and then the heading matters. The controls choose the field of view and
    the heading slice; the field is recomputed on the coarse 6 in × 30° grid (about a second
    per field of view the first time, then cached). Left: the slice; right: how much worse it
    is than the best heading at each cell (slice − min over θ, in inches: what turning to the
    best heading before scanning saves there). The figure is the default (180°, θ = 90°, facing
    +y); run the notebook and use the controls under it. **What to look at.** At 360° the right
    panel is zero everywhere. At 180° facing +y, the corridor of area A loses nothing (its field
    is x's extent, unobservable there whatever the heading), while near the left and right
    ends of the map the best heading is inches better: the edges that bound x there are behind
    the robot. The printed line gives the share of cells where the heading matters.
    """),
    code("""
    import dataclasses
    from functools import lru_cache

    import ipywidgets as widgets
    from setfusion.world.plotting import plot_map

    coarse = GridSpec(dx=6.0, dy=6.0, dtheta_deg=30.0)

    @lru_cache(maxsize=None)
    def field_for(fov_deg):
        \"\"\"The coarse field of a laser with `fov_deg` of view (1° between beams).\"\"\"
        laser = (sensor if fov_deg == 360 else
                 dataclasses.replace(sensor, n_beams=fov_deg, fov=math.radians(fov_deg)))
        return compute_suf_field(world, laser, coarse, progress=False)

    def field_slice(fov_deg=180, heading_deg=90):
        \"\"\"The slice at `heading_deg` of the `fov_deg` field and its excess over min over θ.\"\"\"
        f = field_for(fov_deg)
        k = int(np.argmin(np.abs(np.degrees(f.thetas) - heading_deg)))
        excess = np.where(f.free, f.values[:, :, k], np.nan) - f.min_over_theta()
        fig, axs = plt.subplots(1, 2, figsize=(14, 4.6), layout='constrained')
        plot_field(f, axs[0], theta=f.thetas[k], world=world, vmax=vmax)
        axs[0].set_title(f'{fov_deg}° laser, θ = {heading_deg}°: field (max semi-axis, in)')
        dx, dy = f.xs[1] - f.xs[0], f.ys[1] - f.ys[0]
        im = axs[1].imshow(excess.T, origin='lower', cmap='magma', interpolation='nearest',
                           vmin=0.0, extent=(f.xs[0] - dx / 2, f.xs[-1] + dx / 2,
                                             f.ys[0] - dy / 2, f.ys[-1] + dy / 2))
        fig.colorbar(im, ax=axs[1], shrink=0.8, label='slice − min over θ (in)')
        plot_map(world, axs[1], show_areas=False)
        axs[1].set_aspect('equal')
        axs[1].set_title(f'{fov_deg}° laser, θ = {heading_deg}°: excess over the best heading')
        plt.show()
        print(f'{fov_deg}° laser, θ = {heading_deg}°: the best heading is better by more than '
              f'0.1 in at {np.mean(excess[f.free] > 0.1):.0%} of the free cells '
              f'(largest {np.nanmax(excess):.2f} in)')
        return excess

    excess_default = field_slice()            # the stored figure: the controls' default
    full = field_for(360)                     # with the full-circle laser, every slice is the same
    assert np.array_equal(full.values[full.free], np.repeat(
        full.min_over_theta()[full.free][:, None], full.values.shape[-1], axis=1))
    """),
    code("""
    fov = widgets.SelectionSlider(options=[360, 270, 180, 120], value=180,
                                  description='field of view (°)')
    heading = widgets.SelectionSlider(options=list(range(0, 360, 30)), value=90,
                                      description='θ (°)')
    # the field (recomputed for a new field of view) redrawn under the controls at every change
    display(widgets.VBox([widgets.HBox([fov, heading]), widgets.interactive_output(
        field_slice, {'fov_deg': fov, 'heading_deg': heading})]))
    """),
    md("""
    ## How the prior radius and the measure change it

    The field depends on two modelling choices (`PriorModel`, `FieldMeasure`):

    * **the prior radius R₀** — the size of the set the prediction assumes the robot holds.
      Where only one direction is constrained (area A) the field is ≈ 1.4 R₀, so it scales
      with R₀; where the scan pins the pose (area B) it barely changes. A large R₀ also makes
      the gate reject more points near corners (a point is kept only if no other segment is
      reachable from the whole prior), so parts of area B get worse.
    * **the measure** — `max_semi_axis` (the worst-case position error, in inches) against
      `area` (in²). The area of a long thin ellipse can be small while its length is large —
      small area, large x error, the paper's area A — and an area cannot be compared with a
      drift or a clearance in inches. That is why the default is the largest semi-axis. On
      this map both measures rank the corridor worse than area B (the ratios are printed
      below), so the choice changes the field's units and scale more than its ranking here.

    **What to look at.** Top row: R₀ = 2 and 5 in (same colour scale): the corridor
    brightens with R₀, area B barely changes. Bottom row: the two measures at R₀ = 3 in (each
    its own scale; the colour bar of the area panel is in in²). The cell prints the mean of
    the min-over-θ field in each area and their ratio.
    """),
    code("""
    coarse = GridSpec(dx=6.0, dy=6.0, dtheta_deg=30.0)
    variants = {
        'R₀ = 2 in, max semi-axis (in)': dict(prior=PriorModel(2.0, math.radians(1.0))),
        'R₀ = 5 in, max semi-axis (in)': dict(prior=PriorModel(5.0, math.radians(1.0))),
        'R₀ = 3 in, max semi-axis (in)': dict(prior=PriorModel(3.0, math.radians(1.0))),
        'R₀ = 3 in, area (in²)': dict(prior=PriorModel(3.0, math.radians(1.0)),
                                       measure=FieldMeasure(base='area')),
    }
    fields = {name: compute_suf_field(world, sensor, coarse, progress=False, **kw)
              for name, kw in variants.items()}
    fig = plot_field_grid(fields, world)
    for name, f in fields.items():
        m = f.min_over_theta()
        a = f.free & (f.ys[None, :] < 36)
        b = f.free & (f.ys[None, :] > 50)
        fa, fb = np.nanmean(m[a]), np.nanmean(m[b])
        print(f'{name:32s} mean min-over-θ field: area A {fa:7.2f}, area B {fb:7.2f}, '
              f'ratio A/B {fa / fb:.1f}')
    """),
    md("""
    ## Paths a and b and their waypoints

    The experiments' planner (`experiments.runner.plan_config_path`, what `python -m
    experiments run` calls) plans with λ = 0 (**path a**, the shortest, along the corridor of
    area A: test 3's config) and λ > 0 (**path b**, the SUF path, which climbs into area B
    where sensing is informative: test 1's config) — these are exactly the paths and
    waypoints tests 3 and 1 drive in notebook 4. Neither route is imposed: the areas each path
    enters are computed. Waypoints are numbered (path b in white, over the field; the numbers
    of the first and last waypoint, at s and g, are set below them); the circles at s and g
    are the robot's disk. Solid lines are the final (refined) paths, the thin dashed lines the
    grid-graph paths they were refined from.
    """),
    code("""
    fig, ax = plt.subplots(figsize=(12, 7), layout='constrained')
    plot_paper_paths(world, paths, ax)
    outside_legend(ax, loc='below', ncols=2, frameon=True, facecolor='0.55')
    for key, p in (('shortest', paths.shortest), ('suf', paths.suf)):
        print(f'{key:8s} λ = {p.lam:g}: length {p.length:.0f} in, {p.waypoints.n} waypoints, '
              f'areas entered {paths.areas_visited[key]}')
    """),
    md("""
    ## Why each waypoint is where it is: the rule Δε > W

    From a waypoint, odometry adds an error Δε that grows with the distance driven (distance
    scale, heading drift, the turn at the waypoint: `drift_growth`, from the declared odometry
    bounds of the experiments' config). An estimation at a point q gives a set of size W(q)
    (read from the field: its smallest semi-axis — an estimate reduces the uncertainty in at
    least one direction iff the drift disk does not fit in it). The next waypoint is placed
    once Δε exceeds W, at the lowest W within a short window after that (6 in,
    `WaypointConfig.window`); where a longer straight leg would collide, the waypoint is where
    the leg must end (reason "leg end").

    **What to look at.** The black curve is W along the path, each coloured curve Δε from one
    waypoint on; the grey lines are the waypoints, labelled with their reason. On path a, W
    in the corridor is flat (the smallest semi-axis is y's, well constrained by the bars), so
    the waypoints come at regular intervals, each a few inches after its Δε curve crosses W.
    On path b, W varies with the obstacles in view; each waypoint again follows a crossing,
    at the lowest W in its window. Each Δε curve starts above zero: a move of any length carries
    the additive distance error (0.1 in declared), and the turn at the waypoint adds heading
    error. The table lists the numbers the planner recorded.
    """),
    code("""
    fig, axes = plt.subplots(2, 1, figsize=(13, 7.6), layout='constrained')
    plot_waypoint_rule(paths.shortest, suf, odometry, axes[0], title='path a (λ = 0)')
    plot_waypoint_rule(paths.suf, suf, odometry, axes[1],
                       title=f'path b (λ = {paths.suf.lam:g})')
    rows = ['| path | k | x, y (in) | arc length (in) | reason | Δε on arrival (in) | W (in) |',
            '|---|---:|---|---:|---|---:|---:|']
    for name, p in (('a', paths.shortest), ('b', paths.suf)):
        w = p.waypoints
        for k in range(w.n):
            rows.append(f'| {name} | {k} | {w.waypoints[k, 0]:.0f}, {w.waypoints[k, 1]:.0f} '
                        f'| {w.arclength[k]:.0f} | {w.reasons[k]} | {w.drift[k]:.2f} '
                        f'| {w.field[k]:.2f} |')
    display(Markdown('\\n'.join(rows)))
    """),
    md("""
    The paper's planner found 7 waypoints on path a and 9 on path b; the counts here depend on
    the field's resolution and on the declared odometry bounds (README, "Findings"). Notebook 4
    drives the robot along both paths.

    ## The predicted W against a real cycle's

    W is a *prediction*: the set the C-estimator would return at q from the **noise-free**
    scan there, its lines bounded with the sensor's declared ±0.5 in / ±0.25° bounds
    (`setfusion.estimator.predict_uncertainty`, the same code as a cycle). With an error-free
    scan every point's error interval is centred on the true wall, so the line bounds are as
    wide as the declared bound allows. A real scan's errors are spread over the interval, and
    the set of lines consistent with *all* its points (the bounds are set-membership) is much
    narrower — so a real cycle's set is usually much smaller than the prediction. The
    prediction is the conservative reading (what the bounds alone guarantee), the real cycle
    what a particular scan gave. The cell runs both at path a's first waypoint, from the same
    prior as the field (R₀ = 3 in): the estimator on the ideal scan reproduces the field's
    value, on measured scans it gives a much smaller set.
    """),
    code("""
    from setfusion.estimator import CEstimator, Consensus, predict_uncertainty

    prior_model = planner_config(cfg_a).prior
    q = np.array([*paths.shortest.waypoints.waypoints[1, :2], 0.0])
    predicted = predict_uncertainty(world, sensor, q[None], prior_model).min_semi_axis[0]
    estimator = CEstimator(world, sensor)
    prior_q = Consensus.around(q, prior_model.location_radius, prior_model.theta_halfwidth)
    ideal = estimator.estimate(prior_q, sensor.ideal_scan(world, q))
    rng = np.random.default_rng(0)
    real = [estimator.estimate(prior_q, sensor.measure(world, q, rng)).consensus.location
            .semi_axes()[0].min() for _ in range(20)]
    print(f'at ({q[0]:.0f}, {q[1]:.0f}): predicted W {predicted:.2f} in; the estimator on the '
          f'ideal scan {ideal.consensus.location.semi_axes()[0].min():.2f} in; on 20 measured '
          f'scans {np.median(real):.2f} in (median), {max(real):.2f} in (largest)')
    """),
]

# ============================================================================ 04 paper
NB04 = [
    md("""
    # 4. The paper's experiments (section 5, Table 1)

    Four tests: the robot goes back and forth between s and g, localizing at the waypoints of

    | test | path | localization |
    |---|---|---|
    | 1 | b (SUF, area B) | C-estimator |
    | 2 | b | dead reckoning only |
    | 3 | a (shortest, area A) | C-estimator |
    | 4 | a | dead reckoning only |

    The paper's result (Table 1): only test 1 keeps a bounded drift; 2, 3 and 4 collide, 4
    first; in test 3 the drift is along x, which area A cannot observe. Each test is a YAML
    config (`experiments/configs/test1.yaml` …, extending `default.yaml`);
    `python -m experiments paper --out runs/paper` runs all four and writes this report.

    **Run length.** The shipped configs run 8 legs (the paper's Table 1); this notebook runs
    exactly that, and a 4-leg run at the end (together about a minute and a half on 2 cores;
    the path planning reuses the field cached by notebook 3).
    """),
    code("""
    import tempfile
    from pathlib import Path

    import numpy as np
    import matplotlib.pyplot as plt
    from IPython.display import Image, Markdown, display

    from experiments import load_config
    from experiments.claims import claim_text
    from experiments.paper import run_paper
    from experiments.report import paper_table1
    from experiments.table_views import side_by_side_markdown
    from experiments.plotting import plot_drift, plot_run_map
    from setfusion.plot_layout import outside_legend
    from setfusion.world import clearance, load_paper_map

    out = Path(tempfile.mkdtemp(prefix='paper-'))
    run = run_paper(out, figures=True, calibration_seeds=3)
    report = run.report.read_text()
    # the report's summary and claims; its drift tables are shown side by side below
    display(Markdown(report.split('## Drift tables')[0]))
    """),
    md("""
    ## Table 1: this run beside the paper's

    Each cell is **this run / the paper**: drift in whole inches at every waypoint (rows)
    and leg (columns; odd legs s → g, even legs g → s, an end waypoint recorded once), C where
    the robot collided, x where it did not get to, · where there is no entry (the two
    planners place different numbers of waypoints, so rows are matched by number only). The paper's table is the transcription shipped in
    `experiments/configs/paper_table1.yaml`. Compare the *character* — which tests stay
    bounded, which collide and when — not the inches: the laser, the odometry and the
    workspace are our models (see the calibration below); test 1's drift here stays under
    an inch where the paper's reached a few inches, and our planner places a different
    number of waypoints (notebook 3).
    """),
    code("""
    paper = paper_table1()
    for name, o in run.outcomes.items():
        test = o.setup.config.paper_test
        display(Markdown(side_by_side_markdown(
            o.result, paper.get(test),
            title=f'{name} ({o.setup.config.description}) — this run / the paper')))
    """),
    md("""
    ## The claims

    The report's checklist, decided by `experiments.paper.paper_character` on the runs above
    (the numbers it used are the indented facts in the report).
    """),
    code("""
    for claim, ok in run.character.checks.items():
        print(('holds   ' if ok else 'FAILS   ') + claim_text(claim))
    """),
    md("""
    ## The runs on the map

    **What to look at.** Green: the path and its waypoints; red: the robot's true trajectory
    over all legs; purple: the estimated location sets at the waypoints (every set of the
    C-estimator in tests 1 and 3, the view clipped to the map; the dead-reckoning sets of tests
    2 and 4 grow leg after leg, and those larger than a quarter of the map are not drawn — the
    legend says how many of how many); a red cross marks the collision. Test 3 keeps y locked
    (its sets are thin horizontal ellipses, longer in x leg after leg) but loses x; test 4
    drifts in y inside the narrow corridor.
    """),
    code("""
    fig, axes = plt.subplots(2, 2, figsize=(14, 11), layout='constrained')
    for ax, (name, o) in zip(axes.ravel(), run.outcomes.items()):
        dead_reckoning = o.result.localizer == 'dead_reckoning'
        plot_run_map(o.setup.world, o.result, ax=ax, title=f'{name}: {o.result.status}',
                     max_sets=len(o.result.records),
                     max_set_fraction=0.25 if dead_reckoning else 100.0)
        outside_legend(ax, loc='below', ncols=2)
    """),
    md("""
    ## Drift per leg

    The drift is the distance between the robot's true position and the waypoint it believes
    it reached. **What to look at.** Test 1 stays flat; tests 2 and 4 grow until they
    collide; test 3's drift grows linearly, by about the same amount each leg (x is never
    observed, so the floor slope's x error accumulates), almost purely along x (its x/y ratio
    is in the report's summary), until it leaves the surface. First the toolkit's own figure of
    the run (largest drift in each leg, X at a collision), then every waypoint visit of each
    test, on one y scale for the four panels. The cell prints test 3's drift slope.
    """),
    code("""
    display(Image(filename=str(out / 'drift_per_leg.png')))
    fig, axes = plt.subplots(2, 2, figsize=(14, 6.5), layout='constrained', sharey=True)
    for ax, (name, o) in zip(axes.ravel(), run.outcomes.items()):
        plot_drift(o.result, ax=ax, title=f'{name}: drift at every waypoint visit')
        ax.yaxis.set_tick_params(labelleft=True)
    per_leg = {}
    for rec in run.outcomes['test3'].result.records:
        per_leg[rec.leg] = max(per_leg.get(rec.leg, 0.0), float(rec.drift))
    legs3 = np.array(sorted(per_leg))
    slope, icpt = np.polyfit(legs3, [per_leg[k] for k in legs3], 1)
    print(f'test3: largest drift per leg {[round(per_leg[k], 1) for k in legs3]} in; '
          f'a line fits it with slope {slope:.2f} in/leg')
    """),
    md("""
    ## The calibration behind these results — read this before citing them

    The paper gives neither its workspace's dimensions (its Figure 3 is not in the text) nor
    its robot's odometry errors. Both are **our choices, calibrated so that the paper's claims
    hold**: the map and the odometry were tuned together over many seeds until the four tests
    had Table 1's character. The knobs, read from the shipped files:

    * **the corridor of area A** (`setfusion/world/maps/paper.yaml`): its width leaves the
      9-in robot a few inches of lateral clearance, so that dead reckoning's heading drift
      (a y drift mid-corridor) hits a bar within a few legs — test 4 collides first;
    * **s and g near the surface's edges**: an x drift of a few inches at s or g leaves the
      surface — which is how test 3 fails;
    * **the simulated robot's systematic odometry errors** (`experiments/configs/paper_base.yaml`,
      `odometry.true.systematic`): a floor slope (drives go farther downhill), which
      accumulates x drift back and forth (a constant wheel-scale error would cancel), and a
      veer to the left, which turns into a y drift;
    * **the declared bounds** the estimator's maintenance assumes (`odometry.declared`): the
      true errors (systematic + random) are within them, so the C-estimator's guarantee holds.

    The cell below prints these numbers from the files, and the clearances from the map.
    """),
    code("""
    cfg = load_config('test1')
    world = load_paper_map()
    true_sys = cfg.odometry.true.systematic.model_dump()
    true_rnd = cfg.odometry.true.random.model_dump()
    declared = cfg.odometry.declared.model_dump()
    rows = ['| odometry error | systematic (true) | random half-width (true) | declared bound |',
            '|---|---:|---:|---:|']
    for k in declared:
        rows.append(f'| {k} | {true_sys.get(k, 0.0):g} | {true_rnd.get(k, 0.0):g} | {declared[k]:g} |')
    for k in sorted(set(true_sys) - set(declared)):
        rows.append(f'| {k} | {true_sys[k]:g} | | |')
    display(Markdown('\\n'.join(rows)))

    r = world.robot_radius
    s, g = world.configuration('s'), world.configuration('g')
    mid = np.array([[90.0, s[1]]])
    x0, y0, x1, y1 = world.boundary.bounds
    print(f'robot radius {r:g} in; surface {x1 - x0:g} x {y1 - y0:g} in')
    print(f'corridor centre line y = {s[1]:g}: clearance of the robot disk mid-corridor '
          f'{float(clearance(world, mid)[0]) - r:.1f} in each side')
    print(f's and g: {s[0] - x0:g} in and {x1 - g[0]:g} in from the surface\\'s edges, so an '
          f'x drift of {s[0] - x0 - r:g} in leaves the surface')
    print('legs per test:', cfg.legs, '| seed:', cfg.seed)
    """),
    md("""
    ## The robustness study: how far from the calibration the conclusion holds

    A check of the claims at the calibrated point restates the calibration. The robustness
    study (`python -m experiments robustness`, `experiments/robustness.py`, reading in
    `docs/robustness.md`) varies one calibrated knob at a time — the corridor's clearance, the
    laser's range and error bound, the floor slope — and runs the four tests over several seeds
    in every cell. It takes far too long for a notebook, so this cell **reads the shipped
    result** (`docs/results/robustness/robustness.json`) and shows it with the study's own
    summary and figure (first the commit and date that made it, from the folder's
    `provenance.json`; then the seed count: with 20 seeds per cell a fraction moves in
    steps of 0.05). At Table 1's 8 legs the whole conclusion holds in fewer than half of the
    seeds even at the calibrated point, because test 3 often does not leave the surface
    within 8 legs: read the study's table for where, and by which knob, that changes. **What to look at.** Each entry is the fraction of seeds where a claim holds
    (green: all seeds); the last row is the combined conclusion ("only the C-estimator on the
    SUF path keeps the drift bounded"). Read first its value at the calibrated point (starred
    column) — the shipped runs above are one seed of it — then how it changes along each knob;
    where it breaks, the summary names the claim that failed and why. A conclusion that holds
    only near the calibration, or only on some seeds, is what the study is there to show.
    """),
    code("""
    import json

    import experiments
    from experiments.plotting import plot_robustness
    from experiments.results import provenance_line
    from experiments.robustness import CONCLUSION, robustness_markdown

    shipped = (Path(experiments.__file__).resolve().parents[1]
               / 'docs' / 'results' / 'robustness' / 'robustness.json')
    study = json.loads(shipped.read_text())
    print(provenance_line(shipped.parent))
    print(f"shipped study: {len(study['cells'])} cells, {len(study['seeds'])} seeds per cell, "
          f"{study['legs']} legs; conclusion at the calibrated point: "
          f"{study['cells'][0]['claims'][CONCLUSION]:.0%} of seeds")
    display(Markdown(robustness_markdown(study).split('\\n', 1)[1]))
    fig = plot_robustness(study)
    """),
    md("""
    The comments in `paper_base.yaml` (the paper configs' base) record the sweep this
    calibration was checked on (`python -m experiments sweep paper --seeds 50` repeats it):
    over 100 seeds and 20 legs
    the mean collision leg is about 5.7 (test 2), 8.3 (test 3) and 4.9 (test 4), and test 4
    collides no later than both others in most, not all, seeds. So these are the paper's
    *qualitative* results reproduced on a workspace built to produce them, not an independent
    confirmation of them.

    ## Why a short run differs from the full report

    A run with fewer legs is not a sample of the same result: the claims are about *when* the
    robot collides, and a short run can end before a test that would collide has done so. The
    cell below reruns the four tests with 4 legs and decides the same claims: a test whose
    collision leg in the full run is later than 4 does not collide in the short run, so its
    claim "collides" fails — it is a statement about the run's length, not a change in the
    behaviour (the drift up to leg 4 is the same, same seed).
    """),
    code("""
    short = run_paper(Path(tempfile.mkdtemp(prefix='paper-short-')), legs=4, figures=False,
                  calibration_seeds=0)
    full_legs = {n: (o.result.collision.leg if o.result.collision else None)
                 for n, o in run.outcomes.items()}
    short_legs = {n: (o.result.collision.leg if o.result.collision else None)
                  for n, o in short.outcomes.items()}
    rows = ['| claim | full run (8 legs) | short run (4 legs) |', '|---|---|---|']
    for claim in run.character.checks:
        rows.append(f'| {claim_text(claim)} | {run.character.checks[claim]} | '
                    f'{short.character.checks.get(claim)} |')
    rows += ['', '| test | collision leg, full run | collision leg, short run |',
             '|---|---|---|']
    for n in full_legs:
        rows.append(f'| {n} | {full_legs[n] or "none"} | {short_legs[n] or "none"} |')
    display(Markdown('\\n'.join(rows)))
    for n, o in short.outcomes.items():   # the short run is the full run cut short
        d_short = o.result.drifts()
        d_full = run.outcomes[n].result.drifts()[: len(d_short)]
        assert np.allclose(d_short, d_full), n
    """),
    md("""
    The robustness of these results (many seeds, other maps, other odometry) is what the sweep
    command measures (`python -m experiments sweep test3 --seeds 50`); the comparisons the paper
    could not make — exact vs SDP vs closed-form fusion over whole runs, and set-membership vs
    the EKF — are in `python -m experiments compare` and notebook 7.
    """),
]

# ============================================================================ 05 certified
NB05 = [
    md("""
    # 5. Certified motion: a leg proved collision-free before it is driven

    The C-estimator guarantees that the robot's configuration is in its set X̂ (notebook 2)
    *if* the errors respect their declared bounds. Beyond the paper, the toolkit carries that
    guarantee through a motion (`planning.certify`, derivation in `docs/certified_motion.md`):
    the set is maintained along the leg as the paper's section 3 maintains it between
    waypoints, X̃ = X̂ ⊕ ΔX̃, but piece by piece of the arc, so that the union of the pieces'
    polygons contains **every position the robot's centre can take during the leg**. Dilated by
    the robot's disk and compared with the obstacles and the surface's edge, it gives a
    guaranteed clearance; the leg is *certified* when it is ≥ 0.

    The tracker's `SafetyMonitor` (config key `monitor`) uses it before every motion: if the
    leg does not certify it localizes again, inserts an intermediate waypoint, and otherwise
    **halts safely** — a reported outcome distinct from a collision. The guarantee is
    conditional (start set contains the truth, odometry errors within the declared bounds),
    so it is tested against an **adversary** (`odometry.true.mode: adversarial`) that picks, at
    every motion, the vertex of the error box that brings the robot closest to an obstacle.

    **Run length.** Runs here are short (a few legs and seeds: the sweep cell prints how many)
    to keep the notebook near a minute;
    `python -m experiments.certified --seeds 50` is the full sweep of `docs/certified_motion.md`.
    """),
    code("""
    import tempfile
    from pathlib import Path

    import numpy as np
    import matplotlib.pyplot as plt
    from IPython.display import Markdown, display

    from experiments import load_config
    from experiments.certified import summary_table, sweep
    from experiments.plotting import plot_run_map
    from experiments.runner import prepare, simulate
    from planning.certify import certify_leg
    from planning.plotting import plot_leg_certificate
    from setfusion.estimator import Consensus
    from setfusion.plot_layout import outside_legend

    quiet = {'output': {'figures': False}}
    path_b = prepare(load_config('test5', quiet))     # path b, the monitor on
    path_a = prepare(load_config('test3', quiet))     # path a, the paper's tracker
    world, bounds, radius = path_b.world, path_b.bounds, path_b.config.robot.radius
    """),
    md("""
    ## A certified leg, and one that is not

    Left: the first leg of path b from the robot's initial set (a 1-in disk, ±1.1°). Right: the
    first leg of path a in the corridor of area A, from a set of radius 4 in (the size the
    consensus reaches in x there, notebook 2). **What to look at.** Blue: the swept set of
    centres (the union of the pieces' polygons); orange: the same dilated by the robot's radius
    — every disk the robot can occupy during the leg; the black segment joins the critical
    piece to the nearest obstacle point, labelled with the guaranteed clearance (negative: the
    orange region reaches an obstacle, the leg is not certified). The dashed line is the
    commanded leg from the set's centre.
    """),
    code("""
    start_b = Consensus.around(path_b.start_pose, 1.0, 0.02)
    cert_b = certify_leg(world, start_b, path_b.waypoints[1], bounds, radius)
    start_a = Consensus.around(path_a.start_pose, 4.0, 0.02)
    cert_a = certify_leg(world, start_a, path_a.waypoints[1], bounds, radius)
    for name, c in (('path b, 1-in set', cert_b), ('path a, 4-in set', cert_a)):
        print(f'{name}: certified {c.certified}, guaranteed clearance {c.min_clearance:.2f} in, '
              f'{len(c.pieces)} pieces, {1000 * c.seconds:.0f} ms')
    assert cert_b.certified and not cert_a.certified

    fig, axes = plt.subplots(1, 2, figsize=(15, 6), layout='constrained')
    plot_leg_certificate(world, cert_b, axes[0])
    plot_leg_certificate(world, cert_a, axes[1])
    for ax in axes:
        outside_legend(ax, loc='below', ncols=2)
    """),
    md("""
    ## A safe halt

    Path a with the monitor on (test 3 + `monitor: {enabled: true}`), one leg. Along the
    corridor no scan constrains x (notebook 2), so X̂'s x extent grows; near g (its distance
    from the surface's edge is printed below) the leg no longer certifies — the monitor localizes again (x stays
    unobserved), tries intermediate waypoints down to `min_leg`, then stops. **What to look
    at.** The run ends *before* the robot reaches g, with status `halted_safely` and its
    reason; the left panel marks where the robot halted (black octagon, its true position) and
    the set it held there; the right panel certifies the leg to g from the last set the robot held: its x
    extent is so long that the swept set leaves the surface (negative clearance).
    """),
    code("""
    monitored_a = prepare(load_config('test3', {**quiet, 'monitor': {'enabled': True}}))
    halt = simulate(monitored_a, seed=0, legs=1)
    print('status:', halt.status.value, '|', halt.reason, '| at', halt.where)
    actions = {}
    for c in halt.certificates:
        actions[c.action.value] = actions.get(c.action.value, 0) + 1
    print('motions considered:', actions, '| executed uncertified:',
          sum(c.executed and not c.certified for c in halt.certificates))
    assert halt.halted_safely and not halt.collided
    g = world.configuration('g')
    x0, y0, x1, y1 = world.boundary.bounds
    r_g = world.robot_radius
    print(f"g is {x1 - g[0]:.0f} in from the surface's right edge: the robot disk "
          f'({r_g:g} in) leaves the surface after an x error of {x1 - g[0] - r_g:.0f} in')

    last = halt.records[-1]
    target = monitored_a.waypoints[halt.where['waypoint'] - 1]
    refused = certify_leg(world, last.estimated.state, target, bounds, radius,
                          pose=last.estimated.pose)
    fig, axes = plt.subplots(1, 2, figsize=(15, 5.5), layout='constrained')
    plot_run_map(world, halt, ax=axes[0], title=f'path a, monitor on: {halt.status.value}',
                 max_set_fraction=100.0)
    stop = np.asarray(last.true_pose)
    axes[0].plot(stop[0], stop[1], '8', color='k', ms=10, mfc='none', mew=2, zorder=9,
                 label=f'halted here (leg {halt.where["leg"]}, before waypoint '
                       f'{halt.where["waypoint"]})')
    outside_legend(axes[0], loc='below', ncols=2)
    plot_leg_certificate(world, refused, axes[1],
                         title=f'the leg to g from the last set held: clearance '
                               f'{refused.min_clearance:.2f} in')
    axes[1].set_xlim(-5, 225)                    # room for the clearance label at the edge
    outside_legend(axes[1], loc='below', ncols=2)
    """),
    md("""
    ## The adversary against the uncertified tracker

    Path a, random and adversarial odometry errors, the paper's tracker (test 3) against the
    same with the monitor; path b with the monitor (test 5) under the adversary, which
    completes its legs with every motion certified. The seeds and legs of each are printed
    with the table (the variables `SEEDS_A, LEGS_A, SEEDS_B, LEGS_B` of the cell). The table is
    `experiments.certified.summary_table` over the rows of `experiments.certified.sweep`
    (the command's own functions). **What to look at.** The uncertified tracker executes
    motions that do not certify, and the adversary turns them into collisions; with the monitor
    there is no collision and no uncertified motion — on path a it halts, on path b it finishes.
    """),
    code("""
    tmp = Path(tempfile.mkdtemp(prefix='certified-'))
    (tmp / 'test3_monitor.yaml').write_text(
        'extends: test3\\nname: test3+monitor\\nmonitor: {enabled: true}\\n')
    SEEDS_A, LEGS_A, SEEDS_B, LEGS_B = 3, 8, 2, 2
    rows = sweep(['test3', str(tmp / 'test3_monitor.yaml')], ['random', 'adversarial'],
                 range(SEEDS_A), LEGS_A, tmp / 'a')
    rows += sweep(['test5'], ['adversarial'], range(SEEDS_B), LEGS_B, tmp / 'b')
    print(f'path a (test3, test3_monitor): {SEEDS_A} seeds × {LEGS_A} legs per mode; '
          f'path b (test5): {SEEDS_B} seeds × {LEGS_B} legs, adversarial')
    for r in rows:
        r['config'] = Path(r['config']).stem            # 'test3_monitor', not the file's path
    display(Markdown(summary_table(rows)))
    for r in rows:
        if r['config'] != 'test3':                      # the monitored runs
            assert not r['collided'] and r['uncertified_executed'] == 0, r
    """),
    md("""
    **Reading it.** The certificate is a proof under stated conditions, not a statistic: it
    holds for every error within the declared bounds, hence also for the adversary's choice.
    What it cannot do is make a path followable: on path a the sets are too large for the
    corridor, and the honest answer is to stop. A planner that moves or adds waypoints until
    every leg certifies under the *predicted* sets is the next step (not built yet).
    """),
]

# ============================================================================ 06 your lab
NB06 = [
    md("""
    # 6. Your own lab: import a map, set the sensor, plan, run, read the outputs

    Everything in notebooks 2–5 runs on any map. This notebook builds a small lab from scratch
    the way a ROS user has it: an occupancy grid saved by `map_server` (a PGM image and a YAML
    file), imported as a config's `map_options` say (`setfusion.world.loader.load_map`: free
    cells traced into polygons, metres to inches, unknown cells treated as obstacles). It then
    writes an experiment config
    (a laser with a **270°** field of view, start and goal as coordinates `[x, y, heading_deg]`),
    plans with the function behind `python -m experiments plan`, runs a short experiment with
    the function behind `python -m experiments run`, and reads the files the run wrote.

    **Run length.** The planner grid is coarse (6 in × 6 in × 30°) and the run has 2 legs, to
    keep the notebook short; a real study uses the defaults (4 in × 15°) and more legs.
    """),
    code("""
    import json
    import tempfile
    from pathlib import Path

    import numpy as np
    import matplotlib.pyplot as plt
    from IPython.display import Image, Markdown, display
    from PIL import Image as PILImage

    from experiments import load_config
    from experiments.runner import plan_only, run_experiment
    from experiments.config import MapOptionsConfig
    from setfusion.world.loader import load_map
    from setfusion.world.plotting import plot_map

    lab = Path(tempfile.mkdtemp(prefix='lab-'))
    """),
    md("""
    ## A ROS map, written and imported

    A 4 m × 3 m room at 5 cm per cell (80 × 60 pixels): walls one cell thick, a desk, a
    shelf and a pillar, and an unknown (grey) corner that counts as an obstacle. In the PGM,
    white (254) is free, black (0) occupied, grey (205) unknown, as `map_server` saves it.

    **What to look at.** The unknown corner touches the walls, so it becomes part of the
    boundary (3 obstacles, not 4). The import is the one every config that extends `default`
    makes: the line map. The free cells are traced exactly, then collinear wall pieces are
    merged at one cell (`map_options.line_tolerance_cells: 1`), and the map error ε that this
    costs is measured (`setfusion/world/linemap.py`). `line_tolerance_cells: null` gives the ring
    import instead, simplified at `simplify` cells (half a cell by default). On a SLAM map that
    keeps thousands of short jagged edges, and the estimator then fuses few lines
    (`docs/certified_motion.md`, "Building-scale ROS maps").
    """),
    code("""
    res = 0.05                                   # metres per cell
    img = np.full((60, 80), 254, np.uint8)       # row 0 is the top of the image
    img[[0, -1], :] = 0
    img[:, [0, -1]] = 0                          # the walls
    def box(x0, y0, x1, y1, value=0):            # metres, map frame (origin bottom-left)
        r0, r1 = 60 - int(round(y1 / res)), 60 - int(round(y0 / res))
        img[r0:r1, int(round(x0 / res)):int(round(x1 / res))] = value
    box(1.0, 1.9, 2.2, 2.3)                      # a desk
    box(3.0, 0.6, 3.3, 1.6)                      # a shelf
    box(1.6, 0.7, 1.9, 1.0)                      # a pillar
    box(3.5, 2.4, 4.0, 3.0, value=205)           # an unknown corner
    PILImage.fromarray(img).save(lab / 'lab.pgm')
    (lab / 'lab.yaml').write_text(
        'image: lab.pgm\\nresolution: 0.05\\norigin: [0.0, 0.0, 0.0]\\nnegate: 0\\n'
        'occupied_thresh: 0.65\\nfree_thresh: 0.196\\n')
    world = load_map(lab / 'lab.yaml', MapOptionsConfig().to_options())  # default's import
    x0, y0, x1, y1 = world.boundary.bounds
    print(f'{world.name}: {x1 - x0:.0f} x {y1 - y0:.0f} in, {len(world.obstacles)} obstacles, '
          f'{len(world.segments)} visible edges')

    fig, axes = plt.subplots(1, 2, figsize=(14, 4.8), layout='constrained')
    axes[0].imshow(img, cmap='gray', vmin=0, vmax=255)
    axes[0].set_title('lab.pgm (pixels)')
    plot_map(world, axes[1])
    _ = axes[1].set_title('imported map (inches)')
    """),
    md("""
    ## The experiment config

    A config file may start from a shipped one (`extends: default`, the neutral base) and set
    only what differs; every key is listed with its default by `python -m experiments schema`.
    Here: the map file, a 270° laser with 270 beams (1° apart, blind behind the robot), the
    start and goal as `[x, y, heading_deg]` in inches, the SUF path, 2 legs. A wrong key or
    value is refused with its key path.
    """),
    code("""
    (lab / 'lab_run.yaml').write_text('''
    extends: default
    name: lab
    map: lab.yaml
    sensor: {n_beams: 270, fov_deg: 270.0, max_range: 120.0}
    path:
      kind: suf
      start: [20, 20, 0]
      goal: [143, 76, 90]
      planner: {resolution_xy: 6.0, resolution_theta_deg: 30.0}
    legs: 2
    seed: 0
    ''')
    cfg = load_config(lab / 'lab_run.yaml')
    fov_deg = (cfg.sensor.fov_deg if cfg.sensor.fov_deg is not None
               else np.degrees(cfg.sensor.fov))
    print(f'{cfg.name} | map: {Path(cfg.map).name} | sensor field of view {fov_deg:.0f}° '
          f'| start {cfg.path.start} -> goal {cfg.path.goal} (x, y in, heading °)')
    """),
    md("""
    ## Plan

    `plan_only` is what `python -m experiments plan lab_run.yaml --out plan/` runs: it computes
    the Sensory Uncertainty Field on the lab (notebook 3), plans the SUF path and its
    waypoints, and writes `plan.json` and `plan.png`. **What to look at.** The path and its
    numbered waypoints over the field (min over θ): the waypoints sit where the 270° scan sees
    edges of several directions. With a partial field of view the heading matters: at each
    waypoint the robot turns to its *sensing heading* (the θ of the lowest field value there,
    recorded in `plan.json`), printed with the waypoints and drawn as arrows on the second
    figure.
    """),
    code("""
    files = plan_only(cfg, lab / 'plan')
    plan = json.loads(files['plan'].read_text())
    heads = plan.get('sensing_headings')
    print(f"{plan['kind']} path: {plan['length']:.0f} in, {plan['n_waypoints']} waypoints:")
    for k, w in enumerate(plan['waypoints']):
        h = '' if heads is None else f", sensing heading {np.degrees(heads[k]):.0f}°"
        print(f"  {w['index']}: ({w['x']:.0f}, {w['y']:.0f}) {w['reason']}{h}")
    display(Image(filename=str(files['figure'])))
    if heads is not None:
        fig, ax = plt.subplots(figsize=(8, 5.5), layout='constrained')
        plot_map(world, ax)
        xy = np.array([[w['x'], w['y']] for w in plan['waypoints']])
        ax.plot(xy[:, 0], xy[:, 1], 'o-', color='tab:red', ms=4, lw=1, label='waypoints')
        ax.quiver(xy[:, 0], xy[:, 1], np.cos(heads), np.sin(heads), color='k', width=0.004,
                  scale=22, label='sensing heading')
        for k, (x, y) in enumerate(xy):
            ax.annotate(f'{np.degrees(heads[k]):.0f}°', (x, y), xytext=(6, -12),
                        textcoords='offset points', fontsize=8)
        ax.legend(loc='upper left', bbox_to_anchor=(1.01, 1.0), fontsize=8)
        _ = ax.set_title('sensing headings at the waypoints (270° laser)')
    """),
    md("""
    ## Run, and read the outputs

    `run_experiment` is `python -m experiments run lab_run.yaml --out run/`. It writes, as it
    goes, the resolved config and `run.json` (status, seed, versions), one line of
    `legs.jsonl` per leg, and at the end `summary.json`, the drift table and the figures.
    """),
    code("""
    outcome = run_experiment(cfg, lab / 'run')
    print('status:', outcome.status)
    print('files:', sorted(p.name for p in (lab / 'run').iterdir()))
    summary = json.loads((lab / 'run' / 'summary.json').read_text())
    keep = ('status', 'legs_completed', 'collided', 'halted_safely', 'max_drift')
    display(Markdown('| key | value |\\n|---|---|\\n' + '\\n'.join(
        f'| {k} | {round(summary[k], 3) if isinstance(summary[k], float) else summary[k]} |'
        for k in keep if k in summary)))
    from experiments.report import table_markdown
    # the drift table with one decimal (the file's table.md is in whole inches, as the paper's)
    display(Markdown(table_markdown(outcome.result, title='lab: drift (in)', decimals=1)))
    """),
    code("""
    for png in sorted((lab / 'run').glob('*.png')):
        print(png.name)
        display(Image(filename=str(png), width=760))
    """),
    md("""
    ## The run, animated

    `experiments.animation` draws the run one frame per waypoint visit: the legs swept so far
    (the robot's disk along its true trajectory), the robot at its true pose, and the estimated
    pose, heading and location set at that waypoint. `python -m experiments run ... --animate`
    writes the same frames as `animation.gif`; here they play inline (`run_animation_html`,
    matplotlib's `to_jshtml`), sampled evenly to at most 30 frames and sized to the lab's
    aspect ratio. **What to look at.** Press play or step through: the swept legs keep clear
    of the desk, the shelf and the pillar, and the estimated poses (purple crosses) sit on the
    true trajectory; the title gives the drift at each waypoint and the largest semi-axis of
    the estimated set, a fraction of an inch — too small to see at the lab's scale.
    """),
    code("""
    from IPython.display import HTML
    from experiments.animation import frame_trajectory_ends, run_animation_html

    n_frames = len(frame_trajectory_ends(outcome.result))
    print(f'{len(outcome.result.records)} waypoint visits, {n_frames} frames in the run, '
          f'{min(n_frames, 30)} shown')
    HTML(run_animation_html(outcome.setup.world, outcome.result, cfg.robot.radius,
                            max_frames=30, dpi=60, title='lab'))
    """),
]

# ============================================================================ 07 vs EKF
NB07 = [
    md("""
    # 7. Set-membership against probabilistic estimation

    The C-estimator returns a **set** guaranteed to contain the robot's configuration — *if*
    the errors are within their declared bounds. The EKF (`setfusion.estimator.EkfLocalizer`,
    on the same matching and the same lines) returns a mean and a covariance, optimal if the
    errors are Gaussian, zero-mean and of the assumed variance. Neither assumption holds
    everywhere. This notebook asks both the same question under three error models of the
    laser and compares:

    * **containment** — how often the true configuration is inside the estimator's set (the
      C-estimator's X̂; the EKF's 3σ ellipse × 3σ heading interval);
    * **error** — the distance between the set's centre (the EKF's mean) and the truth.

    | errors | range error of each beam | declared bound (±0.5 in) |
    |---|---|---|
    | **Gaussian** | N(0, σ²), σ = 0.5/√3 in: the variance the EKF assumes | violated by ≈ 8 % of the beams |
    | **bounded** | uniform in ±0.5 in (`paper_sensor()`) | holds |
    | **biased** | +0.4 in on every beam, plus uniform ±0.1 in | holds (every beam reads long) |

    The experiment is single-cycle (fast, and isolates the estimators from the planner): 150
    random configurations in the free space of the paper's map, each with a prior of radius
    3 in and ±1.7° whose centre is a random point of it — for the EKF the same prior as a
    Gaussian whose 3σ set is that disk. `python -m experiments compare` runs the whole-run
    version (odometry noise, many waypoints).

    The localizers are entries of one dictionary, `LOCALIZERS`, each a function
    `(prior, scan) -> (centre, set)`; another estimator (e.g. a particle filter) is compared
    by adding one entry in the cell marked below.
    """),
    code("""
    import math
    import numpy as np
    import matplotlib.pyplot as plt
    from IPython.display import Markdown, display

    from experiments import load_config
    from setfusion.estimator import CEstimator, Consensus, EkfLocalizer
    from setfusion.plot_layout import outside_legend
    from setfusion.world import (LaserSensor, OdometryErrorBounds, Scan, clearance,
                                 load_paper_map, paper_sensor)

    world, sensor = load_paper_map(), paper_sensor()     # `sensor`: the declared model
    odometry = OdometryErrorBounds(**load_config('test1').odometry.declared.model_dump())
    c_estimator = CEstimator(world, sensor)

    def c_estimator_cycle(prior, scan):
        res = c_estimator.estimate(prior, scan)
        return res.consensus.pose, res.consensus

    def ekf_cycle(prior, scan):
        R, w = prior.location.halfwidth([1, 0]), prior.orientation.halfwidth
        cov = np.diag([(R / 3) ** 2, (R / 3) ** 2, (w / 3) ** 2])   # 3σ set = the prior
        ekf = EkfLocalizer(world, sensor, odometry, prior.pose, cov)
        ekf.update(scan)
        return ekf.mean.copy(), ekf.consensus(3.0)

    LOCALIZERS = {'C-estimator': c_estimator_cycle, 'EKF': ekf_cycle}
    """),
    md("""
    **A particle filter.** Monte Carlo localization (`setfusion.estimator.mcl.MclLocalizer`,
    the baseline of `experiments.localizers`): 500 particles uniform in the same prior, one
    weighting by a floored box likelihood of every 10th beam (the box: the declared range and
    bearing bounds, widened ×2), resampling. Its *set* is the particles' convex hull × their
    heading arc — an empirical set, with no guarantee; its centre is the weighted mean.
    """),
    code("""
    from setfusion.estimator.mcl import MclConfig, MclLocalizer, ParticleSet

    mcl = MclLocalizer(world, sensor, odometry, MclConfig(seed=0))

    def mcl_cycle(prior, scan):
        mcl.initialize(prior.pose, 3.0, 0.03)      # uniform in the prior's disk × interval
        mcl.update(scan)
        return mcl.particles.mean, mcl.particles

    LOCALIZERS['MCL'] = mcl_cycle

    def set_area(s):
        return s.hull_area() if isinstance(s, ParticleSet) else s.area
    """),
    code("""
    rng = np.random.default_rng(2024)
    bias_sensor = LaserSensor(n_beams=sensor.n_beams, fov=sensor.fov, max_range=sensor.max_range,
                              range_error=0.1, range_bias=0.4, bearing_error=sensor.bearing_error)
    assert bias_sensor.range_bound <= sensor.range_bound      # within the declared bound

    def gaussian_scan(pose):
        ideal = sensor.ideal_scan(world, pose)
        sigma = sensor.range_bound / math.sqrt(3.0)            # the EKF's assumed variance
        ranges = np.where(ideal.valid, ideal.ranges + rng.normal(0.0, sigma, ideal.ranges.shape),
                          np.inf)
        return Scan(ideal.angles, np.maximum(ranges, 0.0), ideal.valid, ideal.true_segment)

    NOISE = {
        'Gaussian': gaussian_scan,
        'bounded': lambda pose: sensor.measure(world, pose, rng),
        'biased': lambda pose: bias_sensor.measure(world, pose, rng),
    }

    def random_free_poses(n, margin=1.0):
        x0, y0, x1, y1 = world.boundary.bounds
        out = []
        while len(out) < n:
            p = rng.uniform([x0, y0], [x1, y1], size=(4 * n, 2))
            ok = clearance(world, p) > world.robot_radius + margin
            out.extend(p[ok][: n - len(out)])
        th = rng.uniform(-math.pi, math.pi, n)
        return np.column_stack([np.array(out), th])

    N_TRIALS = 150
    poses = random_free_poses(N_TRIALS)
    offsets = []
    for _ in range(N_TRIALS):          # the prior's centre: a uniform point of the prior
        r, a = 3.0 * math.sqrt(rng.uniform()), rng.uniform(-math.pi, math.pi)
        offsets.append([r * math.cos(a), r * math.sin(a), rng.uniform(-0.03, 0.03)])
    offsets = np.array(offsets)

    records = []
    for noise, make_scan in NOISE.items():
        for pose, off in zip(poses, offsets):
            scan = make_scan(pose)
            prior = Consensus.around(pose + off, 3.0, 0.03)
            for name, localize in LOCALIZERS.items():
                centre, est_set = localize(prior, scan)
                records.append(dict(noise=noise, localizer=name,
                                    error=float(np.hypot(*(centre[:2] - pose[:2]))),
                                    inside=bool(est_set.contains(pose)),
                                    area=float(set_area(est_set))))
    print(len(records), 'cycles')
    """),
    md("""
    ## Containment and error

    The table gives, per error model and localizer, how often the truth is inside the set
    with its Wilson 95 % confidence interval (the fraction is over a finite number of trials:
    even 100 % of them bounds the true rate only from below by the interval's lower end), the
    mean and the 95th percentile of the error, and the mean set area (the price of
    containment: a set that always contains the truth by being huge is useless).
    """),
    code("""
    def wilson(k, n, z=1.959964):
        # Wilson score interval of a fraction k/n (95 %): sound near 0 and 1, unlike p ± z·se
        p = k / n
        c = (p + z * z / (2 * n)) / (1 + z * z / n)
        h = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
        return max(0.0, c - h), min(1.0, c + h)

    def stats(noise, name):
        rs = [r for r in records if r['noise'] == noise and r['localizer'] == name]
        e = np.array([r['error'] for r in rs])
        k = sum(r['inside'] for r in rs)
        return dict(inside=k / len(rs), ci=wilson(k, len(rs)), mean=e.mean(),
                    p95=np.percentile(e, 95), area=np.mean([r['area'] for r in rs]), n=len(rs))

    rows = ['| errors | localizer | truth inside the set | Wilson 95 % interval '
            '| mean error (in) | 95 % error (in) | mean set area (in²) |',
            '|---|---|---:|---:|---:|---:|---:|']
    for noise in NOISE:
        for name in LOCALIZERS:
            s = stats(noise, name)
            lo, hi = s['ci']
            rows.append(f"| {noise} | {name} | {s['inside']:.0%} of {s['n']} "
                        f"| {lo:.1%} – {hi:.1%} | {s['mean']:.3f} "
                        f"| {s['p95']:.3f} | {s['area']:.3f} |")
    display(Markdown('\\n'.join(rows)))
    """),
    md("""
    **What to look at.** Left: containment per error model. Under bounded errors — the
    C-estimator's assumption — its set contains the truth in every trial (the guarantee);
    under biased errors too, since the bias is within the declared bound. The EKF's 3σ set is
    calibrated for zero-mean errors: the bias shifts its mean by a few tenths of an inch,
    more than its tight ellipse allows, and containment drops. Under Gaussian errors the
    roles change: some beams exceed the declared bound, so the C-estimator's guarantee no
    longer applies (its line bounds may be violated), while the EKF is in its element.
    The particle filter (MCL) sits in between: its likelihood tolerates beams outside their
    box (the floor) and its box is widened, so the bias does not break it, but its hull of
    500 samples is an empirical set — it misses the truth in a share of the cycles under
    every model, including bounded errors, where the C-estimator's set never does.
    Right: the error distributions (boxes, log scale): comparable sizes — the C-estimator's
    centre is not an optimal point estimate, but its set is what it guarantees. (One seed,
    150 configurations per model; the shipped whole-run comparison, `python -m experiments
    compare`, is in `docs/results/compare/test1/` and `docs/results/compare/test3/`.)
    """),
    code("""
    fig, axes = plt.subplots(1, 2, figsize=(14, 4.6), layout='constrained')
    names, noises = list(LOCALIZERS), list(NOISE)
    width = 0.8 / len(names)
    colors = plt.get_cmap('tab10')
    for j, name in enumerate(names):
        x = np.arange(len(noises)) + (j - (len(names) - 1) / 2) * width
        st = [stats(nz, name) for nz in noises]
        frac = np.array([100 * s['inside'] for s in st])
        lo = np.array([100 * s['ci'][0] for s in st])
        hi = np.array([100 * s['ci'][1] for s in st])
        axes[0].bar(x, frac, width, color=colors(j), label=name,
                    yerr=[frac - lo, hi - frac], capsize=3, ecolor='0.2')
        data = [[r['error'] for r in records if r['noise'] == nz and r['localizer'] == name]
                for nz in noises]
        bp = axes[1].boxplot(data, positions=x, widths=0.8 * width, showfliers=True,
                             patch_artist=True, flierprops=dict(ms=3),
                             medianprops=dict(color=colors(j), lw=1.8))
        for patch in bp['boxes']:
            patch.set_facecolor(colors(j))
            patch.set_alpha(0.5)
        axes[1].plot([], [], 's', color=colors(j), label=name)
    for ax in axes:
        ax.set_xticks(range(len(noises)), noises)
    axes[0].axhline(100, color='0.4', lw=0.8, ls=':')
    axes[0].set_ylabel('truth inside the set (%)')
    axes[0].set_ylim(0, 105)
    axes[0].set_title('containment (bars: Wilson 95 % intervals)')
    outside_legend(axes[0], loc='below', ncols=len(names))
    axes[1].set_yscale('log')
    axes[1].set_ylabel('position error (in)')
    axes[1].set_title('error of the centre / mean')
    outside_legend(axes[1])
    """),
    code("""
    # the guarantee, where its conditions hold (errors within the declared bounds)
    for noise in ('bounded', 'biased'):
        assert stats(noise, 'C-estimator')['inside'] == 1.0, noise
    """),
    md("""
    **Reading it.** The choice is between two kinds of promise. The EKF's 3σ set is a
    statement about averages that holds when its noise model does; a bias within the sensor's
    specification is enough to break it. The C-estimator's set is a statement about every
    single case that holds when the error *bounds* do, whatever the distribution inside them
    — and says nothing once they are exceeded. The particle filter's hull is a statement about
    its samples: usually right, robust to a moderate bias, guaranteed never. Set-membership is the right tool when a bound
    can be certified (a sensor's data sheet, a calibration) and a miss is costly (a collision);
    the EKF when the noise is well modelled and small errors on average are what counts.
    """),
]

# ============================================================================ 08 real data
NB08 = [
    md("""
    # 8. Real data: a CARMEN log, its map, and the estimators replayed on it

    The earlier notebooks simulate their scans. This one reads a **real** laser log: the corrected
    CARMEN log of the Intel Research Lab, 910 SICK scans over 180° with SLAM-corrected poses
    (`docs/real_data.md` lists the formats, units and quirks). The steps are the ones a user
    takes on their own logs:

    1. read the log into the toolkit's types (`setfusion.io.read_log`);
    2. build an occupancy map from the **even** scans and their reference poses
       (`python -m experiments map-from-log`);
    3. replay the **odd** scans against that map, which does not contain them
       (`python -m experiments replay`), with the C-estimator and both baselines on the same scans;
    4. read the summaries and look at the sets on the map.

    The log is looked for in `shared/real/logs/` beside the checkout. Without it the notebook
    uses a simulated room written in the same CARMEN format, and says so.
    """),
    code("""
    import json
    import sys
    from pathlib import Path
    import tempfile

    from IPython.display import Image, Markdown, display

    from setfusion.io import read_log

    ROOT = Path.cwd().resolve().parent
    log_path = next((p / "shared/real/logs/intel.log.gz" for p in [ROOT, *ROOT.parents]
                     if (p / "shared/real/logs/intel.log.gz").is_file()), None)
    work = Path(tempfile.mkdtemp(prefix="nb08-"))
    if log_path is None:  # no real data beside this checkout: a simulated room, same format
        sys.path.insert(0, str(ROOT / "tests"))
        from replay_logs import write_room_log
        log_path = work / "room.log"
        write_room_log(log_path, n=40)
        print("shared/real not found: using a simulated room log", log_path)
    log = read_log(log_path)
    print(log_path.name, ":", len(log.scans), "scans,", len(log.scans[0].scan.angles), "beams")
    print("counts:", dict(log.counts))
    for note in log.notes:
        print("note:", note)
    """),
    md("""
    The last note matters: in these corrected logs the odometry fields *are* the corrected poses,
    so there is no raw odometry to maintain the set with. The replay says so in one line and uses
    **synthetic odometry**: the reference motion plus seeded errors drawn inside the declared
    increment bounds (`odometry.source: synthetic` in `replay.json`). Those bounds then hold by
    construction, which is what a real robot's odometry would have to be shown to satisfy.

    ## The map, from the even scans
    """),
    code("""
    from experiments.logmap import build_log_map

    map_dir = work / "map_even"
    map_dir.mkdir()
    info = build_log_map(log_path, map_dir, resolution_m=0.05, split="even")
    print({k: info[k] for k in ("scans", "seconds") if k in info})
    display(Image(filename=str(map_dir / "map.png"), width=520))
    """),
    md("""
    ## Replaying the odd scans

    `single` mode estimates each scan on its own, from a prior of 20 in radius and ±5° around its
    reference pose; every fourth odd scan keeps this notebook quick (the command line replays all
    of them: `python -m experiments replay LOG --map MAP --out DIR --mode single --split odd`).
    The bounds come from `experiments/configs/replay_default.yaml`: a SICK LMS-class
    specification plus the map's own error, nothing fitted on this log.
    """),
    code("""
    from experiments.config import load_config
    from experiments.replay import ReplayOptions, replay_log, replay_markdown

    config = load_config("replay_default")
    out = work / "replay_single"
    out.mkdir()
    data = replay_log(log_path, map_dir / "map.yaml", out, config=config,
                      options=ReplayOptions(mode="single", split="odd", every=4,
                                            baselines=("ekf", "mcl"), seed=0))
    keys = ("containment", "informative", "median_max_semi_axis_in", "median_error_in",
            "cycle_ms_median")
    for name, s in data["estimators"].items():
        print(f"{name:12s}", {k: (round(s[k], 3) if isinstance(s[k], float) else s[k])
                               for k in keys})
    """),
    code("""
    display(Image(filename=str(out / "replay.png"), width=620))
    """),
    md("""
    ## Reading the result

    * **Containment** is the fraction of scans whose reference pose lies in the estimator's set
      (the EKF's 3σ ellipse, MCL's particle hull and heading arc). The C-estimator's set holds the
      reference: its guarantee holds on real data, given errors inside the declared bounds.
    * **Informative** asks whether that set says anything (here: an area at most 10 % of the
      prior's). On this SLAM map it does not yet: the map's thousands of short edges make nearly
      every laser point ambiguous between neighbouring edges, so the sound gate keeps almost none
      and the estimator fuses almost nothing. MCL is precise but its hull misses the reference on
      some scans.
    * **The beam set** (`beam_set`, `setfusion.estimator.beams`) matches no line. Its measurement is the
      q-relaxed beam set of the scan on the grid (`docs/qrelaxed.md`): every pose at which all
      but `q` = 10 % of the beams end within their bound of an occupied cell. Its single-scan sets
      are smaller than the prior, but not by the 10 % area measure: one scan cannot make a set
      narrower than its beam bound (about 5–6 in here) across each wall. In tracking mode a set
      the scans stop cutting is searched again as cells of 4 in × 2° (relocalization), and a
      global start holds every cell of the map until the scans leave one place
      (`setfusion.estimator.cells`; `docs/real_data.md`, "The global start: a set of cells").
      `docs/real_data.md` keeps the figures of the full replays and the commands that give them.
    """),
    code("""
    print(replay_markdown(data)[:1500])
    """),
    md("""
    ## The targets, judged on the shipped replays

    The replays above use every fourth odd scan, so that this notebook runs in a minute. The
    real-data targets are judged on the full replays that the toolkit ships in
    `docs/results/real` (`python -m experiments results` makes them, with the commands of
    `docs/real_data.md`). `experiments.real_targets` reads each target's figure from their
    `replay.json` and compares it with its threshold; this is the table of `docs/real_data.md`,
    "The targets, judged".
    """),
    code("""
    from experiments.real_targets import target_block

    display(Markdown(target_block(ROOT / "docs" / "results")))
    """),
    md("""
    ## A global start, start by start

    In `global` mode each of 10 starts begins with no prior but the free space. The beam set
    then holds every cell of the map (4 in × 2°, `setfusion.estimator.cells`) until the scans
    leave one place; MCL spreads 500 particles over the free space. Below, per start of the
    shipped Intel replay: the first scan (counted from the start) whose set is informative, and
    whether that set holds the reference pose.
    """),
    code("""
    from collections import defaultdict

    rows = [json.loads(line) for line in
            (ROOT / "docs/results/real/intel-global/scans.jsonl").read_text().splitlines()]
    by_start = defaultdict(list)
    for r in rows:
        by_start[r["start"]].append(r)
    lines = ["| start | scans | beam set: first informative (holds the reference) "
             "| MCL: first informative (holds the reference) |", "|---|---|---|---|"]
    for start, stretch in sorted(by_start.items()):
        cells = []
        for name in ("beam_set", "mcl"):
            first = next((r for r in stretch if r["estimators"][name]["informative"]), None)
            cells.append("never" if first is None else
                         f"{first['since_start']} ({'yes' if first['estimators'][name]['contains'] else 'no'})")
        lines.append(f"| {start} | {len(stretch)} | {cells[0]} | {cells[1]} |")
    display(Markdown("\\n".join(lines)))
    """),
]


NOTEBOOKS = {
    "01_fusion_geometry.ipynb": NB01,
    "02_c_estimator_cycle.ipynb": NB02,
    "03_sensory_uncertainty_field.ipynb": NB03,
    "04_paper_experiments.ipynb": NB04,
    "05_certified_motion.ipynb": NB05,
    "06_your_own_lab.ipynb": NB06,
    "07_set_membership_vs_ekf.ipynb": NB07,
    "08_real_data.ipynb": NB08,
}


def build(name: str, cells: list) -> nbformat.NotebookNode:
    """The notebook object of ``cells`` (no outputs)."""
    nb = new_notebook(cells=cells)
    nb.metadata["kernelspec"] = {"name": "python3", "display_name": "Python 3",
                                 "language": "python"}
    nb.metadata["language_info"] = {"name": "python"}
    return nb


WIDGET_VIEW = "application/vnd.jupyter.widget-view+json"
"""The MIME type of a displayed ipywidget (a slider, a progress bar)."""


def drop_widget_state(nb: nbformat.NotebookNode) -> int:
    """Remove the widgets' outputs and saved state from an executed notebook; how many.

    A widget needs a live kernel: stored, it is a placeholder (``interactive(children=...``)
    or a frozen progress bar ("0% 0/14808"). Each interactive figure is also drawn once by a
    plain call with the controls' defaults, which is the output kept.
    """
    dropped = 0
    for cell in nb.cells:
        if cell.cell_type != "code":
            continue
        keep = [o for o in cell.outputs if WIDGET_VIEW not in o.get("data", {})]
        dropped += len(cell.outputs) - len(keep)
        cell.outputs = keep
    nb.metadata.pop("widgets", None)
    return dropped


def execute(nb: nbformat.NotebookNode, timeout: int = 600) -> float:
    """Execute ``nb`` in place with nbclient (cwd: notebooks/); returns the wall time (s)."""
    from nbclient import NotebookClient

    t0 = time.perf_counter()
    NotebookClient(nb, timeout=timeout, kernel_name="python3",
                   resources={"metadata": {"path": str(HERE)}}).execute()
    return time.perf_counter() - t0


def main(argv: list[str] | None = None) -> int:
    """Write (and with ``--execute``, execute) the notebooks."""
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--execute", action="store_true",
                   help="execute each notebook in place and store its outputs")
    p.add_argument("--only", nargs="+", default=None, metavar="PREFIX",
                   help="only the notebooks whose file name starts with one of these")
    args = p.parse_args(argv)
    os.environ.setdefault("MPLBACKEND", "module://matplotlib_inline.backend_inline")
    # kernels import the toolkit from this checkout, not an installed copy
    os.environ["PYTHONPATH"] = os.pathsep.join(
        [str(ROOT)] + [q for q in os.environ.get("PYTHONPATH", "").split(os.pathsep) if q])
    for name, cells in NOTEBOOKS.items():
        if args.only and not any(name.startswith(x) for x in args.only):
            continue
        nb = build(name, cells)
        if args.execute:
            print(f"executing {name} ...", flush=True)
            print(f"  {execute(nb):.1f} s", flush=True)
            print(f"  {drop_widget_state(nb)} widget output(s) dropped", flush=True)
        path = HERE / name
        nbformat.write(nb, path)
        print(path)
    return 0


if __name__ == "__main__":
    sys.exit(main())
