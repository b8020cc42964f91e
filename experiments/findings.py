"""The prose of README and docs that states shipped results: generated from their files.

Each block of prose that quotes numbers of a shipped result sits in its page between two
HTML comments, ``<!-- NAME:begin -->`` and ``<!-- NAME:end -->``, and is the output of one
function of this module on the shipped files (``docs/results``), so no number in it is typed
by hand. ``python -m experiments results`` rewrites the blocks after regenerating the results
they quote (:func:`fill_blocks`); the tests assert that every block equals the function's
output on the shipped files.

The blocks (:data:`BLOCKS`):

* ``robustness-findings`` (README, "Findings"): the robustness study at Table 1's legs, from
  ``robustness/robustness.json`` and ``robustness/provenance.json``;
* ``table1-differences`` (README, "What Table 1 shows that we do not"): where the four tests
  differ from Table 1 and the knob that moves each difference, from ``robustness.json`` and
  ``robustness/leg_clearance.json``;
* ``robustness-status`` (``docs/robustness.md``, "Status of the shipped results"): the size,
  wall time and seeds of the shipped study;
* ``range-error-test1`` (``docs/robustness.md``): test 1 at the largest range-error bounds,
  and the leg clearances of the planner before and after the margin fix;
* ``baseline-findings`` and ``baseline-details`` (README, "Fair baselines"): the baseline
  comparisons on path b and path a, from ``compare/test1/comparison.json`` and
  ``compare/test3/comparison.json`` and their ``provenance.json``;
* ``baseline-comparison`` (``docs/robustness.md``, "Status of the shipped results"): the same
  comparisons in one paragraph.

A block may quote more than one result (the baseline blocks quote both comparisons): it names
one as its ``result`` and the others in ``also``, and regenerating any of them rewrites it.

Only the numbers (and the words that follow from them, such as "never" or "more often") come
from the files; the explanations around them are the authors'.
"""

from __future__ import annotations

import json
import math
import re
import statistics
import textwrap
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from setfusion.errors import ConfigError

__all__ = ["BLOCKS", "Block", "baseline_comparison", "baseline_details", "baseline_findings",
           "block_text", "fill_blocks", "range_error_test1", "robustness_findings",
           "robustness_status", "shipped_block", "table1_differences"]

WIDTH = 108
"""Column at which a generated block's lines are wrapped (README's and the docs' width)."""


# ----------------------------------------------------------------------------- helpers
def _pct(x: float) -> str:
    return f"{100.0 * x:.0f} %"


def _num(x: float) -> str:
    """A knob value as the docs write it: ``0.011``, ``2.5``, ``4``."""
    return f"{x:g}"


def _of(fraction: float, n: int) -> int:
    return int(round(fraction * n))


def _cells(data: Mapping[str, Any]) -> tuple[dict[str, Any], dict[str, list[dict[str, Any]]]]:
    """The calibrated cell and, per knob, its cells in the order of the knob's values.

    The calibrated cell is also listed under every knob, at the knob's calibrated value.
    """
    calibrated = next(c for c in data["cells"] if c["varied"] is None)
    per: dict[str, list[dict[str, Any]]] = {}
    for knob, spec in data["knobs"].items():
        cells = []
        for value in spec["values"]:
            if value == spec["calibrated"]:
                cells.append(calibrated)
            else:
                cells.append(next(c for c in data["cells"] if c["varied"] == knob
                                  and c["knobs"][knob] == value))
        per[knob] = cells
    return calibrated, per


def _t(cell: Mapping[str, Any], test: str, key: str) -> Any:
    return cell["tests"][test][key]


def _claim(cell: Mapping[str, Any], name: str) -> float:
    return float(cell["claims"][name])


CONCLUSION = "conclusion: only C-estimator on SUF path keeps drift bounded"
"""The combined claim of the robustness study (``experiments.claims``)."""


def _values(knob: Mapping[str, Any]) -> str:
    """``0.25 / 0.5 / 1 / 1.5``."""
    return " / ".join(_num(v) for v in knob["values"])


def _span(fractions: Sequence[float]) -> str:
    """``30–40 %`` (or ``40 %`` when they are all the same)."""
    lo, hi = min(fractions), max(fractions)
    return _pct(lo) if lo == hi else f"{100 * lo:.0f}–{_pct(hi)}"


def _seeds(fraction: float, n: int) -> str:
    """``every seed``, ``no seed`` or ``19 of 20``."""
    k = _of(fraction, n)
    return "every seed" if k == n else "no seed" if k == 0 else f"{k} of {n}"


_WORDS = ("no", "one", "two", "three", "four", "five", "six", "seven", "eight", "nine")


def _count(k: int) -> str:
    """A small count in words (``three``), a larger one in figures."""
    return _WORDS[k] if 0 <= k < len(_WORDS) else str(k)


def _list(items: Sequence[str]) -> str:
    """``a``, ``a and b``, ``a, b and c``."""
    return items[0] if len(items) == 1 else f"{', '.join(items[:-1])} and {items[-1]}"


