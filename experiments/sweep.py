"""Multi-seed sweeps of experiments on Dask, and their aggregates.

Each task runs one seed of one config (the seed-independent setup, including the planned
waypoints, is computed once on the client and shipped to the workers) and returns a compact
:class:`RunDigest`. The aggregates per config (:class:`SweepAggregate`) are: the fraction of
runs that collided, the distribution of legs completed, the drift growth slope (least-squares
slope of the per-leg maximum drift against the leg number, per run; inches per leg), and the
ratio of the x to the y component of the drift (mean |Δx| / mean |Δy| over every visited
waypoint of every run).

Scheduling: ``distributed.LocalCluster`` (2 single-threaded worker processes by default) when
no scheduler address is given, ``distributed.Client(address)`` otherwise.

Notes
-----
Paper: section 5 (the four tests). A single run can be lucky; the claims of Table 1 are
checked over many seeds.
"""

from __future__ import annotations

import contextlib
import dataclasses
import math
import os
from collections import Counter
from collections.abc import Callable, Iterable, Iterator, Mapping, Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from .config import ExperimentConfig
from .persist import append_jsonl, read_jsonl
from .provenance import check_code, provenance
from .records import TrackerResult
from .report import clean_json
from .runner import PathCache, Setup, prepare, simulate


@dataclass(frozen=True)
class RunDigest:
    """What a sweep keeps of one run.

    Attributes
    ----------
    name : str
        Config name.
    seed : int
        Seed.
    status : str
        ``completed``, ``collided`` or ``failed``.
    collided : bool
        Whether the robot collided.
    collision_leg : int or None
        Leg of the collision.
    legs_completed : int
        Legs finished.
    max_drift : float
        Largest drift (in).
    leg_max_drift : list of float
        Largest drift in each leg visited (in).
    mean_abs_dx, mean_abs_dy : float
        Mean |x| and |y| components of the drift over the visited waypoints (in).
    inside : int
        Waypoints where the true pose was inside the estimated set.
    with_set : int
        Waypoints with an estimated set.
    estimate_seconds : float
        Total estimation wall time.
    reason : str
        Why the run stopped early (the tracker's reason, or the error of a failed run).
    solver_fallbacks : int
        Waypoints whose correction fell back to a certified method after a solver failure.
    """

    name: str
    seed: int
    status: str
    collided: bool
    collision_leg: int | None
    legs_completed: int
    max_drift: float
    leg_max_drift: list[float]
    mean_abs_dx: float
    mean_abs_dy: float
    inside: int
    with_set: int
    estimate_seconds: float
    reason: str = ""
    solver_fallbacks: int = 0

    @property
    def drift_slope(self) -> float:
        """Least-squares slope (in/leg) of the per-leg maximum drift (NaN with < 2 legs)."""
        return drift_slope(self.leg_max_drift)


def drift_slope(values: Sequence[float]) -> float:
    """Least-squares slope of ``values`` against 1, 2, ... (NaN for fewer than 2 values).

    Notes
    -----
    slope = Σ (lᵢ − l̄)(vᵢ − v̄) / Σ (lᵢ − l̄)².
    """
    v = np.asarray(values, dtype=float)
    if v.size < 2:
        return math.nan
    legs = np.arange(1, v.size + 1, dtype=float)
    lc = legs - legs.mean()
    return float(np.sum(lc * (v - v.mean())) / np.sum(lc * lc))


def digest(result: TrackerResult, name: str, seed: int) -> RunDigest:
    """Reduce a tracker result to a :class:`RunDigest`."""
    per_leg: dict[int, float] = {}
    for r in result.records:
        per_leg[r.leg] = max(per_leg.get(r.leg, 0.0), r.drift)
    legs = sorted(per_leg)
    dx = [abs(r.drift_x) for r in result.records]
    dy = [abs(r.drift_y) for r in result.records]
    inside, total = result.containment()
    return RunDigest(
        name=name,
        seed=int(seed),
        status=result.status,
        collided=result.collided,
        collision_leg=result.collision.leg if result.collision is not None else None,
        legs_completed=result.legs_completed,
        max_drift=result.max_drift,
        leg_max_drift=[per_leg[k] for k in legs],
        mean_abs_dx=float(np.mean(dx)) if dx else 0.0,
        mean_abs_dy=float(np.mean(dy)) if dy else 0.0,
        inside=inside,
        with_set=total,
        estimate_seconds=float(sum(r.estimate_seconds for r in result.records)),
        reason=result.reason,
        solver_fallbacks=result.solver_fallbacks,
    )


