"""Accuracy comparison of the fusion methods: area, ratio to the exact ellipse, time, status.

:func:`compare_methods` runs every method on every case and returns a
:class:`ComparisonTable` (rows, per-method summary, CSV and Markdown views). The command
``python -m experiments fusion-compare`` (:mod:`experiments.fusion_compare`) writes it with
its figures.
"""

from __future__ import annotations

import csv
import io
import math
import statistics
import time
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass, field

from .errors import ValidationError
from .fusion.api import METHODS, fuse
from .fusion.reference import ReferenceProblem, random_cases
from .fusion.result import FusionResult

__all__ = [
    "ComparisonRow",
    "ComparisonTable",
    "SummaryRow",
    "compare_methods",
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
        The problems (e.g. :func:`random_cases` and
        :func:`~setfusion.fusion.reference.reference_problems`).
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