# ----------------------------------------------------------------------------- blocks
def robustness_findings(data: Mapping[str, Any], provenance: Mapping[str, Any]) -> str:
    """README's finding on the robustness study at Table 1's legs (one paragraph).

    Parameters
    ----------
    data : mapping
        ``robustness.json``.
    provenance : mapping
        The study's ``provenance.json`` (its wall time).

    Returns
    -------
    str
        The paragraph, unwrapped.
    """
    cal, per = _cells(data)
    n, legs, n_cells = len(data["seeds"]), int(data["legs"]), len(data["cells"])
    tests = sorted(cal["tests"])
    runs = n * n_cells * len(tests)
    t1_runs = n * n_cells
    t1_never = all(_t(c, "test1", "fraction_collided") == 0 for c in data["cells"])
    slope, corridor = per["floor_slope"], per["corridor_clearance"]
    lasers, errors = per["laser_range"], per["range_error"]
    kn = data["knobs"]
    every = [_num(v) for v, c in zip(kn["floor_slope"]["values"], slope, strict=True)
             if _claim(c, CONCLUSION) == 1.0]
    none = [_num(v) for v, c in zip(kn["floor_slope"]["values"], slope, strict=True)
            if _claim(c, CONCLUSION) == 0.0]
    wide = [(v, c) for v, c in zip(kn["corridor_clearance"]["values"], corridor, strict=True)
            if v > kn["corridor_clearance"]["calibrated"]]
    narrow = [(v, c) for v, c in zip(kn["corridor_clearance"]["values"], corridor, strict=True)
              if v < kn["corridor_clearance"]["calibrated"]]
    t3 = [_t(c, "test3", "fraction_collided") for c in errors]
    rising = all(b >= a for a, b in zip(t3, t3[1:], strict=False)) and t3[-1] > t3[0]
    trend = "makes test 3 fail more often" if rising else "changes how often test 3 fails"
    text = [
        f"**At Table 1's {legs} legs, the paper's conclusion holds in only "
        f"{_pct(_claim(cal, CONCLUSION))} of the seeds, even at the calibrated point** "
        f"(`docs/results/robustness/`: {n} seeds per cell, {legs} legs, {n_cells} cells with "
        f"one knob varied at a time, {runs:,} runs; regenerated on the current planner by "
        f"`python -m experiments results --only robustness`, "
        f"{float(provenance['wall_seconds']):.0f} s wall with 2 Dask workers on 2 cores; its "
        f"`provenance.json` holds the command, commit and code digest).",
        "Tests 1, 2 and 4 behave as the paper says almost everywhere: test 1 "
        + (f"never collides in any of the {t1_runs} runs across the grid" if t1_never else
           f"collides in {sum(_of(_t(c, 'test1', 'fraction_collided'), n) for c in data['cells'])}"
           f" of the {t1_runs} runs across the grid")
        + f", test 2 collides in {_seeds(_t(cal, 'test2', 'fraction_collided'), n)} "
        f"and test 4 in {_seeds(_t(cal, 'test4', 'fraction_collided'), n)} at the "
        "calibrated point.",
        f"Test 3 (C-estimator on path a) collides within {legs} legs in only "
        f"{_of(_t(cal, 'test3', 'fraction_collided'), n)} of {n} seeds: with y and θ locked it "
        "can fail only by its x drift reaching the 8 in between s or g and the surface's edge, "
        "and that drift grows at the floor slope's rate "
        f"(x/y drift ≈ {_t(cal, 'test3', 'xy_ratio'):.0f}).",
        f"The conclusion holds in every seed at floor slope {_list(every) if every else '—'} "
        f"and in none at {_list(none).replace(' and ', ' or ') if none else '—'}.",
    ]
    for v, c in narrow:
        text.append(f"It breaks at corridor clearance {_num(v)} in" + (
            " (test 3 never collides)." if _t(c, "test3", "fraction_collided") == 0 else "."))
    if wide:
        text.append(
            f"At {_list([_num(v) for v, _ in wide])} in it holds in "
            f"{_list([_pct(_claim(c, CONCLUSION)) for _, c in wide])} of seeds, and test 4 "
            f"collides first in only "
            f"{_list([_pct(_claim(c, 'test4 collides first')) for _, c in wide])} of them.")
    text += [
        f"Laser ranges of {_num(min(kn['laser_range']['values']))}–"
        f"{_num(max(kn['laser_range']['values']))} in leave test 3 at "
        f"{_span([_t(c, 'test3', 'fraction_collided') for c in lasers])}: the upper bar hides "
        "area B from the corridor, so x stays unobservable.",
        f"A wider range-error bound {trend} ("
        + " / ".join(f"{100 * f:.0f}" for f in t3)
        + f" % at {_values(kn['range_error'])} in), because it weakens the y lock.",
    ]
    return " ".join(text)


