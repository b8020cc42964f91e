"""The SUF field and the paper's two paths (planning.suf, planning.cache).

Oracles: predict_uncertainty called on single poses (the field must be the estimator's
own prediction, number for number); the geometry of strips (parallel horizontal strips never
cut x, so the fused set keeps the prior's x extent); shapely for collisions; a recomputation
that would raise if the cache were not used.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
import shapely

import planning.field as field_module
from planning.cache import FieldCache, cache_key
from planning.field import GridSpec, compute_suf_field, default_prior
from planning.suf import PlannerConfig, plan_paper_paths
from setfusion.errors import ValidationError
from setfusion.estimator.prediction import PriorModel, predict_constraints, predict_uncertainty
from setfusion.world.laser import paper_sensor
from setfusion.world.maps import load_paper_map

COARSE = GridSpec(dx=4.0, dy=4.0, dtheta_deg=30.0)


@pytest.fixture(scope="module")
def world():
    return load_paper_map()


@pytest.fixture(scope="module")
def sensor():
    return paper_sensor()


@pytest.fixture(scope="module")
def field(world, sensor, tmp_path_factory):
    cache = FieldCache(tmp_path_factory.mktemp("suf-cache"))
    return compute_suf_field(world, sensor, COARSE, cache=cache, progress=False)


def test_field_equals_the_estimators_prediction_at_grid_configurations(world, sensor, field):
    rng = np.random.default_rng(11)
    fi, fj = np.nonzero(field.free)
    pick = rng.choice(fi.shape[0], size=25, replace=False)
    prior = default_prior()
    for n in pick:
        i, j = fi[n], fj[n]
        k = int(rng.integers(field.thetas.shape[0]))
        pose = np.array([[field.xs[i], field.ys[j], field.thetas[k]]])
        pu = predict_uncertainty(world, sensor, pose, prior)  # one pose, on its own
        assert abs(field.max_semi_axis[i, j, k] - pu.max_semi_axis[0]) <= 1e-12
        assert abs(field.min_semi_axis[i, j, k] - pu.min_semi_axis[0]) <= 1e-12
        assert abs(field.area[i, j, k] - pu.area[0]) <= 1e-12 * max(1.0, pu.area[0])
        assert abs(field.theta_halfwidth[i, j, k] - pu.theta_halfwidth[0]) <= 1e-12
        assert field.n_constraints[i, j, k] == pu.n_constraints[0]
        assert field.status[i, j, k] == pu.status[0]
        assert field.values[i, j, k] == field.max_semi_axis[i, j, k]  # default measure


def test_field_equals_a_loop_of_the_running_estimator(world, sensor, field):
    # the field is what CEstimator.estimate (default config) reports for the planner's prior
    # around each cell and the ideal scan there: one estimator, not a model of it
    from setfusion.estimator import CEstimator, Consensus

    est = CEstimator(world, sensor)
    prior = default_prior()
    rng = np.random.default_rng(12)
    fi, fj = np.nonzero(field.free)
    n_fused = 0
    for n in rng.choice(fi.shape[0], size=40, replace=False):
        i, j = fi[n], fj[n]
        k = int(rng.integers(field.thetas.shape[0]))
        X = np.array([field.xs[i], field.ys[j], field.thetas[k]])
        res = est.estimate(Consensus.around(X, prior.location_radius, prior.theta_halfwidth),
                           sensor.ideal_scan(world, X))
        assert field.area[i, j, k] == pytest.approx(res.consensus.area, rel=1e-9)
        assert field.max_semi_axis[i, j, k] == pytest.approx(res.consensus.max_semi_axis,
                                                             rel=1e-9)
        assert field.theta_halfwidth[i, j, k] == pytest.approx(
            res.consensus.orientation.halfwidth, abs=1e-12)
        assert field.n_constraints[i, j, k] == len(res.constraints)
        n_fused += bool(res.status.fused)
    assert n_fused >= 30


def test_free_mask_and_nan_outside(world, field):
    X, Y = np.meshgrid(field.xs, field.ys, indexing="ij")
    pts = shapely.points(X.ravel(), Y.ravel())
    walls = shapely.union_all([*world.obstacles, world.boundary.exterior])
    inside = shapely.contains(world.boundary, pts) & ~shapely.intersects(world.obstacle_union,
                                                                         pts)
    oracle = (inside & (shapely.distance(pts, walls) >= field.robot_radius)).reshape(X.shape)
    assert np.array_equal(field.free, oracle)
    assert np.isnan(field.values[~field.free]).all()
    assert np.isfinite(field.values[field.free]).all()


def test_field_is_high_with_parallel_edges_only_and_low_with_varied_ones(world, sensor, field):
    R0 = default_prior().location_radius
    fi, fj = np.nonzero(field.free)
    poses = np.column_stack([field.xs[fi], field.ys[fj], np.zeros(fi.shape[0])])
    pc = predict_constraints(world, sensor, poses, prior=default_prior())
    normals = world.segments.normal_angle
    parallel, varied = [], []
    for n in range(fi.shape[0]):
        act = pc.active[n]
        if not act.any():
            continue
        dirs = np.unique(np.round(np.mod(normals[act], math.pi), 6))  # strip directions
        a_max = field.max_semi_axis[fi[n], fj[n], 0]
        if dirs.shape[0] == 1 and np.isclose(dirs[0], math.pi / 2):  # only horizontal edges
            parallel.append(a_max)
        elif dirs.shape[0] >= 3:
            varied.append(a_max)
    parallel, varied = np.array(parallel), np.array(varied)
    assert parallel.size > 20 and varied.size > 20
    # horizontal strips never cut x: the fused ellipse keeps at least the prior's x extent
    assert parallel.min() >= R0 - 1e-9
    # three or more directions cut every direction (a few loose cases near the map's left
    # edge, where the constraining edges are far and their strips wide, stay above R0)
    assert np.mean(varied < R0) > 0.9
    assert np.median(varied) < 0.5 * parallel.min()
    # and the areas of the paper: the corridor of path a vs area B
    f2 = field.min_over_theta()
    X, Y = np.meshgrid(field.xs, field.ys, indexing="ij")
    in_a = field.free & shapely.contains_xy(world.areas["A"], X, Y)
    in_b = field.free & shapely.contains_xy(world.areas["B"], X, Y)
    assert np.median(f2[in_a]) > 2.0 * np.median(f2[in_b])


def test_cache_round_trip_and_key_changes(world, sensor, tmp_path, monkeypatch):
    cache = FieldCache(tmp_path)
    first = compute_suf_field(world, sensor, COARSE, cache=cache, progress=False)
    assert not first.from_cache and cache.path(first.cache_key).is_file()

    def boom(*args, **kwargs):
        raise AssertionError("recomputed instead of loading the cache")

    monkeypatch.setattr(field_module, "_compute_tile", boom)
    again = compute_suf_field(world, sensor, COARSE, cache=cache, progress=False)
    assert again.from_cache and again.cache_key == first.cache_key
    for name in ("values", "area", "max_semi_axis", "min_semi_axis", "theta_halfwidth",
                 "n_constraints", "status", "free", "clearance"):
        assert np.array_equal(getattr(again, name), getattr(first, name), equal_nan=True)
    monkeypatch.undo()
    other = dataclasses.replace(sensor, range_error=sensor.range_error * 1.5)
    changed = compute_suf_field(world, sensor=other, grid=COARSE, cache=cache, progress=False)
    assert changed.cache_key != first.cache_key and not changed.from_cache
    prior2 = PriorModel(2.5, math.radians(1.0))
    assert compute_suf_field(world, sensor, COARSE, prior2, cache=cache, progress=False,
                             use_cache=False).cache_key != first.cache_key
    # the key is exact: one ulp of a grid step changes it
    assert cache_key(a=1.0) != cache_key(a=float(np.nextafter(1.0, 2.0)))
    assert cache_key(a=1.0, b=(2, "x")) == cache_key(b=(2, "x"), a=1.0)


def test_cached_file_holds_exactly_the_field_arrays(field, tmp_path):
    """The .npz holds the nine field arrays and their digest, nothing else (no pickle)."""
    import zipfile

    cache = FieldCache(tmp_path)
    arrays = {"values": field.values, "free": field.free, "clearance": field.clearance,
              "area": field.area, "max_semi_axis": field.max_semi_axis,
              "min_semi_axis": field.min_semi_axis, "theta_halfwidth": field.theta_halfwidth,
              "n_constraints": field.n_constraints, "status": field.status}
    path = cache.save("0" * 64, arrays)
    with np.load(path, allow_pickle=False) as data:
        assert sorted(data.files) == sorted([*arrays, "__sha256__"])
        assert data["__sha256__"].dtype.kind == "U"
        for name, value in arrays.items():
            assert data[name].dtype == np.asarray(value).dtype
            assert np.array_equal(data[name], value, equal_nan=True)
    with zipfile.ZipFile(path) as zf:  # an independent look at the archive's members
        assert sorted(zf.namelist()) == sorted(f"{k}.npy" for k in [*arrays, "__sha256__"])
    assert cache.load("0" * 64).keys() == arrays.keys()
    with pytest.raises(ValidationError, match="expected a numeric or boolean array"):
        cache.save("1" * 64, {"values": np.array([None, 1.0], dtype=object)})
    assert not cache.path("1" * 64).exists()


def test_default_cache_dir_is_read_at_call_time(hermetic_field_cache, tmp_path, monkeypatch):
    """The suite's cache is the per-session directory; the variable is read on every call."""
    from pathlib import Path

    from planning.cache import CACHE_ENV_VAR, default_cache_dir

    assert default_cache_dir() == hermetic_field_cache
    assert Path.home() / ".cache" / "setfusion" not in (default_cache_dir(), FieldCache().directory)
    monkeypatch.setenv(CACHE_ENV_VAR, str(tmp_path / "elsewhere"))
    assert default_cache_dir() == tmp_path / "elsewhere" == FieldCache().directory
    monkeypatch.delenv(CACHE_ENV_VAR)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    assert default_cache_dir() == tmp_path / "xdg" / "setfusion"


