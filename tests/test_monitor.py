"""The tracker's safety monitor and the adversarial odometry errors."""

from __future__ import annotations

import numpy as np
import pytest

from experiments.config import ConfigError, load_config
from experiments.localizers import DeadReckoningLocalizer, make_localizer
from experiments.monitor import MotionAction, SafetyMonitor
from experiments.records import HALT_REASON, TrackerStatus
from experiments.report import summary_dict
from experiments.robot import (
    ADVERSARY_SAMPLES,
    OdometryErrorModel,
    SimulatedRobot,
    adversarial_errors,
)
from experiments.runner import prepare, simulate
from experiments.tracker import PathTracker
from setfusion.errors import ValidationError
from setfusion.world.collision import clearance
from setfusion.world.laser import paper_sensor
from setfusion.world.maps import load_paper_map
from setfusion.world.odometry import (
    ERROR_FIELDS,
    MotionCommand,
    OdometryErrorBounds,
    motion_path,
)

# a path through area B of the paper map (collision-free for the 9 in robot)
AREA_B = [[30.0, 62.0], [60.0, 72.0], [92.0, 72.0], [124.0, 72.0], [150.0, 62.0]]
# the corridor of area A: 4 in of lateral clearance mid-corridor
CORRIDOR = [[25.0, 23.0], [155.0, 23.0]]


def _config(waypoints, **over):
    data = {"path": {"kind": "waypoints", "waypoints": waypoints}, "legs": 2, "seed": 3,
            "output": {"figures": False}}
    data.update(over)
    return load_config("test5", data)


@pytest.mark.parametrize("mode", ["random", "adversarial"])
def test_monitor_never_executes_an_uncertified_motion(mode: str) -> None:
    cfg = _config(AREA_B, odometry={"true": {"mode": mode}})
    setup = prepare(cfg)
    for seed in (0, 1):
        r = simulate(setup, seed=seed)
        assert not r.collided
        assert r.status in (TrackerStatus.COMPLETED, TrackerStatus.HALTED_SAFELY)
        executed = [c for c in r.certificates if c.executed]
        assert executed and all(c.certified and c.min_clearance >= 0.0 for c in executed)
        s = summary_dict(r)
        assert s["halted_safely"] is r.halted_safely
        leg1 = s["legs_detail"][0]["certificate"]
        assert leg1["certified"] and leg1["min_clearance"] >= 0.0


def test_too_large_a_set_halts_safely_without_moving() -> None:
    cfg = _config(CORRIDOR, localization={"kind": "dead_reckoning",
                                          "initial": {"position_radius": 5.0}})
    setup = prepare(cfg)
    r = simulate(setup)
    assert r.status is TrackerStatus.HALTED_SAFELY and r.halted_safely
    assert r.reason.startswith(HALT_REASON) and "toward waypoint 2 does not certify" in r.reason
    assert r.where == {"leg": 1, "waypoint": 2}
    assert not r.collided and r.trajectory.shape[0] == 1  # it never moved
    assert [c.action for c in r.certificates][-1] is MotionAction.REFUSED
    assert not r.certificates[-1].executed
    s = summary_dict(r)
    assert s["status"] == "halted_safely" and s["halted_safely"] and not s["collided"]


def test_monitor_inserts_intermediate_waypoints_when_a_shorter_motion_certifies() -> None:
    """Dead reckoning in the corridor with a wide heading interval: the whole leg sweeps the
    set into the walls, its halves do not."""
    cfg = _config(CORRIDOR, localization={"kind": "dead_reckoning",
                                          "initial": {"position_radius": 1.0,
                                                      "heading_halfwidth": 0.03}})
    setup = prepare(cfg)
    r = simulate(setup)
    actions = [c.action for c in r.certificates]
    assert MotionAction.INTERMEDIATE in actions
    assert not r.collided
    assert all(c.certified for c in r.certificates if c.executed)
    # the same run without the monitor commands the uncertified leg
    off = simulate(prepare(cfg.model_copy(update={"monitor": cfg.monitor.model_copy(
        update={"enabled": False})})))
    assert not off.certificates[0].certified and off.certificates[0].executed