def table1_differences(data: Mapping[str, Any], leg_clearance: Mapping[str, Any]) -> str:
    """README's three differences from Table 1, each with the knob that moves it (a list).

    Parameters
    ----------
    data : mapping
        ``robustness.json``.
    leg_clearance : mapping
        ``robustness/leg_clearance.json``: test 1's leg clearances before and after the margin
        fix, per range-error bound.

    Returns
    -------
    str
        Three Markdown list items (``- ``), unwrapped, one per line.
    """
    cal, per = _cells(data)
    n, legs = len(data["seeds"]), int(data["legs"])
    kn = data["knobs"]

    def slopes(c: Mapping[str, Any]) -> str:
        return (f"{_t(c, 'test2', 'median_drift_slope'):.2f} vs "
                f"{_t(c, 'test4', 'median_drift_slope'):.2f}")

    def cell_at(knob: str, value: float) -> dict[str, Any]:
        return per[knob][kn[knob]["values"].index(value)]

    steep = cell_at("floor_slope", max(kn["floor_slope"]["values"]))
    widest = cell_at("corridor_clearance", max(kn["corridor_clearance"]["values"]))
    reversed_ = [c for c in data["cells"] if _t(c, "test4", "median_drift_slope")
                 >= _t(c, "test2", "median_drift_slope")]
    first = (
        f"- *Test 4's drift grows fastest in the paper, test 2's here* (median drift slope "
        f"{_t(cal, 'test2', 'median_drift_slope'):.2f} in/leg for test 2 vs "
        f"{_t(cal, 'test4', 'median_drift_slope'):.2f} for test 4 at the calibrated point, "
        f"{n} seeds). Dead reckoning's drift is the odometry error integrated over the distance "
        "driven, and path b is longer than path a (it detours through area B), so the floor "
        "slope's x error, the dominant term, accumulates more per leg on path b. The ratio "
        f"shrinks as the slope grows (floor slope "
        f"{_num(max(kn['floor_slope']['values']))}: {slopes(steep)}) and as the corridor widens "
        f"(clearance {_num(max(kn['corridor_clearance']['values']))} in: {slopes(widest)}, "
        "because test 4 survives longer). "
        + ("No cell of the grid reverses it. " if not reversed_ else
           f"{len(reversed_)} cell(s) of the grid reverse it. ")
        + "The veer (heading drift), which drives test 4's y drift, is not a knob of the grid.")
    slope_cells = list(zip(kn["floor_slope"]["values"], per["floor_slope"], strict=True))
    never = [v for v, c in slope_cells if _t(c, "test3", "fraction_collided") == 0]
    steep_t3 = _t(steep, "test3", "fraction_collided")
    worst = cell_at("range_error", max(kn["range_error"]["values"]))
    second = (
        f"- *Test 3 fails later than test 2 here, first in the paper* (mean collision leg "
        f"{_t(cal, 'test3', 'mean_collision_leg'):.1f} vs "
        f"{_t(cal, 'test2', 'mean_collision_leg'):.1f}, and test 3 collides in only "
        f"{_pct(_t(cal, 'test3', 'fraction_collided'))} of the seeds). The workspace prior and "
        "the directed gate keep the C-estimator's lock in area A, so test 3 fails only by "
        "unobservable x drift leaving the surface at g, not by hitting a bar. The floor slope "
        f"moves it ({_num(max(kn['floor_slope']['values']))}: "
        + ("every seed collides" if steep_t3 == 1 else f"{_pct(steep_t3)} of the seeds collide")
        + f", on leg {_t(steep, 'test3', 'mean_collision_leg'):.1f} on average"
        + (f"; ≤ {_num(max(never))}: none within {legs} legs)" if never else ")")
        + f". A range-error bound of {_num(max(kn['range_error']['values']))} in weakens the y "
        f"lock (x/y drift {_t(worst, 'test3', 'xy_ratio'):.1f}) and makes "
        f"{_pct(_t(worst, 'test3', 'fraction_collided'))} of the seeds collide.")
    t1_max = [_t(c, "test1", "max_max_drift") for c in per["range_error"]]
    t1_never = all(_t(c, "test1", "fraction_collided") == 0 for c in data["cells"])
    largest = max(_t(c, "test1", "max_max_drift") for c in data["cells"])
    before = leg_clearance["before_margin_fix (995cc27)"]
    now = leg_clearance["current"]
    big = [k for k in before if float(k) >= 1.0]
    now_values = sorted({float(now[k]["min_leg_clearance_minus_radius"]) for k in now})
    third = (
        f"- *Test 1's drift is 0–{math.ceil(_t(cal, 'test1', 'max_max_drift'))} in here, 0–6 in "
        f"in the paper.* With ±{_num(kn['range_error']['calibrated'])} in range errors over 360 "
        "beams the C-estimator's set is sub-inch, and the tracker drives to within it. The "
        f"range-error bound moves it (largest test-1 drift over {n} seeds "
        + " / ".join(f"{v:.2f}" for v in t1_max)
        + f" in at {_values(kn['range_error'])} in), and test 1 "
        + ("never collides in any cell. " if t1_never else "collides in some cells. ")
        + (f"No cell gives 0–6 in of drift (the largest is {largest:.2f} in): "
           if largest < 6 else "Some cells reach 6 in of drift; ")
        + "the paper's drift probably also contains errors of its controller and its real "
        "sensor that this simulation does not model. An earlier 3-seed study showed test 1 "
        f"colliding at bounds ≥ 1 in. That was the planner before the margin fix: on that code, "
        f"test 1's straight legs at {_list([_num(float(k)) for k in big])} in kept only "
        + _list([f"{before[k]['min_leg_clearance_minus_radius']:.2f}" for k in big])
        + " in of clearance beyond the robot's radius, against "
        + " / ".join(f"{v:.1f}" for v in now_values)
        + " in now (`docs/results/robustness/leg_clearance.json`).")
    return "\n".join([first, second, third])


def robustness_status(data: Mapping[str, Any], provenance: Mapping[str, Any],
                      seeds_journal: Sequence[Mapping[str, Any]]) -> str:
    """``docs/robustness.md``'s size, seeds and wall time of the shipped study (a paragraph).

    Parameters
    ----------
    data : mapping
        ``robustness.json``.
    provenance : mapping
        Its ``provenance.json``.
    seeds_journal : sequence of mapping
        The lines of its ``seeds.jsonl`` (each seed's wall time).

    Returns
    -------
    str
        The paragraph, unwrapped.
    """
    seeds = [int(s) for s in data["seeds"]]
    n, n_cells = len(seeds), len(data["cells"])
    runs = n * n_cells * len(next(iter(data["cells"]))["tests"])
    slowest = max(seeds_journal, key=lambda r: float(r["wall_seconds"]))
    need = math.ceil(float(data["holds_fraction"]) * n - 1e-9)
    return (
        f"The shipped study in `docs/results/robustness/` has **{n} seeds per cell** (seeds "
        f"{seeds[0]}–{seeds[-1]}, {data['legs']} legs, {n_cells} cells, {runs:,} runs). It was "
        "made by `python -m experiments results --only robustness`, which runs `python -m "
        f"experiments robustness --seeds {n}` into a fresh folder and writes `provenance.json` "
        "(the command, the commit and its dirty flag, the digest of the package source, the "
        f"versions, the wall time): {float(provenance['wall_seconds']):.0f} s on a 2-core "
        f"machine shared with other jobs, seed {slowest['seed']} taking the longest "
        f"({float(slowest['wall_seconds']):.0f} s"
        + ("; numba compilation and the cells' fields" if int(slowest["seed"]) == seeds[0]
           else "") + "; `seeds.jsonl`). The raw per-run digests are in `runs.jsonl`; with "
        "them, `--resume` into a copy of this folder summarizes without running, and `python "
        "-m experiments results --check --sample K` re-runs the first K seeds and compares "
        f"their rows. With {n} seeds a fraction moves in steps of {1 / n:.2g}; the "
        f"`HOLDS_FRACTION` of {data['holds_fraction']:g} means at least {need} of {n} seeds.")


