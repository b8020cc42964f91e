"""Outputs of a run: resolved config, run metadata, deterministic summary, Table-1-style tables.

Files written in a run's directory (see :func:`write_run_outputs`):

* ``config.resolved.yaml`` — the config with every default filled in;
* ``run.json`` — seed, package versions, start/end times, status (always written, also when
  the run failed: then with where and why);
* ``summary.json`` — per leg and waypoint: the true pose, the estimate and its set (centre,
  shape, orientation interval), the drift and its components; top level ``collided``,
  ``legs_completed``, ``max_drift``. Deterministic: no timings, floats rounded to
  :data:`JSON_DIGITS` significant digits, so the same seed gives a byte-identical file;
* ``timings.json`` — wall times (kept out of the summary);
* ``table.md`` / ``table.csv`` — the drift table (rows waypoint, columns leg: drift in
  inches, one decimal in ``table.md`` and whole inches in ``table.csv``; ``C`` for a
  collision, ``x`` for not reached); ``table.md`` pairs each leg's column with the paper's
  Table 1 and explains the symbols under the table.

Notes
-----
Paper: section 5, Table 1 ("drift (in inches) of the robot at each waypoint"; † marks a
collision, x a waypoint not reached). The paper's numbers are read from the shipped
transcription ``experiments/configs/paper_table1.yaml``.
"""

from __future__ import annotations

import csv
import io
import json
import math
import platform
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from importlib import metadata, resources
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from .localizers import Belief
from .persist import atomic_write_text
from .records import TrackerResult, WaypointRecord
from .tracker import leg_order

JSON_DIGITS = 10
"""Significant digits kept for floats in ``summary.json`` (determinism across platforms)."""

PACKAGES = (
    "setfusion-toolkit",
    "numpy",
    "scipy",
    "cvxpy",
    "clarabel",
    "casadi",
    "numba",
    "shapely",
    "pydantic",
    "pyyaml",
    "matplotlib",
    "dask",
    "distributed",
    "tqdm",
)
"""Packages whose versions ``run.json`` records."""

COLLISION_MARK = "C"
NOT_REACHED_MARK = "x"
REPORT_DECIMALS = 1
"""Decimals of the drift in the Markdown tables of a run and of the paper report (the CSV
keeps whole inches, the layout of the paper's transcription)."""


# ----------------------------------------------------------------------------- JSON helpers
def clean_json(value: Any, digits: int = JSON_DIGITS) -> Any:
    """Plain JSON types with floats rounded to ``digits`` significant digits (NaN/inf → null)."""
    if isinstance(value, Mapping):
        return {str(k): clean_json(v, digits) for k, v in value.items()}
    if isinstance(value, np.ndarray):
        return clean_json(value.tolist(), digits)
    if isinstance(value, list | tuple):
        return [clean_json(v, digits) for v in value]
    if isinstance(value, bool | np.bool_):
        return bool(value)
    if isinstance(value, int | np.integer):
        return int(value)
    if isinstance(value, float | np.floating):
        x = float(value)
        if not math.isfinite(x):
            return None
        return float(f"{x:.{digits}g}") + 0.0  # + 0.0 turns −0.0 into 0.0
    return value


def dumps(value: Any) -> str:
    """Deterministic JSON text (cleaned, indented, trailing newline)."""
    return json.dumps(clean_json(value), indent=2, ensure_ascii=False) + "\n"


def package_versions(names: Sequence[str] = PACKAGES) -> dict[str, str | None]:
    """Installed versions (``importlib.metadata``), ``None`` for a missing package."""
    out: dict[str, str | None] = {}
    for name in names:
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            out[name] = None
    out["python"] = platform.python_version()
    return out


# ----------------------------------------------------------------------------- summary
def _ellipse_dict(location: Any) -> dict[str, Any] | None:
    if location is None:
        return None
    axes, vectors = location.semi_axes()
    major = vectors[:, -1]
    return {
        "center": location.center,
        "shape": location.shape,
        "semi_axes": axes,
        "major_axis_angle": math.atan2(major[1], major[0]) % math.pi,
        "area": location.area,
    }


def _interval_dict(orientation: Any) -> dict[str, Any] | None:
    if orientation is None:
        return None
    return {
        "center": orientation.center,
        "halfwidth": orientation.halfwidth,
        "lo": orientation.lo,
        "hi": orientation.hi,
    }


