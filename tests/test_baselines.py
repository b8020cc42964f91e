"""The baselines: the particle filter (MCL), the EKF's prior-knowledge options, the comparison.

What a user relies on in the particle filter: on the paper's test 1 with errors within their
bounds its estimate stays near the truth (:data:`MCL_ERROR_BOUND`), and when its particle hull
misses the true pose the miss is counted and reported.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import shapely

from experiments.config import load_config
from experiments.localizers import BASELINES, make_localizer
from experiments.paper import comparison_markdown, run_summary
from experiments.runner import prepare, simulate
from setfusion.errors import ConfigError
from setfusion.estimator.ekf import EkfConfig, project_to_halfplanes
from setfusion.estimator.mcl import MclConfig, MclLocalizer, ParticleSet
from setfusion.world.laser import paper_sensor
from setfusion.world.maps import load_paper_map
from setfusion.world.odometry import OdometryErrorBounds

MCL_ERROR_BOUND = 1.5
"""Largest position error (in) of the MCL's estimate on test 1 with in-bound errors (measured
≤ 0.5 in on seeds 0-1 over 2 legs; the C-estimator's drift there is ≤ 1 in)."""


@pytest.fixture(scope="module")
def test1_setup():
    return prepare(load_config("test1", {"legs": 2}))


@pytest.mark.parametrize("seed", [0, 1])
def test_mcl_stays_near_the_truth_on_test1(test1_setup, seed):
    result = simulate(test1_setup, seed=seed,
                      localizer=make_localizer(test1_setup, "mcl", seed=seed))
    assert result.status == "completed"
    s = run_summary(result)
    assert s["max_position_error"] <= MCL_ERROR_BOUND
    # containment is counted on every waypoint, misses included (not hidden)
    assert s["with_set"] == len(result.records) and 0 <= s["inside"] <= s["with_set"]
    flags = [r.inside_estimated for r in result.records]
    assert s["inside"] == sum(bool(f) for f in flags)


def test_mcl_is_reproducible_with_its_seed(test1_setup):
    a = simulate(test1_setup, seed=0, localizer=make_localizer(test1_setup, "mcl", seed=3))
    b = simulate(test1_setup, seed=0, localizer=make_localizer(test1_setup, "mcl", seed=3))
    np.testing.assert_array_equal([r.estimated.pose for r in a.records],
                                  [r.estimated.pose for r in b.records])


def test_hull_containment_on_vertices_and_just_outside():
    rng = np.random.default_rng(0)
    p = np.column_stack([rng.uniform(0, 10, 50), rng.uniform(0, 5, 50),
                         rng.uniform(-0.1, 0.1, 50)])
    ps = ParticleSet(p, np.full(50, 1 / 50))
    hull = shapely.MultiPoint(p[:, :2]).convex_hull
    verts = np.asarray(hull.exterior.coords)[:-1]
    th = ps.mean[2]
    for v in verts:  # every hull vertex is inside (boundary included)
        assert ps.contains(np.array([v[0], v[1], th]))
        # pushed 1e-6 outward from the centroid: outside
        c = np.asarray(hull.centroid.coords[0])
        out = v + 1e-6 * (v - c) / np.linalg.norm(v - c)
        assert not ps.contains(np.array([out[0], out[1], th]))
    # headings: the extreme particle's heading is inside the arc, beyond it is not
    inner = np.asarray(hull.centroid.coords[0])
    dev = np.abs(p[:, 2] - th).max()
    assert ps.contains(np.array([*inner, th + dev * (1 - 1e-9)]))
    assert not ps.contains(np.array([*inner, th + dev + 1e-6]))
    assert ps.hull_area() == pytest.approx(hull.area)


def test_floored_likelihood_keeps_particles_alive_far_from_the_truth():
    world, sensor = load_paper_map(), paper_sensor()
    mcl = MclLocalizer(world, sensor, OdometryErrorBounds(), MclConfig(n_particles=20, seed=0))
    truth = world.configurations["s"]
    scan = sensor.measure(world, truth, np.random.default_rng(0))
    far = np.array([90.0, 71.0, 1.0])  # in area B's channel, far from s
    mcl.particles = ParticleSet(np.vstack([np.tile(far, (19, 1)), truth]), np.full(20, 0.05))
    out = mcl.outside_counts(scan)
    assert out[-1] == 0  # the true pose's beams are all in their boxes (errors within bounds)
    assert out[0] > 10
    result = mcl.update(scan)
    assert np.all(np.isfinite(result.particles.weights)) and result.effective_size >= 1.0
    assert np.all(result.particles.weights > 0)
    # the true particle dominates: floor^(beams outside) is tiny for the far ones
    assert result.resampled and np.allclose(result.particles.particles, truth)


