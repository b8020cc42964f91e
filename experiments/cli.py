"""Command line: ``python -m experiments COMMAND ...``.

* ``run CONFIG [--out DIR] [--seed N] [--legs N] [--no-figures] [--resume] [--animate]`` — one
  experiment, written as it goes (``legs.jsonl``, one line and checkpoint per leg);
  ``--resume`` continues a killed run in ``DIR`` from its last complete leg, exactly
  (``docs/resume.md``), and refuses a journal of another config, seed or package versions;
  ``--animate`` also writes a GIF of the run (``animation.gif``);
* ``paper [--out DIR] [--legs N] [--seed N] [--no-figures]`` — the paper's four tests and a
  combined report with the four tables beside the paper's Table 1;
* ``sweep CONFIG [CONFIG ...] --seeds N [--scheduler ADDRESS] [--workers K] [--out DIR]
  [--legs N] [--resume]`` — many seeds on Dask (a ``LocalCluster`` when no address is given)
  and their aggregates; every finished seed is appended to ``DIR/runs.jsonl`` and
  ``--resume`` runs only the missing ones; ``paper`` as a CONFIG stands for the four tests;
* ``compare [CONFIG] [--out DIR] [--legs N] [--seeds N] [--resume]`` — fusion methods over whole
  runs, and set-membership vs the EKF, on CONFIG (default ``test1``), journalled run by run;
* ``fusion-compare [--out DIR] [--seed N] [--cases N] [--strips M ...] [--methods ...]
  [--no-reference] [--no-plots]`` — the fusion methods' areas, ratios to the exact ellipse and
  times on seeded random cases and the reference problems (:mod:`experiments.fusion_compare`;
  console script ``setfusion-compare``);
* ``plan CONFIG --out DIR [--no-figures]`` — plan without running: ``plan.json`` (path,
  waypoints and their reasons, refinement record) and ``plan.png`` (the field's heat map
  with the path and the waypoints);
* ``schema`` — the JSON schema of a config, with every field's description;
* ``robustness [--seeds N] [--legs N] [--out DIR] [--scheduler ADDRESS] [--workers K]
  [--resume]`` — the four tests over a grid of the calibrated knobs, and where the paper's
  conclusion holds;
* ``cache [--clear]`` — where the field and numba caches live and their sizes; ``--clear``
  deletes them;
* ``compile [--no-progress]`` — compile every kernel a run needs now (a first run otherwise
  compiles them as it reaches them; :mod:`setfusion.precompile`);
* ``map-from-log LOG --out DIR [--resolution-m M] [--split even|odd|all] [--scan-topic T
  --odom-topic T --reference-topic T]`` — the occupancy map of a CARMEN log or a ROS bag
  (``map.yaml`` + ``map.pgm`` in ROS ``map_server`` format, ``map.png``, ``map.json``;
  :mod:`experiments.logmap`);
* ``replay LOG --map MAP --out DIR [--config CFG] [--mode track|single|global]
  [--split even|odd|all] [--every K] [--baselines ekf,mcl] [--seed S] [--scan-topic T
  --odom-topic T --reference-topic T]`` — the C-estimator and the baselines over a log's scans,
  judged against its reference poses (``scans.jsonl`` as it goes, ``replay.json``,
  ``replay.md``, ``replay.png``; :mod:`experiments.replay`).

* ``refine-study [--out DIR] [--maps N] [--pairs N] [--no-paper]`` — the CasADi path
  refinement on seeded random maps and the paper paths: IPOPT status, acceptance, objective
  gain and time against the graph search (:mod:`experiments.refine_study`);
* ``results [--out DIR] [--only NAME ...] [--check] [--sample K]`` — the shipped results
  regenerated from their recorded command lines, with their provenance, or checked against a
  re-run of their first seeds (:mod:`experiments.results`).

``CONFIG`` is a shipped name (``run --help`` lists them all) or a path. A user-caused
failure (bad config or map, bad option, an ``--out`` that is a file or cannot be written, a
goal the planner cannot reach) prints one line on stderr and exits with status 2 (no
traceback); a run that fails exits 1 and prints why. ``run`` exits 0 when the run completes,
3 when the robot collides and 4 when the safety monitor halts it safely; ``paper``, ``sweep``
and the other studies exit 0 on a study that completes, whatever its runs did. A closed stdout
(``schema | head``) ends quietly with status 141.

Progress goes to stderr (``--no-progress``: none): on a terminal, tqdm bars with their totals and
ETAs; otherwise whole lines (:class:`LineProgress`, no carriage returns), one per stage and one
per leg of a run, or one at each tenth of a study's runs.

Adding a subcommand: write ``_args_NAME(parser)`` and ``_cmd_NAME(args, argv) -> int`` and
add one :class:`Command` line to :data:`COMMANDS`.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, NoReturn, TextIO

from setfusion.errors import ConfigError, SetFusionError

EXIT_OK = 0
EXIT_FAILED = 1
EXIT_CONFIG = 2
EXIT_COLLIDED = 3
"""``run``: the run finished with the robot in collision."""
EXIT_HALTED = 4
"""``run``: the safety monitor halted the robot safely before the goal."""
EXIT_BROKEN_PIPE = 141
"""stdout was closed before the output was written (``schema | head``): 128 + SIGPIPE, the
status a shell gives a command a pipe's reader has left; nothing is printed."""
RUN_EXIT = {"completed": EXIT_OK, "collided": EXIT_COLLIDED, "halted_safely": EXIT_HALTED}
COLD_COMPILE_SECONDS = 30
"""First-run compile estimate (s) for the notice: the numba compile time of a cold ``paper`` run
(empty caches, 2-core machine; ``benchmarks/bench_cold_start.py --top``), rounded up. A slower or
loaded machine takes up to about twice as long."""


