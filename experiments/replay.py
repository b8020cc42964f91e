"""Replaying a real laser log through the estimators: ``python -m experiments replay``.

``replay LOG --map MAP --out DIR`` reads a log (:func:`experiments.logmap.read_replay_log`),
a map (a ROS ``map_server`` map, as ``map-from-log`` writes it, or a polygon map) and a config
(its ``replay`` section, :class:`experiments.config.ReplayConfig`, and its ``localization``
section for the estimators' settings), and runs the C-estimator and the baselines (the EKF and
MCL) over the same scans, each through its adapter of :mod:`experiments.localizers` (the ones
the path tracker uses). On a ROS map it also runs the beam-set estimator
(:mod:`setfusion.estimator.beams`, settings ``replay.beams``; lane ``beam_set``), which works on
the map's grid rather than its line map: ``ε_map`` = the distance field's seed gap +
``replay.beams.map_error_m``, recorded under ``declared_bounds.beam_set``.

**Scans.** The scans of the split (``even``, ``odd`` or ``all``, by position in the log), then
every K-th of them (``--every``), are the scans *used*; each gets one record in
``scans.jsonl``, written as it goes, whatever happens to it.

**The sensor.** One :class:`~setfusion.world.laser.LaserSensor` per log: the log's bearings,
mount and range limits (every used scan must share them), with the declared bounds
``ε_ρ = range_error_m + ε_map`` (the laser's specification plus the map's error, in inches) and
``ε_β = bearing_error_deg``. A ROS map is read as a line map
(:func:`setfusion.world.linemap.grid_line_map`, settings ``replay.map``) and ``ε_map`` is its
computed error ε; a polygon map is taken as exact (``ε_map = 0``).

**Odometry.** When the log's odometry equals its reference poses
(:attr:`setfusion.io.LaserLog.odometry_is_reference`: a corrected log holds no raw odometry),
one line says so and the odometry is synthetic: the reference poses of the used scans with
seeded errors inside the declared increment bounds
(:func:`setfusion.world.odometry.synthetic_odometry`, seed ``--seed``), ``odometry.source:
synthetic``. Otherwise it is the log's odometry at each scan (``source: log``). The motion
between two used scans is the increment ``u = o_{k−1}⁻¹ ⊕ o_k`` between their odometry poses
(a scan without odometry is skipped, and the next increment spans it).

**Modes.**

* ``single``: each scan alone, from the prior of ``replay.prior`` (a disk of ``radius`` and
  ``± heading_halfwidth_deg``) around its reference pose;
* ``track``: from that prior at the first scan with a reference pose (and odometry), then
  along the log: ``predict`` over each increment, ``correct`` with each scan;
* ``global``: the used scans split into ``replay.global_mode.starts`` consecutive stretches
  (at most one per scan), each started from the whole free space with unknown heading
  (:class:`~experiments.localizers.GlobalPrior`: an ellipse holding the map's free space × the
  whole circle) and tracked to the next start. A localizer with ``initial_global``
  (:class:`~experiments.localizers.GlobalLocalizer`) starts from what it gives; one without it
  reports the prior itself at every scan of the stretch (status ``prior``).

**Measures** (one summary S per estimator in ``replay.json``; the *evaluated* scans are those
where the estimator gave a set):

* ``containment``: the fraction of the evaluated scans with a reference pose whose reference
  lies in the set: the location set and the heading interval (the EKF's 3σ sets, MCL's
  particle hull and heading arc, as :meth:`experiments.localizers.Belief.contains`);
* ``informative``: the fraction of the evaluated scans whose location set has a largest
  semi-axis ≤ :data:`INFORMATIVE_SEMI_AXIS_IN` (``track``, ``global``), or an area ≤
  :data:`INFORMATIVE_AREA_FRACTION` of the prior's (``single``; MCL's hull area);
* the median and 95th percentile of the largest semi-axis (MCL: of its particles' 3σ
  ellipse), the median heading half-width, the median distance from the set's centre to the
  reference, the median cycle time (``initial`` or ``predict``, and ``correct``), the longest
  run of consecutive used scans without an informative set, and the count of each status;
* in ``global`` mode, per start: the first informative set within ``window`` scans of the start
  *converges* if it holds the reference and *converges without the reference* otherwise
  (``median_scans_to_converge`` counts the start's scan as 1); and
  ``informative_without_reference`` counts the starts with an informative set that misses the
  reference at any scan of their stretch, within the window or after it.

``containment`` and the convergence counts are null where the log has no reference pose.
An estimator that refuses the log (a layout or a motion it does not take: the toolkit's
``ValidationError`` or ``ConfigError`` from its adapter) is reported as ``refused`` from that
scan on, with the reason; the others go on.

**Bad input** (:class:`~setfusion.errors.ConfigError`, one line, exit status 2 in the CLI): a
file that is none of the formats, a bag without the topics, a map that does not cover the
log's reference poses (one farther than the map's declared error from its free space), a log
whose scans do not share one beam layout, ``single`` or ``track`` without any reference pose,
``track`` or ``global`` without any odometry.

Units: inches and radians in ``scans.jsonl``, unless a key says ``_deg``, ``_ms`` or ``_in2``.
"""

from __future__ import annotations

import json
import math
import os
import time
from collections import Counter
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import IO, Any, Literal