def test_mcl_config_rejects_bad_values():
    with pytest.raises(ConfigError, match="floor"):
        MclConfig(floor=0.0)
    with pytest.raises(ConfigError, match="n_particles"):
        MclConfig(n_particles=0)
    with pytest.raises(ConfigError, match="widening"):
        MclConfig(widening=0.5)
    with pytest.raises(ConfigError, match="beam_stride"):
        MclLocalizer(load_paper_map(), paper_sensor(), OdometryErrorBounds(),
                     MclConfig(beam_stride=361))  # more than the 360 beams


def test_projection_onto_the_workspace_is_the_clamp_for_a_rectangle():
    A = np.array([[1.0, 0.0], [-1.0, 0.0], [0.0, 1.0], [0.0, -1.0]])
    b = np.array([171.0, -9.0, 111.0, -9.0])  # 9 ≤ x ≤ 171, 9 ≤ y ≤ 111
    rng = np.random.default_rng(1)
    for t in rng.uniform(-50, 250, (200, 2)):
        np.testing.assert_allclose(project_to_halfplanes(t, A, b),
                                   [np.clip(t[0], 9, 171), np.clip(t[1], 9, 111)], atol=1e-12)
    inside = np.array([50.0, 50.0])
    np.testing.assert_array_equal(project_to_halfplanes(inside, A, b), inside)
    with pytest.raises(ConfigError, match="workspace_prior"):
        EkfConfig(workspace_prior=1)


def test_every_baseline_builds_and_states_its_prior_knowledge(test1_setup):
    for name in BASELINES:
        assert make_localizer(test1_setup, name).name == name
    with pytest.raises(ConfigError, match="baseline"):
        make_localizer(test1_setup, "kalman")


def test_comparison_reports_misses_and_dead_reckoning_in_its_own_column():
    row = {"mean_position_error": 0.1, "max_position_error": 0.2, "mean_set_area": 1.0,
           "max_drift": 0.5, "mean_estimate_ms": 3.0}
    data = {
        "legs": 1, "seeds": [0], "fusion": {},
        "prior_knowledge": {"mcl": BASELINES["mcl"], "dead_reckoning": BASELINES["dead_reckoning"]},
        "baselines": {"uniform": {"mcl": {0: {**row, "inside": 7, "with_set": 10}},
                                  "dead_reckoning": {0: {**row, "inside": 10, "with_set": 10}}}},
    }
    md = comparison_markdown(data)
    assert "uniform / mcl: 3" in md  # the three misses of the hull are reported
    mcl = next(line for line in md.splitlines() if line.startswith("| uniform | mcl |"))
    dead = next(line for line in md.splitlines() if line.startswith("| uniform | dead_reckoning"))
    assert mcl.split("|")[6].strip() == "7/10 (70%)" and mcl.split("|")[7].strip() == "–"
    assert dead.split("|")[6].strip() == "–" and dead.split("|")[7].strip() == "10/10 (100%)"
    assert BASELINES["mcl"] in md and math.isfinite(float(mcl.split("|")[9]))


def test_comparison_defines_every_noise_scenario_it_shows():
    from experiments.paper import NOISE_DEFINITIONS, NOISE_MODELS

    assert set(NOISE_DEFINITIONS) == set(NOISE_MODELS)  # every scenario has a definition
    row = {"mean_position_error": 0.1, "max_position_error": 0.2, "mean_set_area": 1.0,
           "max_drift": 0.5, "mean_estimate_ms": 3.0, "inside": 1, "with_set": 1}
    shown = ("uniform", "biased+sensor")
    data = {"legs": 1, "seeds": [0], "fusion": {}, "prior_knowledge": {},
            "baselines": {noise: {"mcl": {0: row}} for noise in shown}}
    lines = comparison_markdown(data).splitlines()
    table = next(i for i, ln in enumerate(lines) if ln.startswith("| noise |"))
    defined = [ln for ln in lines[:table] if ln.startswith("- `") and "`: " in ln]
    assert [ln.split("`")[1] for ln in defined] == list(shown)
    for noise in shown:
        assert f"- `{noise}`: {NOISE_DEFINITIONS[noise]}" in lines
    assert "- `adversarial`" not in lines  # only the scenarios shown


