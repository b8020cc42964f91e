"""The layout helpers and plotting modules the tutorial notebooks use."""

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import pytest  # noqa: E402

from experiments.fusion_plots import plot_solve_times, worst_row  # noqa: E402
from setfusion.comparison import compare_methods  # noqa: E402
from setfusion.errors import ValidationError  # noqa: E402
from setfusion.fusion.reference import random_cases  # noqa: E402
from setfusion.plot_layout import outside_legend  # noqa: E402


@pytest.mark.parametrize("loc", ["right", "below"])
def test_outside_legend_does_not_overlap_the_axes(loc):
    fig, ax = plt.subplots(figsize=(4, 3))
    ax.plot([0, 1], [0, 1], label="a line")
    ax.legend(loc="upper right")  # inside, as another plotting function might draw it
    outside_legend(ax, loc=loc)
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    leg = ax.get_legend().get_window_extent(renderer)
    box = ax.get_window_extent(renderer)
    assert not leg.overlaps(box)
    plt.close(fig)


def test_outside_legend_rejects_an_unknown_place():
    fig, ax = plt.subplots()
    ax.plot([0, 1], [0, 1], label="a line")
    with pytest.raises(ValidationError, match="loc: expected 'right' or 'below', found 'left'"):
        outside_legend(ax, loc="left")
    plt.close(fig)


def test_worst_row_and_solve_times_on_a_small_comparison():
    cases = random_cases(3, 2, [1, 2])
    table = compare_methods(cases, ("closed_form", "exact"))
    row = worst_row(table, "closed_form")
    ratios = [r.ratio for r in table.rows if r.method == "closed_form"]
    assert row.ratio == max(ratios) and row.ratio >= 1.0 - 1e-9  # exact is the minimum
    with pytest.raises(ValidationError, match="'sdp'"):
        worst_row(table, "sdp")
    ax = plot_solve_times(table)
    assert len(ax.get_lines()) == 4  # one median marker per (method, M)
    plt.close(ax.figure)


def test_side_by_side_markdown_pairs_each_cell_with_the_papers():
    import numpy as np

    from experiments.report import PaperTable, drift_table
    from experiments.table_views import side_by_side_markdown

    class FakeResult:  # the fields drift_table reads, for a completed two-leg run
        legs = 2
        status = "completed"
        collision = None
        where: dict = {}
        waypoints = np.zeros((2, 2))
        records = [type("R", (), {"leg": 1, "waypoint": 1, "drift": 0.2})(),
                   type("R", (), {"leg": 1, "waypoint": 2, "drift": 1.6})(),
                   type("R", (), {"leg": 2, "waypoint": 1, "drift": 2.4})()]

    ours = drift_table(FakeResult())
    assert ours == [["0", "2"], ["2", ""]]
    paper = PaperTable(1, "b", [["0", "4"], ["2", "3"], ["1", ""]])
    md = side_by_side_markdown(FakeResult(), paper, title="t")
    rows = [ln for ln in md.splitlines() if ln.startswith("| ") and ln[2].isdigit()]
    assert rows == ["| 1 | 0 / 0 | 2 / 4 |", "| 2 | 2 / 2 | · / 3 |", "| 3 | · / 1 | · / · |"]


def test_stored_notebooks_are_the_builders_cells():
    """notebooks/build_notebooks.py is the single source of the cells of the stored notebooks."""
    import importlib.util
    from pathlib import Path

    import nbformat

    here = Path(__file__).resolve().parents[1] / "notebooks"
    spec = importlib.util.spec_from_file_location("build_notebooks", here / "build_notebooks.py")
    builder = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(builder)
    stored = sorted(p.name for p in here.glob("*.ipynb"))
    assert stored == sorted(builder.NOTEBOOKS)
    for name, cells in builder.NOTEBOOKS.items():
        nb = nbformat.read(here / name, as_version=4)
        assert [(c.cell_type, c.source) for c in nb.cells] == \
            [(c.cell_type, c.source) for c in cells], name
        executed = [c for c in nb.cells if c.cell_type == "code"]
        assert all(c.get("execution_count") for c in executed), f"{name}: outputs not stored"


def _builder():
    import importlib.util
    from pathlib import Path

    here = Path(__file__).resolve().parents[1] / "notebooks"
    spec = importlib.util.spec_from_file_location("build_notebooks", here / "build_notebooks.py")
    builder = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(builder)
    return here, builder