def test_recording_only_monitor_does_not_change_the_run() -> None:
    world = load_paper_map()
    wp = np.array(AREA_B)
    bounds = OdometryErrorBounds(0.015, 0.1, 0.00015, 0.006, 0.003, 0.002)
    model = OdometryErrorModel(np.zeros(6), np.array([0.004, 0.1, 0.00005, 0.004, 0.003, 0.002]))

    def run(monitor):
        robot = SimulatedRobot(world, paper_sensor(), np.array([*wp[0], 0.0]), model, seed=5)
        return PathTracker(robot, DeadReckoningLocalizer(bounds), wp, monitor=monitor).run(2)

    a, b = run(None), run(SafetyMonitor(bounds, enabled=False))
    np.testing.assert_array_equal(a.trajectory, b.trajectory)
    assert a.certificates == () and len(b.certificates) == 2 * (wp.shape[0] - 1)


def test_monitor_with_a_localizer_without_guaranteed_set_fails_clearly() -> None:
    # refused when the config is read, naming both keys
    with pytest.raises(ConfigError, match=r"test5: monitor\.enabled: expected a localizer that "
                                          r"holds a guaranteed set .* found localization\.kind "
                                          r"'ekf'"):
        _config(AREA_B, localization={"kind": "ekf"}, legs=1)
    # a config assembled without validation (model_copy) meets the tracker's own check
    cfg = _config(AREA_B, legs=1)
    cfg = cfg.model_copy(update={"localization": cfg.localization.model_copy(
        update={"kind": "ekf"})})
    r = simulate(prepare(cfg))
    assert r.status is TrackerStatus.FAILED and "guaranteed set" in r.reason


def test_monitor_settings_are_checked() -> None:
    b = OdometryErrorBounds.zero()
    with pytest.raises(ValidationError, match="max_relocalize"):
        SafetyMonitor(b, max_relocalize=-1)
    with pytest.raises(ValidationError, match="min_leg"):
        SafetyMonitor(b, min_leg=0.0)
    with pytest.raises(ValidationError, match="bounds"):
        SafetyMonitor("x")  # type: ignore[arg-type]


def test_adversary_is_within_the_model_and_beats_random_draws() -> None:
    world = load_paper_map()
    bias = np.array([0.0, 0.0, 0.0001, 0.0, 0.0, 0.0])
    noise = np.array([0.004, 0.1, 0.00005, 0.004, 0.003, 0.002])
    model = OdometryErrorModel(bias, noise, slope_scale=0.008, slope_direction=0.35,
                               mode="adversarial")
    rng = np.random.default_rng(0)
    for _ in range(20):
        pose = np.array([rng.uniform(20, 160), rng.uniform(15, 30), rng.uniform(-0.3, 0.3)])
        cmd = MotionCommand(float(rng.uniform(-0.2, 0.2)), float(rng.uniform(5, 60)))
        e = adversarial_errors(model, world, pose, cmd)
        heading = float(pose[2] + cmd.turn)
        centre = model.systematic_at(heading)
        vals = np.array([getattr(e, f) for f in ERROR_FIELDS])
        assert np.all(np.abs(vals - centre) <= noise + 1e-15)  # a draw the model can make
        h = ERROR_FIELDS.index("heading_noise")  # and so is its heading history
        assert all(abs(v - centre[h]) <= noise[h] + 1e-15 for _, v in e.drive_heading)
        # its objective: the least clearance at ADVERSARY_SAMPLES points of the whole path
        t = np.linspace(0.0, 1.0, ADVERSARY_SAMPLES + 1)[1:]
        worst = clearance(world, motion_path(pose, cmd, e, t)).min()
        draws = [clearance(world, motion_path(pose, cmd, model.draw(rng, heading, rng), t)).min()
                 for _ in range(100)]
        assert worst <= min(draws) + 1e-12