def failed_digest(name: str, seed: int, reason: str) -> RunDigest:
    """The digest of a run that raised before producing a result."""
    return RunDigest(name=name, seed=int(seed), status="failed", collided=False,
                     collision_leg=None, legs_completed=0, max_drift=0.0, leg_max_drift=[],
                     mean_abs_dx=0.0, mean_abs_dy=0.0, inside=0, with_set=0,
                     estimate_seconds=0.0, reason=reason)


def run_seed(setup: Setup, seed: int, legs: int | None = None) -> RunDigest:
    """One seeded run of a prepared setup, digested (the task a worker executes).

    An exception of the run becomes a ``failed`` digest with its reason: one bad seed does not
    end the sweep.
    """
    try:
        result = simulate(setup, seed=seed, legs=legs)
    except Exception as exc:  # noqa: BLE001 - recorded in the digest, shown in the table
        return failed_digest(setup.config.name, seed, f"{type(exc).__name__}: {exc}")
    return digest(result, setup.config.name, seed)


def read_journal(path: str | Path) -> list[RunDigest]:
    """The digests recorded in a sweep's JSON-lines journal (a torn last line is dropped)."""
    fields = {f.name for f in dataclasses.fields(RunDigest)}
    return [RunDigest(**{k: v for k, v in rec.items() if k in fields})
            for rec in read_jsonl(path)]


@dataclass(frozen=True)
class SweepAggregate:
    """Aggregates of one config over seeds.

    Attributes
    ----------
    name : str
        Config name.
    n_runs : int
        Runs.
    fraction_collided : float
        Fraction of runs that collided.
    legs_completed : dict of int to int
        Histogram: legs completed → number of runs.
    collision_leg : dict of int to int
        Histogram of the leg of the collision (collided runs only).
    mean_collision_leg : float or None
        Mean leg of the collision over collided runs.
    drift_slope_mean, drift_slope_median, drift_slope_max : float
        Statistics of the per-run drift growth slope (in/leg).
    pooled_drift_slope : float
        Slope of the mean (over runs) per-leg maximum drift, over legs every run reached.
    max_drift : float
        Largest drift over all runs (in).
    xy_ratio : float
        mean |Δx| / mean |Δy| over every visited waypoint of every run.
    containment : float or None
        Fraction of waypoints with a set where the true pose was inside it.
    failed : int
        Runs that failed.
    mean_leg_max_drift : list of float
        Mean over runs of the per-leg maximum drift, per leg (over runs that reached it).
    solver_fallbacks : int
        Corrections, over all runs, that fell back to a certified method after a solver
        failure.
    failures : list of (int, str)
        Seed and reason of every failed run.
    """

    name: str
    n_runs: int
    fraction_collided: float
    legs_completed: dict[int, int]
    collision_leg: dict[int, int]
    mean_collision_leg: float | None
    drift_slope_mean: float
    drift_slope_median: float
    drift_slope_max: float
    pooled_drift_slope: float
    max_drift: float
    xy_ratio: float
    containment: float | None
    failed: int
    mean_leg_max_drift: list[float] = field(default_factory=list)
    solver_fallbacks: int = 0
    failures: list[tuple[int, str]] = field(default_factory=list)


def aggregate(digests: Iterable[RunDigest]) -> dict[str, SweepAggregate]:
    """Aggregate digests per config name (see :class:`SweepAggregate`)."""
    groups: dict[str, list[RunDigest]] = {}
    for d in digests:
        groups.setdefault(d.name, []).append(d)
    out: dict[str, SweepAggregate] = {}
    for name, runs in groups.items():
        runs = sorted(runs, key=lambda d: d.seed)
        n = len(runs)
        slopes = np.array([d.drift_slope for d in runs], dtype=float)
        finite = slopes[np.isfinite(slopes)]
        n_legs = max(len(d.leg_max_drift) for d in runs)
        mean_leg = []
        for k in range(n_legs):
            vals = [d.leg_max_drift[k] for d in runs if len(d.leg_max_drift) > k]
            mean_leg.append(float(np.mean(vals)))
        common = min(len(d.leg_max_drift) for d in runs)
        pooled = drift_slope(
            [float(np.mean([d.leg_max_drift[k] for d in runs])) for k in range(common)]
        )
        sum_dx = sum(d.mean_abs_dx for d in runs)
        sum_dy = sum(d.mean_abs_dy for d in runs)
        with_set = sum(d.with_set for d in runs)
        coll = [d.collision_leg for d in runs if d.collision_leg is not None]
        out[name] = SweepAggregate(
            name=name,
            n_runs=n,
            fraction_collided=sum(d.collided for d in runs) / n,
            legs_completed=dict(sorted(Counter(d.legs_completed for d in runs).items())),
            collision_leg=dict(sorted(Counter(coll).items())),
            mean_collision_leg=float(np.mean(coll)) if coll else None,
            drift_slope_mean=float(np.mean(finite)) if finite.size else math.nan,
            drift_slope_median=float(np.median(finite)) if finite.size else math.nan,
            drift_slope_max=float(np.max(finite)) if finite.size else math.nan,
            pooled_drift_slope=pooled,
            max_drift=max(d.max_drift for d in runs),
            xy_ratio=sum_dx / sum_dy if sum_dy > 0 else math.inf,
            containment=(sum(d.inside for d in runs) / with_set) if with_set else None,
            failed=sum(d.status == "failed" for d in runs),
            mean_leg_max_drift=mean_leg,
            solver_fallbacks=sum(d.solver_fallbacks for d in runs),
            failures=[(d.seed, d.reason) for d in runs if d.status == "failed"],
        )
    return out


