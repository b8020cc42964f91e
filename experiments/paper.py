"""The paper's four tests (section 5, Table 1) and the comparisons the paper could not make.

* :func:`run_paper` — tests 1-4 (path b / path a × C-estimator / dead reckoning), each in its
  own directory, and a combined ``report.md`` with the four drift tables beside the paper's,
  the character of the results (:func:`paper_character`) and a figure of the drift per leg;
* :func:`run_comparison` — (1) exact vs SDP vs closed-form fusion over whole runs (set
  areas, containment of the true pose, estimation time); (2) set-membership (C-estimator)
  vs the EKF baseline under bounded non-Gaussian odometry noise (uniform; biased), with the
  estimation error and how often the true pose is inside the set or the EKF's 3σ ellipse.

Notes
-----
Paper, section 5: "only the combination [of the C-estimator and the SUF path] is actually
able to move the robot back and forth s and g within a bounded drift (test 1)".
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from functools import partial
from pathlib import Path
from typing import Any

import numpy as np

from setfusion.errors import ConfigError

from .claims import Character, cell_summary, claim_text, paper_character
from .config import PAPER_TESTS, ExperimentConfig, load_config
from .localizers import BASELINES, make_localizer
from .persist import append_jsonl, atomic_write_text, read_jsonl
from .provenance import check_code, provenance
from .records import TrackerResult
from .report import REPORT_DECIMALS, clean_json, paper_table1, table_markdown, write_json
from .robustness import calibration_markdown
from .runner import PathCache, RunOutcome, prepare, run_experiment, simulate
from .sweep import RunDigest, digest


def _xy_ratio(result: TrackerResult) -> float:
    dx = sum(abs(r.drift_x) for r in result.records)
    dy = sum(abs(r.drift_y) for r in result.records)
    return dx / dy if dy > 0 else math.inf


@dataclass(frozen=True)
class PaperRun:
    """The outcome of :func:`run_paper`.

    Attributes
    ----------
    outcomes : dict of str to RunOutcome
        Per test.
    character : Character
        The paper's claims checked on these runs.
    report : Path
        The combined Markdown report.
    """

    outcomes: dict[str, RunOutcome]
    character: Character
    report: Path


def paper_configs(
    legs: int | None = None, seed: int | None = None, tests: Sequence[str] = PAPER_TESTS
) -> list[ExperimentConfig]:
    """The shipped configs of the paper's tests, with optional leg/seed overrides."""
    over: dict[str, Any] = {}
    if legs is not None:
        over["legs"] = legs
    if seed is not None:
        over["seed"] = seed
    return [load_config(t, over) for t in tests]


