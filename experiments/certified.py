"""Certified motion over seeds and maps: the monitor and the paper's tracker, random vs adversarial.

``python -m experiments.certified --configs test5 certified_doors certified_pillars --seeds 50
--legs 2 --out runs/certified`` runs, for each config (default ``test1``: the paper's
uncertified tracker, and ``test5``: path b with the certified planner and the safety monitor;
``certified_doors`` and ``certified_pillars`` run the same on maps of other character), each
error mode (``random``, ``adversarial``) and each seed, one tracker run of ``--legs`` legs.

Written to ``--out``, as the runs finish:

* ``runs.jsonl`` — the journal: one line per finished run (config, map, mode, seed, legs,
  status, collided, halted safely, legs completed, uncertified executed motions, the least
  guaranteed clearance of an executed motion, the least clearance of the robot's disk at the
  end of its motions, where and why it stopped, the config's and the code's digests, the run's
  wall time),
  appended and flushed to disk; everything else is made from it;
* ``certified_sweep.json`` — the same rows without wall times and code digests, rewritten after
  each run;
* ``certified.json`` — one cell per (config, mode): runs, collisions, safe halts, failures, runs
  that completed all their legs (and the fraction), legs completed, uncertified motions
  executed, the least clearances, and the planned path's certification; no wall times and no
  paths, so the same seeds give the same bytes;
* ``summary.md`` — the table of ``certified.json``; ``run.json`` — the command, the resolved
  configs, seeds, legs, versions, provenance and the wall time of every session.

``--resume`` keeps the runs already journalled (same config digest, mode, seed and legs) and
runs only the others; a journal written with a different config or by other code is refused,
naming it.

Notes
-----
The claim checked (``docs/certified_motion.md``): with the errors within their declared bounds,
the configurations with the certified planner and the monitor never collide, under either
mode, and at least :data:`COMPLETE_FRACTION` of their runs complete all their legs.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import math
import sys
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from setfusion.errors import ConfigError, SetFusionError
from setfusion.world.collision import clearance

from .config import load_config
from .persist import append_jsonl, atomic_write_text, read_jsonl
from .provenance import check_code, provenance
from .report import dumps, package_versions, write_json
from .runner import Setup, prepare, simulate

__all__ = ["COMPLETE_FRACTION", "cell_summary", "cells_table", "headline", "main",
           "results_markdown", "run_one", "summary_table", "sweep"]

COMPLETE_FRACTION: float = 0.8
"""Least fraction of the runs of a certified cell that must complete all their legs."""

JOURNAL = "runs.jsonl"
"""The sweep's journal (one JSON line per finished run)."""

_JOURNAL_ONLY = ("wall_seconds", "code_digest")


def run_one(setup: Setup, seed: int, legs: int) -> dict[str, Any]:
    """One seeded run, as a JSON-ready row (without the config, map and mode)."""
    t0 = time.perf_counter()
    r = simulate(setup, seed=seed, legs=legs)
    executed = [c for c in r.certificates if c.executed]
    radius = setup.config.robot.radius
    # the robot disk's clearance at every true pose the run reached (ends of its motions)
    true_clear = float(np.min(clearance(setup.world, r.trajectory[:, :2]))) - radius
    return {
        "seed": seed,
        "status": r.status.value,
        "collided": r.collided,
        "halted_safely": r.halted_safely,
        "legs_completed": r.legs_completed,
        "legs": r.legs,
        "uncertified_executed": sum(not c.certified for c in executed),
        "min_executed_clearance": min((c.min_clearance for c in executed), default=math.nan),
        "min_true_clearance": true_clear,
        "where": dict(r.where),
        "reason": r.reason,
        "wall_seconds": time.perf_counter() - t0,
    }


def config_digest(config: Any) -> str:
    """SHA-256 of a resolved config's JSON (what a journalled run was made with)."""
    text = json.dumps(config.model_dump(mode="json"), sort_keys=True)
    return hashlib.sha256(text.encode()).hexdigest()


def _planned(setup: Setup) -> dict[str, Any]:
    """The planned path's certification (certified planner) in a cell."""
    cert = setup.path_info.get("certification")
    info: dict[str, Any] = {"n_waypoints": int(setup.waypoints.shape[0])}
    if cert is not None:
        info.update({"certified": bool(cert["certified"]), "repairs": cert.get("repairs"),
                     "min_clearance": cert.get("min_clearance"), "reason": cert["reason"]})
    return info


