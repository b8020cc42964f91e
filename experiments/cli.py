"""Command line: ``python -m experiments {run,paper,sweep,compare} ...``.

* ``run CONFIG [--out DIR] [--seed N] [--legs N] [--no-figures]`` — one experiment;
* ``paper [--out DIR] [--legs N] [--seed N] [--no-figures]`` — the paper's four tests and a
  combined report with the four tables beside the paper's Table 1;
* ``sweep CONFIG [CONFIG ...] --seeds N [--scheduler ADDRESS] [--workers K] [--out DIR]
  [--legs N]`` — many seeds on Dask (a ``LocalCluster`` when no address is given) and their
  aggregates; ``paper`` as a CONFIG stands for the four tests;
* ``compare [--out DIR] [--legs N] [--seeds N]`` — fusion methods over whole runs, and
  set-membership vs the EKF;
* ``robustness [--seeds N] [--legs N] [--out DIR] [--scheduler ADDRESS] [--workers K]`` — the
  four tests over a grid of the calibrated knobs, and where the paper's conclusion holds.

``CONFIG`` is a shipped name (``test1`` ... ``test4``, ``default``) or a path. A bad config
prints one line on stderr and exits with status 2 (no traceback); a run that fails exits 1.
"""

from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import NoReturn

from setfusion.errors import ConfigError, SetFusionError

EXIT_OK = 0
EXIT_FAILED = 1
EXIT_CONFIG = 2


class _Parser(argparse.ArgumentParser):
    """argparse with one-line errors (status 2), like a bad config."""

    def error(self, message: str) -> NoReturn:  # noqa: D102 - argparse API
        self.exit(EXIT_CONFIG, f"{self.prog}: error: {message}\n")


def build_parser() -> argparse.ArgumentParser:
    """Return the argument parser of ``python -m experiments``."""
    parser = _Parser(
        prog="python -m experiments",
        description="Bounded-error localization experiments (the paper's section 5).",
    )
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)

    run = sub.add_parser("run", help="run one experiment config")
    run.add_argument("config", help="shipped config name (test1..test4, default) or YAML path")
    run.add_argument("--out", type=Path, default=None, help="output directory (runs/NAME)")
    run.add_argument("--seed", type=int, default=None, help="override the config's seed")
    run.add_argument("--legs", type=int, default=None, help="override the config's legs")
    run.add_argument("--no-figures", action="store_true", help="do not write figures")
    run.add_argument("--no-progress", action="store_true", help="no progress bar")

    paper = sub.add_parser("paper", help="the paper's four tests and Table 1")
    paper.add_argument("--out", type=Path, default=Path("runs/paper"), help="output directory")
    paper.add_argument("--legs", type=int, default=None, help="legs per test (default 8)")
    paper.add_argument("--seed", type=int, default=None, help="seed of every test")
    paper.add_argument("--no-figures", action="store_true", help="do not write figures")
    paper.add_argument("--no-progress", action="store_true", help="no progress bar")

    sweep = sub.add_parser("sweep", help="many seeds on Dask, aggregated")
    sweep.add_argument("configs", nargs="+", help="config names or paths ('paper': tests 1-4)")
    sweep.add_argument("--seeds", type=int, required=True, help="number of seeds (0..N-1)")
    sweep.add_argument("--first-seed", type=int, default=0, help="first seed")
    sweep.add_argument("--scheduler", default=None, help="Dask scheduler address")
    sweep.add_argument("--workers", type=int, default=2, help="LocalCluster workers")
    sweep.add_argument("--threads", action="store_true", help="LocalCluster with threads")
    sweep.add_argument("--legs", type=int, default=None, help="override the configs' legs")
    sweep.add_argument("--out", type=Path, default=Path("runs/sweep"), help="output directory")
    sweep.add_argument("--no-progress", action="store_true", help="no progress bar")

    compare = sub.add_parser("compare", help="fusion methods; set-membership vs EKF")
    compare.add_argument("--out", type=Path, default=Path("runs/compare"), help="output dir")
    compare.add_argument("--legs", type=int, default=4, help="legs per run")
    compare.add_argument("--seeds", type=int, default=4, help="number of seeds")
    compare.add_argument("--no-progress", action="store_true", help="no progress bar")

    robust = sub.add_parser("robustness", help="the four tests over a grid of calibrated knobs")
    robust.add_argument("--seeds", type=int, default=3, help="seeds per cell (0..N-1)")
    robust.add_argument("--legs", type=int, default=None, help="legs per test (default 8)")
    robust.add_argument("--out", type=Path, default=Path("runs/robustness"), help="output dir")
    robust.add_argument("--scheduler", default=None, help="Dask scheduler address")
    robust.add_argument("--workers", type=int, default=2, help="LocalCluster workers")
    robust.add_argument("--no-progress", action="store_true", help="no progress bar")
    return parser