def run_paper(
    out_dir: str | Path,
    *,
    legs: int | None = None,
    seed: int | None = None,
    figures: bool = True,
    progress: Callable[[str, int, int], None] | None = None,
    argv: list[str] | None = None,
    calibration_seeds: int = 10,
) -> PaperRun:
    """Run the paper's four tests and write each one's outputs and a combined report.

    Parameters
    ----------
    out_dir : str or Path
        Directory; each test writes in ``out_dir/testN``.
    legs, seed : int, optional
        Overrides of the shipped configs.
    figures : bool
        Write the figures.
    progress : callable, optional
        ``progress(test, leg, waypoint)`` after every waypoint.
    argv : list of str, optional
        The command line, recorded in ``run.json``.
    calibration_seeds : int
        Seeds ``0..n-1`` on which the report's calibration section measures the outcome of
        each calibrated choice (the four tests again, without outputs; 0: no section).
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    cache: PathCache = {}
    outcomes: dict[str, RunOutcome] = {}
    for cfg in paper_configs(legs, seed):
        cb = None
        if progress is not None:
            name = cfg.name

            def cb(leg: int, wp: int, _name: str = name) -> None:
                progress(_name, leg, wp)

        outcomes[cfg.name] = run_experiment(
            cfg, out / cfg.name, path_cache=cache, progress=cb, figures=figures, argv=argv
        )
    results = {k: o.result for k, o in outcomes.items() if o.result is not None}
    character = paper_character(results)
    calibration = None
    if calibration_seeds > 0:
        calibration = calibration_summary(range(calibration_seeds), legs=legs, path_cache=cache)
        write_json(out / "calibration.json", calibration)
    report = out / "report.md"
    atomic_write_text(report, paper_report_markdown(outcomes, character, calibration))
    write_json(
        out / "character.json", {"checks": character.checks, "facts": character.facts}
    )
    if figures:
        from .plotting import save_paper_figure

        save_paper_figure(out / "drift_per_leg.png", results)
    return PaperRun(outcomes, character, report)


def calibration_summary(seeds: Sequence[int], *, legs: int | None = None,
                        path_cache: PathCache | None = None) -> dict[str, Any]:
    """The shipped tests 1-4 over ``seeds``: :func:`experiments.claims.cell_summary`.

    Also records the seeds and the number of waypoints of each path (``waypoints``).
    """
    cache = path_cache if path_cache is not None else {}
    digests: list[RunDigest] = []
    waypoints: dict[str, int] = {}
    for cfg in paper_configs(legs):
        setup = prepare(cfg, path_cache=cache)
        waypoints[f"path {'b' if cfg.path.kind == 'suf' else 'a'}"] = int(len(setup.waypoints))
        for seed in seeds:
            digests.append(digest(simulate(setup, seed=int(seed)), f"cal-{cfg.name}", seed))
    return {**cell_summary(digests), "seeds": [int(s) for s in seeds],
            "waypoints": dict(sorted(waypoints.items()))}


def paper_report_markdown(outcomes: Mapping[str, RunOutcome], character: Character,
                          calibration: Mapping[str, Any] | None = None) -> str:
    """The combined report: a summary, the calibration, the claims, and the four tables.

    ``calibration`` (:func:`calibration_summary`) gives the calibration section; the claims
    are labelled as a check of the calibrated configuration either way.
    """
    paper = paper_table1()
    lines = [
        "# The paper's experiments (section 5, Table 1), reproduced",
        "",
        "| test | path | localization | status | legs completed | collision (leg, waypoint) "
        "| max drift (in) | x/y drift ratio | true pose in set |",
        "|---|---|---|---|---:|---|---:|---:|---:|",
    ]
    for name, o in outcomes.items():
        setup = o.setup
        r = o.result
        if r is None or setup is None:
            lines.append(f"| {name} | | | {o.status} | | | | | |")
            continue
        coll = f"{r.collision.leg}, {r.collision.waypoint}" if r.collision is not None else "–"
        inside, total = r.containment()
        contain = f"{inside}/{total}" if total else "–"
        lines.append(
            f"| {name} | {setup.path_info.get('kind', '')} | {setup.config.localization.kind} "
            f"| {r.status} | {r.legs_completed} | {coll} | {r.max_drift:.1f} "
            f"| {_xy_ratio(r):.2f} | {contain} |"
        )
    if calibration is not None:
        lines += ["", calibration_markdown(calibration, calibration["seeds"]).rstrip()]
    lines += [
        "",
        "## The paper's claims, checked on this run (a check of the calibrated configuration)",
        "",
        "These checks restate the calibration above: the configuration was chosen so that they "
        "hold. They are not independent evidence; the robustness study is.",
        "",
    ]
    for claim, ok in character.checks.items():
        lines.append(f"- [{'x' if ok else ' '}] {claim_text(claim)}")
    for fact, value in character.facts.items():
        shown = f"{value:.3g}" if isinstance(value, float) else str(value)
        lines.append(f"  - {fact}: {shown}")
    lines += ["", "## Drift tables: this run beside the paper's Table 1", ""]
    for name, o in outcomes.items():
        if o.result is None or o.setup is None:
            continue
        test = o.setup.config.paper_test
        lines.append(
            table_markdown(o.result, title=f"{name} ({o.setup.config.description})",
                           paper=paper.get(test) if test else None,
                           decimals=REPORT_DECIMALS)
        )
    return "\n".join(lines) + "\n"


# ----------------------------------------------------------------------------- comparisons
def _area(belief: Any) -> float:
    area = getattr(belief, "set_area", None)  # a particle hull's own area
    if area is not None:
        return float(area)
    return float(belief.location.area) if belief.location is not None else math.nan


def run_summary(result: TrackerResult) -> dict[str, Any]:
    """Whole-run accuracy figures: error, set area, containment, estimation time."""
    err = np.array([np.hypot(*(r.true_pose[:2] - r.estimated.pose[:2])) for r in result.records])
    areas = np.array([_area(r.estimated) for r in result.records])
    inside, total = result.containment()
    times = np.array([r.estimate_seconds for r in result.records])
    return {
        "status": result.status,
        "legs_completed": result.legs_completed,
        "max_drift": result.max_drift,
        "mean_position_error": float(err.mean()) if err.size else math.nan,
        "max_position_error": float(err.max()) if err.size else math.nan,
        "mean_set_area": float(np.nanmean(areas)) if np.isfinite(areas).any() else math.nan,
        "containment": inside / total if total else None,
        "inside": inside,
        "with_set": total,
        "mean_estimate_ms": float(times.mean() * 1e3) if times.size else math.nan,
    }


NOISE_MODELS: dict[str, dict[str, Any]] = {
    "uniform": {
        "odometry": {
            "true": {
                "systematic": {
                    "distance_scale": 0.0,
                    "slope_scale": 0.0,
                    "slope_veer": 0.0,
                    "drift_per_inch": 0.0,
                    "turn_scale": 0.0,
                }
            }
        }
    },
    "biased": {},
    "biased+sensor": {"sensor": {"range_error": 0.1, "range_bias": 0.4}},
    "adversarial": {"odometry": {"true": {"mode": "adversarial"}}},
}
"""Noise scenarios of the baseline comparison, all within the declared bounds: ``uniform``
(zero-mean uniform odometry noise, the shipped random part only), ``biased`` (the shipped
odometry: floor-slope and drift biases plus the uniform part), ``biased+sensor`` (also a
laser range bias of 0.4 in with ±0.1 in of uniform noise: the same declared bound of 0.5 in,
but every beam reads long — the adversarial case for a filter that reads the bound as
zero-mean noise), ``adversarial`` (each motion's odometry error is the corner of the declared
error box that brings the robot closest to an obstacle, see
:func:`experiments.robot.adversarial_errors`; laser noise as shipped)."""

NOISE_DEFINITIONS: dict[str, str] = {
    "uniform": "zero-mean uniform odometry errors within the declared bounds (the shipped "
               "random part only, no systematic bias); laser noise as shipped",
    "biased": "the shipped odometry: floor-slope and heading-drift biases plus the uniform "
              "part, all within the declared bounds; laser noise as shipped",
    "biased+sensor": "the biased odometry, and every laser range reads long: a bias of "
                     "0.4 in plus ±0.1 in of uniform noise (the same declared 0.5 in bound, "
                     "but not zero-mean)",
    "adversarial": "each motion's odometry error is the corner of the true error box (the "
                   "systematic part ± the random half-widths, within the declared bounds) "
                   "that brings the robot closest to an obstacle anywhere along the motion; "
                   "laser noise as shipped",
}
"""What each scenario of :data:`NOISE_MODELS` does, printed where a comparison shows it."""


COMPARED = ("c_estimator", "c_estimator/plain", "ekf/plain", "ekf/prior", "mcl",
            "dead_reckoning")
"""Localizers of the baseline comparison (see :data:`experiments.localizers.BASELINES`)."""


def run_comparison(
    out_dir: str | Path,
    *,
    legs: int = 4,
    seeds: Sequence[int] = (0, 1, 2, 3),
    methods: Sequence[str] = ("closed_form", "sdp", "exact"),
    localizers: Sequence[str] = COMPARED,
    progress: Callable[[str], None] | None = None,
    config: str | Path = "test1",
    resume: bool = False,
    noises: Sequence[str] | None = None,
) -> dict[str, Any]:
    """Fusion methods over whole runs, and set-membership vs the baselines under bounded noise.

    Both comparisons run ``config`` (a shipped name or a path; default the test 1 setting,
    path b, where the estimator has full constraints at most waypoints). Every localizer of a
    noise scenario runs on the same seeds, hence the same true odometry errors and laser noise
    draws while their paths coincide.

    Each finished run is appended to ``OUT/comparison.jsonl`` at once, after a first line that
    records the comparison's parameters, so a killed comparison keeps every finished run; with
    ``resume=True`` the runs already journalled are kept and only the others run (the journal
    must record the same parameters).

    ``noises`` selects scenarios of :data:`NOISE_MODELS` (default all).

    Returns
    -------
    dict
        ``{"fusion": {method: {seed: summary}}, "baselines": {noise: {localizer: {seed:
        summary}}}, "prior_knowledge": {localizer: text}}``; also written to
        ``comparison.json`` and ``comparison.md`` in ``out_dir``.

    Raises
    ------
    ConfigError
        ``resume`` with a journal of other parameters, or written by other code
        (:class:`~experiments.provenance.ResumeError`).
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    journal = out / "comparison.jsonl"
    scenarios = list(NOISE_MODELS) if noises is None else list(noises)
    unknown = [n for n in scenarios if n not in NOISE_MODELS]
    if unknown:
        raise ConfigError(f"noises: expected names from {list(NOISE_MODELS)}, found {unknown}")
    header = {"part": "header", "config": str(config), "legs": int(legs),
              "methods": list(methods), "localizers": list(localizers), "noise": scenarios}
    done: dict[tuple[str, str, str, int], Any] = {}
    if resume and journal.is_file():
        records = read_jsonl(journal)
        if records:
            found = dict(records[0])
            check_code(found.pop("provenance", {}).get("code_digest"), journal)
            if found != header:
                raise ConfigError(
                    f"--resume: expected a journal of {header}, found {found} in {journal}")
        for r in records[1:]:
            done[(r["part"], r["group"], r["kind"], int(r["seed"]))] = r["summary"]
    else:
        journal.unlink(missing_ok=True)
    if not journal.is_file() or journal.stat().st_size == 0:
        append_jsonl(journal, {**header, "provenance": provenance()})

    def run_once(part: str, group: str, kind: str, seed: int,
                 run: Callable[[], Any]) -> Any:
        key = (part, group, kind, int(seed))
        if key not in done:
            done[key] = clean_json(run_summary(run()))
            append_jsonl(journal, {"part": part, "group": group, "kind": kind,
                                   "seed": int(seed), "summary": done[key]})
        return done[key]

    cache: PathCache = {}
    fusion: dict[str, dict[int, Any]] = {}
    for method in methods:
        fusion[method] = {}
        cfg = load_config(config, {"legs": legs, "localization": {"fusion": method},
                                    "name": f"fusion-{method}"})
        setup = prepare(cfg, path_cache=cache)
        for seed in seeds:
            if progress is not None:
                progress(f"fusion {method} seed {seed}")
            fusion[method][int(seed)] = run_once(
                "fusion", method, method, seed, partial(simulate, setup, seed=seed))
    base: dict[str, dict[str, dict[int, Any]]] = {}
    for noise in scenarios:
        base[noise] = {}
        cfg = load_config(config, {**NOISE_MODELS[noise], "legs": legs, "name": f"{noise}"})
        setup = prepare(cfg, path_cache=cache)
        for kind in localizers:
            base[noise][kind] = {}
            for seed in seeds:
                if progress is not None:
                    progress(f"{noise} noise, {kind}, seed {seed}")
                base[noise][kind][int(seed)] = run_once(
                    "baselines", noise, kind, seed, partial(_baseline_run, setup, kind, seed))
    data = {"provenance": provenance(), "config": str(config), "legs": legs,
            "seeds": list(seeds), "fusion": fusion,
            "baselines": base,
            "prior_knowledge": {k: BASELINES[k] for k in localizers}}
    write_json(out / "comparison.json", data)
    atomic_write_text(out / "comparison.md", comparison_markdown(data))
    return data


