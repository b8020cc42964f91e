"""User waypoints and the sensing heading: given per waypoint, or the field's least uncertain.

With ``path.kind: waypoints`` there is no planner, so no field tells the robot where to face
before it scans. A waypoint ``[x, y, heading_deg]`` gives the heading; a waypoint ``[x, y]``
with a laser under 360° gets argmin_θ f(x, y, θ) over the planner's heading grid. Oracle: the
estimator's prediction evaluated pose by pose over the heading grid, reduced by the field's
measure, and the robot's true heading at each scan.
"""

from __future__ import annotations

import json
import math
import textwrap
from pathlib import Path

import numpy as np
import pytest

from experiments.config import config_schema, load_config
from experiments.localizers import DeadReckoningLocalizer
from experiments.robot import OdometryErrorModel, SimulatedRobot
from experiments.runner import (
    HEADING_TIE_RTOL,
    build_sensor,
    load_world,
    planner_config,
    prepare,
    run_experiment,
)
from experiments.tracker import PathTracker
from setfusion.errors import ConfigError
from setfusion.estimator.prediction import predict_uncertainty
from setfusion.sets import wrap_angle
from setfusion.world.odometry import OdometryErrorBounds

WAYPOINTS = "[[30, 62], [60, 72, 90], [92, 72], [124, 72], [150, 62]]"
GIVEN = {1: 90.0}  # waypoint index -> the config's heading (degrees)


def _config(folder: Path, fov_deg: float, waypoints: str = WAYPOINTS) -> Path:
    p = folder / "cfg.yaml"
    p.write_text(textwrap.dedent(f"""
        extends: test1
        name: headings
        legs: 1
        sensor: {{fov_deg: {fov_deg:g}, n_beams: 181}}
        path:
          kind: waypoints
          waypoints: {waypoints}
          planner: {{resolution_theta_deg: 15.0}}
        output: {{figures: false}}
    """), encoding="utf-8")
    return p


def _field_oracle(cfg, x: float, y: float) -> tuple[np.ndarray, np.ndarray]:
    """f(x, y, θ_k) over the heading grid, one prediction per pose."""
    pc = planner_config(cfg)
    world, sensor = load_world(cfg), build_sensor(cfg)
    thetas = np.arange(round(360.0 / 15.0)) * math.radians(15.0)
    f = []
    for t in thetas:
        pu = predict_uncertainty(world, sensor, np.array([[x, y, t]]), pc.prior)
        f.append(float(pc.measure.combine(pu.area, pu.max_semi_axis, pu.theta_halfwidth)[0]))
    return thetas, np.array(f)


def test_a_180_degree_laser_scans_user_waypoints_at_the_least_uncertain_heading(tmp_path):
    cfg = load_config(_config(tmp_path, 180))
    outcome = run_experiment(cfg, tmp_path / "run")
    assert outcome.status == "completed"
    run = json.loads((tmp_path / "run" / "run.json").read_text())
    heads, sources = run["path"]["sensing_headings"], run["path"]["heading_sources"]
    assert len(heads) == len(cfg.path.waypoints) == len(sources)
    for i, (x, y, *given) in enumerate(cfg.path.waypoints):
        if given:
            assert sources[i] == "config" and heads[i] == pytest.approx(math.radians(GIVEN[i]))
            continue
        thetas, f = _field_oracle(cfg, x, y)
        assert f.max() - f.min() > 0.5  # the heading matters here: a wrong pick shows
        assert sources[i] == "field"
        first = np.flatnonzero(f <= f.min() + HEADING_TIE_RTOL * max(1.0, abs(f.min())))[0]
        assert heads[i] == pytest.approx(float(thetas[first]), abs=1e-9)  # first of the minima
    # the robot scanned facing them (up to its turn errors)
    for r in outcome.result.records:
        assert abs(float(wrap_angle(r.true_pose[2] - heads[r.waypoint - 1]))) < 0.1


def test_a_full_circle_laser_turns_only_where_a_heading_is_given(tmp_path):
    setup = prepare(load_config(_config(tmp_path, 360)))
    assert np.isnan(setup.sensing_headings).tolist() == [True, False, True, True, True]
    assert setup.sensing_headings[1] == pytest.approx(math.pi / 2)
    assert setup.path_info["heading_sources"] == ["arrival", "config", "arrival", "arrival",
                                                  "arrival"]
    plain = prepare(load_config(_config(tmp_path, 360, "[[30, 62], [60, 72], [92, 72]]")))
    assert plain.sensing_headings is None and "sensing_headings" not in plain.path_info
    # NaN in the tracker: no turn, the robot scans at its arrival heading
    wp = setup.waypoints
    robot = SimulatedRobot(setup.world, setup.sensor, np.array([*wp[0], 0.0]),
                           OdometryErrorModel.zero(), seed=0)
    result = PathTracker(robot, DeadReckoningLocalizer(OdometryErrorBounds.zero()), wp,
                         sensing_headings=setup.sensing_headings).run(1)
    arrival = [math.atan2(*(wp[i] - wp[i - 1])[::-1]) for i in range(1, len(wp))]
    for r in result.records[1:]:
        want = math.pi / 2 if r.waypoint == 2 else arrival[r.waypoint - 2]
        assert abs(float(wrap_angle(r.true_pose[2] - want))) < 1e-9


@pytest.mark.parametrize(("entry", "message"), [
    ("[60, 72, 90, 1]", r"path\.waypoints\[1\]: tuple should have at most 3 items"),
    ("[60]", r"path\.waypoints\[1\]: tuple should have at least 2 items"),
    ("[60, 72, .nan]", r"path\.waypoints\[1\]\[2\]: input should be a finite number"),
])
def test_a_bad_waypoint_is_refused_naming_it(tmp_path, entry, message):
    with pytest.raises(ConfigError, match=message):
        load_config(_config(tmp_path, 180, f"[[30, 62], {entry}]"))


def test_the_schema_documents_the_waypoint_heading():
    prop = config_schema()["$defs"]["PathConfig"]["properties"]["waypoints"]
    items = prop["anyOf"][0]["items"]
    assert (items["minItems"], items["maxItems"]) == (2, 3)
    assert "sensing heading (degrees)" in prop["description"]
    assert "least" in prop["description"] and "resolution_theta_deg" in prop["description"]
