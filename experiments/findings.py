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
  and the leg clearances of the planner before and after the margin fix.

Only the numbers (and the words that follow from them, such as "never" or "more often") come
from the files; the explanations around them are the authors'.
"""

from __future__ import annotations

import json
import math
import re
import textwrap
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from setfusion.errors import ConfigError

__all__ = ["BLOCKS", "Block", "block_text", "fill_blocks", "range_error_test1",
           "robustness_findings", "robustness_status", "shipped_block", "table1_differences"]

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


# ----------------------------------------------------------------------------- files
def _json(path: Path) -> Any:
    return json.loads(path.read_text(encoding="utf-8"))


def _jsonl(path: Path) -> list[Any]:
    return [json.loads(line) for line in path.read_text(encoding="utf-8").splitlines()
            if line.strip()]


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
    """

    name: str
    page: str
    result: str
    make: Callable[[Path], str]
    indent: str = ""
    inline: bool = True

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
        Result names: only the blocks quoting these.

    Returns
    -------
    list of Path
        The pages that changed.
    """
    changed: list[Path] = []
    for block in BLOCKS:
        if only is not None and block.result not in only:
            continue
        page = Path(checkout) / block.page
        if not page.is_file() or not (Path(results) / block.result).is_dir():
            continue
        text = page.read_text(encoding="utf-8")
        start, stop = _span_of(text, block)
        new = text[:start] + shipped_block(block, results) + text[stop:]
        if new != text:
            page.write_text(new, encoding="utf-8")
            if page not in changed:
                changed.append(page)
    return changed