def test_stored_notebooks_hold_figures_not_widget_placeholders():
    """A widget's stored output is a placeholder (or a frozen progress bar): none is stored,
    and each of notebooks 01-03 stores the figure its controls start from."""
    import re

    import nbformat

    here, builder = _builder()
    for path in sorted(here.glob("*.ipynb")):
        nb = nbformat.read(path, as_version=4)
        assert "widgets" not in nb.metadata, path.name
        for cell in nb.cells:
            for out in cell.get("outputs", []):
                data = out.get("data", {})
                assert builder.WIDGET_VIEW not in data, path.name
                text = out.get("text", "") + str(data.get("text/plain", ""))
                assert not re.search(r"\d+%\|| 0/\d+|interactive\(children", text), \
                    (path.name, text[:200])
    for prefix in ("01", "02", "03"):
        [path] = here.glob(f"{prefix}_*.ipynb")
        cells = [c for c in nbformat.read(path, as_version=4).cells if c.cell_type == "code"]
        k = next(i for i, c in enumerate(cells) if "interactive_output(" in c.source)
        assert "# the stored figure" in cells[k - 1].source, path.name
        assert any("image/png" in o.get("data", {}) for o in cells[k - 1].outputs), path.name


def test_drop_widget_state_keeps_every_other_output():
    import nbformat
    from nbformat.v4 import new_code_cell, new_notebook, new_output

    _, builder = _builder()
    cell = new_code_cell("display(w); print('x')")
    cell.outputs = [new_output("display_data", data={builder.WIDGET_VIEW: {"model_id": "m"},
                                                     "text/plain": "IntSlider(value=0)"}),
                    new_output("stream", name="stdout", text="x\n"),
                    new_output("display_data", data={"image/png": "iVBOR"})]
    nb = new_notebook(cells=[cell, nbformat.v4.new_markdown_cell("text")])
    nb.metadata["widgets"] = {"state": {}}
    assert builder.drop_widget_state(nb) == 1
    assert [o.output_type for o in nb.cells[0].outputs] == ["stream", "display_data"]
    assert "widgets" not in nb.metadata and builder.drop_widget_state(nb) == 0


def test_ratio_box_medians_are_drawn_in_each_methods_colour():
    from matplotlib.colors import to_rgba

    from experiments.fusion_plots import plot_ratio_distributions
    from setfusion.plotting import METHOD_COLORS

    cases = random_cases(3, 2, [1, 2])
    table = compare_methods(cases, ("closed_form", "deller", "exact"))
    ax = plot_ratio_distributions(table)
    medians = [ln for ln in ax.get_lines() if ln.get_gid() is None
               and len(ln.get_xdata()) == 2 and ln.get_ydata()[0] == ln.get_ydata()[1]
               and ln.get_linewidth() == 1.8]
    colours = {to_rgba(ln.get_color()) for ln in medians}
    assert colours == {to_rgba(METHOD_COLORS[m]) for m in ("closed_form", "deller")}
    plt.close(ax.figure)


def test_hypotheses_panel_title_counts_the_dots_it_draws():
    import re

    import numpy as np

    from setfusion.estimator import CEstimator, Consensus
    from setfusion.estimator.cycle_plots import plot_hypotheses
    from setfusion.world import load_paper_map, paper_sensor

    world, sensor = load_paper_map(), paper_sensor()
    pose = np.array([90.0, 70.0, 0.2])
    res = CEstimator(world, sensor).estimate(Consensus.around(pose + [1.2, -0.8, 0.01], 3.0, 0.03),
                                             sensor.measure(world, pose,
                                                            np.random.default_rng(7)))
    ax = plot_hypotheses(res, true_pose=pose)
    n_dots = len(ax.collections[0].get_offsets())
    m = re.match(r"1\. (\d+) positions × (\d+) headings = (\d+) hypotheses", ax.get_title())
    assert m, ax.get_title()
    assert int(m.group(1)) == n_dots
    assert int(m.group(1)) * int(m.group(2)) == int(m.group(3)) == len(res.match.hypotheses)
    plt.close(ax.figure)


def test_field_colourbar_unit_follows_the_measure():
    from planning.field import measure_unit

    assert measure_unit("area") == "in²"
    assert measure_unit("max_semi_axis") == "in"
    assert measure_unit("equivalent_radius + 2*theta_halfwidth") == "in"
