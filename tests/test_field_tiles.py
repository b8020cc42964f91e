"""The field in tiles (planning.field): the same numbers as the whole-map prediction.

Oracles: :func:`setfusion.estimator.prediction.predict_uncertainty` called with the whole map
on every free configuration (the untiled computation, in chunks of whole cells like the
field's); the cache's own files (which tiles exist, which were recomputed); pickle round trips.
"""

from __future__ import annotations

import math
import pickle
import threading
import time
import tracemalloc
from concurrent.futures import ProcessPoolExecutor, ThreadPoolExecutor
from multiprocessing import get_context

import numpy as np
import pytest

import planning.field as field_module
from planning.cache import FieldCache
from planning.field import FieldMeasure, GridSpec, compute_suf_field, default_prior
from setfusion.errors import ConfigError, ValidationError
from setfusion.estimator.cestimator import CEstimatorConfig
from setfusion.estimator.lines import LineBoundConfig
from setfusion.estimator.prediction import PriorModel, predict_uncertainty
from setfusion.world.laser import LaserSensor, paper_sensor
from setfusion.world.maps import load_paper_map, random_map

COMPONENTS = ("area", "max_semi_axis", "min_semi_axis", "theta_halfwidth", "n_constraints",
              "status")


def _laser(fov_deg: float, n_beams: int, max_range: float) -> LaserSensor:
    return LaserSensor(n_beams=n_beams, fov=math.radians(fov_deg), max_range=max_range,
                       range_error=0.5, bearing_error=math.radians(0.25))


def _untiled(world, sensor, field, prior, config=None) -> dict[str, np.ndarray]:
    """The prediction with the whole map at every free configuration, shaped like the field."""
    fi, fj = np.nonzero(field.free)
    nt = field.thetas.shape[0]
    poses = np.column_stack([np.repeat(field.xs[fi], nt), np.repeat(field.ys[fj], nt),
                             np.tile(field.thetas, fi.shape[0])])
    step = 64 * nt  # whole cells: the prediction shares a cell's casts among its headings
    parts = [predict_uncertainty(world, sensor, poses[a:a + step], prior, config=config)
             for a in range(0, poses.shape[0], step)]
    return {name: np.concatenate([getattr(p, name) for p in parts]).reshape(fi.shape[0], nt)
            for name in COMPONENTS}


def _assert_same(field, oracle) -> None:
    fi, fj = np.nonzero(field.free)
    for name in ("area", "max_semi_axis", "min_semi_axis", "theta_halfwidth"):
        got = getattr(field, name)[fi, fj]
        assert np.isfinite(got).all()
        assert np.max(np.abs(got - oracle[name])) <= 1e-12, name
    assert np.array_equal(field.n_constraints[fi, fj], oracle["n_constraints"])
    assert np.array_equal(field.status[fi, fj], oracle["status"])
    assert (field.n_constraints[~field.free] == -1).all()
    assert np.isnan(field.values[~field.free]).all()


@pytest.fixture(scope="module")
def paper():
    return load_paper_map()


@pytest.fixture(scope="module")
def city():
    """A map with many segments (the cull runs): 60 random obstacles in 400 x 300 in."""
    world = random_map(np.random.default_rng(25), n_obstacles=60, size=(400.0, 300.0))
    assert len(world.segments) > 200
    return world


@pytest.mark.parametrize("sensor", [paper_sensor(), _laser(270.0, 271, 60.0)],
                         ids=["paper-laser", "270-degree"])
def test_tiled_field_equals_the_untiled_prediction_on_the_paper_map(paper, sensor, tmp_path):
    field = compute_suf_field(paper, sensor, GridSpec(4.0, 4.0, 30.0), cache=FieldCache(tmp_path),
                              progress=False)
    assert field.tiles is not None and field.tiles.count > 4  # 48 in tiles of 12 x 12 cells
    _assert_same(field, _untiled(paper, sensor, field, default_prior()))


