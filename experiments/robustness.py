"""Where the paper's conclusions hold: the four tests over a grid of the calibrated knobs.

The shipped configuration is calibrated (see :data:`CALIBRATION` and ``report.md``): the paper
map's corridor, the laser's range, the laser's error bound and the floor slope of the
simulated odometry were chosen so that the runs have Table 1's character. A check of the
claims at that one point restates the calibration. This module measures how far from it the
claims keep holding.

* :data:`KNOBS` — the varied knobs, their calibrated value and the grid around it;
* :func:`paper_map_data` / :func:`paper_map_variant` — the paper map with the corridor's
  lateral clearance changed (the bars' facing edges moved; everything else as shipped);
* :func:`grid_cells` — one knob varied at a time around the calibrated point (the cells of a
  full product would be ``∏ len(values)``; this grid has ``1 + Σ (len(values) − 1)``);
* :func:`run_robustness` — every cell × the four tests × the seeds on Dask (through
  :func:`experiments.sweep.run_sweep`), the per-cell fraction of seeds where each claim holds
  (:func:`experiments.claims.digest_character`, the same check as ``python -m experiments
  paper``), written to ``robustness.json``, ``robustness.md`` and heat maps.

``robustness.json`` holds no wall times and no paths: the same seeds give the same bytes. The
wall time is in ``run.json``.

Notes
-----
Paper, section 5: "only the combination [of the C-estimator and the SUF path] is actually able
to move the robot back and forth s and g within a bounded drift (test 1)". The combined claim
:data:`CONCLUSION` is that sentence: test 1 never collides and its drift has no upward trend,
while tests 2, 3 and 4 all collide. The study and its reading are in ``docs/robustness.md``.
"""

from __future__ import annotations

import json
import math
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any

import yaml

from setfusion.errors import ConfigError
from setfusion.world.maps import WorldMap

from .claims import CONCLUSION, CONCLUSION_PARTS, cell_summary
from .config import PAPER_TESTS, ExperimentConfig, load_config
from .persist import append_jsonl, atomic_write_text, read_jsonl
from .provenance import provenance
from .report import dumps, package_versions, write_json
from .sweep import RunDigest, local_cluster, read_journal, run_sweep

CORRIDOR_CENTRE_Y = 23.0
"""y of the paper map's corridor centre line (s, g and path a)."""

PAPER_CLEARANCE = 4.0
"""Lateral clearance (in) of the 9 in robot on the corridor's centre line in the shipped map."""

HOLDS_FRACTION = 0.9
"""A claim "holds" in a cell when it holds in at least this fraction of the seeds."""


@dataclass(frozen=True)
class Knob:
    """One calibrated quantity of the study.

    Attributes
    ----------
    name : str
        Key in the cells.
    calibrated : float
        The shipped value.
    values : tuple of float
        The grid (includes ``calibrated``).
    unit : str
        Unit shown in tables.
    controls : str
        What it changes in a run.
    """

    name: str
    calibrated: float
    values: tuple[float, ...]
    unit: str
    controls: str


KNOBS: dict[str, Knob] = {
    k.name: k
    for k in (
        Knob("floor_slope", 0.008, (0.0, 0.004, 0.008, 0.011), "",
             "odometry.true.systematic.slope_scale: drives go this fraction farther downhill "
             "(0.35 rad); 0.011 is the largest within the declared 1.5 % with the 0.4 % "
             "random part"),
        Knob("corridor_clearance", PAPER_CLEARANCE, (2.5, 4.0, 6.0, 8.0), "in",
             "the paper map's bars moved so that the robot has this lateral clearance on the "
             "corridor's centre line (paper_map_variant)"),
        Knob("laser_range", 60.0, (45.0, 60.0, 75.0, 90.0), "in",
             "sensor.max_range: area B's obstacles are 73 in from path a"),
        Knob("range_error", 0.5, (0.25, 0.5, 1.0, 1.5), "in",
             "sensor.range_error: the bound of the uniform range error (true and declared)"),
    )
}
"""The knobs of the study, their calibrated value and the grid around it."""


# ----------------------------------------------------------------------------- the map
def _paper_yaml() -> dict[str, Any]:
    ref = resources.files("setfusion.world").joinpath("maps/paper.yaml")
    data = yaml.safe_load(ref.read_text(encoding="utf-8"))
    if not isinstance(data, dict):
        raise ConfigError(f"paper.yaml: expected a mapping, found {type(data).__name__}")
    return data