def _setfusion_import_closure(start: str) -> set[str]:
    """``setfusion`` modules reachable from ``start`` through ``import`` statements (any depth,
    function-level imports included), with the package ``__init__`` files they run."""
    import ast
    from pathlib import Path

    import setfusion

    root = Path(setfusion.__file__).resolve().parent.parent

    def source(name: str) -> Path | None:
        p = root.joinpath(*name.split("."))
        if p.with_suffix(".py").is_file():
            return p.with_suffix(".py")
        return p / "__init__.py" if (p / "__init__.py").is_file() else None

    def with_parents(name: str) -> set[str]:
        parts = name.split(".")
        return {".".join(parts[:i]) for i in range(1, len(parts) + 1)
                if source(".".join(parts[:i])) is not None}

    def imports(name: str) -> set[str]:
        path = source(name)
        assert path is not None, name
        package = name if path.name == "__init__.py" else name.rpartition(".")[0]
        found: set[str] = set()
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.Import):
                found.update(a.name for a in node.names)
            elif isinstance(node, ast.ImportFrom):
                if node.level:
                    base = package.split(".")[: len(package.split(".")) - node.level + 1]
                    mod = ".".join(base + ([node.module] if node.module else []))
                else:
                    mod = node.module or ""
                found.add(mod)
                found.update(f"{mod}.{a.name}" for a in node.names)  # ``from pkg import module``
        out: set[str] = set()
        for m in found:
            if m.split(".")[0] == "setfusion":
                out |= with_parents(m)
        return out

    seen: set[str] = set()
    todo = sorted(with_parents(start))
    while todo:
        m = todo.pop()
        if m not in seen:
            seen.add(m)
            todo.extend(sorted(imports(m) - seen))
    return seen