def range_error_test1(data: Mapping[str, Any], leg_clearance: Mapping[str, Any]) -> str:
    """``docs/robustness.md``: test 1 at range-error bounds ≥ 1 in, and the leg clearances.

    Parameters
    ----------
    data : mapping
        ``robustness.json``.
    leg_clearance : mapping
        ``robustness/leg_clearance.json``.

    Returns
    -------
    str
        The paragraph, unwrapped.
    """
    _, per = _cells(data)
    n = len(data["seeds"])
    kn = data["knobs"]["range_error"]
    big = [(v, c) for v, c in zip(kn["values"], per["range_error"], strict=True) if v >= 1.0]
    t1_never = all(_t(c, "test1", "fraction_collided") == 0 for c in data["cells"])
    before = leg_clearance["before_margin_fix (995cc27)"]
    now = leg_clearance["current"]
    keys = sorted(before, key=float)
    big_keys = [k for k in keys if float(k) >= 1.0]
    cal_key = next(k for k in keys if float(k) == kn["calibrated"])
    margin = float(before[cal_key]["path_margin"])
    now_values = sorted({float(now[k]["min_leg_clearance_minus_radius"]) for k in now})
    kept = [_of(1.0 - _t(c, "test1", "fraction_collided"), n) for _, c in big]
    return (
        "An earlier 3-seed study, made before the margin fix (waypoint legs are now checked "
        "against `path_margin`), had test 1 colliding at range-error bounds of 1 and 1.5 in. "
        f"In the {n}-seed study on current code, test 1 "
        + ("never collides in any cell" if t1_never else "collides in some cells")
        + ": it completes "
        + (f"{kept[0]} of {n} seeds at " + " and at ".join(_num(v) for v, _ in big)
           if len(set(kept)) == 1 else
           _list([f"{k} of {n} seeds at {_num(v)}" for k, (v, _) in zip(kept, big, strict=True)]))
        + " in, where its largest drift is "
        + _list([f"{_t(c, 'test1', 'max_max_drift'):.2f}" for _, c in big])
        + " in. The cause is confirmed by re-planning test 1 on both codes "
        "(`docs/results/robustness/leg_clearance.py`, output in `leg_clearance.json`). Before "
        "the fix (commit 995cc27), the straight legs between test 1's waypoints kept only "
        + _list([f"{before[k]['min_leg_clearance_minus_radius']:.2f} in (range error "
                 f"{_num(float(k))} in)" for k in big_keys])
        + f" of clearance beyond the robot's radius, against the {margin:g} in `path_margin`. "
        f"Even at the calibrated {_num(kn['calibrated'])} in they kept only "
        f"{before[cal_key]['min_leg_clearance_minus_radius']:.2f} in. On current code every leg "
        "keeps " + " / ".join(f"{v:.1f}" for v in now_values) + f" in at all {_count(len(now))} "
        "values. "
        f"A drift of {_num(float(big_keys[-1]))} in against "
        f"{before[big_keys[-1]]['min_leg_clearance_minus_radius']:.2f} in of clearance is a "
        "collision: those collisions came from the planner, not from estimation.")


# ----------------------------------------------------------------------------- comparisons
LASER_BIAS = "biased+sensor"
"""The comparisons' noise scenario whose laser ranges read long (``experiments.paper``)."""

CEST, CEST_PLAIN, EKF, EKF_PRIOR, PF = ("c_estimator", "c_estimator/plain", "ekf/plain",
                                        "ekf/prior", "mcl")
"""The localizers of a comparison that the prose names."""

_UNDER = {"uniform": "zero-mean", "biased": "biased", "biased+sensor": "biased-plus-laser-bias",
          "adversarial": "adversarial"}
_AT = {"uniform": "under zero-mean odometry", "biased": "under the biased odometry",
       "biased+sensor": "with the laser bias", "adversarial": "under the adversary"}


def _under(noise: str) -> str:
    """A noise scenario as an adjective of "errors": ``zero-mean``, ``biased``."""
    return _UNDER.get(noise, f"`{noise}`")


def _at(noise: str) -> str:
    """A noise scenario after a figure: ``71 % under the biased odometry``."""
    return _AT.get(noise, f"under `{noise}`")


def _runs(data: Mapping[str, Any], noise: str, kind: str) -> list[Mapping[str, Any]]:
    return list(data["baselines"][noise][kind].values())


def _held(data: Mapping[str, Any], noise: str, kind: str) -> tuple[int, int]:
    """``(inside, with_set)``: waypoints whose set holds the true pose, summed over the seeds."""
    rows = _runs(data, noise, kind)
    return sum(int(r["inside"]) for r in rows), sum(int(r["with_set"]) for r in rows)


def _share(data: Mapping[str, Any], noise: str, kind: str) -> float:
    inside, total = _held(data, noise, kind)
    return inside / total if total else math.nan


def _over_runs(data: Mapping[str, Any], noise: str, kind: str, key: str,
               stat: Callable[[list[float]], float] = statistics.fmean) -> float:
    """``stat`` (the mean) over the runs of their finite ``key``, as ``comparison.md``."""
    vals = [float(r[key]) for r in _runs(data, noise, kind) if r.get(key) is not None]
    vals = [v for v in vals if math.isfinite(v)]
    return float(stat(vals)) if vals else math.nan