def paper_map_data(clearance: float = PAPER_CLEARANCE, radius: float = 9.0) -> dict[str, Any]:
    """The paper map's YAML data with the corridor's lateral clearance set to ``clearance``.

    The bottom bar's top edge moves to ``y = 23 − radius − clearance`` (its bottom and its x
    extents stay, so its end faces stay undercut); the upper bar and the vertices of areas A
    and B that it shares move by ``δ = clearance − 4`` along y (its end-face angles stay).
    ``clearance = 4`` returns the shipped map's geometry exactly.

    Raises
    ------
    ConfigError
        ``clearance`` not in (0, 12.5] (the bottom bar must keep a positive height).
    """
    c = float(clearance)
    y_bottom = CORRIDOR_CENTRE_Y - radius - c  # top edge of the bottom bar
    if not (math.isfinite(c) and 0.0 < c and y_bottom > 1.5):
        raise ConfigError(
            f"corridor_clearance: expected a number in (0, {CORRIDOR_CENTRE_Y - radius - 1.5}], "
            f"found {clearance}"
        )
    data = _paper_yaml()
    delta = c - PAPER_CLEARANCE
    upper = None
    for ob in data["obstacles"]:
        if ob["name"] == "bottom_bar":
            ob["polygon"] = [[x, y if y <= 1.0 else y_bottom] for x, y in ob["polygon"]]
        elif ob["name"] == "upper_bar":
            upper = {(float(x), float(y)) for x, y in ob["polygon"]}
            ob["polygon"] = [[x, y + delta] for x, y in ob["polygon"]]
    if upper is None:
        raise ConfigError("paper.yaml: obstacles: expected an obstacle named upper_bar")
    for key, poly in data.get("areas", {}).items():
        data["areas"][key] = [
            [x, y + delta] if (float(x), float(y)) in upper else [x, y] for x, y in poly
        ]
    if delta != 0.0:
        data["name"] = f"paper-clearance-{c:g}"
    return data


def paper_map_variant(clearance: float = PAPER_CLEARANCE) -> WorldMap:
    """The paper :class:`WorldMap` with the corridor clearance ``clearance`` (in)."""
    return WorldMap.from_dict(paper_map_data(clearance), source=f"paper map, clearance {clearance}")


# ----------------------------------------------------------------------------- the grid
def grid_cells(values: Mapping[str, Sequence[float]] | None = None) -> list[dict[str, float]]:
    """Cells that vary one knob at a time around the calibrated point.

    Parameters
    ----------
    values : mapping, optional
        Knob name → its values (default: every knob of :data:`KNOBS` with its grid). Knobs not
        named stay at their calibrated value.

    Returns
    -------
    list of dict
        The calibrated cell first, then each knob's other values in order.
    """
    grid = {k.name: k.values for k in KNOBS.values()} if values is None else dict(values)
    for name in grid:
        if name not in KNOBS:
            raise ConfigError(
                f"knob: expected one of {', '.join(KNOBS)}, found {name!r}")
    base = {k.name: k.calibrated for k in KNOBS.values()}
    cells = [dict(base)]
    for name, vals in grid.items():
        for v in vals:
            if float(v) != base[name]:
                cells.append({**base, name: float(v)})
    return cells


def _map_path(out: Path, clearance: float) -> Path:
    folder = out / "maps"
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / f"paper_clearance_{clearance:g}.yaml"
    path.write_text(yaml.safe_dump(paper_map_data(clearance), sort_keys=False), encoding="utf-8")
    return path


def cell_configs(
    cell: Mapping[str, float], index: int, map_path: Path, legs: int | None = None,
    tests: Sequence[str] = PAPER_TESTS,
) -> list[ExperimentConfig]:
    """The four tests' configs of one cell (names ``cNN-testK``)."""
    over: dict[str, Any] = {
        "map": str(Path(map_path).resolve()),
        "odometry": {"true": {"systematic": {"slope_scale": cell["floor_slope"]}}},
        "sensor": {"max_range": cell["laser_range"], "range_error": cell["range_error"]},
    }
    if legs is not None:
        over["legs"] = legs
    return [load_config(t, {**over, "name": f"c{index:02d}-{t}"}) for t in tests]


# ----------------------------------------------------------------------------- the study
RUNS_JOURNAL = "runs.jsonl"
"""Per-run journal of a study (one :class:`~experiments.sweep.RunDigest` a line)."""

SEEDS_JOURNAL = "seeds.jsonl"
"""Per-seed journal of a study: each finished seed with its runs' wall time."""