def test_prediction_modules_cover_the_import_closure():
    """Every setfusion module the prediction imports is fingerprinted into the cache key."""
    import subprocess
    import sys

    closure = _setfusion_import_closure("setfusion.estimator.prediction")
    assert {"setfusion.fusion.merge", "setfusion.tolerances", "setfusion.world.raycast"} <= closure
    missing = closure - set(field_module.PREDICTION_MODULES)
    assert not missing, f"add to planning.field.PREDICTION_MODULES: {sorted(missing)}"
    # a second oracle: the modules a fresh interpreter actually loads
    code = ("import sys; import setfusion.estimator.prediction; "
            "print(' '.join(m for m in sys.modules if m.split('.')[0] == 'setfusion'))")
    loaded = set(subprocess.run([sys.executable, "-c", code], check=True, capture_output=True,
                                text=True).stdout.split())
    assert "setfusion.estimator.prediction" in loaded
    assert not loaded - set(field_module.PREDICTION_MODULES), sorted(loaded - closure)
    # every listed module exists (a typo would silently drop a file from the fingerprint)
    import importlib.util

    assert all(importlib.util.find_spec(m) is not None for m in field_module.PREDICTION_MODULES)


def test_bad_grid_specs():
    with pytest.raises(ValidationError, match="dtheta_deg"):
        GridSpec(dtheta_deg=7.0)
    with pytest.raises(ValidationError, match="dx"):
        GridSpec(dx=0.0)
    with pytest.raises(ValidationError, match="bounds"):
        GridSpec(bounds=(10.0, 0.0, 0.0, 5.0))