def _error(data: Mapping[str, Any], noise: str, kind: str) -> float:
    return _over_runs(data, noise, kind, "mean_position_error")


def _inches(values: Sequence[float], fmt: str = ".2f") -> str:
    """``0.05–0.11 in`` (or ``0.05 in`` when they round alike)."""
    lo, hi = format(min(values), fmt), format(max(values), fmt)
    return f"{lo} in" if lo == hi else f"{lo}–{hi} in"


def _noises(*data: Mapping[str, Any]) -> list[str]:
    """The noise scenarios of the comparisons, in their order."""
    return list(dict.fromkeys(n for d in data for n in d["baselines"]))


def _odometry(data: Mapping[str, Any]) -> list[str]:
    """The scenarios that leave the laser as shipped (all but :data:`LASER_BIAS`)."""
    return [n for n in data["baselines"] if n != LASER_BIAS]


def _has(data: Mapping[str, Any], noise: str, kind: str) -> bool:
    return noise in data["baselines"] and kind in data["baselines"][noise]


def _lowest_error(data: Mapping[str, Any], noise: str, kind: str) -> bool:
    """Whether ``kind``'s mean error is the lowest of the estimators of other families."""
    family = kind.split("/")[0]
    mine = _error(data, noise, kind)
    others = [_error(data, noise, k) for k in data["baselines"][noise]
              if k != "dead_reckoning" and k.split("/")[0] != family]
    return math.isfinite(mine) and all(mine <= e for e in others if math.isfinite(e))


def _missed(data: Mapping[str, Any], kind: str) -> list[str]:
    """The scenarios where ``kind``'s set missed the true pose, the laser bias last."""
    order = [*_odometry(data), *([LASER_BIAS] if LASER_BIAS in data["baselines"] else [])]
    return [n for n in order if _has(data, n, kind) and _share(data, n, kind) < 1]


def _shares(data: Mapping[str, Any], kind: str, noises: Sequence[str]) -> str:
    """``71 % of waypoints under the biased odometry, 64 % under the adversary and ...``."""
    return _list([f"{_pct(_share(data, n, kind))}{' of waypoints' if i == 0 else ''} {_at(n)}"
                  for i, n in enumerate(noises)])


def _folders(provenance1: Mapping[str, Any], provenance3: Mapping[str, Any]
             ) -> tuple[str, str, str]:
    """The two result names and the command that regenerates both."""
    a, b = str(provenance1["name"]), str(provenance3["name"])
    return a, b, f"python -m experiments results --only {a} {b}"


def _sizes(test1: Mapping[str, Any], test3: Mapping[str, Any]) -> tuple[str, str]:
    s1, s3 = (f"{int(d['legs'])} legs × {len(d['seeds'])} seeds" for d in (test1, test3))
    return s1, s3


def _cest_misses(test1: Mapping[str, Any], test3: Mapping[str, Any]
                 ) -> tuple[int, int, list[str]]:
    """The C-estimator's waypoints over both comparisons: held, checked, and where it missed."""
    held = total = 0
    where = []
    for data, path in ((test1, "path b"), (test3, "path a")):
        for noise in data["baselines"]:
            k, n = _held(data, noise, CEST)
            held, total = held + k, total + n
            if k < n:
                where.append(f"{n - k} of {n} on {path} {_at(noise)}")
    return held, total, where


def _prior_changes(test1: Mapping[str, Any], test3: Mapping[str, Any]) -> list[str]:
    """Where ``ekf/prior`` differs from ``ekf/plain`` in containment or mean error (2 decimals)."""
    out = []
    for data, path in ((test1, "path b"), (test3, "path a")):
        for noise in data["baselines"]:
            if not (_has(data, noise, EKF) and _has(data, noise, EKF_PRIOR)):
                continue
            h0, h1 = _held(data, noise, EKF), _held(data, noise, EKF_PRIOR)
            e0, e1 = f"{_error(data, noise, EKF):.2f}", f"{_error(data, noise, EKF_PRIOR):.2f}"
            if h0 != h1 or e0 != e1:
                out.append(f"{path} {_at(noise)}, {h0[0]}/{h0[1]} → {h1[0]}/{h1[1]} waypoints "
                           f"and {e0} → {e1} in")
    return out


def _laser_bias() -> tuple[float, float]:
    """The laser-bias scenario's range bias and its declared bound (``range_error + |bias|``)."""
    from .paper import NOISE_MODELS

    sensor = NOISE_MODELS[LASER_BIAS]["sensor"]
    bias = abs(float(sensor["range_bias"]))
    return bias, float(sensor["range_error"]) + bias


def baseline_findings(test1: Mapping[str, Any], test3: Mapping[str, Any],
                      provenance1: Mapping[str, Any], provenance3: Mapping[str, Any]) -> str:
    """README's "Fair baselines" finding: what was compared, and the C-estimator's containment.

    Parameters
    ----------
    test1, test3 : mapping
        ``compare/test1/comparison.json`` (path b) and ``compare/test3/comparison.json``
        (path a).
    provenance1, provenance3 : mapping
        Their ``provenance.json`` (the result names the command regenerates).

    Returns
    -------
    str
        The paragraph, unwrapped; :func:`baseline_details` follows it.
    """
    a, b, command = _folders(provenance1, provenance3)
    s1, s3 = _sizes(test1, test3)
    size = f"{s1} each, on path b and path a" if s1 == s3 else f"{s1} on path b and {s3} on path a"
    held, total, where = _cest_misses(test1, test3)

    def per_scenario(data: Mapping[str, Any]) -> str:
        counts = [_held(data, n, CEST)[1] for n in data["baselines"]]
        lo, hi = min(counts), max(counts)
        return str(lo) if lo == hi else f"{lo}–{hi}"

    contained = (
        "The C-estimator's set held the true pose at every waypoint of every run ("
        f"{per_scenario(test1)} per scenario on path b, {per_scenario(test3)} on path a)."
        if held == total else
        f"The C-estimator's set missed the true pose at {total - held} of the {total:,} waypoints "
        f"({'; '.join(where)}).")
    return (
        f"**Fair baselines** (`docs/results/{a}/` and `{b.rsplit('/', 1)[-1]}/`, regenerated on "
        f"the current planner by `{command}`; {size}, under "
        f"{_list([_under(n) for n in _noises(test1, test3)])} odometry errors, all within the "
        "declared bounds; each folder's `provenance.json` holds its command, commit and code "
        f"digest). {contained} The others:")


