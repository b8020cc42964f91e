"""Compile the toolkit's kernels now, instead of on a first run (``python -m experiments compile``).

numba compiles a kernel the first time it is called with new argument types, and caches the
machine code on disk (:func:`setfusion.caches.numba_cache_dir`); a first run therefore spends
its first seconds compiling. :func:`compile_kernels` calls the toolkit's public entry points
once each on small inputs on the paper's map — collision checks, ray casting, one estimation
cycle (closed form and the EKF), the prediction behind the planner's field, the batched and the
n-D fusion — so that every kernel a run reaches is compiled, or loaded from the cache, for the
argument types the run gives it. The calls are the runs' own code paths, so nothing is recorded
and nothing needs re-recording when a kernel changes.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable

import numpy as np

__all__ = ["compile_kernels", "warmups"]


def warmups() -> list[tuple[str, Callable[[], object]]]:
    """The calls that compile the kernels, in the order a run reaches them: ``(name, call)``."""
    from .estimator import (
        CEstimator,
        Consensus,
        EkfLocalizer,
        PriorModel,
        predict_uncertainty,
        predict_uncertainty_grid,
    )
    from .fusion import fuse, parallel_cut_batch
    from .sets import AngleInterval, Ellipsoid, Strip
    from .world import (
        OdometryErrorBounds,
        clearance,
        free_mask,
        load_paper_map,
        paper_sensor,
        swept_disk_collision,
        swept_free_mask,
    )

    world, sensor = load_paper_map(), paper_sensor()
    pose = np.array([60.0, 80.0, 0.3])  # a free pose in the paper map's area A
    scan = sensor.measure(world, pose, np.random.default_rng(0))
    prior = Consensus(Ellipsoid(pose[:2] + 0.5, 4.0 * np.eye(2)),
                      AngleInterval(pose[2] + 0.01, 0.03))
    pts = np.array([[60.0, 80.0], [100.0, 60.0]])
    thetas = -math.pi + np.arange(4) * (math.pi / 2)
    E3 = Ellipsoid(np.zeros(3), np.eye(3))

    def collision() -> object:
        swept_disk_collision(world, pts[0], pts[1], 9.0)
        swept_free_mask(world, pts, pts[::-1], 9.0)
        return clearance(world, pts), free_mask(world, pts, 9.0)

    def ekf() -> object:
        P = np.diag([1.0, 1.0, 1e-4])
        return EkfLocalizer(world, sensor, OdometryErrorBounds(), pose, P).update(scan)

    return [
        ("collision", collision),
        ("estimation cycle", lambda: CEstimator(world, sensor).estimate(prior, scan)),
        ("EKF update", ekf),
        ("field prediction", lambda: predict_uncertainty_grid(
            world, sensor, np.array([60.0, 100.0]), np.array([60.0, 80.0]), thetas,
            PriorModel(3.0, 0.03))),
        ("scattered prediction", lambda: predict_uncertainty(
            world, sensor, np.column_stack([pts, [0.1, 0.7]]), PriorModel(3.0, 0.03))),
        ("2-D fusion", lambda: parallel_cut_batch(
            np.zeros((1, 2)), np.eye(2)[None], np.ones((1, 2)), [-0.5], [0.5])),
        ("n-D fusion", lambda: (fuse(E3, Strip([1.0, 0.0, 0.0], -0.5, 0.5)),
                                fuse(E3, Strip([1.0, 0.0, 0.0], -0.5, 0.5), method="deller"))),
    ]


def compile_kernels(progress: Callable[[str, float], None] | None = None) -> list[str]:
    """Run every call of :func:`warmups`; return the failures, one line each.

    ``progress(name, seconds)`` is called after each. A call that fails leaves its kernels to be
    compiled when a run reaches them (the failure is reported, the others still run).
    """
    failures: list[str] = []
    for name, call in warmups():
        t0 = time.perf_counter()
        try:
            call()
        except Exception as exc:  # noqa: BLE001 - one failed call must not stop the others
            failures.append(f"{name}: {type(exc).__name__}: {exc}")
        if progress is not None:
            progress(name, time.perf_counter() - t0)
    return failures
