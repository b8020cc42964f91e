"""Write the three notebooks of notebooks/ with nbformat (no outputs are stored).

Run ``python notebooks/build_notebooks.py`` after changing a cell below; the test suite
executes the notebooks with nbmake (``pytest --nbmake notebooks/``).
"""

from __future__ import annotations

from pathlib import Path

import nbformat
from nbformat.v4 import new_code_cell, new_markdown_cell, new_notebook

HERE = Path(__file__).resolve().parent

NB1 = [
    new_markdown_cell(
        "# Fusion geometry: exact vs closed form\n\n"
        "The toolkit's fusion methods on its reference problems "
        "(`setfusion.fusion.reference`): each problem is a prior ellipse and strips whose "
        "minimum-area bounding ellipse is known in closed form (a published value or a hand "
        "derivation, see each problem's `source`). The closed form (a parallel cut per strip, "
        "sequentially) is exact for one strip; with several strips only the joint methods "
        "(`sdp`, `exact`) find the minimum-area ellipse of the whole intersection. Paper: "
        "section 4.2, relation (6), and the Appendix."
    ),
    new_code_cell(
        "import math\n"
        "import matplotlib.pyplot as plt\n"
        "from setfusion.fusion.api import fuse\n"
        "from setfusion.fusion.reference import reference_problems\n"
        "from setfusion.plotting import plot_case_geometry\n\n"
        "METHODS = ('closed_form', 'sdp', 'exact')\n"
        "problems = reference_problems()\n"
        "results = {p.name: {m: fuse(p.ellipsoid, list(p.strips), method=m) for m in METHODS}\n"
        "           for p in problems}"
    ),
    new_code_cell(
        "def cell(area, status, width):\n"
        "    return f'{area:{width}.6f}' if area is not None else f'{status.value:>{width}s}'\n\n"
        "print(f\"{'problem':34s} {'expected':>10s} \" + ' '.join(f'{m:>12s}' for m in METHODS))\n"
        "for p in problems:\n"
        "    row = [cell(results[p.name][m].volume, results[p.name][m].status, 12)\n"
        "           for m in METHODS]\n"
        "    exp = cell(p.expected_area, p.expected_status, 10)\n"
        "    print(f'{p.name:34s} {exp} ' + ' '.join(row))"
    ),
    new_markdown_cell(
        "Every method meets the reference where it must: one strip (all three agree with the "
        "closed form, which is the exact minimum-volume ellipse). The rectangle problems show "
        "the cost of sequential cuts: the true answer is the Löwner–John ellipse of the "
        "rectangle (area 2πw₁w₂); the sequential closed form is larger."
    ),
    new_code_cell(
        "for p in problems:\n"
        "    exp = p.expected_area\n"
        "    for m in ('sdp', 'exact'):\n"
        "        r = results[p.name][m]\n"
        "        if exp is not None and r.volume is not None:\n"
        "            assert abs(r.volume - exp) <= 1e-3 * exp, (p.name, m, r.volume, exp)\n"
        "        if exp is None:\n"
        "            assert r.status == p.expected_status, (p.name, m, r.status)\n"
        "rect = results['rectangle_in_disk_0.6x0.3']\n"
        "print('sequential / exact area ratio on the rectangle:',\n"
        "      round(rect['closed_form'].volume / rect['exact'].volume, 4))"
    ),
    new_code_cell(
        "fig, axes = plt.subplots(1, 3, figsize=(15, 5))\n"
        "for ax, name in zip(axes, ['disk_halfplane_y<=0.25', 'rectangle_in_disk_0.6x0.3',\n"
        "                           'affine_rectangle']):\n"
        "    case = next(p for p in problems if p.name == name)\n"
        "    plot_case_geometry(case, results[name], ax=ax, n_samples=4000)\n"
        "    ax.set_title(name)\n"
        "plt.tight_layout()"
    ),
]