import numpy as np
import shapely

from setfusion._typing import Pose
from setfusion.errors import ConfigError, ValidationError
from setfusion.fusion.mvee import khachiyan_mvee
from setfusion.io import LaserLog, LogScan
from setfusion.sets import AngleInterval, Ellipsoid
from setfusion.world.laser import LaserSensor
from setfusion.world.linemap import LineMap, grid_line_map
from setfusion.world.maps import WorldMap
from setfusion.world.occupancy import split_indices
from setfusion.world.odometry import IncrementBounds, OdometryIncrement, synthetic_odometry
from setfusion.world.rosmap import INCHES_PER_METRE, OccupancyGrid, is_ros_map, read_occupancy
from setfusion.yamlio import load_yaml

from .config import ExperimentConfig, InitialConfig
from .localizers import (
    BeamSetLocalizer,
    Belief,
    GlobalPrior,
    Localizer,
    ParticleBelief,
    make_localizer,
)
from .logmap import LogTopics, Split, read_replay_log
from .provenance import provenance
from .report import clean_json, write_json

__all__ = [
    "BASELINE_NAMES",
    "INFORMATIVE_AREA_FRACTION",
    "INFORMATIVE_SEMI_AXIS_IN",
    "MODES",
    "ReplayMap",
    "ReplayOptions",
    "ReplaySetup",
    "check_coverage",
    "global_prior",
    "load_replay_map",
    "log_sensor",
    "parse_baselines",
    "replay_log",
    "replay_markdown",
]

Mode = Literal["track", "single", "global"]
Action = Literal["single", "start", "global", "continue", "skip"]
MODES: tuple[str, ...] = ("track", "single", "global")
"""The replay modes (module docstring)."""
BASELINE_NAMES: tuple[str, ...] = ("ekf", "mcl")
"""The baselines a replay may run beside the C-estimator (``--baselines``)."""
INFORMATIVE_SEMI_AXIS_IN = 24.0
"""A ``track``/``global`` set is informative when its largest semi-axis is at most this (in)."""
INFORMATIVE_AREA_FRACTION = 0.10
"""A ``single`` set is informative when its area is at most this fraction of the prior's."""
_REFUSED = (ValidationError, ConfigError)  # an estimator's refusal of what the log holds


# ----------------------------------------------------------------------------- inputs
@dataclass(frozen=True)
class ReplayOptions:
    """How to replay: the mode, the scans used, the baselines and the seed.

    Attributes
    ----------
    mode : {"track", "single", "global"}
        Module docstring.
    split : {"even", "odd", "all"}
        The scans replayed, by position in the log.
    every : int
        Every K-th scan of the split (≥ 1).
    baselines : tuple of str
        Of :data:`BASELINE_NAMES`, run beside the C-estimator.
    seed : int or None
        Seed of the synthetic odometry and of MCL; ``None``: the config's ``seed``.
    """

    mode: Mode = "track"
    split: Split = "all"
    every: int = 1
    baselines: tuple[str, ...] = BASELINE_NAMES
    seed: int | None = None

    def __post_init__(self) -> None:
        if self.mode not in MODES:
            raise ConfigError(f"--mode: expected one of {', '.join(MODES)}, found {self.mode!r}")
        if self.split not in ("even", "odd", "all"):
            raise ConfigError(f"--split: expected even, odd or all, found {self.split!r}")
        if isinstance(self.every, bool) or not isinstance(self.every, int) or self.every < 1:
            raise ConfigError(f"--every: expected an integer >= 1, found {self.every!r}")
        bad = [b for b in self.baselines if b not in BASELINE_NAMES]
        if bad:
            raise ConfigError(f"--baselines: expected names among {', '.join(BASELINE_NAMES)}, "
                              f"found {', '.join(bad)}")
        if self.seed is not None and self.seed < 0:
            raise ConfigError(f"--seed: expected an integer >= 0, found {self.seed}")


def parse_baselines(text: str) -> tuple[str, ...]:
    """``"ekf,mcl"`` → ``("ekf", "mcl")``; ``""`` or ``"none"`` → no baseline."""
    if text.strip().lower() in ("", "none"):
        return ()
    names = tuple(dict.fromkeys(t.strip() for t in text.split(",") if t.strip()))
    ReplayOptions(baselines=names)  # refuses an unknown name, naming --baselines
    return names


@dataclass(frozen=True)
class ReplayMap:
    """The map of a replay and its declared error.

    Attributes
    ----------
    world : WorldMap
        The map (inches).
    path : str
        Its file.
    resolution_m : float or None
        A ROS map's cell size (metres); ``None`` for a polygon map.
    error_in : float
        The map error (inches): the line map's computed ε for a ROS map, 0 for a polygon map
        (taken as exact).
    line_map : LineMap or None
        A ROS map's line map (its tolerance, dropped holes, segments), ``None`` otherwise.
    grid : OccupancyGrid or None
        A ROS map's grid (the beam set's distance field), ``None`` otherwise.
    """

    world: WorldMap
    path: str
    resolution_m: float | None
    error_in: float
    line_map: LineMap | None = None
    grid: OccupancyGrid | None = None


