"""Accuracy comparison of the fusion methods: area, ratio to the exact ellipse, time, status.

Function :func:`compare_methods` and the command ``python -m setfusion.comparison`` (console
script ``setfusion-compare``)::

    python -m setfusion.comparison --seed 0 --cases 20 --strips 1 2 3 4 --out comparison-results

writes ``table.md``, ``table.csv``, ``results.json`` (resolved arguments, seed, package
versions, every row and the summary) and the figures ``ratios.png`` and ``geometry.png`` to
the output directory, and prints the Markdown tables.
"""

from __future__ import annotations

import argparse
import csv
import io
import json
import math
import platform
import statistics
import sys
import time
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass, field
from importlib import metadata
from pathlib import Path

from .errors import ValidationError
from .fusion.api import METHODS, fuse
from .fusion.reference import ReferenceProblem, random_cases, reference_problems
from .fusion.result import FusionResult

__all__ = [
    "ComparisonRow",
    "ComparisonTable",
    "SummaryRow",
    "compare_methods",
    "main",
    "random_cases",
]


@dataclass(frozen=True)
class ComparisonRow:
    """One (case, method) outcome.

    Attributes
    ----------
    case : str
        Case name.
    n_strips : int
        M.
    method : str
        Fusion method.
    status : str
        Fusion status value.
    area : float
        Area of the result (nan when empty, 0 when tangent).
    ratio : float
        ``area / area of the baseline`` (nan when either is missing).
    time_ms : float
        Wall time of the ``fuse`` call, milliseconds.
    expected_area : float
        The case's known area (nan when unknown).
    cert_gap : float
        Relative gap ``(upper − lower)/upper`` of the result's certificate (nan if none).
    max_violation : float
        The certificate's ``max_violation`` (nan if none).
    """

    case: str
    n_strips: int
    method: str
    status: str
    area: float
    ratio: float
    time_ms: float
    expected_area: float = math.nan
    cert_gap: float = math.nan
    max_violation: float = math.nan


@dataclass(frozen=True)
class SummaryRow:
    """Statistics of one method over the cases with a given M."""

    method: str
    n_strips: int
    count: int
    mean_ratio: float
    median_ratio: float
    max_ratio: float
    mean_time_ms: float
    median_time_ms: float
    max_cert_gap: float


@dataclass(frozen=True)
class ComparisonTable:
    """Rows, summary and the raw results of :func:`compare_methods`.

    Attributes
    ----------
    rows : tuple of ComparisonRow
        One per case and method, in case order.
    summary : tuple of SummaryRow
        Per method and M, over the cases whose ratio is defined.
    methods : tuple of str
        The methods compared.
    baseline : str
        The method the ratios are taken against.
    results : mapping
        ``(case name, method) -> FusionResult`` (for plots).
    """

    rows: tuple[ComparisonRow, ...]
    summary: tuple[SummaryRow, ...]
    methods: tuple[str, ...]
    baseline: str
    results: Mapping[tuple[str, str], FusionResult] = field(default_factory=dict)

    def rows_for(self, method: str) -> tuple[ComparisonRow, ...]:
        """Rows of one method."""
        return tuple(r for r in self.rows if r.method == method)

    def to_csv(self) -> str:
        """All rows as CSV text."""
        buf = io.StringIO()
        names = list(ComparisonRow.__dataclass_fields__)
        w = csv.writer(buf, lineterminator="\n")
        w.writerow(names)
        for r in self.rows:
            w.writerow([_fmt(getattr(r, k)) for k in names])
        return buf.getvalue()

    def summary_markdown(self) -> str:
        """Return the summary as a Markdown table."""
        head = ("| method | M | cases | mean ratio | median ratio | max ratio | mean ms | "
                "median ms | max cert gap |")
        lines = [head, "|" + "---|" * 9]
        for s in self.summary:
            lines.append(
                f"| {s.method} | {s.n_strips} | {s.count} | {s.mean_ratio:.4f} | "
                f"{s.median_ratio:.4f} | {s.max_ratio:.4f} | {s.mean_time_ms:.3f} | "
                f"{s.median_time_ms:.3f} | {_fmt_gap(s.max_cert_gap)} |")
        return "\n".join(lines)

    def rows_markdown(self, cases: Sequence[str] | None = None) -> str:
        """Rows (optionally only the given cases) as a Markdown table, one line per case."""
        names = [c for c in dict.fromkeys(r.case for r in self.rows)
                 if cases is None or c in cases]
        cols = ["case", "M", "expected area"] + [f"{m} (status, area, ratio)" for m in self.methods]
        lines = ["| " + " | ".join(cols) + " |", "|" + "---|" * len(cols)]
        by_key = {(r.case, r.method): r for r in self.rows}
        for c in names:
            first = next(r for r in self.rows if r.case == c)
            cells = [c, str(first.n_strips), _fmt_num(first.expected_area)]
            for m in self.methods:
                r = by_key.get((c, m))
                cells.append("" if r is None else
                             f"{r.status}, {_fmt_num(r.area)}, {_fmt_num(r.ratio)}")
            lines.append("| " + " | ".join(cells) + " |")
        return "\n".join(lines)

    def to_records(self) -> dict[str, object]:
        """JSON-ready dict of rows and summary (nan written as null)."""
        return {
            "methods": list(self.methods),
            "baseline": self.baseline,
            "rows": [_json_clean(asdict(r)) for r in self.rows],
            "summary": [_json_clean(asdict(s)) for s in self.summary],
        }