class _Parser(argparse.ArgumentParser):
    """argparse with one-line errors (status 2), like a bad config."""

    def error(self, message: str) -> NoReturn:  # noqa: D102 - argparse API
        self.exit(EXIT_CONFIG, f"{self.prog}: error: {message}\n")


# ----------------------------------------------------------------------------- helpers
def _positive(value: int | None, name: str) -> None:
    if value is not None and value < 1:
        raise ConfigError(f"{name}: expected an integer >= 1, found {value}")


def output_dir(path: Path, flag: str = "--out") -> Path:
    """Create (if needed) and check an output directory, naming the option on failure.

    Raises
    ------
    ConfigError
        ``path`` is an existing file, cannot be created, or is not writable.
    """
    if path.exists() and not path.is_dir():
        raise ConfigError(f"{flag}: expected a directory, found an existing file: {path}")
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise ConfigError(
            f"{flag}: cannot create directory {path} ({exc.strerror or exc})"
        ) from None
    if not os.access(path, os.W_OK | os.X_OK):
        raise ConfigError(f"{flag}: expected a writable directory, found {path} read-only")
    return path


def _bar(enabled: bool, desc: str, unit: str, total: int | None = None):  # noqa: ANN202
    if not enabled:
        return None
    from tqdm import tqdm

    # tqdm's bar: n/total, elapsed<ETA and the rate once a total is known
    return tqdm(total=total, desc=desc, unit=unit, leave=False, file=sys.stderr)


def _seconds(t: float) -> str:
    return f"{t:.1f} s" if t < 120 else f"{t / 60:.1f} min"


class Progress:
    """A progress bar on stderr that a command feeds; nothing at all when disabled.

    A context manager: the bar is closed on exit, also when the command fails. With a total
    (given here, by :meth:`start` or by ``step(total=...)``) tqdm shows it and an ETA.
    """

    def __init__(self, enabled: bool, desc: str, unit: str, total: int | None = None) -> None:
        self.bar = _bar(enabled, desc, unit, total)

    def __enter__(self) -> Progress:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def close(self) -> None:
        """Close the bar (again: nothing)."""
        if self.bar is not None:
            self.bar.close()
            self.bar = None

    def start(self, total: int, done: int = 0) -> None:
        """Set the total, with ``done`` items already done (a resumed run), printing nothing."""
        if self.bar is None:
            return
        self.bar.total = total
        self.bar.n = self.bar.last_print_n = done
        self.bar.refresh()

    def step(self, note: str = "", *, done: int | None = None, total: int | None = None,
             key: str | None = None) -> None:
        """One more item (or ``done`` items in all, of ``total``), with a note beside the bar.

        ``key`` (the group of the item, e.g. its leg) is for :class:`LineProgress`.
        """
        del key
        if self.bar is None:
            return
        if total is not None:
            self.bar.total = total
        if done is None:
            self.bar.update(1)
        else:
            self.bar.n = done
            self.bar.refresh()
        if note:
            self.bar.set_postfix_str(note)


class LineProgress:
    """Progress as whole lines on stderr (for a log, not a terminal): no carriage returns.

    Items grouped by a ``key`` (a leg) give one line as each group ends (and one at
    :meth:`close` for the last); otherwise a line at each tenth of the total. A line reads
    ``[desc] done/total unit, elapsed, ETA ...``. The same interface as :class:`Progress`.
    """

    def __init__(self, desc: str, unit: str, total: int | None = None,
                 stream: TextIO | None = None) -> None:
        self.desc, self.unit, self.total = desc, unit, total
        self.stream = stream if stream is not None else sys.stderr
        self.done = 0
        self._said = -1
        self._first = 0  # items done before this display started (a resumed run)
        self._key: str | None = None
        self._key_said = True
        self._t0 = time.perf_counter()

    def __enter__(self) -> LineProgress:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def close(self) -> None:
        """The line of the last group, if it has not been said (each line is complete)."""
        if self._key is not None and not self._key_said:
            self._line(self._key)
            self._key_said = True

    def start(self, total: int, done: int = 0) -> None:
        """Set the total, with ``done`` items already done (a resumed run), printing nothing."""
        self.total, self.done, self._first = total, done, done
        self._said = 10 * done // total if total else -1

    def _line(self, key: str | None = None, note: str = "") -> None:
        elapsed = time.perf_counter() - self._t0
        count = f"{self.done}/{self.total}" if self.total else f"{self.done}"
        text = f"[{self.desc}]" + (f" {key}:" if key else "") + f" {count} {self.unit}, "
        text += _seconds(elapsed)
        ran = self.done - self._first
        if self.total and 0 < ran and self.done < self.total:
            text += f", ETA {_seconds(elapsed / ran * (self.total - self.done))}"
        print(text + (f" ({note})" if note else ""), file=self.stream, flush=True)

    def step(self, note: str = "", *, done: int | None = None, total: int | None = None,
             key: str | None = None) -> None:
        """One more item (or ``done`` in all, of ``total``) of group ``key``; maybe a line."""
        if total is not None:
            self.total = total
        if key is not None:
            if self._key is not None and key != self._key and not self._key_said:
                self._line(self._key)  # the previous group ended with the previous item
            if key != self._key:
                self._key, self._key_said = key, False
        self.done = self.done + 1 if done is None else done
        if key is not None or not self.total:
            return
        tenth = 10 * self.done // self.total
        if tenth > self._said:
            self._said = tenth
            self._line(note=note)