def baseline_details(test1: Mapping[str, Any], test3: Mapping[str, Any],
                     laser: tuple[float, float] | None = None) -> str:
    """README's "Fair baselines" list: the EKF, the C-estimator's prior, the particle filter.

    Parameters
    ----------
    test1, test3 : mapping
        ``compare/test1/comparison.json`` (path b) and ``compare/test3/comparison.json``
        (path a).
    laser : (float, float), optional
        The laser-bias scenario's range bias and declared range bound (in); by default those
        of ``experiments.paper.NOISE_MODELS``, which the comparisons ran.

    Returns
    -------
    str
        Markdown list items (``- ``), unwrapped, one per line.
    """
    bias, declared = _laser_bias() if laser is None else laser
    items = []

    # EKF, path b
    odo = [n for n in _odometry(test1) if _has(test1, n, EKF)]
    best = [n for n in odo if _lowest_error(test1, n, EKF)]
    accurate = (f"the most accurate under {_list([_under(n) for n in best])} odometry"
                + ("" if best == odo else " only") if best else
                "never the most accurate under odometry errors alone")
    shares = [_share(test1, n, EKF) for n in odo]
    worst = odo[shares.index(min(shares))]
    text = (f"- **EKF, path b**: {accurate} ({_inches([_error(test1, n, EKF) for n in odo])} mean "
            f"error against {_inches([_error(test1, n, CEST) for n in odo])} for the "
            f"C-estimator), and its 3σ set holds the truth at {_span(shares)} of waypoints"
            + (f" ({_pct(min(shares))} {_at(worst)})." if _pct(min(shares)) != _pct(max(shares))
               else "."))
    if _has(test1, LASER_BIAS, EKF):
        k, n = _held(test1, LASER_BIAS, EKF)
        text += (f" With a laser range bias of {_num(bias)} in, inside the declared "
                 f"{_num(declared)} in, the set "
                 + (f"misses at {n - k} of {n}." if k < n else
                    "still holds the truth at every waypoint."))
    items.append(text)

    # EKF, path a
    missed = _missed(test3, EKF)
    kept = [n for n in _odometry(test3) if _has(test3, n, EKF) and n not in missed]

    def miss_rate(data: Mapping[str, Any]) -> float:
        counts = [_held(data, n, EKF) for n in _odometry(data) if _has(data, n, EKF)]
        total = sum(t for _, t in counts)
        return sum(t - k for k, t in counts) / total if total else 0.0

    ra, rb = miss_rate(test3), miss_rate(test1)
    how = ("far more often" if ra > 0 and ra >= 2 * rb else "more often" if ra > rb else
           "as often" if ra == rb else "less often")
    if missed:
        e = [_error(test3, n, EKF) for n in missed]
        c = [_error(test3, n, CEST) for n in missed]
        ratios = [x / y for x, y in zip(e, c, strict=True) if y > 0]
        cmp = ("as large as" if all(0.9 <= r <= 1.1 for r in ratios) else
               "larger than" if all(r > 1 for r in ratios) else
               "smaller than" if all(r < 1 for r in ratios) else
               "sometimes larger and sometimes smaller than")
        those = "that scenario" if len(missed) == 1 else f"those {_count(len(missed))} scenarios"
        text = (f"- **EKF, path a**: the 3σ set misses {how} than on path b: it holds the truth "
                f"at {_shares(test3, EKF, missed)}. In {those} its mean error "
                f"({_inches(e)}) is {cmp} the C-estimator's ({_inches(c)})"
                + (", since x is unobservable for both" if cmp == "as large as" else ""))
    else:
        text = "- **EKF, path a**: the 3σ set holds the truth at every waypoint"
    if kept:
        e = [_error(test3, n, EKF) for n in kept]
        c = [_error(test3, n, CEST) for n in kept]
        near = {f"{v:.1f}" for v in e + c}
        text += (f"; under {_list([_under(n) for n in kept])} odometry "
                 + (f"both stay near {near.pop()} in" if len(near) == 1 else
                    f"its mean error is {_inches(e)} against {_inches(c)} for the C-estimator"))
    changes = _prior_changes(test1, test3)
    text += (". Giving the EKF the C-estimator's workspace prior and directed gate (`ekf/prior`) "
             + ("changes none of these figures." if not changes else
                f"changes them: {'; '.join(changes)}."))
    items.append(text)

    # the C-estimator's own prior, path a
    zero = "uniform" if "uniform" in test3["baselines"] else next(iter(test3["baselines"]))
    with_prior = _over_runs(test3, zero, CEST, "mean_set_area")
    without = _over_runs(test3, zero, CEST_PLAIN, "mean_set_area")
    items.append(
        f"- **C-estimator's own prior on path a**: it "
        f"{'matters' if without >= 2 * with_prior else 'matters little'} for the C-estimator "
        f"itself, whose mean set area is {with_prior:,.0f} in² with the prior against "
        f"{without:,.0f} in² without it ({_under(zero)} odometry).")

    # the particle filter
    pf_missed = [n for n in _noises(test1, test3)
                 if any(_has(d, n, PF) and _share(d, n, PF) < 1 for d in (test1, test3))]
    if pf_missed:
        def figures(data: Mapping[str, Any]) -> str:
            return _list([_pct(_share(data, n, PF)) if _has(data, n, PF) else "–"
                          for n in pf_missed])

        lowest = [n for n in pf_missed if _has(test3, n, PF) and _lowest_error(test3, n, PF)]
        text = (f"- **Particle filter**: its hull has no guarantee and misses under "
                f"{_list([_under(n) for n in pf_missed])} errors (it holds the truth at "
                f"{figures(test1)} of waypoints on path b, {figures(test3)} on path a).")
        errors = [_error(test3, n, PF) for n in (lowest or pf_missed) if _has(test3, n, PF)]
        if lowest:
            under = ("those errors" if lowest == pf_missed else
                     f"{_list([_under(n) for n in lowest])} errors")
            text += (f" Under {under} its mean error on path a is the lowest ({_inches(errors)}). "
                     "It weighs raw beams rather than fitted lines; which beams bound x there "
                     "was not isolated.")
        elif errors:
            text += (f" Under those errors its mean error on path a is not the lowest "
                     f"({_inches(errors)}).")
    else:
        text = ("- **Particle filter**: its hull has no guarantee, yet it held the truth at every "
                "waypoint on both paths.")
    items.append(text)

    items.append("- **Dead reckoning**: its maintained odometric set is reported in its own "
                 "column.")
    cycles = [_over_runs(d, n, k, "mean_estimate_ms", statistics.median)
              for d in (test1, test3) for n in d["baselines"] for k in d["baselines"][n]
              if k != "dead_reckoning"]
    cycles = [v for v in cycles if math.isfinite(v)]
    items.append(f"- **Cycle times**: the median run's mean, {min(cycles):.1f}–{max(cycles):.1f} "
                 "ms. They were measured on a machine shared with other jobs and do not rank "
                 "the methods.")
    return "\n".join(items)