def _positive(value: int | None, name: str) -> None:
    if value is not None and value < 1:
        raise ConfigError(f"{name}: expected an integer >= 1, found {value}")


def _waypoint_bar(enabled: bool, total: int, desc: str):  # noqa: ANN202 - tqdm or None
    if not enabled:
        return None
    from tqdm import tqdm

    return tqdm(total=total, desc=desc, unit="wp", leave=False, file=sys.stderr)


def _cmd_run(args: argparse.Namespace, argv: list[str]) -> int:
    from .config import load_config
    from .runner import config_overrides, run_experiment

    _positive(args.legs, "--legs")
    cfg = load_config(args.config, config_overrides(args.seed, args.legs))
    out = args.out if args.out is not None else Path("runs") / cfg.name
    bar = _waypoint_bar(not args.no_progress, 0, cfg.name)
    progress = None
    if bar is not None:

        def progress(leg: int, wp: int) -> None:
            bar.update(1)
            bar.set_postfix(leg=leg, waypoint=wp)

    try:
        outcome = run_experiment(
            cfg, out, progress=progress, figures=False if args.no_figures else None, argv=argv
        )
    finally:
        if bar is not None:
            bar.close()
    r = outcome.result
    if r is not None:
        print(
            f"{cfg.name}: {outcome.status}; legs completed {r.legs_completed}/{r.legs}; "
            f"max drift {r.max_drift:.1f} in; outputs in {out}"
        )
    return EXIT_OK if outcome.status != "failed" else EXIT_FAILED


def _cmd_paper(args: argparse.Namespace, argv: list[str]) -> int:
    from .paper import run_paper

    _positive(args.legs, "--legs")
    bar = _waypoint_bar(not args.no_progress, 0, "paper")
    progress = None
    if bar is not None:

        def progress(test: str, leg: int, wp: int) -> None:
            bar.update(1)
            bar.set_postfix(test=test, leg=leg, waypoint=wp)

    try:
        run = run_paper(
            args.out, legs=args.legs, seed=args.seed, figures=not args.no_figures,
            progress=progress, argv=argv,
        )
    finally:
        if bar is not None:
            bar.close()
    for name, o in run.outcomes.items():
        r = o.result
        coll = f" (collision on leg {r.collision.leg})" if r is not None and r.collision else ""
        drift = f", max drift {r.max_drift:.1f} in" if r is not None else ""
        print(f"{name}: {o.status}{coll}{drift}")
    held = sum(run.character.checks.values())
    print(f"paper's claims holding: {held}/{len(run.character.checks)}; report: {run.report}")
    return EXIT_OK if all(o.status != "failed" for o in run.outcomes.values()) else EXIT_FAILED