def progress_display(enabled: bool, desc: str, unit: str,
                     total: int | None = None) -> Progress | LineProgress:
    """A bar on a terminal, lines otherwise (:class:`LineProgress`), nothing when disabled."""
    if enabled and not sys.stderr.isatty():
        return LineProgress(desc, unit, total)
    return Progress(enabled, desc, unit, total)


class StageDisplay:
    """Names each stage of a run on a stream, with how long the previous one took.

    ``display(stage, detail)`` prints ``[stage] detail`` (the runner's ``on_stage``); the
    compile notice (:func:`_compile_notice`) is the first run's extra stage. Disabled
    (``--no-progress``) it prints nothing, so a failing command's stderr stays one line.
    """

    def __init__(self, stream: TextIO | None, enabled: bool = True) -> None:
        self.stream = stream if stream is not None else sys.stderr
        self.enabled = enabled
        self.current: str | None = None
        self._t0 = time.perf_counter()

    def __call__(self, stage: str, detail: str = "") -> None:
        """Enter ``stage``; say how long the previous stage took."""
        if not self.enabled:
            return
        now = time.perf_counter()
        if self.current is not None:
            print(f"[{self.current}] done in {now - self._t0:.1f} s", file=self.stream,
                  flush=True)
        self.current, self._t0 = stage, now
        print(f"[{stage}] {detail}".rstrip(), file=self.stream, flush=True)


def config_help(what: str = "") -> str:
    """``--help`` text of a CONFIG argument: every shipped config name, then "or a YAML path".

    Parameters
    ----------
    what : str
        A lead-in (``"config to compare on"``), or none.
    """
    from .config import SHIPPED_CONFIGS

    text = f"a shipped config name ({', '.join(sorted(SHIPPED_CONFIGS))}) or a YAML path"
    return f"{what}: {text}" if what else text


def _common_run_args(p: argparse.ArgumentParser, out_default: Path | None) -> None:
    p.add_argument("--out", type=Path, default=out_default, help="output directory")
    p.add_argument("--legs", type=int, default=None, help="override the config's legs")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")


# ----------------------------------------------------------------------------- run
def _args_run(p: argparse.ArgumentParser) -> None:
    p.add_argument("config", help=config_help())
    _common_run_args(p, None)
    p.add_argument("--seed", type=int, default=None, help="override the config's seed")
    p.add_argument("--no-figures", action="store_true", help="do not write figures")
    p.add_argument("--resume", action="store_true",
                   help="continue the killed run in --out from its last journalled leg "
                        "(a finished run is not repeated)")
    p.add_argument("--animate", action="store_true", help="also write animation.gif")
    _scheduler_arg(p)


def _scheduler_arg(p: argparse.ArgumentParser) -> None:
    p.add_argument("--scheduler", default=None, metavar="ADDR",
                   help="compute the field's tiles on Dask: a scheduler address, or 'local' "
                        "for a LocalCluster of 2 worker processes")


def _executor(scheduler: str | None) -> contextlib.AbstractContextManager[Any]:
    """The field's executor for ``--scheduler`` (none: in this process)."""
    if scheduler is None:
        return contextlib.nullcontext(None)
    from .sweep import dask_executor

    return dask_executor(scheduler)