NB2 = [
    new_markdown_cell(
        "# One C-estimator cycle on one scan\n\n"
        "Paper, sections 3 and 4: from the maintained consensus X̃ and one laser scan, the "
        "C-estimator (1) spreads N configurations over X̃, predicts their scans and keeps the "
        "closest, (2) assigns the scan points to map segments, fits a line per segment with "
        "guaranteed error bounds, and (3) fuses the strips and orientation intervals into the "
        "new consensus X̂. Here on the paper map, once in area B (differently oriented edges) "
        "and once in area A (only edges parallel to x)."
    ),
    new_code_cell(
        "import numpy as np\n"
        "import matplotlib.pyplot as plt\n"
        "from setfusion.estimator import CEstimator, Consensus\n"
        "from setfusion.estimator.plotting import plot_estimation\n"
        "from setfusion.world import load_paper_map, paper_sensor\n\n"
        "world, sensor = load_paper_map(), paper_sensor()\n"
        "estimator = CEstimator(world, sensor)\n"
        "rng = np.random.default_rng(7)"
    ),
    new_code_cell(
        "def cycle(true_pose, offset, radius=3.0, halfwidth=0.03):\n"
        "    true_pose = np.asarray(true_pose, float)\n"
        "    prior = Consensus.around(true_pose + np.asarray(offset), radius, halfwidth)\n"
        "    assert prior.contains(true_pose)\n"
        "    scan = sensor.measure(world, true_pose, rng)\n"
        "    return prior, scan, estimator.estimate(prior, scan)\n\n"
        "cases = {'area B': (np.array([90.0, 70.0, 0.2]), (1.2, -0.8, 0.01)),\n"
        "         'area A': (np.array([90.0, 23.0, 0.0]), (1.2, -0.8, 0.01))}\n"
        "out = {k: cycle(*v) for k, v in cases.items()}\n"
        "for name, (prior, scan, res) in out.items():\n"
        "    true_pose = cases[name][0]\n"
        "    axes, _ = res.consensus.location.semi_axes()\n"
        "    print(f'{name}: {res.status.value}, {len(res.constraints)} constraints, '\n"
        "          f'{len(res.rejected)} segments rejected; area {prior.area:.1f} -> '\n"
        "          f'{res.consensus.area:.2f} in^2; semi-axes {np.round(axes, 2)}; '\n"
        "          f'true pose inside: {res.consensus.contains(true_pose)}; '\n"
        "          f'{res.timings.total * 1e3:.1f} ms')"
    ),
    new_code_cell(
        "# the guarantee, and area A's missing x constraint (section 5, test 3)\n"
        "for name, (prior, scan, res) in out.items():\n"
        "    assert res.consensus.contains(cases[name][0])\n"
        "loc_a = out['area A'][2].consensus.location\n"
        "loc_b = out['area B'][2].consensus.location\n"
        "for name, loc in (('A', loc_a), ('B', loc_b)):\n"
        "    print(f'half-widths along x, y in area {name}:', loc.halfwidth([1, 0]),\n"
        "          loc.halfwidth([0, 1]))\n"
        "assert loc_a.halfwidth([1, 0]) > 3 * loc_a.halfwidth([0, 1])"
    ),
    new_markdown_cell(
        "In area A the fused set is thin in y but long in x, longer even than the prior's "
        "radius: the minimum-area ellipse containing a thin horizontal slice of a disk is "
        "√2 times the slice's half-length along x (the two bars' strips are parallel: they "
        "are intersected first and cut the set once). No scan along path a constrains x, so "
        "waypoint after waypoint the x extent of the consensus follows the odometry errors "
        "and grows (test 3)."
    ),
    new_code_cell(
        "fig, axes = plt.subplots(1, 2, figsize=(14, 5))\n"
        "for ax, (name, (prior, scan, res)) in zip(axes, out.items()):\n"
        "    plot_estimation(world, res, scan, ax, true_pose=cases[name][0], window=45.0)\n"
        "    ax.set_title(f'{name}: {res.status.value}')\n"
        "plt.tight_layout()"
    ),
]

NB3 = [
    new_markdown_cell(
        "# The paper's experiments (section 5, Table 1), short legs\n\n"
        "The four tests: path b (the SUF planner's, through area B) or path a (the shortest, "
        "through area A), with the C-estimator or with dead reckoning only. The robot goes "
        "back and forth between s and g; Table 1 records the drift at every waypoint. "
        "`python -m experiments paper` runs the same with 8 legs; "
        "`python -m experiments sweep paper --seeds 50` runs many seeds."
    ),
    new_code_cell(
        "import tempfile\n"
        "from pathlib import Path\n"
        "import matplotlib.pyplot as plt\n"
        "from IPython.display import Markdown, display\n"
        "from experiments.paper import run_paper\n"
        "from experiments.plotting import plot_run_map, plot_drift_components\n\n"
        "out = Path(tempfile.mkdtemp(prefix='paper-'))\n"
        "run = run_paper(out, legs=6, figures=False)\n"
        "display(Markdown(run.report.read_text()))"
    ),
    new_code_cell(
        "for claim, ok in run.character.checks.items():\n"
        "    print(('holds   ' if ok else 'fails   ') + claim)\n"
        "assert run.character.checks['test1 never collides']\n"
        "assert run.character.checks['test3 drift mostly along x']"
    ),
    new_code_cell(
        "fig, axes = plt.subplots(2, 2, figsize=(14, 10))\n"
        "for ax, (name, o) in zip(axes.ravel(), run.outcomes.items()):\n"
        "    plot_run_map(o.setup.world, o.result, ax=ax, title=f'{name}: {o.result.status}')\n"
        "plt.tight_layout()"
    ),
    new_code_cell(
        "fig, axes = plt.subplots(1, 2, figsize=(14, 3.5))\n"
        "for ax, name in zip(axes, ('test3', 'test4')):\n"
        "    plot_drift_components(run.outcomes[name].result, ax=ax, title=name)\n"
        "plt.tight_layout()"
    ),
]


def _write(name: str, cells: list) -> Path:
    nb = new_notebook(cells=cells)
    nb.metadata["kernelspec"] = {"name": "python3", "display_name": "Python 3",
                                 "language": "python"}
    nb.metadata["language_info"] = {"name": "python"}
    path = HERE / name
    nbformat.write(nb, path)
    return path


def main() -> None:
    """Write the notebooks."""
    for name, cells in (("01_fusion_geometry.ipynb", NB1), ("02_c_estimator_cycle.ipynb", NB2),
                        ("03_paper_experiments.ipynb", NB3)):
        print(_write(name, cells))


if __name__ == "__main__":
    main()
