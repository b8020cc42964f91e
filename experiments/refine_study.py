"""The refinement study: convergence, acceptance and time of the CasADi refinement.

``python -m experiments refine-study --out DIR [--maps 10] [--pairs 5] [--no-paper]`` writes
``DIR/refine.md`` (the table and summary) and ``DIR/refine.json`` (the command, every row, the
summary, versions and provenance); ``benchmarks/bench_refine.py`` is the same study printed.

Cases
-----
* ``--maps`` × ``--pairs`` seeded random start/goal pairs (default 10 × 5): ``random_map``
  maps (``setfusion.world.maps.random_map``, 6 obstacles in a 200 in × 150 in room, map seed
  ``1000 + k``), the SUF field of the paper's laser on a 4 in × 4 in × 60° grid (the laser sees
  the full circle, so the field barely depends on θ), a robot of radius 9 in with the planner's
  default 2 in margin; start and goal drawn among the connected graph nodes at least 100 in apart
  (:func:`planning.suf.sample_queries`, seed ``k``), λ alternating 0 (shortest) and 1 (SUF);
* both paper paths as the experiments plan them: ``test3`` (path a), ``test1`` (path b) and
  ``test5`` (path b, certified planner: the refined waypoints must certify too), through
  :func:`experiments.runner.plan_config_path` (field from the field cache).

Each row records IPOPT's status, whether the refinement was accepted (and why not), the graph
and refined objectives ``J = length + λ ∫ f ds``, the refinement's time and the graph search's
time measured in the same call of :func:`planning.suf.plan_path`; the summary gives the
acceptance rate and the time ratio. The maps are the study's seeds (``python -m experiments
results`` re-runs the first ``K`` of them for ``--check --sample K``, with the paper paths).
"""

from __future__ import annotations

import math
import os
import statistics
import time
from pathlib import Path
from typing import Any

import numpy as np

from planning.field import GridSpec, compute_suf_field
from planning.graph import WorldCollisionChecker, build_grid_graph
from planning.suf import PlannerConfig, plan_path, sample_queries
from setfusion.errors import ConfigError
from setfusion.world.laser import paper_sensor
from setfusion.world.maps import random_map

from .persist import atomic_write_text
from .provenance import provenance
from .report import package_versions, write_json

__all__ = ["markdown", "paper_cases", "random_cases", "run_refine_study", "summarize"]

RADIUS = 9.0
SIZE = (200.0, 150.0)
MIN_DISTANCE = 100.0


def random_cases(n_maps: int, pairs: int) -> list[dict[str, Any]]:
    """Plan and refine ``pairs`` queries on each of ``n_maps`` random maps; their rows.

    Map ``k`` (seed ``1000 + k``) and its queries (seed ``k``) do not depend on ``n_maps``:
    the first ``K`` maps of a larger study are the study with ``K`` maps. Each row's ``map``
    is ``k``.
    """
    sensor = paper_sensor()
    cfg = PlannerConfig(grid=GridSpec(dx=4.0, dy=4.0, dtheta_deg=60.0))
    out = []
    for k in range(n_maps):
        world = random_map(np.random.default_rng(1000 + k), n_obstacles=6, size=SIZE)
        checker = WorldCollisionChecker(world, RADIUS)
        pc = WorldCollisionChecker(world, RADIUS + cfg.path_margin)
        suf = compute_suf_field(world, sensor, cfg.grid, cfg.prior, robot_radius=RADIUS,
                                measure=cfg.measure, use_cache=False, checker=checker)
        graph = build_grid_graph(suf.xs, suf.ys, pc, connectivity=cfg.connectivity,
                                 free=suf.free & (suf.clearance >= pc.radius),
                                 clearance=suf.clearance)
        queries = sample_queries(graph, np.random.default_rng(k), pairs,
                                 min_distance=MIN_DISTANCE)
        for j, (s, g) in enumerate(queries):
            lam = 0.0 if j % 2 == 0 else 1.0
            pp = plan_path(suf, graph, s, g, checker, lam=lam, config=cfg, plan_checker=pc)
            out.append({**_row(f"map {k} pair {j}", lam, pp), "map": k})
    return out


def paper_cases() -> list[dict[str, Any]]:
    """The paper paths as the experiments plan them (test3: path a, test1/test5: path b)."""
    from .config import load_config
    from .runner import build_sensor, load_world, plan_config_path

    out = []
    for name in ("test3", "test1", "test5"):
        cfg = load_config(name)
        _, info, pp = plan_config_path(cfg, load_world(cfg), build_sensor(cfg))
        row = _row(f"paper {name} ({'path a' if cfg.path.kind == 'shortest' else 'path b'})",
                   pp.lam, pp)
        if "certification" in info:
            row["legs_certified"] = bool(info["certification"]["certified"])
        out.append(row)
    return out