def belief_dict(belief: Belief) -> dict[str, Any]:
    """The estimate and its set as JSON-ready data."""
    return {
        "pose": belief.pose,
        "location": _ellipse_dict(belief.location),
        "orientation": _interval_dict(belief.orientation),
    }


def record_dict(record: WaypointRecord) -> dict[str, Any]:
    """One waypoint visit as JSON-ready data (no timings)."""
    return {
        "waypoint": record.waypoint,
        "target": record.target,
        "true_pose": record.true_pose,
        "drift": record.drift,
        "drift_x": record.drift_x,
        "drift_y": record.drift_y,
        "estimate": belief_dict(record.estimated),
        "maintained": belief_dict(record.predicted),
        "inside": record.inside_estimated,
        "inside_maintained": record.inside_predicted,
        "estimation_status": record.estimation_status,
        "n_constraints": record.n_constraints,
        "n_rejected": record.n_rejected,
    }


def summary_dict(result: TrackerResult, *, name: str = "", paper_test: int | None = None,
                 seed: int | None = None) -> dict[str, Any]:
    """The deterministic summary of a run (what ``summary.json`` holds).

    Notes
    -----
    ``motions`` lists every motion the robot executed, in order
    (:class:`~experiments.records.MotionRecord`): its ``kind`` (``turn``, the turn in place
    that starts a drive command; ``drive``; ``sensing_turn``, the turn in place to a
    waypoint's sensing heading), ``leg``, ``waypoint`` and ``certificate``
    (``{"certified", "min_clearance"}`` of the command it belongs to, ``null`` without a
    monitor). A certified motion keeps the robot's disk off every obstacle and inside the
    boundary whenever the set held contained the true configuration and the odometry errors
    stayed within the declared bounds (``docs/certified_motion.md``).
    """
    legs: list[dict[str, Any]] = []
    for leg in range(1, result.legs + 1):
        recs = [record_dict(r) for r in result.records if r.leg == leg]
        legs.append(
            {
                "leg": leg,
                "direction": "s->g" if leg % 2 == 1 else "g->s",
                "completed": leg <= result.legs_completed,
                "waypoints": recs,
                "certificate": result.leg_certificate(leg),
            }
        )
    inside, total = result.containment()
    collision = None
    if result.collision is not None:
        c = result.collision
        collision = {
            "leg": c.leg,
            "waypoint": c.waypoint,
            "position": c.position,
            "true_pose": c.true_pose,
            "obstacle": c.obstacle,
        }
    drifts = result.drifts()
    return {
        "name": name,
        "paper_test": paper_test,
        "seed": seed,
        "localizer": result.localizer,
        "status": result.status,
        "reason": result.reason,
        "where": result.where,
        "collided": result.collided,
        "halted_safely": result.halted_safely,
        "legs": result.legs,
        "legs_completed": result.legs_completed,
        "max_drift": result.max_drift,
        "mean_drift": float(drifts.mean()) if drifts.size else 0.0,
        "containment": {"inside": inside, "total": total},
        "solver_fallbacks": result.solver_fallbacks,
        "collision": collision,
        "waypoints": result.waypoints,
        "legs_detail": legs,
        "motions": [m.to_dict() for m in result.motions],
    }


def timings_dict(result: TrackerResult) -> dict[str, Any]:
    """Wall times of a run (not deterministic; kept out of ``summary.json``)."""
    est = [r.estimate_seconds for r in result.records]
    return {
        "tracker_seconds": result.seconds,
        "estimations": len(est),
        "estimate_seconds_total": float(sum(est)),
        "estimate_seconds_mean": float(np.mean(est)) if est else 0.0,
        "estimate_seconds_max": float(max(est)) if est else 0.0,
        "per_waypoint": [
            {"leg": r.leg, "waypoint": r.waypoint, "estimate_seconds": r.estimate_seconds}
            for r in result.records
        ],
    }


# ----------------------------------------------------------------------------- Table 1
def round_inches(x: float) -> int:
    """Drift rounded to whole inches, halves up (the paper's table is in whole inches)."""
    return int(math.floor(x + 0.5))