def test_comparison_journals_each_run_and_resumes_without_rerunning(tmp_path):
    import json

    from experiments.paper import run_comparison
    from experiments.persist import read_jsonl

    kw = {"legs": 1, "seeds": (0,), "methods": (), "localizers": ("dead_reckoning", "c_estimator"),
          "noises": ("uniform", "adversarial")}
    full = tmp_path / "full"
    run_comparison(full, **kw)
    journal = read_jsonl(full / "comparison.jsonl")
    # the header, then one record per run, in order
    assert journal[0]["part"] == "header" and journal[0]["config"] == "test1"
    assert [(r["group"], r["kind"]) for r in journal[1:]] == [
        ("uniform", "dead_reckoning"), ("uniform", "c_estimator"),
        ("adversarial", "dead_reckoning"), ("adversarial", "c_estimator")]
    # a comparison killed during its last run: that record is torn
    killed = tmp_path / "killed"
    killed.mkdir()
    lines = (full / "comparison.jsonl").read_text(encoding="utf-8").splitlines(keepends=True)
    (killed / "comparison.jsonl").write_text("".join(lines[:-1]) + lines[-1][:25],
                                             encoding="utf-8")
    with pytest.warns(UserWarning):  # the torn line is cut, with a warning
        run_comparison(killed, resume=True, **kw)
    a = json.loads((full / "comparison.json").read_text(encoding="utf-8"))
    b = json.loads((killed / "comparison.json").read_text(encoding="utf-8"))
    # the journalled runs are kept as they were (their cycle times too: they did not run again)
    for noise, kind in (("uniform", "dead_reckoning"), ("uniform", "c_estimator"),
                        ("adversarial", "dead_reckoning")):
        assert b["baselines"][noise][kind] == a["baselines"][noise][kind]
    # the rerun one is the same seed's run: the same but for its cycle time
    rerun_a, rerun_b = (d["baselines"]["adversarial"]["c_estimator"]["0"] for d in (a, b))
    assert rerun_a.pop("mean_estimate_ms") > 0 and rerun_b.pop("mean_estimate_ms") > 0
    assert rerun_a == rerun_b
    assert len(read_jsonl(killed / "comparison.jsonl")) == len(journal)
    with pytest.raises(ConfigError, match="--resume"):
        run_comparison(killed, resume=True, **{**kw, "legs": 2})
    with pytest.raises(ConfigError, match="noises"):
        run_comparison(killed, **{**kw, "noises": ("gaussian",)})


def test_mcl_global_start_is_uniform_over_the_free_space():
    """Every particle in the free space; the free area's halves get their share (binomial)."""
    world, sensor = load_paper_map(), paper_sensor()
    free = world.free_space
    mcl = MclLocalizer(world, sensor, OdometryErrorBounds(), MclConfig(n_particles=4000, seed=3))
    ps = mcl.initialize_global()
    p = ps.particles
    assert p.shape == (4000, 3) and np.allclose(ps.weights, 1.0 / 4000)
    assert shapely.contains_xy(free, p[:, 0], p[:, 1]).all()
    assert p[:, 2].min() >= -math.pi and p[:, 2].max() < math.pi
    assert abs(float(np.mean(p[:, 2] >= 0.0)) - 0.5) < 4 * math.sqrt(0.25 / 4000)  # 4σ
    x0, y0, x1, y1 = free.bounds
    left = free.intersection(shapely.box(x0, y0, 0.5 * (x0 + x1), y1)).area / free.area
    share = float(np.mean(p[:, 0] < 0.5 * (x0 + x1)))
    assert abs(share - left) < 4 * math.sqrt(left * (1 - left) / 4000)  # 4σ of a binomial
    again = MclLocalizer(world, sensor, OdometryErrorBounds(),
                         MclConfig(n_particles=4000, seed=3)).initialize_global()
    assert np.array_equal(again.particles, p)  # reproducible with its seed