def sweep(configs: Sequence[str], modes: Sequence[str], seeds: Sequence[int], legs: int,
          out: Path, map_name: str | None = None, *, resume: bool = False,
          progress: Callable[[str], None] | None = None) -> list[dict[str, Any]]:
    """Every (config, mode, seed), journalled to ``out/runs.jsonl`` as the runs finish.

    Parameters
    ----------
    configs : sequence of str
        Shipped config names or config files.
    modes : sequence of {"random", "adversarial", "adversarial_declared"}
        The true odometry errors' mode.
    seeds : sequence of int
        The seeds of every (config, mode).
    legs : int
        Legs of every run.
    out : Path
        Output folder (created).
    map_name : str, optional
        Run every config on this map instead of its own.
    resume : bool
        Keep the runs of ``runs.jsonl`` made with the same resolved config, mode, seed and
        legs; without it the journal is started afresh.
    progress : callable, optional
        Told one line per finished run.

    Returns
    -------
    list of dict
        The rows (without wall times), in (config, mode, seed) order; also written to
        ``certified_sweep.json``. The per-cell summary is :func:`cell_summary`.

    Raises
    ------
    ConfigError
        A bad config, or with ``resume`` a journal line of the same config name made with a
        different resolved config.
    """
    out.mkdir(parents=True, exist_ok=True)
    journal = out / JOURNAL
    if not resume:
        journal.unlink(missing_ok=True)
    done = {(r["config"], r["mode"], int(r["seed"]), int(r["legs"])): r
            for r in read_jsonl(journal)}
    for r in done.values():
        check_code(r.get("code_digest"), journal)
    rows: list[dict[str, Any]] = []
    cells: dict[str, dict[str, Any]] = {}
    path_cache: dict[str, Any] = {}
    setups: list[tuple[str, str, Setup, str]] = []
    for name in configs:
        for mode in modes:
            over: dict[str, Any] = {"odometry": {"true": {"mode": mode}},
                                    "output": {"figures": False}}
            if map_name is not None:
                over["map"] = map_name
            cfg = load_config(name, over)
            digest = config_digest(cfg)
            for (c, m, _, _), r in done.items():
                if c == name and m == mode and r["config_digest"] != digest:
                    raise ConfigError(
                        f"--resume: {journal} has runs of {name} ({mode}) made with a "
                        f"different config (digest {r['config_digest'][:12]}, now "
                        f"{digest[:12]}); use a new --out"
                    )
            setup = prepare(cfg, path_cache=path_cache)
            setups.append((name, mode, setup, digest))
            cells[f"{name}/{mode}"] = {"map": setup.world.name, "planned": _planned(setup),
                                       "config": cfg.model_dump(mode="json")}
            write_json(out / "cells.json", cells)
    # seed by seed across the cells, so that an interrupted sweep is balanced
    by_key: dict[tuple[str, str, int], dict[str, Any]] = {}
    for seed in seeds:
        for name, mode, setup, digest in setups:
            row = done.get((name, mode, int(seed), int(legs)))
            if row is None:
                row = {"config": name, "map": setup.world.name, "mode": mode,
                       **run_one(setup, int(seed), legs), "config_digest": digest,
                       "code_digest": provenance()["code_digest"]}
                append_jsonl(journal, json.loads(dumps(row)))
                if progress is not None:
                    progress(f"{name} {mode} seed {seed}: {row['status']}, "
                             f"{row['legs_completed']}/{row['legs']} legs, "
                             f"{row['wall_seconds']:.1f} s")
            by_key[(name, mode, int(seed))] = {k: v for k, v in row.items()
                                               if k not in _JOURNAL_ONLY}
            rows = [by_key[k] for k in sorted(by_key, key=lambda k: (
                configs.index(k[0]), modes.index(k[1]), k[2]))]
            write_json(out / "certified_sweep.json", rows)
    return rows


def _least(values: Sequence[float | None]) -> float | None:
    finite = [v for v in values if v is not None and math.isfinite(v)]
    return min(finite) if finite else None