def drift_table(result: TrackerResult, *, decimals: int = 0) -> list[list[str]]:
    """The Table-1-style grid: ``table[w][l]`` for waypoint w+1 and leg l+1.

    A cell holds the drift (whole inches, halves up, as the paper's table; with ``decimals``
    > 0 that many decimals), ``C`` where the robot collided (on its way to that
    waypoint), ``x`` for a waypoint not reached after a collision or a failure, and ``""``
    where the waypoint is not visited on that leg (a shared end waypoint is recorded once).
    """
    m = result.waypoints.shape[0]
    table = [["" for _ in range(result.legs)] for _ in range(m)]
    for r in result.records:
        table[r.waypoint - 1][r.leg - 1] = (str(round_inches(r.drift)) if decimals <= 0
                                            else f"{r.drift:.{decimals}f}")
    stop = result.collision
    if result.status == "completed":
        return table
    stop_leg = stop.leg if stop is not None else result.where.get("leg", 1)
    stop_wp = stop.waypoint if stop is not None else result.where.get("waypoint", 1)
    order = leg_order(m, stop_leg)
    visited_on_stop_leg = order if stop_leg == 1 else order[1:]
    after = False
    for idx in visited_on_stop_leg:
        if idx + 1 == stop_wp:
            table[idx][stop_leg - 1] = COLLISION_MARK if stop is not None else NOT_REACHED_MARK
            after = True
        elif after:
            table[idx][stop_leg - 1] = NOT_REACHED_MARK
    for leg in range(stop_leg + 1, result.legs + 1):
        for w in range(m):
            table[w][leg - 1] = NOT_REACHED_MARK
    return table


@dataclass(frozen=True)
class PaperTable:
    """One test of the paper's Table 1.

    Attributes
    ----------
    test : int
        1-4.
    path : str
        ``"a"`` or ``"b"``.
    cells : list of list of str
        ``cells[w][l]``: the paper's entry for waypoint w+1 and leg l+1 (``C`` for †).
    """

    test: int
    path: str
    cells: list[list[str]]


def paper_table1() -> dict[int, PaperTable]:
    """The paper's Table 1, read from the shipped transcription (package data)."""
    ref = resources.files("experiments") / "configs" / "paper_table1.yaml"
    data = yaml.safe_load(ref.read_text(encoding="utf-8"))
    lines = [ln for ln in data["csv"].splitlines() if ln.strip() and not ln.startswith("#")]
    rows = list(csv.reader(lines))
    header, body = rows[0], rows[1:]
    n_legs = sum(1 for h in header if h.startswith("leg"))
    tables: dict[int, PaperTable] = {}
    for row in body:
        test, path = int(row[0]), row[1]
        cells = [c.strip() for c in row[3 : 3 + n_legs]]
        if test not in tables:
            tables[test] = PaperTable(test, path, [])
        tables[test].cells.append(cells)
    return tables


TABLE_LEGEND = (
    "Drift in inches at each waypoint (rows) and leg (columns). `C`: the robot collided on "
    "its way to that waypoint; `x`: the waypoint was not reached, after a collision, a safe "
    "halt or a failure; a blank cell: the waypoint is not visited on that leg (a leg starts "
    "at the waypoint where the previous one ended, which is recorded once); `·`: the table "
    "has no such waypoint."
)
"""The symbols of the drift tables, printed under each table of a report."""

ROW_MATCH_NOTE = (
    "Rows are matched by waypoint index: this run's planner and the paper's place their "
    "waypoints differently (and may place a different number of them), so a row pairs the "
    "i-th waypoint of each path, not the same place."
)
"""How a run's table and the paper's are paired, printed under a side-by-side table."""

MISSING_MARK = "·"
"""A cell beyond the end of one of the two tables of a side-by-side grid."""


def _grid_markdown(cells: list[list[str]], n_legs: int) -> list[str]:
    lines = ["| waypoint | " + " | ".join(f"leg {i + 1}" for i in range(n_legs)) + " |"]
    lines.append("|---:|" + "---:|" * n_legs)
    for w, row in enumerate(cells):
        padded = list(row) + [""] * (n_legs - len(row))
        lines.append(f"| {w + 1} | " + " | ".join(padded) + " |")
    return lines


def _cell(table: list[list[str]], w: int, leg: int) -> str:
    """``table[w][leg]``, or :data:`MISSING_MARK` past the end of the table."""
    if w >= len(table) or leg >= len(table[w]):
        return MISSING_MARK
    return table[w][leg]