@pytest.mark.parametrize(
    ("sensor", "prior", "passes"),
    [(_laser(270.0, 271, 90.0), default_prior(), 2),
     (_laser(360.0, 360, 90.0), default_prior(), 2),
     (_laser(180.0, 91, 120.0), PriorModel(6.0, math.radians(4.0)), 3)],
    ids=["270-degree", "full-circle", "wide-prior-3-passes"])
def test_culled_tiles_equal_the_whole_map_prediction(city, sensor, prior, passes, tmp_path):
    config = CEstimatorConfig(lines=LineBoundConfig(gate_passes=passes))
    grid = GridSpec(8.0, 8.0, 45.0, bounds=(40.0, 232.0, 40.0, 232.0))
    field = compute_suf_field(city, sensor, grid, prior, cache=FieldCache(tmp_path),
                              progress=False, estimator=config)
    assert 12 <= field.tiles.count <= 16  # of 4 x 4 (those with a free cell)
    # each tile predicted with a fraction of the map's segments
    assert field.tiles.max_segments < 0.6 * len(city.segments)
    assert (field.n_constraints[field.free] > 0).mean() > 0.5  # the scans constrain the sets
    _assert_same(field, _untiled(city, sensor, field, prior, config))


def test_tiles_are_cached_and_recomputed_one_by_one(paper, tmp_path):
    cache = FieldCache(tmp_path)
    sensor = paper_sensor()
    grid = GridSpec(4.0, 4.0, 30.0)
    first = compute_suf_field(paper, sensor, grid, cache=cache, progress=False)
    n = first.tiles.count
    assert not first.from_cache and first.tiles.from_cache == 0
    files = sorted(tmp_path.glob("*.npz"))
    tiles = [f for f in files if "area" in np.load(f).files]
    assert len(tiles) == n and len(files) == n + 1  # and one entry: free mask, clearance
    again = compute_suf_field(paper, sensor, grid, cache=cache, progress=False)
    assert again.from_cache and again.tiles.from_cache == n
    assert again.cache_key == first.cache_key
    # another measure reads the same tiles
    other = compute_suf_field(paper, sensor, grid, cache=cache, progress=False,
                              measure=FieldMeasure("area"))
    assert other.tiles.from_cache == n and other.cache_key != first.cache_key
    assert np.array_equal(other.values, first.area, equal_nan=True)
    assert len(list(tmp_path.glob("*.npz"))) == n + 2  # its own free mask entry
    # a lost tile is recomputed alone, to the same numbers
    max(tiles, key=lambda f: f.stat().st_size).unlink()
    redo = compute_suf_field(paper, sensor, grid, cache=cache, progress=False)
    assert redo.tiles.from_cache == n - 1 and not redo.from_cache
    assert len(list(tmp_path.glob("*.npz"))) == n + 2
    for name in (*COMPONENTS, "values", "free", "clearance"):
        assert np.array_equal(getattr(redo, name), getattr(first, name), equal_nan=True)


class _RecordingExecutor:
    """The least an executor offers: ``submit(fn, arg)``, futures with ``result()``/``cancel()``.

    With ``fail_at`` the future of that submission raises; the ones queued after it must be
    cancelled.
    """

    def __init__(self, fail_at: int | None = None) -> None:
        self.submitted = 0
        self.cancelled = 0
        self.fail_at = fail_at

    def submit(self, fn, *args):
        self.submitted += 1
        failing = self.submitted == self.fail_at
        value = None if failing else fn(*args)
        owner = self

        class Future:
            def result(self):
                if failing:
                    raise RuntimeError("worker lost")
                return value

            def cancel(self):
                owner.cancelled += 1
                return True

        return Future()


