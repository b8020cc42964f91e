"""Every knob from YAML: the schema, its descriptions, round trips and the wiring to the code."""

from __future__ import annotations

import math
from pathlib import Path

import jsonschema
import pytest

from experiments.config import (
    SHIPPED_CONFIGS,
    config_schema,
    config_to_yaml,
    load_config,
    pose_of,
    raw_config,
)
from setfusion.errors import ConfigError

# a value different from the default for every knob added to YAML
KNOBS = {
    "path": {
        "start": [20.0, 23.0, 90.0],
        "goal": "g",
        "planner": {
            "connectivity": 8,
            "field": {"prior_radius": 4.5, "prior_arc_deg": 2.0, "measure": "area",
                      "theta_weight": 0.5},
            "waypoints": {"window": 12.0, "criterion": "max_semi_axis", "sample_step": 2.0},
            "refinement": {"max_iter": 77, "tol": 1e-6, "acceptable_tol": 1e-4,
                           "max_retries": 1, "max_segment_factor": 2.0,
                           "clearance_samples": 5},
        },
    },
    "localization": {
        "rings": [4, 8], "n_orientations": 5, "q": 2, "workspace_prior": False,
        "gate": {"directed": False, "trim_threshold": 2.0, "max_trim_fraction": 0.1,
                 "max_unexplained": None},
    },
    "sensor": {"n_beams": 270, "fov": 3 * math.pi / 2, "max_range": 150.0,
               "range_error": 0.3, "bearing_error": 0.002},
}


def _leaves(data: object, prefix: str = "") -> dict[str, object]:
    if isinstance(data, dict):
        out: dict[str, object] = {}
        for k, v in data.items():
            out.update(_leaves(v, f"{prefix}.{k}" if prefix else k))
        return out
    return {prefix: data}


def test_shipped_configs_validate_against_the_schema() -> None:
    schema = config_schema()
    jsonschema.Draft202012Validator.check_schema(schema)
    for name in SHIPPED_CONFIGS:
        jsonschema.validate(raw_config(name), schema)  # the files as written (with extends)
        jsonschema.validate(load_config(name).model_dump(mode="json"), schema)  # resolved


@pytest.mark.parametrize(
    "bad",
    [{"legs": True}, {"legs": 0}, {"robot": {"radious": 9}}, {"path": {"start": [1, 2]}},
     {"path": {"planner": {"connectivity": 12}}}, {"sensor": {"n_beams": 10**9}}],
)
def test_schema_and_loader_refuse_the_same_bad_values(bad: dict) -> None:
    schema = config_schema()
    with pytest.raises(jsonschema.ValidationError):
        jsonschema.validate(bad, schema)
    with pytest.raises(ConfigError):
        load_config("default", bad)


def test_every_field_of_the_schema_has_a_description() -> None:
    schema = config_schema()
    nodes = {"ExperimentConfig": schema, **schema["$defs"]}
    missing = [f"{name}.{key}" for name, node in nodes.items()
               for key, prop in node.get("properties", {}).items()
               if len(prop.get("description", "")) < 10]
    assert missing == []
    assert len(nodes) >= 15  # every nested section is a documented model


def test_every_knob_round_trips_through_the_resolved_yaml(tmp_path: Path) -> None:
    cfg = load_config("default", KNOBS)
    f = tmp_path / "config.resolved.yaml"
    f.write_text(config_to_yaml(cfg), encoding="utf-8")
    again = load_config(f)
    assert again == cfg
    dumped = _leaves(again.model_dump(mode="json"))
    for key, value in _leaves(KNOBS).items():
        assert dumped[key] == value, key