def _paired_grid_markdown(ours: list[list[str]], paper: list[list[str]],
                          n_legs: int) -> list[str]:
    """One grid whose columns pair ``this run | paper`` for every leg (rows by index)."""
    head = " | ".join(f"leg {i + 1}: this run | leg {i + 1}: paper" for i in range(n_legs))
    lines = [f"| waypoint | {head} |", "|---:|" + "---:|" * (2 * n_legs)]
    for w in range(max(len(ours), len(paper))):
        pairs = [f"{_cell(ours, w, k)} | {_cell(paper, w, k)}" for k in range(n_legs)]
        lines.append(f"| {w + 1} | " + " | ".join(pairs) + " |")
    return lines


def table_markdown(
    result: TrackerResult, *, title: str = "", paper: PaperTable | None = None,
    decimals: int = 0,
) -> str:
    """Markdown drift table of a run, side by side with the paper's with ``paper``.

    Parameters
    ----------
    result : TrackerResult
        The run.
    title : str, optional
        A ``###`` heading above the table.
    paper : PaperTable, optional
        The paper's test to show beside the run: then one grid whose columns alternate
        ``leg k: this run`` and ``leg k: paper``, rows matched by waypoint index (section 5,
        Table 1's layout); the paper's cells are shown as transcribed (whole inches).
    decimals : int, optional
        Decimals of this run's drift (0: whole inches, halves up, as the paper's table).

    Returns
    -------
    str
        The caption, the grid and, under it, :data:`TABLE_LEGEND` (and with ``paper``
        :data:`ROW_MATCH_NOTE`).
    """
    ours = drift_table(result, decimals=decimals)
    n_legs = max(result.legs, len(paper.cells[0]) if paper is not None else 0)
    lines = [f"### {title}", ""] if title else []
    m = result.waypoints.shape[0]
    if paper is None:
        lines += [f"This run ({m} waypoints):", ""]
        lines += _grid_markdown(ours, n_legs)
        lines += ["", TABLE_LEGEND]
    else:
        lines += [
            f"This run ({m} waypoints) beside the paper's Table 1, test {paper.test} "
            f"(path {paper.path}, {len(paper.cells)} waypoints):",
            "",
        ]
        lines += _paired_grid_markdown(ours, paper.cells, n_legs)
        lines += ["", TABLE_LEGEND, ROW_MATCH_NOTE]
    return "\n".join(lines) + "\n"


def table_csv(result: TrackerResult, *, test: int | str = "", path: str = "") -> str:
    """CSV drift table in the layout of the paper's transcription (test,path,waypoint,legs)."""
    table = drift_table(result)
    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")
    writer.writerow(["test", "path", "waypoint"] + [f"leg{i + 1}" for i in range(result.legs)])
    for w, row in enumerate(table):
        writer.writerow([test, path, w + 1, *row])
    return buf.getvalue()


# ----------------------------------------------------------------------------- writing
def write_json(path: Path, value: Any) -> None:
    """Write deterministic JSON, replacing ``path`` atomically."""
    atomic_write_text(path, dumps(value))


def write_run_outputs(
    out_dir: Path,
    result: TrackerResult,
    *,
    name: str,
    seed: int,
    paper_test: int | None,
    path_label: str,
    tables: bool = True,
) -> dict[str, Path]:
    """Write ``summary.json``, ``timings.json`` and the tables of a finished run."""
    out_dir.mkdir(parents=True, exist_ok=True)
    written: dict[str, Path] = {}
    summary = summary_dict(result, name=name, paper_test=paper_test, seed=seed)
    written["summary"] = out_dir / "summary.json"
    write_json(written["summary"], summary)
    written["timings"] = out_dir / "timings.json"
    write_json(written["timings"], timings_dict(result))
    if tables:
        paper = paper_table1().get(paper_test) if paper_test is not None else None
        written["table_md"] = out_dir / "table.md"
        atomic_write_text(written["table_md"],
                          table_markdown(result, title=name, paper=paper,
                                         decimals=REPORT_DECIMALS))
        written["table_csv"] = out_dir / "table.csv"
        atomic_write_text(written["table_csv"],
                          table_csv(result, test=paper_test or "", path=path_label))
    return written
