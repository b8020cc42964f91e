"""Views of the Table-1-style drift tables: a run's table beside the paper's.

:func:`side_by_side_markdown` puts both in one Markdown grid (every cell "this run / paper",
readable on any viewer). The separate Markdown and CSV forms are in
:mod:`experiments.report`. Takes results as input and computes nothing a run needs.

Notes
-----
Paper, section 5, Table 1 (drift in inches at every waypoint and leg; † a collision).
"""

from __future__ import annotations

from .records import TrackerResult
from .report import PaperTable, drift_table

__all__ = ["side_by_side_markdown"]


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