def _fmt(v: object) -> object:
    if isinstance(v, float):
        return "" if math.isnan(v) else repr(v)
    return v


def _fmt_num(v: float) -> str:
    return "—" if v is None or (isinstance(v, float) and math.isnan(v)) else f"{v:.6g}"


def _fmt_gap(v: float) -> str:
    return "—" if math.isnan(v) else f"{v:.1e}"


def _json_clean(d: dict[str, object]) -> dict[str, object]:
    return {k: (None if isinstance(v, float) and not math.isfinite(v) else v) for k, v in d.items()}


def _area(res: FusionResult) -> float:
    v = res.volume
    return math.nan if v is None else float(v)


def compare_methods(
    cases: Sequence[ReferenceProblem],
    methods: Sequence[str] = ("closed_form", "sdp", "exact"),
    *,
    baseline: str = "exact",
    warmup: bool = True,
) -> ComparisonTable:
    """Run every method on every case and compare areas, times and statuses.

    Parameters
    ----------
    cases : sequence of ReferenceProblem
        The problems (e.g. :func:`random_cases` and :func:`reference_problems`).
    methods : sequence of str
        Methods of :func:`~setfusion.fusion.api.fuse`.
    baseline : str
        The method the area ratios are taken against (must be in ``methods``).
    warmup : bool
        Solve the first case of each M once per method before timing, so that the one-time
        compilation of the SDP / MVEE problems is not counted.

    Returns
    -------
    ComparisonTable
        Rows per case and method and summary statistics per method and M.

    Raises
    ------
    ValidationError
        Unknown method or a baseline not among the methods.
    """
    methods = tuple(methods)
    for m in methods:
        if m not in METHODS:
            raise ValidationError(f"methods: expected values in {METHODS}, found {m!r}")
    if baseline not in methods:
        raise ValidationError(f"baseline: expected one of {methods}, found {baseline!r}")
    if warmup:
        seen: set[int] = set()
        for c in cases:
            if c.n_strips in seen:
                continue
            seen.add(c.n_strips)
            for m in methods:
                fuse(c.ellipsoid, c.strips, method=m)
    results: dict[tuple[str, str], FusionResult] = {}
    times: dict[tuple[str, str], float] = {}
    for c in cases:
        for m in methods:
            t0 = time.perf_counter()
            res = fuse(c.ellipsoid, c.strips, method=m)
            times[(c.name, m)] = 1e3 * (time.perf_counter() - t0)
            results[(c.name, m)] = res
    rows = []
    for c in cases:
        base = _area(results[(c.name, baseline)])
        for m in methods:
            res = results[(c.name, m)]
            area = _area(res)
            ratio = area / base if (base > 0 and not math.isnan(area)) else math.nan
            cert = res.certificate
            rows.append(ComparisonRow(
                case=c.name, n_strips=c.n_strips, method=m, status=res.status.value,
                area=area, ratio=ratio, time_ms=times[(c.name, m)],
                expected_area=math.nan if c.expected_area is None else float(c.expected_area),
                cert_gap=math.nan if cert is None else float(cert.relative_gap),
                max_violation=math.nan if cert is None else float(cert.max_violation)))
    summary = []
    for M in sorted({c.n_strips for c in cases}):
        for m in methods:
            sel = [r for r in rows if r.method == m and r.n_strips == M and not math.isnan(r.ratio)]
            if not sel:
                continue
            ratios = [r.ratio for r in sel]
            ts = [r.time_ms for r in sel]
            gaps = [r.cert_gap for r in sel if not math.isnan(r.cert_gap)]
            summary.append(SummaryRow(
                method=m, n_strips=M, count=len(sel), mean_ratio=statistics.fmean(ratios),
                median_ratio=statistics.median(ratios), max_ratio=max(ratios),
                mean_time_ms=statistics.fmean(ts), median_time_ms=statistics.median(ts),
                max_cert_gap=max(gaps) if gaps else math.nan))
    return ComparisonTable(tuple(rows), tuple(summary), methods, baseline, results)