def _cmd_run(args: argparse.Namespace, argv: list[str]) -> int:
    from .config import load_config
    from .runner import config_overrides, run_experiment

    _positive(args.legs, "--legs")
    cfg = load_config(args.config, config_overrides(args.seed, args.legs))
    out = output_dir(args.out if args.out is not None else Path("runs") / cfg.name)
    show = not args.no_progress
    stages = StageDisplay(sys.stderr, show)
    bar: Progress | LineProgress = Progress(False, "", "")

    def on_stage(stage: str, detail: str) -> None:
        nonlocal bar
        bar.close()  # the tracking bar ends with its stage
        stages(stage, detail)
        bar = progress_display(show and stage == "tracking", "tracking", "waypoints")

    def on_waypoint(leg: int, wp: int) -> None:
        bar.step(f"leg={leg}, waypoint={wp}", key=f"leg {leg}/{cfg.legs}")

    try:
        # off a terminal: no field bar (its stage is a line) and a line per leg
        with _executor(args.scheduler) as executor:
            outcome = run_experiment(cfg, out, progress=on_waypoint,
                                     figures=False if args.no_figures else None, argv=argv,
                                     resume=args.resume, on_stage=on_stage,
                                     field_progress=show and sys.stderr.isatty(),
                                     on_tracking=lambda total, done: bar.start(total, done),
                                     executor=executor)
    finally:
        bar.close()
        if stages.current is not None:
            stages("finished")
    r = outcome.result
    if args.animate and r is not None and outcome.setup is not None and r.records:
        from .animation import animate_run

        gif = animate_run(out / "animation.gif", outcome.setup.world, r, cfg.robot.radius,
                          title=cfg.name)
        print(f"animation: {gif}")
    if r is None:  # --resume of a finished run
        print(f"{cfg.name}: {outcome.status} (already finished, not repeated); outputs in {out}")
        return RUN_EXIT.get(outcome.status, EXIT_FAILED)
    line = (f"{cfg.name}: {outcome.status}; legs completed {r.legs_completed}/{r.legs}; "
            f"max drift {r.max_drift:.1f} in")
    if r.solver_fallbacks:
        line += f"; solver fallbacks {r.solver_fallbacks}"
    if outcome.status != "completed" and r.reason:
        where = ", ".join(f"{k} {v}" for k, v in r.where.items())
        line += f"; {r.reason}" + (f" (at {where})" if where else "")
    print(f"{line}; outputs in {out}")
    return RUN_EXIT.get(outcome.status, EXIT_FAILED)


# ----------------------------------------------------------------------------- paper
def _args_paper(p: argparse.ArgumentParser) -> None:
    _common_run_args(p, Path("runs/paper"))
    p.add_argument("--seed", type=int, default=None, help="seed of every test")
    p.add_argument("--no-figures", action="store_true", help="do not write figures")


def _cmd_paper(args: argparse.Namespace, argv: list[str]) -> int:
    from .paper import run_paper

    _positive(args.legs, "--legs")
    out = output_dir(args.out)
    with progress_display(not args.no_progress, "paper", "waypoints") as bar:
        run = run_paper(out, legs=args.legs, seed=args.seed, figures=not args.no_figures,
                        progress=lambda test, leg, wp: bar.step(
                            f"test={test}, leg={leg}, waypoint={wp}", key=f"{test} leg {leg}"),
                        argv=argv)
    for name, o in run.outcomes.items():
        r = o.result
        coll = f" (collision on leg {r.collision.leg})" if r is not None and r.collision else ""
        drift = f", max drift {r.max_drift:.1f} in" if r is not None else ""
        why = f": {r.reason}" if r is not None and o.status == "failed" else ""
        print(f"{name}: {o.status}{coll}{drift}{why}")
    held = sum(run.character.checks.values())
    print(f"paper's claims holding: {held}/{len(run.character.checks)} (a check of the "
          f"calibrated configuration, not independent evidence); report: {run.report}")
    return EXIT_OK if all(o.status != "failed" for o in run.outcomes.values()) else EXIT_FAILED


# ----------------------------------------------------------------------------- sweep
def _args_sweep(p: argparse.ArgumentParser) -> None:
    p.add_argument("configs", nargs="+",
                   help="each " + config_help() + " ('paper': tests 1-4)")
    _common_run_args(p, Path("runs/sweep"))
    p.add_argument("--seeds", type=int, required=True, help="number of seeds")
    p.add_argument("--first-seed", type=int, default=0, help="first seed")
    p.add_argument("--scheduler", default=None, help="Dask scheduler address")
    p.add_argument("--workers", type=int, default=2, help="LocalCluster workers")
    p.add_argument("--threads", action="store_true", help="LocalCluster with threads")
    p.add_argument("--resume", action="store_true",
                   help="keep the seeds already in --out/runs.jsonl, run the others")


def _cmd_sweep(args: argparse.Namespace, argv: list[str]) -> int:
    from .config import PAPER_TESTS, load_config
    from .plotting import save_sweep_figure
    from .provenance import provenance
    from .report import write_json
    from .sweep import aggregates_dict, aggregates_markdown, digests_dict, run_sweep

    _positive(args.seeds, "--seeds")
    _positive(args.legs, "--legs")
    _positive(args.workers, "--workers")
    if args.first_seed < 0:
        raise ConfigError(f"--first-seed: expected an integer >= 0, found {args.first_seed}")
    out = output_dir(args.out)
    names: list[str] = []
    for c in args.configs:
        names.extend(PAPER_TESTS if c == "paper" else [c])
    configs = [load_config(n) for n in names]
    seeds = list(range(args.first_seed, args.first_seed + args.seeds))
    with progress_display(not args.no_progress, "sweep", "runs",
                          len(configs) * len(seeds)) as bar:
        digests, aggs = run_sweep(
            configs, seeds, legs=args.legs, scheduler=args.scheduler, n_workers=args.workers,
            processes=not args.threads, progress=lambda done, total: bar.step(done=done),
            journal=out / "runs.jsonl", resume=args.resume)
    write_json(out / "sweep.json", {"seeds": seeds, "aggregates": aggregates_dict(aggs),
                                    "runs": digests_dict(digests), "command": argv,
                                    "provenance": provenance()})
    table = aggregates_markdown(aggs)
    from .persist import atomic_write_text

    atomic_write_text(out / "sweep.md", "# Sweep\n\n" + table)
    save_sweep_figure(out / "sweep.png", digests)
    print(table, end="")
    print(f"outputs in {out}")
    return EXIT_OK