def cell_summary(rows: Sequence[dict[str, Any]],
                 cells: dict[str, dict[str, Any]] | None = None) -> list[dict[str, Any]]:
    """Per (config, mode): runs, collisions, safe halts, legs completed, least clearances.

    ``cells`` (from ``cells.json``) adds the map and the planned path's certification.
    """
    out = []
    for cfg, mode in sorted({(r["config"], r["mode"]) for r in rows},
                            key=lambda k: (k[0], k[1] != "random", k[1])):
        sel = [r for r in rows if r["config"] == cfg and r["mode"] == mode]
        n = len(sel)
        done = sum(r["legs_completed"] == r["legs"] for r in sel)
        cell = {
            "config": cfg,
            "map": sel[0].get("map"),
            "mode": mode,
            "runs": n,
            "seeds": [int(r["seed"]) for r in sel],
            "legs": sorted({int(r["legs"]) for r in sel}),
            "collided": sum(bool(r["collided"]) for r in sel),
            "halted_safely": sum(bool(r["halted_safely"]) for r in sel),
            "failed": sum(r["status"] == "failed" for r in sel),
            "all_legs_completed": done,
            "all_legs_completed_fraction": done / n,
            "legs_completed": sum(int(r["legs_completed"]) for r in sel),
            "legs_planned": sum(int(r["legs"]) for r in sel),
            "uncertified_executed": sum(int(r["uncertified_executed"]) for r in sel),
            "min_executed_clearance": _least([r["min_executed_clearance"] for r in sel]),
            "min_true_clearance": _least([r.get("min_true_clearance") for r in sel]),
            "halts": [{"seed": int(r["seed"]), "where": r.get("where"), "reason": r.get("reason")}
                      for r in sel if r["status"] != "completed"],
        }
        if cells is not None and f"{cfg}/{mode}" in cells:
            cell["planned"] = cells[f"{cfg}/{mode}"]["planned"]
        out.append(cell)
    return out


def _fmt(x: float | None) -> str:
    return "—" if x is None else f"{x:.2f}"


def cells_table(cells: Sequence[dict[str, Any]]) -> str:
    """Markdown table of :func:`cell_summary` cells (one row per config and mode)."""
    lines = ["| config | map | mode | runs | collided | halted safely | all legs completed | "
             "uncertified motions executed | least guaranteed clearance (in) | "
             "least true clearance (in) |", "|---|---|---|---|---|---|---|---|---|---|"]
    for c in cells:
        lines.append(
            f"| {c['config']} | {c['map']} | {c['mode']} | {c['runs']} | {c['collided']} "
            f"| {c['halted_safely']} | {c['all_legs_completed']} "
            f"({c['all_legs_completed_fraction']:.0%}) | {c['uncertified_executed']} "
            f"| {_fmt(c['min_executed_clearance'])} | {_fmt(c['min_true_clearance'])} |")
    return "\n".join(lines) + "\n"


def summary_table(rows: Sequence[dict[str, Any]]) -> str:
    """Markdown: per (config, mode) runs, collisions, safe halts, all legs completed, clearances."""
    return cells_table(cell_summary(rows))


def _completion_phrase(cells: Sequence[dict[str, Any]]) -> str:
    """How many runs completed all their legs; a per-cell minimum only when it says more.

    ``"all N runs completed all their legs"`` when every run did; otherwise the count and
    fraction, followed by the cell with the fewest completions when the cells differ (a
    "least in a cell" equal to the overall fraction, or of a single cell, says nothing).
    """
    runs = sum(c["runs"] for c in cells)
    done = sum(c["all_legs_completed"] for c in cells)
    if done == runs:
        return f"all {runs} runs completed all their legs"
    text = f"{done} of {runs} runs ({done / runs:.0%}) completed all their legs"
    fractions = [c["all_legs_completed_fraction"] for c in cells]
    if len(cells) > 1 and min(fractions) < max(fractions):
        worst = min(cells, key=lambda c: c["all_legs_completed_fraction"])
        text += (f", the fewest in {worst['config']} {worst['mode']}: "
                 f"{worst['all_legs_completed']} of {worst['runs']} "
                 f"({worst['all_legs_completed_fraction']:.0%})")
    return text


def headline(data: dict[str, Any]) -> str:
    """One sentence of a ``certified.json``: runs, collisions, safe halts, runs completed."""
    cells = data["cells"]
    runs = sum(c["runs"] for c in cells)
    maps = sorted({c["map"] for c in cells})
    return (f"{runs} runs ({data['seeds']} seeds × {len(data['modes'])} error modes × "
            f"{len(cells) // len(data['modes'])} configs, {data['legs']} legs each, maps "
            f"{', '.join(maps)}): {sum(c['collided'] for c in cells)} collisions, "
            f"{sum(c['halted_safely'] for c in cells)} safe halts, "
            f"{sum(c['failed'] for c in cells)} failures; {_completion_phrase(cells)}; "
            f"least guaranteed clearance of an executed motion "
            f"{_fmt(_least([c['min_executed_clearance'] for c in cells]))} in.")