def load_replay_map(path: str | Path, config: ExperimentConfig) -> ReplayMap:
    """Read ``--map``: a ROS ``map_server`` map (the config's import options) or a polygon map.

    Raises
    ------
    ConfigError
        An unreadable or malformed map (naming the file and the key).
    """
    p = Path(path)
    data = load_yaml(p)  # untrusted: bounded, no aliases or duplicate keys
    settings = config.replay.map
    if not is_ros_map(data):
        return ReplayMap(WorldMap.from_dict(data, source=str(p)), str(p), None, 0.0)
    grid = read_occupancy(p)
    tolerance = settings.tolerance_for(grid.resolution, config.replay.sensor.range_error_m)
    min_hole = settings.min_hole_area_m2 / grid.resolution**2  # m² → square cells
    try:
        lm = grid_line_map(grid, tolerance=tolerance, min_hole_area=min_hole,
                           name=p.parent.name if p.stem == "map" else p.stem)
    except (ConfigError, ValidationError) as exc:
        raise ConfigError(f"{p}: {exc}") from exc
    return ReplayMap(lm.world, str(p), grid.resolution, lm.error, lm, grid)  # ε_map = computed ε


def log_sensor(log: LaserLog, scans: Sequence[LogScan], config: ExperimentConfig,
               map_error_in: float) -> LaserSensor:
    """The laser of a log's used ``scans`` with the declared bounds (module docstring).

    Raises
    ------
    ConfigError
        Scans that do not share one layout (bearings, mount, range limits), or a log without
        a maximum range when ``replay.sensor.max_range_m`` is not set.
    """
    first = scans[0]
    s0 = first.scan
    for s in scans[1:]:
        sc = s.scan
        same = (sc.angles.shape == s0.angles.shape
                and float(np.max(np.abs(sc.angles - s0.angles))) <= 1e-12
                and sc.mount == s0.mount and sc.min_range == s0.min_range
                and sc.max_range == s0.max_range)
        if not same:
            raise ConfigError(
                f"{log.source}: scan {s.index}: expected the beam layout of scan {first.index} "
                f"({s0.angles.shape[0]} bearings, mount {s0.mount}, ranges {s0.min_range:g} to "
                f"{s0.max_range:g} in), found another: a replay takes one layout per log")
    bounds = config.replay.sensor
    max_range = s0.max_range
    if not math.isfinite(max_range):
        if bounds.max_range_m is None:
            raise ConfigError(f"replay.sensor.max_range_m: expected the laser's maximum range "
                              f"(m), found none in the config and none in {log.source}")
        max_range = bounds.max_range_m * INCHES_PER_METRE
    range_error = bounds.range_error_m * INCHES_PER_METRE + map_error_in  # ε_ρ = laser + map
    try:
        return LaserSensor(bearings=tuple(s0.angles.tolist()), max_range=max_range,
                           range_error=range_error,
                           bearing_error=math.radians(bounds.bearing_error_deg),
                           min_range=s0.min_range, mount=s0.mount)
    except ValidationError as exc:
        raise ConfigError(f"{log.source}: its beam layout: {exc}") from exc


def check_coverage(world: WorldMap, scans: Sequence[LogScan], map_path: str,
                   tolerance: float) -> int:
    """Refuse a map whose free space does not hold the scans' reference positions.

    A reference position farther than ``tolerance`` (the declared map error, inches) from the
    free space is not covered. Returns how many reference positions lie in the free space
    itself.

    Raises
    ------
    ConfigError
        One line: how many positions are not covered, and the first.
    """
    refs = [(s.index, s.reference) for s in scans if s.reference is not None]
    if not refs:
        return 0
    xy = np.array([r[:2] for _, r in refs])
    pts = shapely.points(xy)
    free = world.free_space
    shapely.prepare(free)
    covered = np.asarray(shapely.dwithin(free, pts, max(tolerance, 1e-9)))
    if not covered.all():
        k = int(np.flatnonzero(~covered)[0])
        i, r = refs[k]
        raise ConfigError(
            f"{map_path}: expected a map that covers the log's reference poses, found "
            f"{int((~covered).sum())} of {len(refs)} farther than {tolerance:.3g} in from its "
            f"free space (the first: scan {i} at ({r[0]:.1f}, {r[1]:.1f}) in); build the map "
            "from this log (python -m experiments map-from-log)")
    return int(np.count_nonzero(shapely.contains(free, pts)))


def global_prior(world: WorldMap) -> GlobalPrior:
    """The free space's enclosing ellipse (of its hull's vertices) × the whole circle."""
    hull = np.asarray(world.free_space.convex_hull.exterior.coords)[:-1]
    location = khachiyan_mvee(hull).ellipsoid  # holds every vertex, hence the hull
    return GlobalPrior(world, location, AngleInterval(0.0, math.pi))


@dataclass(frozen=True)
class ReplaySetup:
    """What the localizers are built on (:class:`experiments.localizers.LocalizerSetup`).

    Attributes
    ----------
    config : ExperimentConfig
        The config, its ``localization.initial`` set to the replay's prior.
    world : WorldMap
        The map.
    sensor : LaserSensor
        The log's laser with the declared bounds.
    bounds : IncrementBounds
        The declared odometry increment bounds.
    start_pose : ndarray, shape (3,)
        Where the EKF starts before its first ``initial``.
    """

    config: ExperimentConfig
    world: WorldMap
    sensor: LaserSensor
    bounds: IncrementBounds
    start_pose: Pose