def journal_wall_seconds(out_dir: str | Path, seeds: Sequence[int]) -> float | None:
    """Total wall time journalled for ``seeds`` in ``seeds.jsonl`` (over resumed sessions).

    ``None`` when a seed has no journalled wall time.
    """
    walls = {int(r["seed"]): float(r["wall_seconds"])
             for r in read_jsonl(Path(out_dir) / SEEDS_JOURNAL)}
    if any(int(s) not in walls for s in seeds):
        return None
    return sum(walls[int(s)] for s in seeds)


def _run_seed_major(
    out: Path, configs: Sequence[ExperimentConfig], seeds: Sequence[int], *,
    scheduler: str | None, n_workers: int, processes: bool,
    progress: Callable[[int, int], None] | None, resume: bool,
) -> list[RunDigest]:
    """Every config for every seed, one seed at a time, journalled (see :func:`run_robustness`)."""
    journal, seed_journal = out / RUNS_JOURNAL, out / SEEDS_JOURNAL
    if not resume:
        journal.unlink(missing_ok=True)
        seed_journal.unlink(missing_ok=True)
    finished = {int(r["seed"]) for r in read_jsonl(seed_journal)}
    total, done = len(configs) * len(seeds), 0
    cluster = None
    if scheduler is None and any(s not in finished for s in seeds):
        cluster = local_cluster(n_workers, processes)  # one cluster for all the seeds
        scheduler = cluster.scheduler_address

    def tick(k: int, _n: int) -> None:
        if progress is not None:
            progress(done + k, total)

    digests: list[RunDigest] = []
    cache: dict[Any, Any] = {}
    try:
        for seed in seeds:
            t0 = time.perf_counter()
            ds, _ = run_sweep(configs, [seed], scheduler=scheduler, n_workers=n_workers,
                              processes=processes, progress=tick, path_cache=cache,
                              journal=journal, resume=True)
            if seed not in finished:
                append_jsonl(seed_journal, {"seed": seed, "n_runs": len(ds),
                                            "wall_seconds": time.perf_counter() - t0})
            digests += ds
            done += len(ds)
    finally:
        if cluster is not None:
            cluster.close()
    # the summary is made of the journal's records, so a resumed study and an uninterrupted
    # one summarize the same (JSON-rounded) numbers: the same seeds give the same bytes
    order = {c.name: i for i, c in enumerate(configs)}
    wanted = {(c.name, int(s)) for c in configs for s in seeds}
    kept = {(d.name, d.seed): d for d in read_journal(journal) if (d.name, d.seed) in wanted}
    if len(kept) != len(digests):
        raise ConfigError(f"{journal}: expected {len(digests)} journalled runs, found {len(kept)}")
    return sorted(kept.values(), key=lambda d: (order[d.name], d.seed))