MMAP_THRESHOLD_BYTES = 32 * 1024 * 1024
"""glibc's mmap threshold in the local cluster's worker processes (:func:`local_cluster`)."""

WORKER_ENVIRONMENT: dict[str, str] = {
    "NUMBA_NUM_THREADS": "1", "OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1",
    "MKL_NUM_THREADS": "1", "MALLOC_MMAP_THRESHOLD_": str(MMAP_THRESHOLD_BYTES)}
"""The environment each worker process of :func:`local_cluster` starts with."""


def local_cluster(n_workers: int, processes: bool) -> Any:
    """A ``distributed.LocalCluster`` of single-threaded workers (processes or threads).

    Worker processes start with :data:`WORKER_ENVIRONMENT`, set before Dask spawns them:

    * one compute thread each. numba's parallel kernels would otherwise start a thread per core
      in every worker and oversubscribe the machine. Dask's ``env`` argument is applied only
      once the worker runs, after the spawn has imported the parent's main module, and
      ``python -m experiments`` imports numba there: its workers then had 2 numba threads each;
    * glibc's mmap threshold fixed at :data:`MMAP_THRESHOLD_BYTES`. Dask sets
      ``MALLOC_TRIM_THRESHOLD_`` before the spawn, and glibc then stops raising its mmap
      threshold above the 128 KiB default. Every numpy array over 128 KiB then becomes a fresh
      mapping whose pages fault in on first use. The field's tiles allocate such arrays in every
      pass, and ran 1.7 times slower on a worker than in process (``docs/field.md``,
      "Measured"). 32 MiB is the ceiling of glibc's own dynamic threshold on 64-bit systems.

    A variable already set in this process's environment keeps its value (Dask's rule).
    Dask writes its spawn environment (these variables and its own) into this process's
    environment to spawn the workers. It is restored once the cluster has started.
    """
    import dask
    from distributed import LocalCluster

    if not processes:
        return LocalCluster(n_workers=n_workers, threads_per_worker=1, processes=False,
                            dashboard_address=":0")
    spawn = {f"distributed.nanny.pre-spawn-environ.{k}": v for k, v in WORKER_ENVIRONMENT.items()}
    keys = {*WORKER_ENVIRONMENT, *dask.config.get("distributed.nanny.pre-spawn-environ", {}),
            "PYTHONHASHSEED"}
    saved = {k: os.environ.get(k) for k in keys}
    try:
        with dask.config.set(spawn):  # each Nanny reads it when it is built, and keeps it
            return LocalCluster(n_workers=n_workers, threads_per_worker=1, processes=True,
                                dashboard_address=":0")
    finally:
        for k, v in saved.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v


@contextlib.contextmanager
def dask_executor(scheduler: str, n_workers: int = 2) -> Iterator[Any]:
    """A Dask client for the field's tiles: ``"local"`` starts a LocalCluster, else an address.

    ``"local"``: :func:`local_cluster` of ``n_workers`` single-threaded worker processes, closed
    on exit; any other value is a scheduler address (``tcp://host:8786``).
    """
    client, cluster = _client(None if scheduler == "local" else scheduler, n_workers, True)
    try:
        yield client
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


def _client(scheduler: str | None, n_workers: int, processes: bool) -> tuple[Any, Any]:
    from distributed import Client

    if scheduler:
        return Client(scheduler), None
    cluster = local_cluster(n_workers, processes)
    return Client(cluster), cluster