# ----------------------------------------------------------------------------- the plan
@dataclass(frozen=True)
class _Step:
    """What every estimator does at one used scan (the same for all of them)."""

    position: int
    scan: LogScan
    odometry: Pose | None
    action: Action
    reason: str = ""
    increment: OdometryIncrement | None = None
    start: int | None = None  # global: which start's stretch
    since_start: int | None = None  # global: 1 at the start's scan


def _plan(scans: Sequence[LogScan], odometry: np.ndarray, mode: Mode,
          starts: int) -> list[_Step]:
    """The steps of a replay (module docstring): one per used scan."""
    steps: list[_Step] = []
    first = {int(p) for p in np.floor(np.linspace(0, len(scans), min(starts, len(scans)),
                                                  endpoint=False))}
    last_odo: Pose | None = None
    start_no, since = -1, 0
    action: Action
    for k, s in enumerate(scans):
        odo = odometry[k] if np.isfinite(odometry[k]).all() else None
        if mode == "single":
            steps.append(_Step(k, s, odo, "single") if s.reference is not None
                         else _Step(k, s, odo, "skip", "no reference pose"))
            continue
        if mode == "global" and k in first:
            start_no, since = start_no + 1, 0
            last_odo = None
        if odo is None:
            steps.append(_Step(k, s, None, "skip", "no odometry",
                               start=start_no if mode == "global" else None))
            continue
        if mode == "global":
            since += 1
            action = "global" if last_odo is None else "continue"
        elif last_odo is None:
            if s.reference is None:
                steps.append(_Step(k, s, odo, "skip", "before the first reference pose"))
                continue
            action = "start"
        else:
            action = "continue"
        inc = None if last_odo is None else OdometryIncrement.between(last_odo, odo)
        steps.append(_Step(k, s, odo, action, increment=inc,
                           start=start_no if mode == "global" else None,
                           since_start=since if mode == "global" else None))
        last_odo = odo
    return steps


# ----------------------------------------------------------------------------- the lanes
@dataclass(frozen=True)
class _Outcome:
    """What one estimator reports at one scan."""

    belief: Belief | None
    status: str
    seconds: float | None = None
    n_constraints: int = 0
    solver_fallback: bool = False


@dataclass
class _Lane:
    """One estimator along the replay: its localizer, its belief, its refusal."""

    name: str
    localizer: Localizer | None
    refused: str | None = None
    belief: Belief | None = None
    on_global_prior: bool = False  # global mode, no initial_global: the prior is reported

    def advance(self, step: _Step, prior: GlobalPrior) -> _Outcome:
        """Run the step (refusals recorded, never raised)."""
        if self.refused is not None or self.localizer is None:
            return _Outcome(None, "refused")
        if step.action == "skip":
            return _Outcome(None, f"skipped: {step.reason}")
        loc = self.localizer
        ref = step.scan.reference
        try:
            t0 = time.perf_counter()
            if step.action == "global":
                hook = getattr(loc, "initial_global", None)
                self.on_global_prior = hook is None
                if hook is None:
                    self.belief = None
                    return _Outcome(_prior_belief(prior), "prior")
                belief = hook(prior)
            elif step.action == "continue":
                if self.on_global_prior:
                    return _Outcome(_prior_belief(prior), "prior")
                assert self.belief is not None and step.increment is not None
                belief = loc.predict(self.belief, step.increment)
            else:  # single, start: around the reference pose
                assert ref is not None
                belief = loc.initial(np.asarray(ref, dtype=float))
            corr = loc.correct(belief, step.scan.scan)
            seconds = time.perf_counter() - t0
        except _REFUSED as exc:
            self.refused = f"{type(exc).__name__}: {exc}"
            self.belief = None
            return _Outcome(None, "refused")
        if step.action != "single":
            self.belief = corr.belief
        return _Outcome(corr.belief, corr.status, seconds, corr.n_constraints,
                        corr.solver_fallback)


def _line_map_dict(lm: LineMap | None) -> dict[str, Any] | None:
    """What ``replay.json`` records of a line map (None for a polygon map)."""
    if lm is None:
        return None
    cells2_to_m2 = (lm.cell / INCHES_PER_METRE) ** 2
    return {"tolerance_cells": lm.tolerance, "error_in": lm.error, "error_cells": lm.error_cells,
            "raster_error_in": lm.raster_error, "a_priori_error_in": lm.a_priori_error,
            "min_hole_area_m2": lm.min_hole_area * cells2_to_m2, "segments": lm.segments,
            "raster_segments": lm.raster_segments, "obstacles": len(lm.world.obstacles),
            "dropped_holes": len(lm.dropped_holes)}


def _prior_belief(prior: GlobalPrior) -> Belief:
    c = prior.location.center
    return Belief(np.array([c[0], c[1], prior.orientation.center]), prior.location,
                  prior.orientation)


def _set_area(belief: Belief) -> float:
    """The area of the position set: MCL's particle hull, else the location ellipse."""
    if isinstance(belief, ParticleBelief):
        return belief.set_area
    assert belief.location is not None
    return float(belief.location.area)


