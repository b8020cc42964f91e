"""The fusion-method comparison as a command: seeded random cases and the reference problems.

``python -m experiments fusion-compare --out DIR [--seed N] [--cases N] [--strips M ...]
[--methods ...] [--no-reference] [--no-plots]`` (console script ``setfusion-compare``) runs
:func:`setfusion.comparison.compare_methods` on ``--cases`` seeded random cases per number of
strips M and on the reference problems, and writes to ``DIR``:

* ``table.md`` — the summary per method and M, and the reference problems' rows;
* ``table.csv`` — every row;
* ``results.json`` — the resolved arguments, seed, package versions, provenance, wall time,
  every row and the summary, and the figures' file names (in ``DIR``);
* ``ratios.png`` and ``geometry.png`` (:mod:`experiments.fusion_plots`).

Notes
-----
Paper, section 4.2 (relation (6)) and the Appendix (its M = 1 closed form).
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from setfusion.comparison import compare_methods
from setfusion.errors import ConfigError
from setfusion.fusion.reference import random_cases, reference_problems

from .persist import atomic_write_text
from .provenance import provenance
from .report import package_versions, write_json

__all__ = ["TABLE_NOTE", "run_fusion_compare"]

TABLE_NOTE = (
    "Ratio = area / area of the exact minimum-area ellipse. 'max cert gap' = the widest "
    "relative bracket (upper − lower)/upper of a method's certificate on the optimal area: for "
    "exact, its certified distance to the optimum; for sdp with M = 1 the closed form is the "
    "lower end, for M ≥ 2 only an inscribed disk (uninformative). Times are wall milliseconds "
    "per call (after a warm-up that compiles the conic problems).")
"""How to read the tables of ``table.md``."""


def run_fusion_compare(out: Path, *, seed: int = 0, cases: int = 20,
                       strips: Sequence[int] = (1, 2, 3, 4),
                       methods: Sequence[str] = ("closed_form", "sdp", "exact"),
                       reference: bool = True, plots: bool = True) -> dict[str, Any]:
    """Compare the fusion methods and write the outputs of the module docstring in ``out``.

    Returns
    -------
    dict
        The content of ``results.json``, with ``markdown``: the text of ``table.md``.

    Raises
    ------
    ConfigError
        ``cases`` < 0, an M < 1, or ``exact`` (the baseline of the ratios) not among
        ``methods``; the option is named.
    """
    if cases < 0:
        raise ConfigError(f"--cases: expected an integer >= 0, found {cases}")
    if any(m < 1 for m in strips):
        raise ConfigError(f"--strips: expected integers >= 1, found {list(strips)}")
    if "exact" not in methods:
        raise ConfigError(f"--methods: expected 'exact' among them (the baseline), found "
                          f"{list(methods)}")
    t0 = time.perf_counter()
    rand = random_cases(seed, cases, list(strips))
    table = compare_methods(rand, methods)
    refs = reference_problems() if reference else ()
    ref_table = compare_methods(refs, methods, warmup=False) if refs else None
    md = [f"# Fusion accuracy comparison (seed {seed}, {cases} cases per M)", "", TABLE_NOTE,
          "", "## Random cases", "", table.summary_markdown(), ""]
    if ref_table is not None:
        md += ["## Reference problems", "", ref_table.rows_markdown(), ""]
    markdown = "\n".join(md)
    atomic_write_text(out / "table.md", markdown + "\n")
    csv_text = table.to_csv()
    if ref_table is not None:
        csv_text += "".join(ref_table.to_csv().splitlines(keepends=True)[1:])
    atomic_write_text(out / "table.csv", csv_text)
    figures: list[str] = []
    if plots:
        from .fusion_plots import save_comparison_figures

        figures = [Path(p).name for p in save_comparison_figures(table, rand, out)]
    payload = {
        "arguments": {"seed": seed, "cases": cases, "strips": list(strips),
                      "methods": list(methods), "out": str(out), "reference": reference,
                      "plots": plots},
        "seed": seed,
        "versions": package_versions(),
        "provenance": provenance(),
        "wall_time_s": time.perf_counter() - t0,
        "random": table.to_records(),
        "reference": None if ref_table is None else ref_table.to_records(),
        "figures": figures,
    }
    write_json(out / "results.json", payload)
    return {**payload, "markdown": markdown}