def baseline_comparison(test1: Mapping[str, Any], test3: Mapping[str, Any],
                        provenance1: Mapping[str, Any], provenance3: Mapping[str, Any]) -> str:
    """``docs/robustness.md``'s paragraph on the shipped baseline comparisons.

    Parameters
    ----------
    test1, test3 : mapping
        ``compare/test1/comparison.json`` (path b) and ``compare/test3/comparison.json``
        (path a).
    provenance1, provenance3 : mapping
        Their ``provenance.json`` (the result names the command regenerates).

    Returns
    -------
    str
        The paragraph, unwrapped.
    """
    a, b, command = _folders(provenance1, provenance3)
    s1, s3 = _sizes(test1, test3)
    held, total, where = _cest_misses(test1, test3)
    missed = _missed(test3, EKF)
    pf_missed = [n for n in _noises(test1, test3)
                 if any(_has(d, n, PF) and _share(d, n, PF) < 1 for d in (test1, test3))]

    def figures(data: Mapping[str, Any]) -> str:
        return _list([_pct(_share(data, n, PF)) if _has(data, n, PF) else "–" for n in pf_missed])

    changes = _prior_changes(test1, test3)
    return (
        f"The baseline comparison is in `docs/results/{a}/` (path b) and `docs/results/{b}/` "
        f"(path a): {f'{s1} each' if s1 == s3 else f'{s1} and {s3}'}, under "
        f"{_list([f'`{n}`' for n in _noises(test1, test3)])} errors, regenerated the same way "
        f"(`{command}`). "
        + (f"In all {total:,} waypoint checks of the two comparisons, the C-estimator's set held "
           "the true pose (the simulator and the adversary model the heading error anywhere "
           "along the drive, `docs/certified_motion.md`, \"Heading error anywhere along the "
           "drive\"). " if held == total else
           f"In {total - held} of the {total:,} waypoint checks of the two comparisons, the "
           f"C-estimator's set missed the true pose ({'; '.join(where)}). ")
        + ("On path a, the EKF's 3σ set held it "
           + (f"at {_shares(test3, EKF, missed)}. " if missed else
              "at every waypoint. "))
        + "Giving the EKF the workspace prior and the directed gate "
        + ("changed none of its figures on either path. " if not changes else
           f"changed its figures: {'; '.join(changes)}. ")
        + (f"The particle filter's hull held it at {figures(test3)} ({', '.join(pf_missed)}) "
           f"on path a, and {figures(test1)} on path b. " if pf_missed else
           "The particle filter's hull held it at every waypoint on both paths. ")
        + "Cycle times were measured on a shared machine and do not rank the methods.")


# ----------------------------------------------------------------------------- files
def _json(path: Path) -> Any:
    return json.loads(path.read_text(encoding="utf-8"))


def _jsonl(path: Path) -> list[Any]:
    return [json.loads(line) for line in path.read_text(encoding="utf-8").splitlines()
            if line.strip()]


def _comparisons(folder: Path) -> tuple[Any, Any, Any, Any]:
    """``compare/test1``'s and its sibling ``compare/test3``'s comparison and provenance."""
    other = folder.parent / "test3"
    return (_json(folder / "comparison.json"), _json(other / "comparison.json"),
            _json(folder / "provenance.json"), _json(other / "provenance.json"))