@pytest.fixture(scope="module")
def paper_paths(world, sensor, tmp_path_factory):
    cfg = PlannerConfig(grid=GridSpec(dx=2.0, dy=2.0, dtheta_deg=30.0))
    return plan_paper_paths(world, sensor, config=cfg,
                            cache=FieldCache(tmp_path_factory.mktemp("paper")))


def test_paper_paths_go_through_areas_a_and_b(world, paper_paths):
    a, b = paper_paths.shortest, paper_paths.suf
    la = shapely.LineString(a.path)
    lb = shapely.LineString(b.path)
    assert la.intersection(world.areas["B"]).length == 0.0  # path a stays in area A
    assert lb.intersection(world.areas["B"]).length > 100.0  # path b goes through area B
    assert paper_paths.areas_visited["shortest"] == ("A",)
    assert a.graph.length <= b.graph.length and a.length <= b.length
    assert b.field_integral < a.field_integral
    walls = shapely.union_all([*world.obstacles, world.boundary.exterior])
    for p in (a, b):
        for pts in (p.path, p.waypoints.waypoints[:, :2]):  # the path and the legs
            line = shapely.LineString(pts)
            assert world.boundary.contains(line)
            assert line.distance(walls) >= paper_paths.field.robot_radius - 1e-9
        assert np.allclose(p.waypoints.waypoints[0, :2], world.configuration("s")[:2])
        assert np.allclose(p.waypoints.waypoints[-1, :2], world.configuration("g")[:2])
        assert p.waypoints.n >= 3


def test_plots_draw_the_computed_field_and_paths(world, paper_paths, tmp_path):
    import matplotlib.pyplot as plt

    from planning.plotting import plot_field, plot_paper_paths

    fig, ax = plt.subplots()
    plot_field(paper_paths.field, ax, world=world)
    shown = ax.get_images()[0].get_array()
    assert np.array_equal(np.ma.filled(shown, np.nan), paper_paths.field.min_over_theta().T,
                          equal_nan=True)
    fig2, ax2 = plt.subplots()
    plot_paper_paths(world, paper_paths, ax2)
    fig2.savefig(tmp_path / "paths.png")
    lines = [ln for ln in ax2.get_lines() if ln.get_label().startswith(("a (", "b ("))
             and "graph path" not in ln.get_label()]
    assert len(lines) == 2
    graph = [ln for ln in ax2.get_lines() if "graph path" in ln.get_label()]
    assert len(graph) == sum(p.refinement is not None and p.refinement.accepted
                             for p in (paper_paths.shortest, paper_paths.suf))  # in the legend
    assert np.allclose(lines[0].get_xydata(), paper_paths.shortest.path)
    plt.close("all")