def _versions() -> dict[str, str]:
    out = {"python": platform.python_version()}
    for pkg in ("setfusion-toolkit", "numpy", "scipy", "cvxpy", "clarabel", "matplotlib"):
        try:
            out[pkg] = metadata.version(pkg)
        except metadata.PackageNotFoundError:
            out[pkg] = "not installed"
    return out


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="setfusion-compare",
        description="Compare the fusion methods (area, ratio to the exact ellipse, time) on "
                    "seeded random 2-D cases and the reference problems.")
    p.add_argument("--seed", type=int, default=0, help="seed of the random cases (default 0)")
    p.add_argument("--cases", type=int, default=20,
                   help="random cases per number of strips (default 20)")
    p.add_argument("--strips", type=int, nargs="+", default=[1, 2, 3, 4],
                   help="numbers of strips M (default 1 2 3 4)")
    p.add_argument("--methods", nargs="+", default=["closed_form", "sdp", "exact"],
                   choices=list(METHODS), help="methods (default closed_form sdp exact)")
    p.add_argument("--out", type=Path, default=Path("comparison-results"),
                   help="output directory (default ./comparison-results)")
    p.add_argument("--no-reference", action="store_true",
                   help="do not include the reference problems")
    p.add_argument("--no-plots", action="store_true", help="do not write figures")
    return p


def main(argv: Sequence[str] | None = None) -> int:
    """Command-line entry point (see the module docstring). Returns the exit code."""
    parser = _parser()
    args = parser.parse_args(argv)
    if args.cases < 0:
        parser.error(f"--cases: expected an integer >= 0, found {args.cases}")
    if any(m < 1 for m in args.strips):
        parser.error(f"--strips: expected integers >= 1, found {args.strips}")
    if "exact" not in args.methods:
        parser.error(f"--methods: expected 'exact' among them (the baseline), "
                     f"found {args.methods}")
    t0 = time.perf_counter()
    rand = random_cases(args.seed, args.cases, args.strips)
    table = compare_methods(rand, args.methods)
    refs = reference_problems() if not args.no_reference else ()
    ref_table = compare_methods(refs, args.methods, warmup=False) if refs else None
    out: Path = args.out
    out.mkdir(parents=True, exist_ok=True)
    md = [f"# Fusion accuracy comparison (seed {args.seed}, {args.cases} cases per M)", "",
          "Ratio = area / area of the exact minimum-area ellipse. 'max cert gap' = the widest "
          "relative bracket (upper − lower)/upper of a method's certificate on the optimal "
          "area: for exact, its certified distance to the optimum; for sdp with M = 1 the "
          "closed form is the lower end, for M ≥ 2 only an inscribed disk (uninformative). "
          "Times are wall milliseconds per call (after a warm-up that compiles the conic "
          "problems).", "",
          "## Random cases", "", table.summary_markdown(), ""]
    if ref_table is not None:
        md += ["## Reference problems", "", ref_table.rows_markdown(), ""]
    md_text = "\n".join(md)
    (out / "table.md").write_text(md_text + "\n", encoding="utf-8")
    csv_text = table.to_csv()
    if ref_table is not None:
        csv_text += "".join(ref_table.to_csv().splitlines(keepends=True)[1:])
    (out / "table.csv").write_text(csv_text, encoding="utf-8")
    figures: list[str] = []
    if not args.no_plots:
        from .plotting import save_comparison_figures

        figures = [str(p) for p in save_comparison_figures(table, rand, out)]
    payload = {
        "arguments": {"seed": args.seed, "cases": args.cases, "strips": list(args.strips),
                      "methods": list(args.methods), "out": str(out),
                      "reference": not args.no_reference, "plots": not args.no_plots},
        "seed": args.seed,
        "versions": _versions(),
        "wall_time_s": time.perf_counter() - t0,
        "random": table.to_records(),
        "reference": None if ref_table is None else ref_table.to_records(),
        "figures": figures,
    }
    (out / "results.json").write_text(json.dumps(payload, indent=2), encoding="utf-8")
    print(md_text)
    print(f"\nwrote {out / 'table.md'}, {out / 'table.csv'}, {out / 'results.json'}"
          + (", " + ", ".join(figures) if figures else ""))
    return 0


if __name__ == "__main__":
    sys.exit(main())