# ----------------------------------------------------------------------------- compare
def _args_compare(p: argparse.ArgumentParser) -> None:
    p.add_argument("config", nargs="?", default="test1",
                   help=config_help("config to compare on (default test1)"))
    p.add_argument("--out", type=Path, default=Path("runs/compare"), help="output dir")
    p.add_argument("--legs", type=int, default=4, help="legs per run")
    p.add_argument("--seeds", type=int, default=4, help="number of seeds")
    p.add_argument("--resume", action="store_true",
                   help="keep the runs journalled in OUT/comparison.jsonl and run only the others")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")


def _cmd_compare(args: argparse.Namespace, argv: list[str]) -> int:
    from .config import load_config
    from .paper import COMPARED, NOISE_MODELS, comparison_markdown, run_comparison

    _positive(args.legs, "--legs")
    _positive(args.seeds, "--seeds")
    load_config(args.config)  # a bad config is reported before anything runs
    out = output_dir(args.out)
    with progress_display(not args.no_progress, "compare", "runs",
                  (3 + len(NOISE_MODELS) * len(COMPARED)) * args.seeds) as bar:
        data = run_comparison(out, legs=args.legs, seeds=range(args.seeds),
                              progress=bar.step, config=args.config, resume=args.resume)
    print(comparison_markdown(data), end="")
    print(f"outputs in {out}")
    return EXIT_OK


# ----------------------------------------------------------------------------- fusion-compare
def _args_fusion_compare(p: argparse.ArgumentParser) -> None:
    from setfusion.fusion.api import METHODS

    p.add_argument("--out", type=Path, default=Path("runs/fusion"),
                   help="output directory (default runs/fusion)")
    p.add_argument("--seed", type=int, default=0, help="seed of the random cases (default 0)")
    p.add_argument("--cases", type=int, default=20,
                   help="random cases per number of strips (default 20)")
    p.add_argument("--strips", type=int, nargs="+", default=[1, 2, 3, 4],
                   help="numbers of strips M (default 1 2 3 4)")
    p.add_argument("--methods", nargs="+", default=["closed_form", "sdp", "exact"],
                   choices=list(METHODS), help="methods (default closed_form sdp exact)")
    p.add_argument("--no-reference", action="store_true",
                   help="do not include the reference problems")
    p.add_argument("--no-plots", action="store_true", help="do not write figures")


def _cmd_fusion_compare(args: argparse.Namespace, argv: list[str]) -> int:
    from .fusion_compare import run_fusion_compare

    out = output_dir(args.out)
    data = run_fusion_compare(out, seed=args.seed, cases=args.cases, strips=args.strips,
                              methods=args.methods, reference=not args.no_reference,
                              plots=not args.no_plots)
    print(data["markdown"])
    print(f"\nwrote {out / 'table.md'}, {out / 'table.csv'}, {out / 'results.json'}"
          + "".join(f", {out / f}" for f in data["figures"]))
    return EXIT_OK


def fusion_compare_main() -> int:
    """The console script ``setfusion-compare``: ``python -m experiments fusion-compare``."""
    return main(["fusion-compare", *sys.argv[1:]])


# ----------------------------------------------------------------------------- plan
def _args_plan(p: argparse.ArgumentParser) -> None:
    p.add_argument("config", help=config_help() + " (path.kind shortest/suf)")
    p.add_argument("--out", type=Path, required=True, help="output directory")
    p.add_argument("--no-figures", action="store_true", help="do not write plan.png")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    _scheduler_arg(p)


def _cmd_plan(args: argparse.Namespace, argv: list[str]) -> int:
    from .config import load_config
    from .runner import plan_only

    cfg = load_config(args.config)
    out = output_dir(args.out)
    stages = StageDisplay(sys.stderr, not args.no_progress)
    with _executor(args.scheduler) as executor:
        files = plan_only(cfg, out, figure=not args.no_figures,  # the field bar: a terminal's
                          progress=not args.no_progress and sys.stderr.isatty(),
                          on_stage=stages, executor=executor)
    if stages.current is not None:
        stages("finished")
    plan = json.loads(files["plan"].read_text(encoding="utf-8"))
    line = (f"{cfg.name}: {plan['kind']} path of {plan['length']:.1f} in with "
            f"{plan['n_waypoints']} waypoints")
    if plan["kind"] == "waypoints":
        cert = plan["certification"]
        line += "; every leg certified" if cert["certified"] else f"; {cert['reason']}"
    print(f"{line}; outputs in {out}")
    return EXIT_OK