def run_robustness(
    out_dir: str | Path,
    *,
    seeds: Sequence[int] = range(4),
    legs: int | None = None,
    values: Mapping[str, Sequence[float]] | None = None,
    scheduler: str | None = None,
    n_workers: int = 2,
    processes: bool = True,
    figures: bool = True,
    progress: Callable[[int, int], None] | None = None,
    argv: list[str] | None = None,
    resume: bool = False,
) -> dict[str, Any]:
    """Run the four tests in every cell of :func:`grid_cells` for every seed, and summarize.

    Parameters
    ----------
    out_dir : str or Path
        Output directory: ``robustness.json``, ``robustness.md``, ``robustness.png``,
        ``run.json`` (command, seeds, versions, provenance, wall time) and ``maps/`` (the map
        variants).
    seeds : sequence of int
        Seeds of every cell.
    legs : int, optional
        Override of the tests' leg count (the shipped 8).
    values : mapping, optional
        The grid (see :func:`grid_cells`).
    scheduler, n_workers, processes, progress
        As :func:`experiments.sweep.run_sweep`.
    figures : bool
        Write the heat maps.
    argv : list of str, optional
        The command line, recorded in ``run.json``.
    resume : bool
        Keep the runs already journalled in ``runs.jsonl`` (same cell, test and seed) and run
        only the others; without it the journal is started afresh.

    Returns
    -------
    dict
        The content of ``robustness.json``.

    Notes
    -----
    Nothing is lost: the runs go seed by seed (every cell and test of seed 0, then of seed 1,
    ...), each digest is appended to ``runs.jsonl`` as soon as its run finishes and each
    finished seed to ``seeds.jsonl`` with its wall time, so a killed study keeps every
    finished run, and ``--resume`` with the number of completed seeds summarizes them without
    running anything.
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    seeds = [int(s) for s in seeds]
    if not seeds:
        raise ConfigError("seeds: expected at least one seed, found none")
    t0 = time.perf_counter()
    cells = grid_cells(values)
    maps = {c: _map_path(out, c) for c in sorted({cell["corridor_clearance"] for cell in cells})}
    configs: list[ExperimentConfig] = []
    for i, cell in enumerate(cells):
        configs += cell_configs(cell, i, maps[cell["corridor_clearance"]], legs)
    digests = _run_seed_major(out, configs, seeds, scheduler=scheduler, n_workers=n_workers,
                              processes=processes, progress=progress, resume=resume)
    by_cell: dict[int, list[RunDigest]] = {}
    for d in digests:
        by_cell.setdefault(int(d.name[1:3]), []).append(d)
    base = cells[0]
    rows = []
    for i, cell in enumerate(cells):
        varied = [k for k in cell if cell[k] != base[k]]
        rows.append({"index": i, "knobs": cell, "varied": varied[0] if varied else None,
                     **cell_summary(by_cell[i])})
    data = {
        "seeds": seeds,
        "legs": legs if legs is not None else configs[0].legs,
        "design": "one knob at a time around the calibrated point",
        "holds_fraction": HOLDS_FRACTION,
        "knobs": {k.name: {"calibrated": k.calibrated, "values": list(k.values), "unit": k.unit,
                           "controls": k.controls} for k in KNOBS.values()},
        "cells": rows,
    }
    write_json(out / "robustness.json", data)
    data = json.loads(dumps(data))  # the tables and figures are made of the JSON's numbers
    atomic_write_text(out / "robustness.md", robustness_markdown(data))
    if figures:
        from .plotting import save_robustness_figure

        save_robustness_figure(out / "robustness.png", data)
    write_json(out / "run.json", {"command": argv, "seeds": seeds, "n_cells": len(cells),
                                  "n_runs": len(digests),
                                  "wall_seconds": time.perf_counter() - t0,
                                  "journal_wall_seconds": journal_wall_seconds(out, seeds),
                                  "versions": package_versions(),
                                  "provenance": provenance()})
    return data


# ----------------------------------------------------------------------------- summary
WHY = {
    "test1 never collides": "the C-estimator on path b no longer keeps the robot off the "
                            "obstacles (test 1 collided)",
    "test1 drift has no upward trend": "test 1's per-leg drift grows",
    "test2 collides": "dead reckoning on path b does not drift into an obstacle within the legs",
    "test3 collides": "the C-estimator on path a does not leave the surface within the legs: "
                      "its x drift still grows leg after leg (linearly, x is not observed), "
                      "but too slowly to reach the surface's edge, or x is observed",
    "test4 collides": "dead reckoning on path a does not drift into a bar within the legs",
}
"""Why the conclusion breaks when one of its parts fails."""


def _fmt(x: Any, nd: int = 1) -> str:
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return "–"
    return f"{x:.{nd}f}"


def knob_label(name: str, value: float) -> str:
    """``name = value unit`` (the calibrated value marked)."""
    k = KNOBS[name]
    mark = " (calibrated)" if value == k.calibrated else ""
    return f"{name} = {value:g}{(' ' + k.unit) if k.unit else ''}{mark}"


def robustness_markdown(data: Mapping[str, Any]) -> str:
    """The study's summary: claims per cell, where the conclusion holds, where and why it breaks."""
    cells = data["cells"]
    claims = list(cells[0]["claims"])
    frac = data["holds_fraction"]
    lines = [
        "# Robustness of the paper's conclusions to the calibrated knobs",
        "",
        f"{data['design'].capitalize()}; {len(data['seeds'])} seeds per cell "
        f"({data['seeds'][0]}..{data['seeds'][-1]}), {data['legs']} legs per test. Each entry is "
        f"the fraction of seeds where the claim holds; a claim *holds* in a cell at ≥ "
        f"{frac:.0%}. The calibrated cell is the shipped configuration, where the claims were "
        "made to hold: it is a check of the calibration, the other cells are the evidence.",
        "",
        "| cell | " + " | ".join(claims) + " | test 1 max drift (in) "
        "| collision leg 2 / 3 / 4 |",
        "|---|" + "---:|" * (len(claims) + 2),
    ]
    for c in cells:
        label = knob_label(c["varied"], c["knobs"][c["varied"]]) if c["varied"] else "calibrated"
        t = c["tests"]
        legs = " / ".join(_fmt(t.get(n, {}).get("mean_collision_leg")) for n in
                          ("test2", "test3", "test4"))
        lines.append(
            f"| {label} | " + " | ".join(f"{c['claims'][k]:.2f}" for k in claims)
            + f" | {_fmt(t.get('test1', {}).get('max_max_drift'))} | {legs} |"
        )
    lines += ["", "## Where the conclusion holds, and where it breaks", ""]
    explained: list[str] = []  # the parts that failed somewhere, each explained once below
    base = cells[0]
    lines.append(
        f"- Calibrated point: the conclusion holds in {base['claims'][CONCLUSION]:.0%} of seeds."
    )
    for name in KNOBS:
        row = [c for c in cells if c["varied"] in (name, None)]
        row.sort(key=lambda c: c["knobs"][name])
        if len(row) < 2:
            continue
        held = [c["knobs"][name] for c in row if c["claims"][CONCLUSION] >= frac]
        broke = [c for c in row if c["claims"][CONCLUSION] < frac]
        unit = f" {KNOBS[name].unit}" if KNOBS[name].unit else ""
        grid = ", ".join(f"{c['knobs'][name]:g}" for c in row)
        where = ", ".join(f"{v:g}" for v in held) if held else "none of them"
        text = f"- **{name}** ({grid}{unit}): holds at {where}"
        if broke:
            reasons = []
            for c in broke:
                failing = [p for p in CONCLUSION_PARTS if c["claims"].get(p, 0.0) < frac]
                explained += [p for p in failing if p not in explained]
                why = "; ".join(f"{p} in {c['claims'].get(p, 0.0):.0%} of seeds"
                                for p in failing)
                why = why or "its parts hold separately but not together on the same seeds"
                reasons.append(f"at {c['knobs'][name]:g}{unit} it breaks ({why})")
            text += "; " + "; ".join(reasons)
        lines.append(text + ".")
    if explained:
        lines += ["", "What a failing part means:", ""]
        lines += [f"- *{p}* fails: {WHY[p]}." for p in explained]
    return "\n".join(lines) + "\n"