def test_executors_compute_the_same_tiles(city, tmp_path):
    sensor = _laser(270.0, 271, 90.0)
    grid = GridSpec(8.0, 8.0, 45.0, bounds=(40.0, 232.0, 40.0, 136.0))
    here = compute_suf_field(city, sensor, grid, use_cache=False, progress=False)
    rec = _RecordingExecutor()
    recorded = compute_suf_field(city, sensor, grid, use_cache=False, progress=False,
                                 executor=rec)
    assert rec.submitted == here.tiles.count == 8
    with ProcessPoolExecutor(2, mp_context=get_context("spawn")) as pool:  # pickled tasks
        pooled = compute_suf_field(city, sensor, grid, use_cache=False, progress=False,
                                   executor=pool)
    for f in (recorded, pooled):
        for name in (*COMPONENTS, "values"):
            assert np.array_equal(getattr(f, name), getattr(here, name), equal_nan=True)
    failing = _RecordingExecutor(fail_at=1)
    with pytest.raises(RuntimeError, match="worker lost"):
        compute_suf_field(city, sensor, grid, use_cache=False, progress=False, executor=failing)
    assert failing.submitted == 8 and failing.cancelled == 7  # all queued behind the failure
    with pytest.raises(ValidationError, match="executor: expected an object with submit"):
        compute_suf_field(city, sensor, grid, use_cache=False, progress=False, executor=4)


class _OneWorkerPool(ThreadPoolExecutor):
    """Two threads that report themselves as one Dask worker's (``nthreads``): 2 tiles in flight.

    The first tile is held back for a while; the log records every submission and finish.
    """

    def __init__(self) -> None:
        super().__init__(2)
        self.log: list[tuple[str, int]] = []
        self.lock = threading.Lock()
        self.in_flight = self.peak = 0

    def nthreads(self) -> dict[str, int]:
        return {"tcp://worker": 1}

    def submit(self, fn, *args):
        with self.lock:
            k = sum(e == "submit" for e, _ in self.log)
            self.log.append(("submit", k))
            self.in_flight += 1
            self.peak = max(self.peak, self.in_flight)

        def run():
            if k == 0:
                time.sleep(1.0)  # the slow tile
            try:
                return fn(*args)
            finally:
                with self.lock:
                    self.log.append(("finish", k))
                    self.in_flight -= 1

        return super().submit(run)


def test_tiles_are_handed_out_as_workers_finish(city):
    """A Dask client's workers get a tile as soon as one is done, with threads + 1 in flight."""
    sensor = _laser(270.0, 271, 90.0)
    grid = GridSpec(8.0, 8.0, 45.0, bounds=(40.0, 232.0, 40.0, 136.0))
    here = compute_suf_field(city, sensor, grid, use_cache=False, progress=False)
    with _OneWorkerPool() as pool:
        got = compute_suf_field(city, sensor, grid, use_cache=False, progress=False,
                                executor=pool)
    for name in (*COMPONENTS, "values"):
        assert np.array_equal(getattr(got, name), getattr(here, name), equal_nan=True)
    assert pool.peak == 2  # 1 thread + 1, not all 8 tiles at once
    # the other slot went on through the tiles while the slow first one ran
    assert pool.log.index(("submit", here.tiles.count - 1)) < pool.log.index(("finish", 0))


def test_grid_too_large_is_refused_before_allocating(paper, tmp_path):
    huge = GridSpec(dx=0.01, dy=0.01, dtheta_deg=1.0)  # 18000 x 12000 x 360 configurations
    tracemalloc.start()
    try:
        with pytest.raises(ConfigError, match=r"grid: a field of 18000 x 12000 x 360 = "
                                              r"77760000000 configurations.*GiB") as e:
            compute_suf_field(paper, paper_sensor(), huge, cache=FieldCache(tmp_path),
                              progress=False)
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert "coarsen the grid (dx, dy or dtheta_deg)" in str(e.value)
    assert "memory_budget" not in str(e.value)
    assert peak < 50 * 2**20  # nothing of the grid's size was allocated


