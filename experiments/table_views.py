"""Views of the Table-1-style drift tables: a run's table beside the paper's.

:func:`side_by_side_markdown` puts both in one Markdown grid (every cell "this run / paper",
readable on any viewer); :func:`side_by_side_html` draws the two tables next to each other
(for viewers that keep inline styles). The separate Markdown and CSV forms are in
:mod:`experiments.report`. Takes results as input and computes nothing a run needs.

Notes
-----
Paper, section 5, Table 1 (drift in inches at every waypoint and leg; † a collision).
"""

from __future__ import annotations

import html
from collections.abc import Mapping

from .records import TrackerResult
from .report import COLLISION_MARK, NOT_REACHED_MARK, PaperTable, drift_table

__all__ = ["drift_grid_html", "side_by_side_html", "side_by_side_markdown"]

_CELL_STYLE = {
    COLLISION_MARK: "background:#f4b6b6;font-weight:bold",
    NOT_REACHED_MARK: "color:#999",
}


def drift_grid_html(cells: list[list[str]], n_legs: int, caption: str) -> str:
    """One drift grid as an HTML table (``C`` cells shaded, ``x`` cells grey)."""
    head = "".join(f"<th>leg {i + 1}</th>" for i in range(n_legs))
    rows = []
    for w, row in enumerate(cells):
        padded = list(row) + [""] * (n_legs - len(row))
        tds = "".join(
            f'<td style="text-align:right;{_CELL_STYLE.get(c, "")}">{html.escape(c)}</td>'
            for c in padded)
        rows.append(f"<tr><th>{w + 1}</th>{tds}</tr>")
    return (f'<table style="margin:0 1.5em 1em 0;font-size:90%">'
            f"<caption style=\"caption-side:top;text-align:left\">{html.escape(caption)}"
            f"</caption><tr><th>waypoint</th>{head}</tr>{''.join(rows)}</table>")


def side_by_side_html(
    results: Mapping[str, TrackerResult], paper: Mapping[int, PaperTable],
    tests: Mapping[str, int],
) -> str:
    """Each run's drift table (left) beside the paper's Table 1 for the same test (right).

    Parameters
    ----------
    results : mapping of str to TrackerResult
        Runs by name (e.g. ``"test1"``).
    paper : mapping of int to PaperTable
        :func:`experiments.report.paper_table1`.
    tests : mapping of str to int
        The paper's test number of each run name (runs without one are shown alone).
    """
    blocks = []
    for name, result in results.items():
        ours = drift_table(result)
        ref = paper.get(tests.get(name, -1))
        n_legs = max(result.legs, len(ref.cells[0]) if ref is not None else 0)
        parts = [drift_grid_html(ours, n_legs, f"{name}, this run "
                                                f"({result.waypoints.shape[0]} waypoints)")]
        if ref is not None:
            parts.append(drift_grid_html(ref.cells, n_legs, f"the paper's test {ref.test} "
                                                            f"(path {ref.path}, "
                                                            f"{len(ref.cells)} waypoints)"))
        blocks.append('<div style="display:flex;flex-wrap:wrap;align-items:flex-start">'
                      + "".join(parts) + "</div>")
    return "\n".join(blocks)


def side_by_side_markdown(result: TrackerResult, paper: PaperTable | None, *,
                          title: str = "") -> str:
    """One Markdown grid: each cell is ``this run / paper`` (waypoint rows, leg columns).

    Rows run to the longer of the two tables (the planners' waypoint counts differ); a
    missing entry is shown as ``·``.
    """
    ours = drift_table(result)
    ref = paper.cells if paper is not None else []
    n_legs = max(result.legs, len(ref[0]) if ref else 0)
    n_rows = max(len(ours), len(ref))

    def cell(table: list[list[str]], w: int, leg: int) -> str:
        if w >= len(table) or leg >= len(table[w]):
            return "·"
        return table[w][leg] or "·"

    lines = [f"**{title}**", ""] if title else []
    lines.append("| waypoint | " + " | ".join(f"leg {i + 1}" for i in range(n_legs)) + " |")
    lines.append("|---:|" + "---:|" * n_legs)
    for w in range(n_rows):
        cells = [f"{cell(ours, w, k)} / {cell(ref, w, k)}" if paper is not None
                 else cell(ours, w, k) for k in range(n_legs)]
        lines.append(f"| {w + 1} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"
