"""The real-data targets, each judged from the replays' own summaries.

The targets are those of ``docs/real_data.md`` ("The targets, judged"): replays of the shared
logs' odd scans on maps built from their even scans, with the default config. Each target reads
one number from a replay's ``replay.json`` (the summary ``S`` of :mod:`experiments.replay`), or,
against MCL, two numbers of the same replay, and compares it with its threshold. Nothing here is
measured anew: a target whose replay is absent is *not run*, never met.

The estimator judged is the toolkit's set-membership estimator for an occupancy grid,
``beam_set`` (:mod:`setfusion.estimator.beams`); the C-estimator's figures are in the replays'
table beside it.

Notes
-----
``docs/real_data.md``, "What the replays measure today" (the table of every estimator) and
"The targets, judged" (the block this module writes).
"""

from __future__ import annotations

import json
import operator
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

__all__ = ["JUDGED", "LOGS", "TARGETS", "TARGET_BLOCK", "Target", "TargetResult", "judge",
           "judge_all", "load_summaries", "target_block"]

JUDGED = "beam_set"
"""The estimator whose figures the targets judge."""

LOGS: tuple[str, ...] = ("intel", "aces")
"""The shared logs whose replays are judged (``docs/results/real/<log>-<mode>``)."""

TARGET_BLOCK = ("<!-- real-targets:start -->", "<!-- real-targets:end -->")
"""The markers of the block of ``docs/real_data.md`` that :func:`target_block` fills."""

Summaries = Mapping[str, Mapping[str, Any]]  # mode -> estimator -> summary S


@dataclass(frozen=True)
class Target:
    """One target: a replay mode, the figure it reads, and the comparison that meets it.

    Attributes
    ----------
    mode : str
        ``single``, ``track`` or ``global``.
    label : str
        What the target says, as ``docs/real_data.md`` shows it.
    value : callable
        ``value(summaries) -> float or None``: the figure, from the replay summaries of one log
        (``None``: the replay or the figure is absent).
    meets : callable
        ``meets(value, summaries) -> bool``: whether the figure meets the target.
    unit : str
        ``"pct"`` (a fraction shown in per cent), ``"in"``, ``"deg"``, ``"ms"``, ``"x"``
        (a ratio) or ``""`` (a count).
    """

    mode: str
    label: str
    value: Callable[[Summaries], float | None]
    meets: Callable[[float, Summaries], bool]
    unit: str


@dataclass(frozen=True)
class TargetResult:
    """A target judged on one log: its figure and whether it is met (``None``: not run)."""

    target: Target
    log: str
    value: float | None
    met: bool | None


def _figure(mode: str, key: str, estimator: str = JUDGED) -> Callable[[Summaries], float | None]:
    def value(s: Summaries) -> float | None:
        v = s.get(mode, {}).get(estimator, {}).get(key)
        return None if v is None else float(v)
    return value


def _threshold(op: Callable[[float, float], bool], bound: float
               ) -> Callable[[float, Summaries], bool]:
    return lambda v, _s: bool(op(v, bound))


def _ratio(mode: str, key: str) -> Callable[[Summaries], float | None]:
    """The judged estimator's figure over MCL's (``None`` when either is absent or MCL's is 0)."""
    ours, theirs = _figure(mode, key), _figure(mode, key, "mcl")

    def value(s: Summaries) -> float | None:
        a, b = ours(s), theirs(s)
        return None if a is None or b is None or b == 0.0 else a / b
    return value


def _containment_where_mcl_lower(mode: str) -> Target:
    """Containment ≥ 99 % wherever MCL's hull holds less (met trivially where MCL's is higher)."""
    ours, theirs = _figure(mode, "containment"), _figure(mode, "containment", "mcl")

    def meets(v: float, s: Summaries) -> bool:
        m = theirs(s)
        return v >= 0.99 or (m is not None and m >= v)
    return Target(mode, f"`{mode}`: containment ≥ 99 % where MCL's is lower", ours, meets, "pct")


def _global(key: str) -> Callable[[Summaries], float | None]:
    def value(s: Summaries) -> float | None:
        g = s.get("global", {}).get(JUDGED, {}).get("global")
        if not g or not g.get("starts") or g.get(key) is None:
            return None
        return float(g[key]) / float(g["starts"]) if key == "converged" else float(g[key])
    return value