def test_adversary_chooses_the_heading_history_not_only_the_vertex() -> None:
    """Along a wall the heading error applied before the drive beats every former choice.

    Oracle: the former adversary's best (every vertex of the declared box, no heading error
    until the drive ends) computed here by brute force.
    """
    import itertools

    from setfusion.world.odometry import MotionErrors

    world = load_paper_map()
    declared = np.array([0.02, 0.1, 0.0005, 0.01, 0.005, 0.003])
    model = OdometryErrorModel(np.zeros(6), declared / 2, mode="adversarial_declared",
                               declared=declared)
    pose, cmd = np.array([40.0, 21.0, 0.0]), MotionCommand(0.0, 70.0)  # above the bottom bar
    t = np.linspace(0.0, 1.0, ADVERSARY_SAMPLES + 1)[1:]
    former = min(clearance(world, motion_path(pose, cmd, MotionErrors(*(s * declared)), t)).min()
                 for s in itertools.product((-1.0, 1.0), repeat=6))
    e = adversarial_errors(model, world, pose, cmd)
    chosen = clearance(world, motion_path(pose, cmd, e, t)).min()
    assert e.drive_heading and e.drive_heading[0] == (0.0, -declared[5])  # toward the bar
    assert chosen < former - 0.2  # lateral ē·s = 0.21 in more


def test_declared_adversary_puts_every_error_at_its_declared_bound() -> None:
    world = load_paper_map()
    declared = np.array([0.02, 0.1, 0.0005, 0.01, 0.005, 0.003])
    model = OdometryErrorModel(np.zeros(6), declared / 2, mode="adversarial_declared",
                               declared=declared)
    assert np.array_equal(model.worst_case(), declared)
    rng = np.random.default_rng(1)
    for _ in range(10):
        pose = np.array([rng.uniform(20, 160), rng.uniform(15, 30), rng.uniform(-0.3, 0.3)])
        cmd = MotionCommand(float(rng.uniform(-0.2, 0.2)), float(rng.uniform(5, 60)))
        e = adversarial_errors(model, world, pose, cmd)
        vals = np.array([getattr(e, f) for f in ERROR_FIELDS])
        assert np.array_equal(np.abs(vals), declared)  # a vertex of the declared box
    with pytest.raises(ValidationError, match="declared"):
        OdometryErrorModel(np.zeros(6), declared, mode="adversarial_declared")


def test_mode_is_validated_and_read_from_the_config() -> None:
    with pytest.raises(ValidationError, match="mode"):
        OdometryErrorModel(np.zeros(6), np.zeros(6), mode="nasty")
    cfg = _config(AREA_B, odometry={"true": {"mode": "adversarial"}})
    assert OdometryErrorModel.from_config(cfg.odometry.true).mode == "adversarial"
    assert make_localizer(prepare(cfg)).name == "c_estimator"


def test_certified_sweep_writes_rows_and_the_table(tmp_path) -> None:
    import json

    from experiments.certified import main

    cfg = tmp_path / "t5w.yaml"
    cfg.write_text("extends: test5\nname: t5w\npath:\n  kind: waypoints\n  waypoints: "
                   + json.dumps(AREA_B) + "\n")
    assert main(["--configs", str(cfg), "--seeds", "2", "--legs", "1",
                 "--out", str(tmp_path / "out")]) == 0
    rows = json.loads((tmp_path / "out" / "certified_sweep.json").read_text())
    assert len(rows) == 4 and {r["mode"] for r in rows} == {"random", "adversarial"}
    assert all(not r["collided"] and r["uncertified_executed"] == 0 for r in rows)
    table = (tmp_path / "out" / "summary.md").read_text()
    assert "| random | 2 | 0 |" in table and "| adversarial | 2 | 0 |" in table