def _baseline_run(setup: Any, kind: str, seed: int) -> TrackerResult:
    """One run of ``setup`` with the baseline localizer ``kind``, seeded by ``seed``."""
    return simulate(setup, seed=seed, localizer=make_localizer(setup, kind, seed=int(seed)))


def _mean(rows: Mapping[int, Mapping[str, Any]], key: str, stat: Any = np.mean) -> float:
    """``stat`` (mean) over the runs of their finite ``key``.

    Cycle times take the median: a run's mean cycle time includes the numba compilation of
    the first run in a process, an outlier that a mean over the runs would carry.
    """
    vals = [float(r[key]) for r in rows.values() if r.get(key) is not None]
    vals = [v for v in vals if math.isfinite(v)]
    return float(stat(vals)) if vals else math.nan


def _containment(rows: Mapping[int, Mapping[str, Any]]) -> str:
    inside = sum(int(r["inside"]) for r in rows.values())
    total = sum(int(r["with_set"]) for r in rows.values())
    return f"{inside}/{total} ({inside / total:.0%})" if total else "–"


def comparison_markdown(data: Mapping[str, Any]) -> str:
    """Markdown tables of :func:`run_comparison`'s results."""
    lines = [
        "# Comparisons the paper could not make",
        "",
        f"Config `{data.get('config', 'test1')}`, {data['legs']} legs, seeds {data['seeds']}. "
        "Every localizer of a noise scenario runs on the same seeds, so the same odometry "
        "errors and laser draws while their paths coincide. Times are each run's mean time per "
        "cycle, median over the runs (the first run in a process also compiles the numba "
        "kernels).",
        "",
        "## Fusion method over whole runs",
        "",
        "| method | mean set area (in²) | true pose in set | mean error (in) | max drift (in) "
        "| estimation (ms/cycle, median run) |",
        "|---|---:|---:|---:|---:|---:|",
    ]
    for method, rows in data["fusion"].items():
        lines.append(
            f"| {method} | {_mean(rows, 'mean_set_area'):.2f} | {_containment(rows)} "
            f"| {_mean(rows, 'mean_position_error'):.2f} | {_mean(rows, 'max_drift'):.2f} "
            f"| {_mean(rows, 'mean_estimate_ms', np.median):.1f} |"
        )
    lines += [
        "",
        "## Set-membership (C-estimator) vs the EKF and a particle filter under bounded noise",
        "",
        "Prior knowledge of each localizer:",
        "",
    ]
    for kind, text in data["prior_knowledge"].items():
        lines.append(f"- `{kind}`: {text}")
    lines += [
        "",
        "Noise scenarios (the `noise` column), all within the declared error bounds:",
        "",
        *[f"- `{noise}`: {NOISE_DEFINITIONS.get(noise, 'not defined by this version')}"
          for noise in data["baselines"]],
        "",
        "Estimator set: the C-estimator's consensus X̂; the EKF's 3σ ellipse × 3σ heading "
        "interval; the particle filter's hull of the particles × the arc of their headings "
        "(no guarantee: a miss is counted). Dead reckoning corrects nothing: its maintained "
        "odometric set is sound by construction and is shown in its own column.",
        "",
        "| noise | localizer | mean error (in) | max error (in) | mean set area (in²) "
        "| estimator set holds true pose | odometric set holds true pose | max drift (in) "
        "| cycle (ms, median run) |",
        "|---|---|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for noise, by_kind in data["baselines"].items():
        for kind, rows in by_kind.items():
            dead = kind == "dead_reckoning"
            est_col = "–" if dead else _containment(rows)
            odo_col = _containment(rows) if dead else "–"
            cycle = "–" if dead else f"{_mean(rows, 'mean_estimate_ms', np.median):.1f}"
            lines.append(
                f"| {noise} | {kind} | {_mean(rows, 'mean_position_error'):.2f} "
                f"| {_mean(rows, 'max_position_error'):.2f} | {_mean(rows, 'mean_set_area'):.2f} "
                f"| {est_col} | {odo_col} | {_mean(rows, 'max_drift'):.2f} | {cycle} |"
            )
    misses = {f"{noise} / {kind}": sum(int(r["with_set"]) - int(r["inside"])
                                       for r in rows.values())
              for noise, by_kind in data["baselines"].items()
              for kind, rows in by_kind.items() if kind != "dead_reckoning"}
    lines += ["", "Waypoints where the estimator's set missed the true pose: "
              + ", ".join(f"{k}: {v}" for k, v in misses.items()) + "."]
    return "\n".join(lines) + "\n"