def _cmd_sweep(args: argparse.Namespace, argv: list[str]) -> int:
    from .config import PAPER_TESTS, load_config
    from .report import write_json
    from .sweep import aggregates_dict, aggregates_markdown, digests_dict, run_sweep

    _positive(args.seeds, "--seeds")
    _positive(args.legs, "--legs")
    _positive(args.workers, "--workers")
    names: list[str] = []
    for c in args.configs:
        names.extend(PAPER_TESTS if c == "paper" else [c])
    configs = [load_config(n) for n in names]
    seeds = list(range(args.first_seed, args.first_seed + args.seeds))
    bar = None
    progress = None
    if not args.no_progress:
        from tqdm import tqdm

        bar = tqdm(total=len(configs) * len(seeds), desc="sweep", unit="run", file=sys.stderr)

        def progress(done: int, total: int) -> None:
            bar.update(1)

    try:
        digests, aggs = run_sweep(
            configs, seeds, legs=args.legs, scheduler=args.scheduler, n_workers=args.workers,
            processes=not args.threads, progress=progress,
        )
    finally:
        if bar is not None:
            bar.close()
    out: Path = args.out
    out.mkdir(parents=True, exist_ok=True)
    write_json(out / "sweep.json", {"seeds": seeds, "aggregates": aggregates_dict(aggs),
                                    "runs": digests_dict(digests), "command": argv})
    table = aggregates_markdown(aggs)
    (out / "sweep.md").write_text("# Sweep\n\n" + table, encoding="utf-8")
    from .plotting import save_sweep_figure

    save_sweep_figure(out / "sweep.png", digests)
    print(table, end="")
    print(f"outputs in {out}")
    return EXIT_OK


def _cmd_compare(args: argparse.Namespace, argv: list[str]) -> int:
    from .paper import comparison_markdown, run_comparison

    _positive(args.legs, "--legs")
    _positive(args.seeds, "--seeds")
    bar = None
    progress = None
    if not args.no_progress:
        from tqdm import tqdm

        bar = tqdm(total=(3 + 3 * 6) * args.seeds, desc="compare", unit="run", file=sys.stderr)

        def progress(label: str) -> None:
            bar.update(1)
            bar.set_postfix_str(label)

    try:
        data = run_comparison(args.out, legs=args.legs, seeds=range(args.seeds),
                              progress=progress)
    finally:
        if bar is not None:
            bar.close()
    print(comparison_markdown(data), end="")
    print(f"outputs in {args.out}")
    return EXIT_OK


def _cmd_robustness(args: argparse.Namespace, argv: list[str]) -> int:
    from .robustness import CONCLUSION, run_robustness

    for name in ("seeds", "legs", "workers"):
        _positive(getattr(args, name), f"--{name}")
    bar = None
    progress = None
    if not args.no_progress:
        from tqdm import tqdm

        bar = tqdm(desc="robustness", unit="run", file=sys.stderr)

        def progress(done: int, total: int) -> None:
            bar.total = total
            bar.update(1)

    try:
        data = run_robustness(args.out, seeds=range(args.seeds), legs=args.legs,
                              scheduler=args.scheduler, n_workers=args.workers,
                              progress=progress, argv=argv)
    finally:
        if bar is not None:
            bar.close()
    for c in data["cells"]:
        label = f"{c['varied']} = {c['knobs'][c['varied']]:g}" if c["varied"] else "calibrated"
        print(f"{label}: conclusion holds in {c['claims'][CONCLUSION]:.0%} of seeds")
    print(f"outputs in {args.out}")
    return EXIT_OK


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point; returns the exit status."""
    os.environ.setdefault("MPLBACKEND", "Agg")
    args_list = list(sys.argv[1:] if argv is None else argv)
    args = build_parser().parse_args(args_list)
    commands = {"run": _cmd_run, "paper": _cmd_paper, "sweep": _cmd_sweep,
                "compare": _cmd_compare, "robustness": _cmd_robustness}
    try:
        return commands[args.command](args, ["python -m experiments", *args_list])
    except ConfigError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return EXIT_CONFIG
    except SetFusionError as exc:
        print(f"error: {type(exc).__name__}: {exc}", file=sys.stderr)
        return EXIT_FAILED
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130