@dataclass
class _Row:
    """One estimator at one scan, as the summary reads it."""

    status: str
    evaluated: bool
    contains: bool | None = None
    informative: bool = False
    max_semi_axis: float | None = None
    heading_halfwidth: float | None = None
    error: float | None = None
    cycle_ms: float | None = None
    location: Ellipsoid | None = None
    start: int | None = None
    since_start: int | None = None


def _evaluate(out: _Outcome, step: _Step, mode: Mode, prior_area: float
              ) -> tuple[_Row, dict[str, Any]]:
    """The summary row and the ``scans.jsonl`` entry of one outcome."""
    b = out.belief
    ref = step.scan.reference
    if b is None or b.location is None or b.orientation is None:
        row = _Row(out.status, False, start=step.start, since_start=step.since_start)
        return row, {"status": out.status}
    a_max = float(b.location.semi_axes()[0][-1])
    area = _set_area(b)
    informative = (area <= INFORMATIVE_AREA_FRACTION * prior_area if mode == "single"
                   else a_max <= INFORMATIVE_SEMI_AXIS_IN)
    contains = b.contains(np.asarray(ref, dtype=float)) if ref is not None else None
    error = float(math.hypot(b.pose[0] - ref[0], b.pose[1] - ref[1])) if ref is not None else None
    cycle = None if out.seconds is None else 1e3 * out.seconds
    w = b.orientation.halfwidth
    row = _Row(out.status, True, contains, informative, a_max, math.degrees(w), error, cycle,
               b.location, step.start, step.since_start)
    entry = {
        "status": out.status,
        "centre": np.asarray(b.pose, dtype=float),
        "shape": np.asarray(b.location.shape, dtype=float),
        "heading": [b.orientation.lo, b.orientation.hi],
        "max_semi_axis_in": a_max,
        "area_in2": area,
        "heading_halfwidth_deg": math.degrees(w),
        "contains": contains,
        "informative": informative,
        "error_in": error,
        "cycle_ms": cycle,
        "constraints": out.n_constraints,
        "solver_fallback": out.solver_fallback,
    }
    return row, entry


# ----------------------------------------------------------------------------- summaries
def _median(values: Sequence[float | None]) -> float | None:
    v = [x for x in values if x is not None]
    return float(np.median(v)) if v else None


def _longest_run(flags: Sequence[bool]) -> int:
    best = run = 0
    for f in flags:
        run = 0 if f else run + 1
        best = max(best, run)
    return best


def _global_summary(rows: Sequence[_Row], window: int, has_reference: bool,
                    initialization: str) -> dict[str, Any]:
    """Per start: the first informative set within ``window`` scans (module docstring)."""
    by_start: dict[int, list[_Row]] = {}
    for r in rows:
        if r.start is not None:
            by_start.setdefault(r.start, []).append(r)
    converged, wrong, scans_to = 0, 0, []
    astray = sum(any(r.evaluated and r.informative and r.contains is False for r in rows_)
                 for rows_ in by_start.values())  # an informative set without the reference
    for start_rows in by_start.values():
        first = next((r for r in start_rows if r.evaluated and r.informative
                      and r.since_start is not None and r.since_start <= window), None)
        if first is None or not has_reference:
            continue
        if first.contains:
            converged += 1
            scans_to.append(first.since_start)
        else:
            wrong += 1
    return {
        "initialization": initialization,
        "starts": len(by_start),
        "window": window,
        "converged": converged if has_reference else None,
        "converged_without_reference": wrong if has_reference else None,
        "informative_without_reference": astray if has_reference else None,
        "median_scans_to_converge": _median([float(s) for s in scans_to if s is not None]),
    }


def _summary(rows: Sequence[_Row], has_reference: bool) -> dict[str, Any]:
    """The summary S of one estimator (module docstring)."""
    ev = [r for r in rows if r.evaluated]
    with_ref = [r for r in ev if r.contains is not None]
    axes = [r.max_semi_axis for r in ev if r.max_semi_axis is not None]
    return {
        "containment": (sum(bool(r.contains) for r in with_ref) / len(with_ref)
                        if has_reference and with_ref else None),
        "informative": sum(r.informative for r in ev) / len(ev) if ev else None,
        "median_max_semi_axis_in": _median(axes),
        "p95_max_semi_axis_in": float(np.percentile(axes, 95)) if axes else None,
        "median_heading_halfwidth_deg": _median([r.heading_halfwidth for r in ev]),
        "median_error_in": _median([r.error for r in ev]),
        "cycle_ms_median": _median([r.cycle_ms for r in ev]),
        "longest_uninformative_run": _longest_run([r.evaluated and r.informative for r in rows]),
        "statuses": dict(Counter(r.status for r in rows)),
        "evaluated": len(ev),
        "with_reference": len(with_ref),
    }


# ----------------------------------------------------------------------------- the replay
def _odometry(log: LaserLog, scans: Sequence[LogScan], bounds: IncrementBounds, seed: int
              ) -> tuple[np.ndarray, str]:
    """The odometry pose at each used scan (NaN where none) and its source."""
    if log.odometry_is_reference:
        refs = np.array([s.reference for s in scans], dtype=float)
        return synthetic_odometry(refs, bounds, seed), "synthetic"
    return np.array([s.odometry if s.odometry is not None else np.full(3, np.nan)
                     for s in scans], dtype=float), "log"