def test_maps_pickle_and_restrict_their_segments(city):
    back = pickle.loads(pickle.dumps(city))
    assert back.obstacles == city.obstacles and back.boundary.equals(city.boundary)
    for name in ("p0", "p1", "normal_angle", "distance", "owner"):
        assert np.array_equal(getattr(back.segments, name), getattr(city.segments, name))
    paper = load_paper_map()
    again = pickle.loads(pickle.dumps(paper))
    assert dict(again.configurations).keys() == {"s", "g"}
    assert np.array_equal(again.configuration("s"), paper.configuration("s"))
    assert again.areas.keys() == paper.areas.keys()
    with pytest.raises(TypeError):
        again.configurations["x"] = np.zeros(3)  # still read-only

    keep = np.array([0, 5, 9, len(city.segments) - 1])
    sub = city.with_visible_segments(keep)
    assert len(sub.segments) == 4 and len(city.segments) > 4
    assert np.array_equal(sub.segments.p1, city.segments.p1[keep])
    assert np.array_equal(sub.segments.edge_vectors, city.segments.edge_vectors[keep])
    assert sub.obstacles == city.obstacles and sub.free_space.equals(city.free_space)
    for bad in ([3, 1], [0, len(city.segments)], [-1, 2], [[0, 1]], [0.0, 1.0]):
        with pytest.raises(ValidationError, match="index: expected strictly increasing"):
            city.with_visible_segments(np.array(bad))
    assert len(city.with_visible_segments(np.zeros(0, dtype=np.int64)).segments) == 0


def test_tile_results_do_not_depend_on_the_tiling(paper, tmp_path, monkeypatch):
    """One tile covering the grid (the untiled case) gives the tiled field's numbers."""
    sensor = _laser(270.0, 271, 60.0)
    grid = GridSpec(6.0, 6.0, 30.0)
    tiled = compute_suf_field(paper, sensor, grid, use_cache=False, progress=False)
    monkeypatch.setattr(field_module, "TILE_SIDE", 1000.0)
    whole = compute_suf_field(paper, sensor, grid, use_cache=False, progress=False)
    assert whole.tiles.count == 1 < tiled.tiles.count
    for name in (*COMPONENTS, "values"):
        assert np.array_equal(getattr(whole, name), getattr(tiled, name), equal_nan=True)


def test_gate_reach_is_the_radius_of_the_consensus_that_gates_pass_two(city):
    """gate_reach against the first pass's constraints fused with X̃ by the estimator's fusion."""
    import shapely

    from setfusion.estimator.core import fuse_strips
    from setfusion.estimator.prediction import predict_constraints

    sensor, prior = _laser(270.0, 271, 90.0), PriorModel(20.0, math.radians(5.0))
    rng = np.random.default_rng(7)
    free = city.free_space
    x0, y0, x1, y1 = free.bounds
    pts = []
    while len(pts) < 40:
        p = rng.uniform([x0, y0], [x1, y1])
        if free.contains(shapely.Point(*p)):
            pts.append(p)
    poses = np.column_stack([np.array(pts), rng.uniform(-math.pi, math.pi, 40)])
    pu = predict_uncertainty(city, sensor, poses, prior)
    one = CEstimatorConfig(lines=LineBoundConfig(gate_passes=1))
    pc = predict_constraints(city, sensor, poses, config=one, prior=prior)
    R = prior.location_radius
    shapes = np.broadcast_to((R * R) * np.eye(2), (40, 2, 2)).copy()
    res, empty = fuse_strips(np.ascontiguousarray(poses[:, :2]), shapes, pc.normals, pc.lo,
                             pc.hi, pc.active)
    gates = ~np.asarray(empty) & (np.asarray(res.status) <= 1) & pc.active.any(axis=1)
    lam = np.linalg.eigvalsh(np.asarray(res.shapes))[:, -1]
    oracle = np.where(gates, np.hypot(*(np.asarray(res.centers) - poses[:, :2]).T)
                      + np.sqrt(lam), R)
    oracle = np.maximum(oracle, R)
    assert gates.sum() >= 20  # most poses fuse a first pass
    assert (oracle[gates] > R).any()  # some first-pass consensus reaches past X̃
    assert np.allclose(pu.gate_reach, oracle, rtol=1e-12, atol=1e-12)
    no_second = predict_uncertainty(city, sensor, poses, prior, config=one)
    assert np.array_equal(no_second.gate_reach, np.full(40, R))  # one pass: X̃ gates alone