ge, le = operator.ge, operator.le
TARGETS: tuple[Target, ...] = (
    Target("single", "`single`: containment ≥ 99 %", _figure("single", "containment"),
           _threshold(ge, 0.99), "pct"),
    Target("single", "`single`: informative ≥ 90 %", _figure("single", "informative"),
           _threshold(ge, 0.90), "pct"),
    Target("single", "`single`: median largest semi-axis ≤ 4 in",
           _figure("single", "median_max_semi_axis_in"), _threshold(le, 4.0), "in"),
    Target("single", "`single`: median heading half-width ≤ 1.5°",
           _figure("single", "median_heading_halfwidth_deg"), _threshold(le, 1.5), "deg"),
    Target("track", "`track`: containment ≥ 99 %", _figure("track", "containment"),
           _threshold(ge, 0.99), "pct"),
    Target("track", "`track`: informative ≥ 95 %", _figure("track", "informative"),
           _threshold(ge, 0.95), "pct"),
    Target("track", "`track`: median largest semi-axis ≤ 8 in",
           _figure("track", "median_max_semi_axis_in"), _threshold(le, 8.0), "in"),
    Target("track", "`track`: p95 largest semi-axis ≤ 24 in",
           _figure("track", "p95_max_semi_axis_in"), _threshold(le, 24.0), "in"),
    Target("track", "`track`: longest uninformative run ≤ 20 scans",
           _figure("track", "longest_uninformative_run"), _threshold(le, 20.0), ""),
    Target("global", "`global`: ≥ 80 % of the starts informative with the reference in 20 scans",
           _global("converged"), _threshold(ge, 0.80), "pct"),
    Target("global", "`global`: no informative set without the reference",
           _global("informative_without_reference"), _threshold(le, 0.0), ""),
    _containment_where_mcl_lower("single"),
    _containment_where_mcl_lower("track"),
    Target("single", "`single`: median centre error ≤ 2× MCL's",
           _ratio("single", "median_error_in"), _threshold(le, 2.0), "x"),
    Target("track", "`track`: median centre error ≤ 2× MCL's",
           _ratio("track", "median_error_in"), _threshold(le, 2.0), "x"),
    Target("single", "`single`: median cycle ≤ MCL's update", _ratio("single", "cycle_ms_median"),
           _threshold(le, 1.0), "x"),
    Target("track", "`track`: median cycle ≤ MCL's update", _ratio("track", "cycle_ms_median"),
           _threshold(le, 1.0), "x"),
)
"""The targets of ``docs/real_data.md``, in its order."""


def load_summaries(root: str | Path, log: str) -> dict[str, dict[str, Any]]:
    """The estimators' summaries of ``root/real/<log>-<mode>/replay.json``, by mode (those present).

    A file that is not a replay's JSON object with an ``estimators`` object is absent, like a
    missing one: a target it would judge is then *not run*.
    """
    out: dict[str, dict[str, Any]] = {}
    for mode in ("single", "track", "global"):
        path = Path(root) / "real" / f"{log}-{mode}" / "replay.json"
        try:
            data = json.loads(path.read_text(encoding="utf-8"))
        except (OSError, ValueError):
            continue
        if isinstance(data, dict) and isinstance(data.get("estimators"), dict):
            out[mode] = data["estimators"]
    return out


def judge(target: Target, log: str, summaries: Summaries) -> TargetResult:
    """``target`` on one log's summaries: its figure and whether it is met (``None``: not run)."""
    v = target.value(summaries)
    return TargetResult(target, log, v, None if v is None else target.meets(v, summaries))


def judge_all(root: str | Path, logs: Sequence[str] = LOGS) -> list[TargetResult]:
    """Every target on every log of ``root/real``, target by target."""
    summ = {log: load_summaries(root, log) for log in logs}
    return [judge(t, log, summ[log]) for t in TARGETS for log in logs]


def _shown(r: TargetResult) -> str:
    if r.value is None or r.met is None:
        return "not run"
    u = r.target.unit
    v = (f"{100.0 * r.value:.1f} %" if u == "pct" else f"{r.value:.3g} in" if u == "in"
         else f"{r.value:.3g}°" if u == "deg" else f"{r.value:.3g}×" if u == "x"
         else f"{r.value:.0f}")
    return f"{v} {'met' if r.met else '**not met**'}"


def target_block(root: str | Path, logs: Sequence[str] = LOGS) -> str:
    """The Markdown table of :func:`judge_all`, between :data:`TARGET_BLOCK`."""
    results = judge_all(root, logs)
    head = "| target | " + " | ".join(f"`{log}`" for log in logs) + " |"
    lines = [TARGET_BLOCK[0],
             f"Generated by `python -m experiments results` from the same `replay.json` files "
             f"(do not edit by hand), for `{JUDGED}`; `not run`: no such replay is shipped.", "",
             head, "|---|" + "---|" * len(logs)]
    for i in range(0, len(results), len(logs)):
        row = results[i:i + len(logs)]
        lines.append(f"| {row[0].target.label} | " + " | ".join(_shown(r) for r in row) + " |")
    met = sum(bool(r.met) for r in results)
    run = sum(r.met is not None for r in results)
    lines += ["", f"Met: {met} of the {run} judged ({len(results) - run} not run).",
              TARGET_BLOCK[1]]
    return "\n".join(lines)