def _bounds_dict(bounds: IncrementBounds) -> dict[str, float]:
    return {f: getattr(bounds, f) for f in bounds.__dataclass_fields__}


class _JsonLines:
    """``scans.jsonl``, written as the replay goes: one flushed line per scan, synced at close.

    Not a resume journal (:mod:`experiments.persist` writes those, one sync per line): a
    replay is run again from the start, so a line is flushed, and the file synced once.
    """

    def __init__(self, path: Path) -> None:
        self.fh: IO[str] = open(path, "w", encoding="utf-8")  # noqa: SIM115 - closed in close()

    def write(self, record: Any) -> None:
        self.fh.write(json.dumps(clean_json(record), ensure_ascii=False,
                                 separators=(",", ":")) + "\n")
        self.fh.flush()

    def close(self) -> None:
        self.fh.flush()
        os.fsync(self.fh.fileno())
        self.fh.close()


def replay_log(
    log_path: str | Path,
    map_path: str | Path,
    out_dir: str | Path,
    *,
    config: ExperimentConfig,
    options: ReplayOptions | None = None,
    topics: LogTopics | None = None,
    progress: Callable[[int, int], None] | None = None,
    notify: Callable[[str], None] | None = None,
    argv: Sequence[str] = (),
    figure: bool = True,
) -> dict[str, Any]:
    """Replay a log (module docstring); write ``scans.jsonl``, ``replay.json``/``.md``/``.png``.

    Parameters
    ----------
    log_path, map_path : str or Path
        The log and the map.
    out_dir : str or Path
        The output directory (it must exist).
    config : ExperimentConfig
        Its ``replay``, ``localization`` and ``robot`` sections.
    options : ReplayOptions, optional
        Mode, split, every, baselines, seed.
    topics : LogTopics, optional
        A bag's topics.
    progress : callable, optional
        ``progress(done, total)`` after each scan.
    notify : callable, optional
        Receives the one-line notes (synthetic odometry, an estimator's refusal).
    argv : sequence of str
        The command, recorded in ``replay.json``.
    figure : bool
        Write ``replay.png``.

    Returns
    -------
    dict
        The content of ``replay.json``.

    Raises
    ------
    ConfigError
        Bad input (module docstring).
    """
    opts = options if options is not None else ReplayOptions()
    say = notify if notify is not None else (lambda line: None)
    out = Path(out_dir)
    seed = opts.seed if opts.seed is not None else config.seed
    t0 = time.perf_counter()
    log = read_replay_log(log_path, topics)
    t_read = time.perf_counter()
    rmap = load_replay_map(map_path, config)
    t_map = time.perf_counter()
    in_split = split_indices(len(log.scans), opts.split)
    used_idx = in_split[::opts.every]
    scans = [log.scans[int(i)] for i in used_idx]
    if not scans:
        raise ConfigError(f"{log.source}: --split {opts.split}: expected at least one scan, "
                          f"found none of {len(log.scans)}")
    n_ref = sum(s.reference is not None for s in scans)
    if n_ref == 0 and opts.mode != "global":
        raise ConfigError(f"{log.source}: --mode {opts.mode}: expected reference poses for the "
                          f"prior, found none in the {len(scans)} scans used (--mode global "
                          "needs none; a bag's come from --reference-topic)")
    in_free = check_coverage(rmap.world, scans, rmap.path, rmap.error_in)
    sensor = log_sensor(log, scans, config, rmap.error_in)
    bounds = config.replay.odometry.to_bounds()
    odometry, source = _odometry(log, scans, bounds, seed)
    if opts.mode != "single" and not np.isfinite(odometry).all(axis=1).any():
        raise ConfigError(f"{log.source}: --mode {opts.mode}: expected odometry, found none in "
                          f"the {len(scans)} scans used (a bag's comes from --odom-topic)")
    if source == "synthetic":
        say(f"{log.odometry_note}: using synthetic odometry (the reference motion with seeded "
            f"errors inside the declared bounds, seed {seed})")
    prior = config.replay.prior
    r0, w0 = prior.radius, math.radians(prior.heading_halfwidth_deg)
    loc_cfg = config.localization.model_copy(update={
        "kind": "c_estimator", "initial": InitialConfig(position_radius=r0, heading_halfwidth=w0)})
    gprior = global_prior(rmap.world)
    start = next((np.asarray(s.reference, dtype=float) for s in scans if s.reference is not None),
                 np.array([gprior.location.center[0], gprior.location.center[1], 0.0]))
    setup = ReplaySetup(config.model_copy(update={"localization": loc_cfg}), rmap.world, sensor,
                        bounds, start)
    lanes = [_build_lane(setup, name, seed) for name in ("c_estimator", *opts.baselines)]
    beam_record = None
    if rmap.grid is not None:  # a grid: the beam-set estimator beside the C-estimator
        beam_lane, beam_record = _beam_lane(rmap.grid, config, bounds, r0, w0)
        lanes.insert(1, beam_lane)
    for lane in lanes:
        if lane.refused is not None:
            say(f"{lane.name}: refused the log: {lane.refused}")
    t_setup = time.perf_counter()
    steps = _plan(scans, odometry, opts.mode, config.replay.global_mode.starts)
    prior_area = math.pi * r0 * r0  # the disk prior's area πr²
    rows: dict[str, list[_Row]] = {lane.name: [] for lane in lanes}
    jsonl = _JsonLines(out / "scans.jsonl")
    try:
        for step in steps:
            entry: dict[str, Any] = {
                "position": step.position, "index": step.scan.index, "time": step.scan.time,
                "reference": step.scan.reference, "odometry": step.odometry,
                "action": step.action}
            if opts.mode == "global":
                entry["start"], entry["since_start"] = step.start, step.since_start
            entry["estimators"] = {}
            for lane in lanes:
                was_refused = lane.refused
                outcome = lane.advance(step, gprior)
                if lane.refused is not None and was_refused is None:
                    say(f"{lane.name}: refused at scan {step.scan.index}: {lane.refused}")
                row, e = _evaluate(outcome, step, opts.mode, prior_area)
                rows[lane.name].append(row)
                entry["estimators"][lane.name] = e
            jsonl.write(entry)
            if progress is not None:
                progress(step.position + 1, len(steps))
    finally:
        jsonl.close()
    t_replay = time.perf_counter()
    has_ref = n_ref > 0
    estimators: dict[str, Any] = {}
    for lane in lanes:
        s = _summary(rows[lane.name], has_ref)
        s["refused"] = lane.refused
        if opts.mode == "global":
            init = ("initial_global" if hasattr(lane.localizer, "initial_global")
                    else "none: the free-space prior is reported")
            s["global"] = _global_summary(rows[lane.name], config.replay.global_mode.window,
                                          has_ref, init)
        estimators[lane.name] = s
    n_odo = sum(st.increment is not None for st in steps)
    data: dict[str, Any] = {
        "log": log.source,
        "log_format": log.format,
        "map": rmap.path,
        "mode": opts.mode,
        "split": opts.split,
        "every": opts.every,
        "seed": seed,
        "scans": {
            "read": len(log.scans),
            "in_split": int(in_split.shape[0]),
            "used": len(scans),
            "not_used_every": int(in_split.shape[0] - len(scans)),
            "records": len(steps),
            "with_reference": n_ref,
            "without_reference": len(scans) - n_ref,
            "without_odometry": int(sum(not np.isfinite(o).all() for o in odometry)),
            "skipped": dict(Counter(st.reason for st in steps if st.action == "skip")),
        },
        "poses": {
            "reference_records": len(log.reference),
            "odometry_records": len(log.odometry),
            "references_in_free_space": in_free,
        },
        "odometry": {"source": source, "bounds": _bounds_dict(bounds),
                     "note": log.odometry_note, "increments": n_odo},
        "declared_bounds": {
            "range_in": sensor.range_bound,
            "range_laser_in": config.replay.sensor.range_error_m * INCHES_PER_METRE,
            "range_map_in": rmap.error_in,
            "bearing_deg": math.degrees(sensor.bearing_bound),
            "map_resolution_m": rmap.resolution_m,
            "map_error_cells": (None if rmap.line_map is None
                                else rmap.line_map.error_cells),
            "line_map": _line_map_dict(rmap.line_map),
            "odometry": _bounds_dict(bounds),
            "prior": {"radius_in": r0, "heading_halfwidth_deg": prior.heading_halfwidth_deg},
            "beam_set": beam_record,
        },
        "sensor": {"beams": sensor.n_beams, "fov_deg": math.degrees(sensor.fov),
                   "bearing_min_deg": math.degrees(float(sensor.beam_angles.min())),
                   "bearing_max_deg": math.degrees(float(sensor.beam_angles.max())),
                   "mount": list(sensor.mount), "min_range_in": sensor.min_range,
                   "max_range_in": sensor.max_range},
        "estimators": estimators,
        "log_counts": dict(log.counts),
        "log_notes": list(log.notes),
        "seconds": {"read": t_read - t0, "map": t_map - t_read, "setup": t_setup - t_map,
                    "replay": t_replay - t_setup},
        "command": list(argv),
        "provenance": provenance(),
    }
    write_json(out / "replay.json", data)
    from .persist import atomic_write_text

    atomic_write_text(out / "replay.md", replay_markdown(data))
    if figure:
        from .replay_plots import save_replay_figure

        save_replay_figure(out / "replay.png", rmap.world, scans,
                           {name: [r.location for r in rs] for name, rs in rows.items()},
                           title=f"{Path(log.source).name}: {opts.mode}, {opts.split} scans")
    return data


