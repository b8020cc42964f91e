"""Certified motion over seeds: the monitor against the paper's tracker, random vs adversarial.

``python -m experiments.certified --seeds 50 --legs 8 --out runs/certified`` runs, for each
config (default ``test1``: the paper's uncertified tracker, and ``test5``: the same with the
safety monitor) and each error mode (``random``, ``adversarial``), the given seeds, and writes
``certified_sweep.json`` (one row per run: status, collided, halted_safely, legs completed,
uncertified executed motions, least executed clearance) incrementally, then ``summary.md``.

Notes
-----
The claim checked (``docs/certified_motion.md``): with the errors within their declared bounds,
the configuration with the monitor never collides, under either mode.
"""

from __future__ import annotations

import argparse
import json
import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from .config import load_config
from .runner import prepare, simulate


def run_one(setup: Any, seed: int, legs: int) -> dict[str, Any]:
    """One seeded run, as a JSON-ready row."""
    r = simulate(setup, seed=seed, legs=legs)
    executed = [c for c in r.certificates if c.executed]
    return {
        "seed": seed,
        "status": r.status.value,
        "collided": r.collided,
        "halted_safely": r.halted_safely,
        "legs_completed": r.legs_completed,
        "legs": r.legs,
        "uncertified_executed": sum(not c.certified for c in executed),
        "min_executed_clearance": min((c.min_clearance for c in executed), default=math.nan),
    }


def sweep(configs: Sequence[str], modes: Sequence[str], seeds: Sequence[int], legs: int,
          out: Path, map_name: str | None = None) -> list[dict[str, Any]]:
    """Every (config, mode, seed); rows written to ``out/certified_sweep.json`` as they come."""
    out.mkdir(parents=True, exist_ok=True)
    rows: list[dict[str, Any]] = []
    for name in configs:
        for mode in modes:
            over: dict[str, Any] = {"odometry": {"true": {"mode": mode}},
                                    "output": {"figures": False}}
            if map_name is not None:
                over["map"] = map_name
            setup = prepare(load_config(name, over))
            for seed in seeds:
                row = {"config": name, "mode": mode, **run_one(setup, seed, legs)}
                rows.append(row)
                (out / "certified_sweep.json").write_text(json.dumps(rows, indent=1))
    return rows


def summary_table(rows: Sequence[dict[str, Any]]) -> str:
    """Markdown: per (config, mode) runs, collisions, safe halts, all legs completed."""
    lines = ["| config | mode | runs | collided | halted safely | all legs completed | "
             "uncertified motions executed |", "|---|---|---|---|---|---|---|"]
    keys = sorted({(r["config"], r["mode"]) for r in rows})
    for cfg, mode in keys:
        sel = [r for r in rows if r["config"] == cfg and r["mode"] == mode]
        n = len(sel)
        coll = sum(r["collided"] for r in sel)
        halt = sum(r["halted_safely"] for r in sel)
        done = sum(r["legs_completed"] == r["legs"] for r in sel)
        unc = sum(r["uncertified_executed"] for r in sel)
        lines.append(f"| {cfg} | {mode} | {n} | {coll} | {halt} | {done} ({done / n:.0%}) "
                     f"| {unc} |")
    return "\n".join(lines) + "\n"


def main(argv: Sequence[str] | None = None) -> int:
    """Command line (module docstring)."""
    p = argparse.ArgumentParser(prog="python -m experiments.certified", description=__doc__)
    p.add_argument("--configs", nargs="+", default=["test1", "test5"])
    p.add_argument("--modes", nargs="+", default=["random", "adversarial"],
                   choices=["random", "adversarial"])
    p.add_argument("--seeds", type=int, default=50)
    p.add_argument("--legs", type=int, default=8)
    p.add_argument("--map", default=None)
    p.add_argument("--out", type=Path, default=Path("runs/certified"))
    a = p.parse_args(argv)
    rows = sweep(a.configs, a.modes, range(a.seeds), a.legs, a.out, a.map)
    table = summary_table(rows)
    (a.out / "summary.md").write_text(table)
    print(table, end="")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