# ----------------------------------------------------------------------------- calibration
@dataclass(frozen=True)
class Calibrated:
    """One calibrated choice of the shipped configuration.

    Attributes
    ----------
    knob : str
        What was chosen.
    value : str
        Its shipped value.
    controls : str
        What it changes.
    why : str
        Why this value (what it was chosen to produce).
    outcome : callable
        ``outcome(summary) -> str``: the measured outcome it controls, from a
        :func:`cell_summary` of the calibrated configuration over seeds.
    study : str
        The knob of the robustness study that varies it (``""``: not varied).
    """

    knob: str
    value: str
    controls: str
    why: str
    outcome: Callable[[Mapping[str, Any]], str]
    study: str = ""


def _t(summary: Mapping[str, Any], test: str, key: str) -> Any:
    return summary["tests"].get(test, {}).get(key)


def _pct(x: Any) -> str:
    return "–" if x is None else f"{x:.0%}"


def _claim(summary: Mapping[str, Any], name: str) -> str:
    return _pct(summary["claims"].get(name))


CALIBRATION: tuple[Calibrated, ...] = (
    Calibrated(
        "corridor width (paper map)", "4 in of lateral clearance on the centre line",
        "how much y drift hits a bar in area A",
        "so that dead reckoning's heading drift hits a bar mid-corridor within a few legs "
        "(test 4 collides first)",
        lambda s: (f"test 4 collides in {_pct(_t(s, 'test4', 'fraction_collided'))} of seeds, "
                   f"mean leg {_fmt(_t(s, 'test4', 'mean_collision_leg'))}; test 4 first in "
                   f"{_claim(s, 'test4 collides first')}"),
        "corridor_clearance"),
    Calibrated(
        "s and g placement (paper map)", "17 in from the left/right edges",
        "how much x drift at s or g leaves the surface (8 in)",
        "so that test 3's unobservable x drift ends the run by leaving the surface",
        lambda s: (f"test 3 collides in {_pct(_t(s, 'test3', 'fraction_collided'))} of seeds, "
                   f"mean leg {_fmt(_t(s, 'test3', 'mean_collision_leg'))}")),
    Calibrated(
        "bar end-face angles (paper map)", "22.6° (upper bar), 24.2° (undercut bottom bar)",
        "whether path a ever sees a face that bounds x",
        "so that no scan from path a constrains x, even 8 in off s or g",
        lambda s: (f"test 3 x/y drift ratio {_fmt(_t(s, 'test3', 'xy_ratio'))}; x dominates "
                   f"in {_claim(s, 'test3 drift mostly along x')} of seeds")),
    Calibrated(
        "laser range", "60 in",
        "what is in range: area B's obstacles are 73 in from path a",
        "short enough that path a sees only the corridor's x-parallel edges",
        lambda s: (f"test 3 collides in {_pct(_t(s, 'test3', 'fraction_collided'))}, x/y "
                   f"ratio {_fmt(_t(s, 'test3', 'xy_ratio'))}"),
        "laser_range"),
    Calibrated(
        "floor slope and veer (simulated odometry)",
        "slope 0.8 % toward 0.35 rad; veer 0.0001 rad/in (+0.00005 random)",
        "the systematic odometry error: x drift that does not cancel back and forth (slope), "
        "y drift mid-corridor (veer)",
        "they reproduce Table 1's character over seeds (the shipped YAML says so)",
        lambda s: (f"mean collision leg test 2 {_fmt(_t(s, 'test2', 'mean_collision_leg'))}, "
                   f"test 3 {_fmt(_t(s, 'test3', 'mean_collision_leg'))}, test 4 "
                   f"{_fmt(_t(s, 'test4', 'mean_collision_leg'))}"),
        "floor_slope"),
    Calibrated(
        "path_margin of tests 1-2", "8 in beyond the robot's radius",
        "how far the SUF path b keeps from obstacles",
        "so that test 1's small drift never reaches an obstacle",
        lambda s: (f"test 1 never collides in {_claim(s, 'test1 never collides')} of seeds; "
                   f"its max drift ≤ {_fmt(_t(s, 'test1', 'max_max_drift'))} in")),
    Calibrated(
        "waypoint window", "6 in (planning.waypoints.WaypointConfig)",
        "how many waypoints the Δε > W rule places",
        "the planner's default; the paper's planner placed 7 (path a) and 9 (path b) waypoints, "
        "this one places the counts measured (right)",
        lambda s: ", ".join(f"{k}: {v} waypoints" for k, v in s.get("waypoints", {}).items())
        or "–"),
    Calibrated(
        "laser range error bound", "±0.5 in (uniform)",
        "the strips' widths (the C-estimator's line bounds) and the laser noise",
        "a plausible figure for the sensor; the paper gives none",
        lambda s: (f"test 1 max drift ≤ {_fmt(_t(s, 'test1', 'max_max_drift'))} in; sets "
                   f"hold the true pose at {_pct(_t(s, 'test1', 'containment'))} of test 1's "
                   "waypoints"),
        "range_error"),
)
"""The calibrated choices of the shipped configuration, and the outcome each controls."""