# ----------------------------------------------------------------------------- schema
def _args_schema(p: argparse.ArgumentParser) -> None:
    del p  # no options


def _cmd_schema(args: argparse.Namespace, argv: list[str]) -> int:
    from .config import config_schema

    print(json.dumps(config_schema(), indent=2, ensure_ascii=False))
    return EXIT_OK


# ----------------------------------------------------------------------------- refine-study
def _args_refine_study(p: argparse.ArgumentParser) -> None:
    p.add_argument("--out", type=Path, default=Path("runs/refine"),
                   help="output directory (default runs/refine)")
    p.add_argument("--maps", type=int, default=10, help="random maps (default 10)")
    p.add_argument("--pairs", type=int, default=5,
                   help="start/goal pairs per map (default 5)")
    p.add_argument("--no-paper", action="store_true", help="random maps only")


def _cmd_refine_study(args: argparse.Namespace, argv: list[str]) -> int:
    from .refine_study import run_refine_study

    out = output_dir(args.out)
    data = run_refine_study(out, maps=args.maps, pairs=args.pairs, paper=not args.no_paper)
    print(data["markdown"], end="")
    print(f"\nwrote {out / 'refine.md'}, {out / 'refine.json'}")
    return EXIT_OK


# ----------------------------------------------------------------------------- results
def _args_results(p: argparse.ArgumentParser) -> None:
    p.add_argument("--out", type=Path, default=Path("docs/results"),
                   help="the results folder (default docs/results)")
    p.add_argument("--only", nargs="+", default=None, metavar="NAME",
                   help="only these results (e.g. certified compare/test1)")
    p.add_argument("--check", action="store_true",
                   help="re-run the first --sample seeds of each result and compare its rows")
    p.add_argument("--sample", type=int, default=1, help="seeds re-run by --check")


def _cmd_results(args: argparse.Namespace, argv: list[str]) -> int:
    from .results import check_results, regenerate

    def say(line: str) -> None:
        print(line, file=sys.stderr, flush=True)

    if args.check:
        problems = check_results(args.out, args.sample, say=say, only=args.only)
        for line in problems:
            print(f"differs: {line}")
        if not problems:
            print(f"every result in {args.out} reproduces its first {args.sample} seed(s)")
        return EXIT_FAILED if problems else EXIT_OK
    for folder in regenerate(args.out, args.only, say=say):
        print(f"regenerated: {folder}")
    return EXIT_OK


# ----------------------------------------------------------------------------- cache
def _args_cache(p: argparse.ArgumentParser) -> None:
    p.add_argument("--clear", action="store_true", help="delete both caches' files")


def _cmd_cache(args: argparse.Namespace, argv: list[str]) -> int:
    from setfusion.caches import cache_usage, clear_caches

    usage = clear_caches() if args.clear else cache_usage()
    for line in usage.lines():
        print(("cleared " if args.clear else "") + line)
    return EXIT_OK


# ----------------------------------------------------------------------------- compile
def _args_compile(p: argparse.ArgumentParser) -> None:
    p.add_argument("--no-progress", action="store_true", help="no progress bar")


def _cmd_compile(args: argparse.Namespace, argv: list[str]) -> int:
    from setfusion.caches import numba_cache_dir
    from setfusion.precompile import compile_kernels, warmups

    t0 = time.perf_counter()
    with progress_display(not args.no_progress, "compiling kernels", "steps",
                          len(warmups())) as bar:
        failures = compile_kernels(progress=lambda name, seconds: bar.step(name))
    for line in failures:
        print(f"not compiled: {line}", file=sys.stderr)
    print(f"kernels compiled or loaded in {time.perf_counter() - t0:.1f} s; cache: "
          f"{numba_cache_dir()}")
    return EXIT_OK if not failures else EXIT_FAILED


_NOTICE_REGISTERED = False  # one listener per process, however often main() runs


def _compile_notice(command: str) -> None:
    """Say so (once, on stderr) when numba starts compiling a kernel: the first run's cost.

    Only on a terminal: a script or a test reading stderr gets exactly the one-line errors the
    CLI promises.
    """
    global _NOTICE_REGISTERED
    if command in ("cache", "compile") or _NOTICE_REGISTERED or not sys.stderr.isatty():
        return
    _NOTICE_REGISTERED = True
    import numba.core.event as numba_event

    class _FirstCompile(numba_event.Listener):
        said = False

        def on_start(self, event: numba_event.Event) -> None:
            if not self.said:
                self.said = True
                print(f"[compiling kernels] first run only, about {COLD_COMPILE_SECONDS} s "
                      "(or now: python -m experiments compile); later runs load them from the "
                      "cache", file=sys.stderr, flush=True)

        def on_end(self, event: numba_event.Event) -> None:
            """Nothing to say at the end: the notice is printed once, at the first start."""

    numba_event.register("numba:compile", _FirstCompile())