def _row(label: str, lam: float, pp: Any) -> dict[str, Any]:
    """The row of one planned path ``pp`` (its refinement record and timings)."""
    ref = pp.refinement
    return {"case": label, "lambda": lam, "status": ref.solver_status,
            "accepted": bool(ref.accepted), "certified": ref.certified,
            "graph_objective": ref.objective_before, "refined_objective": ref.objective_after,
            "gain": 1.0 - ref.objective_after / ref.objective_before,
            "refine_seconds": pp.timings["refine"], "search_seconds": pp.timings["search"],
            "iterations": ref.iterations, "rounds": ref.rounds,
            "reason": "" if ref.accepted else ref.reason}


def markdown(rows: list[dict[str, Any]], summary: dict[str, Any]) -> str:
    """The table and the summary lines."""
    lines = ["| case | λ | IPOPT status | accepted | J graph | J refined | gain | refine s | "
             "search s |", "|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        acc = "yes" if r["accepted"] else f"no: {r['reason']}"
        lines.append(f"| {r['case']} | {r['lambda']:g} | {r['status']} | {acc} | "
                     f"{r['graph_objective']:.2f} | {r['refined_objective']:.2f} | "
                     f"{100 * r['gain']:.2f} % | {r['refine_seconds']:.2f} | "
                     f"{r['search_seconds']:.3f} |")
    lines += ["", *summary["lines"]]
    return "\n".join(lines) + "\n"


def summarize(rows: list[dict[str, Any]], wall: float) -> dict[str, Any]:
    """The counts, the total times and the summary lines of ``rows`` (``wall``: seconds)."""
    rnd = [r for r in rows if r["case"].startswith("map")]
    pap = [r for r in rows if r["case"].startswith("paper")]
    ok = sum(r["accepted"] for r in rnd)
    solved = sum(r["status"] == "Solve_Succeeded" for r in rnd)
    both = sum(r["status"] == "Solve_Succeeded" and r["accepted"] for r in rnd)
    t_ref = sum(r["refine_seconds"] for r in rows)
    t_search = sum(r["search_seconds"] for r in rows)
    med = statistics.median(r["refine_seconds"] for r in rows)
    gains = [r["gain"] for r in rows if r["accepted"]]
    lines = [
        f"random_map pairs: {both}/{len(rnd)} Solve_Succeeded and accepted "
        f"({100 * both / max(1, len(rnd)):.0f} %); {ok}/{len(rnd)} accepted, {solved}/{len(rnd)} "
        "Solve_Succeeded (the other solves: Solved_To_Acceptable_Level)",
        f"paper paths: {sum(r['accepted'] for r in pap)}/{len(pap)} accepted "
        f"({', '.join(r['case'] + ': ' + r['status'] for r in pap)})",
        f"refinement time: total {t_ref:.1f} s, median {med:.2f} s per path; graph search "
        f"total {t_search:.2f} s; ratio refinement / search {t_ref / max(t_search, 1e-12):.1f}",
        f"objective gain (1 − J refined / J graph), accepted cases: median "
        f"{100 * statistics.median(gains or [math.nan]):.2f} %",
        f"wall time of the whole study: {wall:.0f} s",
    ]
    return {"random_accepted": ok, "random_solved_and_accepted": both,
            "random_cases": len(rnd), "random_solved": solved,
            "paper_accepted": sum(r["accepted"] for r in pap), "paper_cases": len(pap),
            "refine_seconds": t_ref, "search_seconds": t_search, "wall_seconds": wall,
            "lines": lines}


def run_refine_study(out: Path, *, maps: int = 10, pairs: int = 5,
                     paper: bool = True) -> dict[str, Any]:
    """Run the study of the module docstring and write ``refine.md`` and ``refine.json``.

    Returns
    -------
    dict
        The content of ``refine.json``, with ``markdown``: the text of ``refine.md``.

    Raises
    ------
    ConfigError
        ``maps`` < 0 or ``pairs`` < 1 (the option is named), or no case at all.
    """
    if maps < 0:
        raise ConfigError(f"--maps: expected an integer >= 0, found {maps}")
    if pairs < 1:
        raise ConfigError(f"--pairs: expected an integer >= 1, found {pairs}")
    if maps == 0 and not paper:
        raise ConfigError("--maps: expected >= 1 with --no-paper (no case otherwise), found 0")
    t0 = time.perf_counter()
    rows = random_cases(maps, pairs)
    if paper:
        rows += paper_cases()
    summary = summarize(rows, time.perf_counter() - t0)
    text = markdown(rows, summary)
    cmd = (f"python -m experiments refine-study --maps {maps} --pairs {pairs}"
           + ("" if paper else " --no-paper"))
    where = (f"Times are wall-clock seconds of this one run ({os.cpu_count()} cores, "
             f"shared with other jobs; CasADi {package_versions().get('casadi', '?')}); the "
             "graph-search and refinement times of each case come from the same call of "
             "`planning.suf.plan_path`.")
    page = f"# Refinement study\n\nCommand: `{cmd}`\n\n{where}\n\n{text}"
    out.mkdir(parents=True, exist_ok=True)
    atomic_write_text(out / "refine.md", page)
    payload = {"command": cmd, "arguments": {"maps": maps, "pairs": pairs, "paper": paper},
               "versions": package_versions(), "provenance": provenance(), "rows": rows,
               "summary": summary}
    write_json(out / "refine.json", payload)
    return {**payload, "markdown": page}