def run_sweep(
    configs: Sequence[ExperimentConfig],
    seeds: Sequence[int],
    *,
    legs: int | None = None,
    scheduler: str | None = None,
    n_workers: int = 2,
    processes: bool = True,
    progress: Callable[[int, int], None] | None = None,
    path_cache: PathCache | None = None,
    journal: str | Path | None = None,
    resume: bool = False,
) -> tuple[list[RunDigest], dict[str, SweepAggregate]]:
    """Run every config for every seed on Dask and aggregate.

    Parameters
    ----------
    configs : sequence of ExperimentConfig
        The configs (names must differ: aggregates are keyed by name).
    seeds : sequence of int
        Seeds.
    legs : int, optional
        Override of the configs' leg counts.
    scheduler : str, optional
        Address of a running Dask scheduler; ``None`` starts a ``LocalCluster``.
    n_workers : int
        Workers of the local cluster.
    processes : bool
        Worker processes (default) or threads in this process.
    progress : callable, optional
        ``progress(done, total)`` after each finished run.
    path_cache : dict, optional
        Planned paths shared with the caller.
    journal : path-like, optional
        A JSON-lines file that receives each digest, with the code digest
        (:func:`experiments.provenance.code_digest`), as soon as its run finishes (a killed
        sweep keeps every finished run).
    resume : bool
        Keep the runs already in ``journal`` (same config name and seed) and run only the
        others; without it the journal is started afresh. A journal written by other code is
        refused (:class:`~experiments.provenance.ResumeError`).

    Returns
    -------
    digests : list of RunDigest
        One per (config, seed), sorted by config then seed.
    aggregates : dict of str to SweepAggregate
        Per config name.
    """
    names = [c.name for c in configs]
    if len(set(names)) != len(names):
        from setfusion.errors import ConfigError

        raise ConfigError(f"configs: expected distinct names, found {names}")
    cache = path_cache if path_cache is not None else {}
    setups = [prepare(c, path_cache=cache) for c in configs]
    wanted = {(n, int(sd)) for n in names for sd in seeds}
    digests: list[RunDigest] = []
    if journal is not None:
        if resume:
            for rec in read_jsonl(journal):
                check_code(rec.get("code_digest"), journal)
            digests = [d for d in read_journal(journal) if (d.name, d.seed) in wanted]
        else:
            Path(journal).unlink(missing_ok=True)
    done = {(d.name, d.seed) for d in digests}
    todo = [(setup, int(sd)) for setup in setups for sd in seeds
            if (setup.config.name, int(sd)) not in done]
    total = len(wanted)
    if todo:
        client, cluster = _client(scheduler, n_workers, processes)
        try:
            from distributed import as_completed

            futures = []
            shipped = {id(st): client.scatter(st, broadcast=True) for st, _ in todo}
            for setup, seed in todo:
                futures.append(client.submit(run_seed, shipped[id(setup)], seed, legs,
                                             pure=False))
            for fut in as_completed(futures):
                d = fut.result()
                if journal is not None:
                    append_jsonl(journal, clean_json(
                        {**asdict(d), "code_digest": provenance()["code_digest"]}))
                digests.append(d)
                if progress is not None:
                    progress(len(digests), total)
        finally:
            client.close()
            if cluster is not None:
                cluster.close()
    order = {n: i for i, n in enumerate(names)}
    digests.sort(key=lambda d: (order[d.name], d.seed))
    return digests, aggregate(digests)


def aggregates_dict(aggregates: Mapping[str, SweepAggregate]) -> dict[str, Any]:
    """Aggregates as JSON-ready data."""
    return {name: asdict(agg) for name, agg in aggregates.items()}


def digests_dict(digests: Sequence[RunDigest]) -> list[dict[str, Any]]:
    """Digests as JSON-ready data (with their drift slope)."""
    return [{**asdict(d), "drift_slope": d.drift_slope} for d in digests]


def aggregates_markdown(aggregates: Mapping[str, SweepAggregate]) -> str:
    """A Markdown table of the aggregates, one row per config, then every failed run's reason."""

    def fmt(x: float | None, nd: int = 2) -> str:
        if x is None or (isinstance(x, float) and not math.isfinite(x)):
            return "–"
        return f"{x:.{nd}f}"

    lines = [
        "| config | runs | collided | mean collision leg | legs completed | drift slope "
        "(in/leg, median) | max drift (in) | x/y drift ratio | true pose in set | failed "
        "| solver fallbacks |",
        "|---|---:|---:|---:|---|---:|---:|---:|---:|---:|---:|",
    ]
    for name, a in aggregates.items():
        hist = ", ".join(f"{k}: {v}" for k, v in a.legs_completed.items())
        lines.append(
            f"| {name} | {a.n_runs} | {a.fraction_collided:.0%} | {fmt(a.mean_collision_leg, 1)} "
            f"| {hist} | {fmt(a.drift_slope_median)} | {fmt(a.max_drift, 1)} "
            f"| {fmt(a.xy_ratio)} | "
            + ("–" if a.containment is None else f"{a.containment:.1%}")
            + f" | {a.failed} | {a.solver_fallbacks} |"
        )
    failures = [(name, seed, why) for name, a in aggregates.items() for seed, why in a.failures]
    if failures:
        lines += ["", "Failed runs:", ""]
        lines += [f"- {name}, seed {seed}: {why or 'no reason recorded'}"
                  for name, seed, why in failures]
    return "\n".join(lines) + "\n"