def _beam_lane(grid: OccupancyGrid, config: ExperimentConfig, bounds: IncrementBounds,
               r0: float, w0: float) -> tuple[_Lane, dict[str, Any]]:
    """The beam-set estimator's lane on the map's grid, and what ``replay.json`` records of it.

    ``ε_map`` = the field's seed gap + ``replay.beams.map_error_m``; ``e_r`` and ``e_β`` are the
    laser's declared bounds (``replay.sensor``), without the line map's error.
    """
    from setfusion.estimator.beams import BeamSetConfig, BeamSetEstimator
    from setfusion.fusion.qrelaxed import BeamBounds
    from setfusion.world.distance import DistanceField

    settings, sensor = config.replay.beams, config.replay.sensor
    field = DistanceField.from_occupancy_grid(grid, subdivision=settings.subdivision,
                                              seeds="cells")
    map_error = field.seed_gap + settings.map_error_m * INCHES_PER_METRE  # ε_map = gap + reg.
    beam_bounds = BeamBounds(sensor.range_error_m * INCHES_PER_METRE,
                             math.radians(sensor.bearing_error_deg), map_error)
    reloc = (None if settings.relocalize_semi_axis_m is None
             else settings.relocalize_semi_axis_m * INCHES_PER_METRE)
    est = BeamSetEstimator(field, beam_bounds, bounds,
                           BeamSetConfig(q_fraction=settings.q_fraction,
                                         fit_fraction=settings.fit_fraction,
                                         cell_xy=settings.cell_m * INCHES_PER_METRE,
                                         cell_theta=math.radians(settings.cell_deg),
                                         relocalize_semi_axis=reloc))
    record = {"range_in": beam_bounds.range_error, "bearing_deg": sensor.bearing_error_deg,
              "map_error_in": map_error, "seed_gap_in": field.seed_gap,
              "registration_in": settings.map_error_m * INCHES_PER_METRE,
              "q_fraction": settings.q_fraction, "fit_fraction": settings.fit_fraction,
              "subdivision": settings.subdivision,
              "cell_in": settings.cell_m * INCHES_PER_METRE, "cell_deg": settings.cell_deg,
              "relocalize_semi_axis_in": reloc}
    return _Lane("beam_set", BeamSetLocalizer(est, r0, w0)), record