def results_markdown(data: dict[str, Any]) -> str:
    """``summary.md`` of a ``certified.json``: the headline, the table, the planned paths."""
    out = [headline(data), "", cells_table(data["cells"]).rstrip("\n"), "",
           "Planned paths (certified planner, predicted sets):", ""]
    seen = set()
    for c in data["cells"]:
        p = c.get("planned")
        if p is None or c["config"] in seen:
            continue
        seen.add(c["config"])
        cert = ("certified" if p.get("certified") else f"not certified ({p.get('reason')})"
                if "certified" in p else "no certified planner")
        out.append(f"- {c['config']} ({c['map']}): {p['n_waypoints']} waypoints, {cert}, "
                   f"{p.get('repairs')} repairs, least predicted clearance "
                   f"{_fmt(p.get('min_clearance'))} in")
    stops = [(c["config"], c["mode"], h) for c in data["cells"] for h in c["halts"]]
    if stops:
        out += ["", "Runs that did not complete all their legs:", ""]
        out += [f"- {cfg} {mode} seed {h['seed']}: {h['reason']} at {h['where']}"
                for cfg, mode, h in stops]
    return "\n".join(out) + "\n"


def main(argv: Sequence[str] | None = None) -> int:
    """Command line (module docstring)."""
    p = argparse.ArgumentParser(prog="python -m experiments.certified", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--configs", nargs="+", default=["test1", "test5"])
    p.add_argument("--modes", nargs="+", default=["random", "adversarial"],
                   choices=["random", "adversarial", "adversarial_declared"])
    p.add_argument("--seeds", type=int, default=50, help="seeds 0 .. N-1")
    p.add_argument("--legs", type=int, default=8)
    p.add_argument("--map", default=None, help="run every config on this map")
    p.add_argument("--out", type=Path, default=Path("runs/certified"))
    p.add_argument("--resume", action="store_true",
                   help="keep the runs already journalled in OUT/runs.jsonl")
    p.add_argument("--quiet", action="store_true", help="no line per finished run")
    a = p.parse_args(argv)
    if a.seeds < 1 or a.legs < 1:
        print("error: --seeds and --legs: expected integers >= 1, found "
              f"{a.seeds} and {a.legs}", file=sys.stderr)
        return 2
    t0 = time.perf_counter()
    before = len(read_jsonl(a.out / JOURNAL)) if a.resume else 0
    say = None if a.quiet else (lambda line: print(line, flush=True))
    try:
        rows = sweep(a.configs, a.modes, range(a.seeds), a.legs, a.out, a.map, resume=a.resume,
                     progress=say)
    except SetFusionError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    cells = json.loads((a.out / "cells.json").read_text(encoding="utf-8"))
    write_json(a.out / "certified.json", {"legs": a.legs, "seeds": a.seeds,
                                          "modes": list(a.modes),
                                          "complete_fraction_required": COMPLETE_FRACTION,
                                          "cells": cell_summary(rows, cells)})
    data = json.loads((a.out / "certified.json").read_text(encoding="utf-8"))
    atomic_write_text(a.out / "summary.md", results_markdown(data))
    table = cells_table(data["cells"])
    previous = []
    if a.resume and (a.out / "run.json").is_file():
        previous = json.loads((a.out / "run.json").read_text(encoding="utf-8")).get(
            "sessions", [])
    new_runs = len(read_jsonl(a.out / JOURNAL)) - before
    journal_wall = sum(float(r.get("wall_seconds", 0.0)) for r in read_jsonl(a.out / JOURNAL))
    command = ["python", "-m", "experiments.certified",
               *(sys.argv[1:] if argv is None else list(argv))]
    sessions = [*previous, {"command": command, "wall_seconds": time.perf_counter() - t0,
                            "new_runs": new_runs}]
    write_json(a.out / "run.json", {
        "command": sessions[0].get("command", command),  # the session that started the sweep
        "configs": list(a.configs), "modes": list(a.modes), "seeds": a.seeds, "legs": a.legs,
        "sessions": sessions,
        "journal_run_seconds": journal_wall,
        "versions": package_versions(),
        "provenance": provenance(),
    })
    print(table, end="")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