def test_knobs_reach_the_planner_and_the_estimator() -> None:
    from experiments.localizers import make_localizer
    from experiments.runner import planner_config, prepare

    cfg = load_config("default", {**KNOBS, "path": {**KNOBS["path"], "kind": "waypoints",
                                                   "waypoints": [[30, 62], [60, 72]]}})
    pc = planner_config(cfg)
    assert pc.connectivity == 8
    assert pc.prior.location_radius == 4.5
    assert pc.prior.theta_halfwidth == pytest.approx(math.radians(2.0))
    assert (pc.measure.base, pc.measure.theta_weight) == ("area", 0.5)
    assert (pc.waypoints.window, pc.waypoints.uncertainty, pc.waypoints.sample_step) == \
        (12.0, "max_semi_axis", 2.0)
    assert (pc.refine_config.max_iter, pc.refine_config.clearance_samples) == (77, 5)
    est = make_localizer(prepare(cfg)).estimator
    c = est.config
    assert (c.directed_gate, c.trim_threshold, c.max_trim_fraction, c.max_unexplained) == \
        (False, 2.0, 0.1, None)
    assert c.clip_to_workspace is False and c.max_rejected == 2
    assert c.matching.rings == (4, 8) and c.matching.n_orientations == 5
    assert c.robot_radius == cfg.robot.radius
    assert est.sensor.n_beams == 270 and est.sensor.fov == pytest.approx(3 * math.pi / 2)


def test_yaml_defaults_are_the_codes_defaults() -> None:
    """The documented defaults of the config equal those of the classes they configure."""
    from experiments.config import (
        FieldSettings,
        GateSettings,
        PlannerSettings,
        RefineSettings,
        WaypointSettings,
    )
    from planning.field import DEFAULT_PRIOR_RADIUS, DEFAULT_PRIOR_THETA_HALFWIDTH, FieldMeasure
    from planning.refine import RefineConfig
    from planning.suf import PlannerConfig as SufPlannerConfig
    from planning.waypoints import WaypointConfig
    from setfusion.estimator.cestimator import CEstimatorConfig

    f = FieldSettings()
    assert f.prior_radius == DEFAULT_PRIOR_RADIUS
    assert math.radians(f.prior_arc_deg) == pytest.approx(DEFAULT_PRIOR_THETA_HALFWIDTH)
    assert (f.measure, f.theta_weight) == (FieldMeasure().base, FieldMeasure().theta_weight)
    w, cw = WaypointSettings(), WaypointConfig()
    assert (w.window, w.criterion, w.sample_step) == (cw.window, cw.uncertainty, cw.sample_step)
    r, cr = RefineSettings(), RefineConfig()
    for key, value in r.model_dump().items():
        assert getattr(cr, key) == value, key
    assert PlannerSettings().connectivity == SufPlannerConfig().connectivity
    g, ce = GateSettings(), CEstimatorConfig()
    assert (g.directed, g.trim_threshold, g.max_trim_fraction, g.max_unexplained) == \
        (ce.directed_gate, ce.trim_threshold, ce.max_trim_fraction, ce.max_unexplained)


def test_start_and_goal_as_poses() -> None:
    from setfusion.world.maps import load_paper_map

    world = load_paper_map()
    cfg = load_config("default", {"path": {"start": [20, 23, 90], "goal": "g"}})
    s, g = pose_of(cfg, "start", world), pose_of(cfg, "goal", world)
    assert s.tolist() == pytest.approx([20.0, 23.0, math.pi / 2])
    assert g.tolist() == pytest.approx(list(world.configurations["g"]))
    with pytest.raises(ConfigError, match=r"path\.start"):
        load_config("default", {"path": {"start": [20, 23]}})
    with pytest.raises(ConfigError, match=r"path\.goal"):
        load_config("default", {"path": {"goal": [20, "x", 0]}})


def test_default_is_neutral_and_the_paper_calibration_is_in_the_paper_configs() -> None:
    default = load_config("default")
    assert "paper" not in default.description.lower()
    t = default.odometry.true.systematic
    assert (t.slope_scale, t.drift_per_inch, t.distance_scale) == (0.0, 0.0, 0.0)
    for name in ("test1", "test2", "test3", "test4"):
        cfg = load_config(name)
        assert cfg.odometry.true.systematic.slope_scale == 0.008  # the paper's floor slope
        assert cfg.sensor.max_range == 60.0  # the paper's laser (paper_sensor)