@dataclass(frozen=True)
class Block:
    """A generated block: its name, the page it is in, how it is made and laid out.

    Attributes
    ----------
    name : str
        The block's name: its markers are ``<!-- NAME:begin -->`` and ``<!-- NAME:end -->``.
    page : str
        The page holding it, relative to the checkout (``README.md``, ``docs/robustness.md``).
    result : str
        The result folder (under ``docs/results``) whose files it quotes.
    make : callable
        ``make(folder)``: the block's text from the result's folder.
    indent : str
        The indent of its continuation lines (a README list item's: two spaces).
    inline : bool
        Markers on the text's first and last line (inside a paragraph) rather than on lines of
        their own (around list items).
    also : tuple of str
        Other result folders whose files it quotes (``make`` reads them beside ``result``'s):
        regenerating any of them rewrites the block too.
    """

    name: str
    page: str
    result: str
    make: Callable[[Path], str]
    indent: str = ""
    inline: bool = True
    also: tuple[str, ...] = ()

    @property
    def results(self) -> tuple[str, ...]:
        """Every result folder the block quotes: :attr:`result`, then :attr:`also`."""
        return (self.result, *self.also)

    @property
    def markers(self) -> tuple[str, str]:
        """The HTML comments that begin and end the block."""
        return f"<!-- {self.name}:begin -->", f"<!-- {self.name}:end -->"


BLOCKS: tuple[Block, ...] = (
    Block("robustness-findings", "README.md", "robustness",
          lambda f: robustness_findings(_json(f / "robustness.json"),
                                        _json(f / "provenance.json")), indent="  "),
    Block("table1-differences", "README.md", "robustness",
          lambda f: table1_differences(_json(f / "robustness.json"),
                                       _json(f / "leg_clearance.json")),
          indent="  ", inline=False),
    Block("robustness-status", "docs/robustness.md", "robustness",
          lambda f: robustness_status(_json(f / "robustness.json"), _json(f / "provenance.json"),
                                      _jsonl(f / "seeds.jsonl"))),
    Block("range-error-test1", "docs/robustness.md", "robustness",
          lambda f: range_error_test1(_json(f / "robustness.json"),
                                      _json(f / "leg_clearance.json"))),
    Block("baseline-findings", "README.md", "compare/test1",
          lambda f: baseline_findings(*_comparisons(f)), indent="  ", also=("compare/test3",)),
    Block("baseline-details", "README.md", "compare/test1",
          lambda f: baseline_details(*_comparisons(f)[:2]), indent="  ", inline=False,
          also=("compare/test3",)),
    Block("baseline-comparison", "docs/robustness.md", "compare/test1",
          lambda f: baseline_comparison(*_comparisons(f)), also=("compare/test3",)),
)
"""Every generated block of prose (module docstring)."""


_KEEP = chr(0)  # a space the wrapping must not break at


def _wrap(text: str, width: int, indent: str, first: int = 0) -> list[str]:
    """``text`` wrapped at ``width`` (its first line starting at column ``first``).

    A percentage's number and its sign (``5 %``) stay on one line.
    """
    kept = re.sub(r"(\d) %", rf"\1{_KEEP}%", text)
    lines = textwrap.wrap(kept, width=width - len(indent), break_long_words=False,
                          break_on_hyphens=False, initial_indent=" " * first)
    if lines:
        lines[0] = lines[0][first:]
    return [ln.replace(_KEEP, " ") for ln in lines]


def block_text(block: Block, text: str) -> str:
    """The block as it stands in its page: markers and ``text``, wrapped at :data:`WIDTH`.

    An inline block holds one paragraph whose first line follows the begin marker; a block
    of list items holds one item per line of ``text``, its markers on lines of their own.
    The first line is not indented (it continues the page's line), the others are.
    """
    begin, end = block.markers
    ind = block.indent
    if block.inline:
        body = _wrap(f"{begin.replace(' ', _KEEP)}{text}", WIDTH, ind, first=len(ind) + 2)
        return ("\n" + ind).join(body) + end
    out = [begin]
    for item in text.split("\n"):
        head, rest = item[:2], item[2:]
        lines = _wrap(rest, WIDTH, ind + "  ")
        out.append(ind + head + lines[0])
        out += [ind + "  " + ln for ln in lines[1:]]
    out.append(ind + end)
    return "\n".join(out)


def shipped_block(block: Block, results: str | Path) -> str:
    """:func:`block_text` of ``block`` made from its result's folder under ``results``."""
    return block_text(block, block.make(Path(results) / block.result))


def _span_of(page: str, block: Block) -> tuple[int, int]:
    begin, end = block.markers
    start = page.find(begin)
    stop = page.find(end, start)
    if start < 0 or stop < 0:
        raise ConfigError(f"{block.page}: expected the markers {begin} ... {end}, found none")
    return start, stop + len(end)


def current_block(page_text: str, block: Block) -> str:
    """The block of ``block`` as it stands in ``page_text``, markers included."""
    start, stop = _span_of(page_text, block)
    return page_text[start:stop]


def fill_blocks(checkout: str | Path, results: str | Path,
                only: Sequence[str] | None = None) -> list[Path]:
    """Rewrite the blocks (of the results in ``only``, or all) in the pages of ``checkout``.

    Parameters
    ----------
    checkout : str or Path
        The folder holding README.md and docs/.
    results : str or Path
        The results folder the blocks are made from.
    only : sequence of str, optional
        Result names: only the blocks quoting any of these (:attr:`Block.results`).

    Returns
    -------
    list of Path
        The pages that changed.
    """
    changed: list[Path] = []
    for block in BLOCKS:
        if only is not None and not set(block.results) & set(only):
            continue
        page = Path(checkout) / block.page
        if not page.is_file() or not all((Path(results) / r).is_dir() for r in block.results):
            continue
        text = page.read_text(encoding="utf-8")
        start, stop = _span_of(text, block)
        new = text[:start] + shipped_block(block, results) + text[stop:]
        if new != text:
            page.write_text(new, encoding="utf-8")
            if page not in changed:
                changed.append(page)
    return changed