def _build_lane(setup: ReplaySetup, name: str, seed: int) -> _Lane:
    """An estimator's lane; its localizer's refusal of the setup is recorded, not raised."""
    try:
        loc = make_localizer(setup, None if name == "c_estimator" else name, seed=seed)
    except _REFUSED as exc:
        return _Lane(name, None, f"{type(exc).__name__}: {exc}")
    return _Lane(name, loc)


# ----------------------------------------------------------------------------- markdown
def _fmt(value: Any, spec: str = ".3g", pct: bool = False) -> str:
    if value is None:
        return "–"
    return f"{100 * value:.1f} %" if pct else format(value, spec)


def replay_markdown(data: dict[str, Any]) -> str:
    """``replay.md``: the counts, the odometry, the declared bounds and one row per estimator."""
    sc, od, db = data["scans"], data["odometry"], data["declared_bounds"]
    lines = [
        f"# Replay of {Path(data['log']).name} ({data['mode']}, split {data['split']}"
        + (f", every {data['every']}" if data["every"] > 1 else "") + ")", "",
        f"- log: `{data['log']}` ({data['log_format']}); map: `{data['map']}`",
        f"- scans: {sc['read']} read, {sc['in_split']} in the split, {sc['used']} used "
        f"({sc['with_reference']} with a reference pose, {sc['without_odometry']} without "
        f"odometry); skipped: "
        + (", ".join(f"{n} ({k})" for k, n in sc["skipped"].items()) or "none"),
        f"- odometry: {od['source']} ({od['note']}); {od['increments']} increments",
        f"- declared bounds: range ±{db['range_in']:.3g} in (laser {db['range_laser_in']:.3g} "
        f"+ map {db['range_map_in']:.3g}), bearing ±{db['bearing_deg']:.3g}°; prior "
        f"{db['prior']['radius_in']:g} in, ±{db['prior']['heading_halfwidth_deg']:g}°",
        "",
        "| estimator | containment | informative | median / p95 max semi-axis (in) | "
        "median heading ± (°) | median error (in) | median cycle (ms) | longest uninformative "
        "run | statuses |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for name, s in data["estimators"].items():
        statuses = ", ".join(f"{k} {v}" for k, v in s["statuses"].items())
        lines.append(
            f"| {name} | {_fmt(s['containment'], pct=True)} | {_fmt(s['informative'], pct=True)}"
            f" | {_fmt(s['median_max_semi_axis_in'])} / {_fmt(s['p95_max_semi_axis_in'])} | "
            f"{_fmt(s['median_heading_halfwidth_deg'])} | {_fmt(s['median_error_in'])} | "
            f"{_fmt(s['cycle_ms_median'])} | {s['longest_uninformative_run']} | {statuses} |")
    refused = [(n, s["refused"]) for n, s in data["estimators"].items() if s["refused"]]
    if refused:
        lines += ["", "Refused:", ""] + [f"- {n}: {r}" for n, r in refused]
    if data["mode"] == "global":
        lines += ["", "| estimator | initialization | starts | converged | converged without "
                  "the reference | starts with an informative set without the reference | "
                  "median scans to converge |", "|---|---|---|---|---|---|---|"]
        for name, s in data["estimators"].items():
            g = s["global"]
            lines.append(f"| {name} | {g['initialization']} | {g['starts']} | "
                         f"{_fmt(g['converged'], 'd')} | "
                         f"{_fmt(g['converged_without_reference'], 'd')} | "
                         f"{_fmt(g.get('informative_without_reference'), 'd')} | "
                         f"{_fmt(g['median_scans_to_converge'])} |")
    if data["log_notes"]:
        lines += ["", "Log notes:", ""] + [f"- {n}" for n in data["log_notes"]]
    return "\n".join(lines) + "\n"