def calibration_markdown(summary: Mapping[str, Any], seeds: Sequence[int]) -> str:
    """The calibration section of ``report.md``: each choice and its measured outcome.

    Parameters
    ----------
    summary : mapping
        :func:`cell_summary` of the shipped configuration's four tests over ``seeds`` (with
        an optional ``waypoints`` entry: path kind → number of waypoints).
    seeds : sequence of int
        The seeds it was measured on.
    """
    seeds = list(seeds)
    span = f"seeds {seeds[0]}..{seeds[-1]}" if seeds else "no seeds"
    lines = [
        "## Calibration: what was chosen so that the claims hold",
        "",
        "The paper gives neither its workspace's layout nor its sensor's or odometry's figures. "
        "The values below are ours, chosen so that the runs have Table 1's character. The claim "
        "checklist of this report is therefore **a check of the calibrated configuration, not "
        "independent evidence** for the paper's conclusions; how far from these values the "
        "conclusions keep holding is measured by `python -m experiments robustness` "
        "(`docs/robustness.md`).",
        "",
        f"Measured outcome: the four tests at the calibrated values over {len(seeds)} seeds "
        f"({span}).",
        "",
        "| calibrated knob | value | what it controls | why this value | measured outcome "
        "| varied by the robustness study |",
        "|---|---|---|---|---|---|",
    ]
    for c in CALIBRATION:
        lines.append(f"| {c.knob} | {c.value} | {c.controls} | {c.why} | {c.outcome(summary)} "
                     f"| {('`' + c.study + '`') if c.study else 'no'} |")
    return "\n".join(lines) + "\n"