def test_a_short_cull_radius_is_widened_to_the_reported_reach(city, tmp_path, monkeypatch):
    """With ϱ guessed as R₀ some poses are predicted again, and the field is still exact."""
    sensor, prior = _laser(270.0, 271, 90.0), PriorModel(20.0, math.radians(5.0))
    grid = GridSpec(8.0, 8.0, 45.0, bounds=(40.0, 232.0, 40.0, 136.0))
    calls = []
    inner = field_module._predict_poses

    def counting(task, world, poses, index, out):
        calls.append((len(world.segments), index.shape[0]))
        return inner(task, world, poses, index, out)

    monkeypatch.setattr(field_module, "_CULL_REACH_GUESS", 1.0)
    monkeypatch.setattr(field_module, "_predict_poses", counting)
    field = compute_suf_field(city, sensor, grid, prior, use_cache=False, progress=False)
    assert len(calls) > field.tiles.count  # some tile needed a larger subset
    # ... for some of its poses only, with more segments
    assert any(b[0] > a[0] and 0 < b[1] < a[1] for a, b in zip(calls, calls[1:], strict=False))
    _assert_same(field, _untiled(city, sensor, field, prior))


def test_culled_tiles_with_a_laser_off_the_rotation_axis(city, tmp_path):
    """A mounted laser scans from p ⊕ mount: the cull casts from there too (exact again)."""
    sensor = LaserSensor(n_beams=271, fov=math.radians(270.0), max_range=90.0, range_error=0.5,
                         bearing_error=math.radians(0.25), mount=(10.0, 4.0, 0.3))
    prior = PriorModel(8.0, math.radians(3.0))
    grid = GridSpec(8.0, 8.0, 45.0, bounds=(40.0, 232.0, 40.0, 136.0))
    field = compute_suf_field(city, sensor, grid, prior, use_cache=False, progress=False)
    assert field.tiles.max_segments < 0.6 * len(city.segments)
    assert (field.n_constraints[field.free] > 0).mean() > 0.5
    _assert_same(field, _untiled(city, sensor, field, prior))


def test_tiles_on_threads_give_the_serial_field(paper, monkeypatch):
    """In process, one tile per numba thread: the field of the tiles run one after the other."""
    import numba

    sensor = _laser(270.0, 271, 60.0)
    grid = GridSpec(6.0, 6.0, 30.0)
    pools = []
    real = field_module._tile_threads
    monkeypatch.setattr(field_module, "_tile_threads", lambda n: pools.append(real(n))
                        or pools[-1])
    threaded = compute_suf_field(paper, sensor, grid, use_cache=False, progress=False)
    threads = numba.get_num_threads()
    assert (pools[0] is not None) == (threads > 1)  # a pool exactly when there are threads
    numba.set_num_threads(1)
    try:
        serial = compute_suf_field(paper, sensor, grid, use_cache=False, progress=False)
    finally:
        numba.set_num_threads(threads)
    assert pools[1] is None and threaded.tiles.count > 1
    for name in (*COMPONENTS, "values"):
        assert np.array_equal(getattr(threaded, name), getattr(serial, name), equal_nan=True)


def test_a_failing_tile_on_threads_raises_its_error(paper, monkeypatch):
    def boom(task):
        raise RuntimeError("tile failed")

    monkeypatch.setattr(field_module, "_compute_tile", boom)
    with pytest.raises(RuntimeError, match="tile failed"):
        compute_suf_field(paper, _laser(270.0, 271, 60.0), GridSpec(6.0, 6.0, 30.0),
                          use_cache=False, progress=False)