# ----------------------------------------------------------------------------- robustness
def _args_robustness(p: argparse.ArgumentParser) -> None:
    p.add_argument("--seeds", type=int, default=3, help="seeds per cell (0..N-1)")
    p.add_argument("--legs", type=int, default=None, help="legs per test (default 8)")
    p.add_argument("--out", type=Path, default=Path("runs/robustness"), help="output dir")
    p.add_argument("--scheduler", default=None, help="Dask scheduler address")
    p.add_argument("--workers", type=int, default=2, help="LocalCluster workers")
    p.add_argument("--resume", action="store_true",
                   help="keep the runs journalled in OUT/runs.jsonl and run only the others")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")


def _cmd_robustness(args: argparse.Namespace, argv: list[str]) -> int:
    from .robustness import CONCLUSION, run_robustness

    for name in ("seeds", "legs", "workers"):
        _positive(getattr(args, name), f"--{name}")
    out = output_dir(args.out)
    with progress_display(not args.no_progress, "robustness", "runs") as bar:
        data = run_robustness(out, seeds=range(args.seeds), legs=args.legs,
                              scheduler=args.scheduler, n_workers=args.workers,
                              progress=lambda done, total: bar.step(total=total), argv=argv,
                              resume=args.resume)
    for c in data["cells"]:
        label = f"{c['varied']} = {c['knobs'][c['varied']]:g}" if c["varied"] else "calibrated"
        print(f"{label}: conclusion holds in {c['claims'][CONCLUSION]:.0%} of seeds")
    print(f"outputs in {out}")
    return EXIT_OK


# ----------------------------------------------------------------------------- real logs
def _log_topic_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("--scan-topic", default="/scan", help="a bag's LaserScan topic (/scan)")
    p.add_argument("--odom-topic", default="/odom",
                   help="a bag's Odometry topic (/odom; 'none' for none)")
    p.add_argument("--reference-topic", default=None,
                   help="a bag's reference pose topic (PoseStamped or Odometry; default none)")


def _topics(args: argparse.Namespace):  # noqa: ANN202 - experiments.logmap.LogTopics
    from .logmap import LogTopics

    return LogTopics(args.scan_topic, args.odom_topic, args.reference_topic)


def _args_map_from_log(p: argparse.ArgumentParser) -> None:
    p.add_argument("log", type=Path, help="a CARMEN log (.log, .log.gz) or a ROS 1/2 bag")
    p.add_argument("--out", type=Path, required=True, help="output directory")
    p.add_argument("--resolution-m", type=float, default=0.05, help="cell size (m, 0.05)")
    p.add_argument("--split", choices=("even", "odd", "all"), default="all",
                   help="which scans (by position) make the map (all)")
    _log_topic_args(p)


def _cmd_map_from_log(args: argparse.Namespace, argv: list[str]) -> int:
    from .logmap import build_log_map

    out = output_dir(args.out)
    data = build_log_map(args.log, out, resolution_m=args.resolution_m, split=args.split,
                         topics=_topics(args), argv=argv)
    sc, size = data["scans"], data["size_cells"]
    print(f"{data['log']}: map of {size['width']} x {size['height']} cells at "
          f"{data['resolution_m']:g} m from {sc['used']} of {sc['read']} scans "
          f"(split {data['split']}) in {data['seconds']['total']:.1f} s; outputs in {out}")
    return EXIT_OK


def _percent(x: float | None) -> str:
    return "n/a" if x is None else f"{100 * x:.1f} %"


def _args_replay(p: argparse.ArgumentParser) -> None:
    p.add_argument("log", type=Path, help="a CARMEN log (.log, .log.gz) or a ROS 1/2 bag")
    p.add_argument("--map", type=Path, required=True,
                   help="the map: a ROS map_server YAML (as map-from-log writes) or a polygon map")
    p.add_argument("--out", type=Path, required=True, help="output directory")
    p.add_argument("--config", default="replay_default",
                   help="config name or YAML path (its replay section; replay_default)")
    p.add_argument("--mode", choices=("track", "single", "global"), default="track",
                   help="track (default), single or global")
    p.add_argument("--split", choices=("even", "odd", "all"), default="all",
                   help="which scans (by position) are replayed (all)")
    p.add_argument("--every", type=int, default=1, help="every K-th scan of the split (1)")
    p.add_argument("--baselines", default="ekf,mcl",
                   help="baselines beside the C-estimator: ekf,mcl (default), ekf, mcl or none")
    p.add_argument("--seed", type=int, default=None,
                   help="seed of the synthetic odometry and of MCL (default: the config's)")
    p.add_argument("--no-figures", action="store_true", help="do not write replay.png")
    p.add_argument("--no-progress", action="store_true", help="no progress display")
    _log_topic_args(p)


def _cmd_replay(args: argparse.Namespace, argv: list[str]) -> int:
    from .config import load_config
    from .replay import ReplayOptions, parse_baselines, replay_log

    options = ReplayOptions(mode=args.mode, split=args.split, every=args.every,
                            baselines=parse_baselines(args.baselines), seed=args.seed)
    cfg = load_config(args.config)
    out = output_dir(args.out)

    def notify(line: str) -> None:
        print(line, file=sys.stderr, flush=True)

    with progress_display(not args.no_progress, "replay", "scans") as bar:
        data = replay_log(args.log, args.map, out, config=cfg, options=options,
                          topics=_topics(args), argv=argv, notify=notify,
                          figure=not args.no_figures,
                          progress=lambda done, total: bar.step(done=done, total=total))
    for name, s in data["estimators"].items():
        cycle = s["cycle_ms_median"]
        line = (f"{name}: containment {_percent(s['containment'])}, informative "
                f"{_percent(s['informative'])}, median cycle "
                + ("n/a" if cycle is None else f"{cycle:.1f} ms"))
        if s["refused"]:
            line += f" (refused: {s['refused']})"
        print(line)
    sc = data["scans"]
    print(f"{data['mode']} replay of {sc['used']} scans ({sc['read']} read, split "
          f"{data['split']}), odometry {data['odometry']['source']}, in "
          f"{data['seconds']['replay']:.1f} s; outputs in {out}")
    return EXIT_OK


# ----------------------------------------------------------------------------- registry
@dataclass(frozen=True)
class Command:
    """A subcommand: its name, one-line help, argument setup and handler."""

    name: str
    help: str
    add_arguments: Callable[[argparse.ArgumentParser], None]
    run: Callable[[argparse.Namespace, list[str]], int]


COMMANDS: tuple[Command, ...] = (
    Command("run", "run one experiment config", _args_run, _cmd_run),
    Command("paper", "the paper's four tests and Table 1", _args_paper, _cmd_paper),
    Command("sweep", "many seeds on Dask, aggregated", _args_sweep, _cmd_sweep),
    Command("compare", "fusion methods; set-membership vs EKF", _args_compare, _cmd_compare),
    Command("fusion-compare", "fusion methods' accuracy on seeded cases", _args_fusion_compare,
            _cmd_fusion_compare),
    Command("plan", "plan a config's path without running it", _args_plan, _cmd_plan),
    Command("schema", "print the JSON schema of a config", _args_schema, _cmd_schema),
    Command("robustness", "the four tests over a grid of calibrated knobs", _args_robustness,
            _cmd_robustness),
    Command("refine-study", "the path refinement's convergence, acceptance and time",
            _args_refine_study, _cmd_refine_study),
    Command("results", "regenerate the shipped results, or --check them", _args_results,
            _cmd_results),
    Command("cache", "where the field and numba caches are, their sizes", _args_cache,
            _cmd_cache),
    Command("compile", "compile every kernel a run needs, now", _args_compile, _cmd_compile),
    Command("map-from-log", "an occupancy map (ROS map_server) from a laser log",
            _args_map_from_log, _cmd_map_from_log),
    Command("replay", "the estimators over a real log, against its reference poses",
            _args_replay, _cmd_replay),
)
"""Every subcommand of ``python -m experiments``, in help order."""


def build_parser() -> argparse.ArgumentParser:
    """Return the argument parser of ``python -m experiments``."""
    parser = _Parser(
        prog="python -m experiments",
        description="Bounded-error localization experiments (the paper's section 5).",
    )
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    for cmd in COMMANDS:
        cmd.add_arguments(sub.add_parser(cmd.name, help=cmd.help))
    return parser


def _silence_stdout() -> None:
    """Point stdout at ``os.devnull``, so that the exit's flush of a closed pipe is quiet.

    What the Python docs recommend for ``BrokenPipeError`` (``signal`` module, "Note on
    SIGPIPE"); a stdout without a file descriptor (a test's capture) is left alone.
    """
    try:
        fd = sys.stdout.fileno()
    except (AttributeError, OSError, ValueError):
        return
    devnull = os.open(os.devnull, os.O_WRONLY)
    os.dup2(devnull, fd)
    os.close(devnull)


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point; returns the exit status."""
    os.environ.setdefault("MPLBACKEND", "Agg")
    args_list = list(sys.argv[1:] if argv is None else argv)
    args = build_parser().parse_args(args_list)
    handlers = {cmd.name: cmd.run for cmd in COMMANDS}
    try:
        _compile_notice(args.command)
        status = handlers[args.command](args, ["python -m experiments", *args_list])
        sys.stdout.flush()  # a closed pipe fails here, not in the interpreter's exit
        return status
    except BrokenPipeError:  # stdout closed early (``schema | head``): end quietly
        _silence_stdout()
        return EXIT_BROKEN_PIPE
    except ConfigError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return EXIT_CONFIG
    except SetFusionError as exc:
        print(f"error: {type(exc).__name__}: {exc}", file=sys.stderr)
        return EXIT_FAILED
    except OSError as exc:  # writing outputs: a full disk, a path that vanished, permissions
        where = f" {exc.filename}" if exc.filename else ""
        print(f"error: cannot write{where}: {exc.strerror or exc}", file=sys.stderr)
        return EXIT_CONFIG
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130
