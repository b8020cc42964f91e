"""The safety monitor's drive-time check is what keeps the robot off the walls.

Before every command the tracker computes the command's certificate from the set held and
refuses it when it does not certify (``PathTracker._command`` with ``SafetyMonitor.blocks``).
The waypoint-level pre-check of ``PathTracker._goto`` (``SafetyMonitor.certifies``: localize
again, insert an intermediate waypoint) only chooses *which* motion to try. In the paper map's
corridor of area A (4 in of lateral clearance mid-corridor) under adversarial odometry:

* with the pre-check disabled (every motion "certifies"), the drive-time check alone keeps
  every executed motion certified and the robot off the walls;
* with the drive-time check disabled too, the robot executes uncertified motions and
  collides. So a tracker without the drive-time check fails the first test.

The independent oracle is the simulator: its swept-disk collision test along the true arc,
and the robot disk's clearance at every true pose the run reached.
"""

from __future__ import annotations

import numpy as np
import pytest

from experiments.config import load_config
from experiments.monitor import MotionAction, SafetyMonitor
from experiments.records import TrackerStatus
from experiments.runner import prepare, simulate
from setfusion.world.collision import clearance

CORRIDOR = [[25.0, 23.0], [155.0, 23.0]]
SEEDS = (0, 1)


@pytest.fixture(scope="module")
def setup():
    cfg = load_config("test5", {"path": {"kind": "waypoints", "waypoints": CORRIDOR},
                                "legs": 4, "seed": 3, "output": {"figures": False},
                                "odometry": {"true": {"mode": "adversarial"}}})
    return prepare(cfg)


def _true_clearance(setup, r) -> float:
    return float(np.min(clearance(setup.world, r.trajectory[:, :2]))) - setup.config.robot.radius


def _safe(setup, r) -> None:
    assert not r.collided and r.status in (TrackerStatus.COMPLETED, TrackerStatus.HALTED_SAFELY)
    executed = [c for c in r.certificates if c.executed]
    assert all(c.certified and c.min_clearance >= 0.0 for c in executed)
    assert all(m.certificate is not None and m.certificate.certified for m in r.motions)
    assert _true_clearance(setup, r) >= 0.0
    if executed:  # the certificates are lower bounds of the truth
        assert min(c.min_clearance for c in executed) <= _true_clearance(setup, r)


@pytest.mark.parametrize("seed", SEEDS)
def test_the_monitor_keeps_the_robot_off_the_corridor_walls(setup, seed) -> None:
    _safe(setup, simulate(setup, seed=seed))


@pytest.mark.parametrize("seed", SEEDS)
def test_the_drive_time_check_alone_refuses_every_uncertified_motion(setup, seed,
                                                                    monkeypatch) -> None:
    monkeypatch.setattr(SafetyMonitor, "certifies", lambda self, *a, **k: True)
    r = simulate(setup, seed=seed)
    _safe(setup, r)
    assert r.certificates[-1].action is MotionAction.REFUSED  # the check, not luck
    assert r.status is TrackerStatus.HALTED_SAFELY


@pytest.mark.parametrize("seed", SEEDS)
def test_without_the_drive_time_check_the_robot_collides(setup, seed, monkeypatch) -> None:
    """The scenario discriminates: with both checks disabled the robot hits a wall."""
    monkeypatch.setattr(SafetyMonitor, "certifies", lambda self, *a, **k: True)
    monkeypatch.setattr(SafetyMonitor, "blocks", lambda self, cert: False)
    r = simulate(setup, seed=seed)
    assert r.collided and r.status is TrackerStatus.COLLIDED
    executed = [c for c in r.certificates if c.executed]
    assert any(not c.certified for c in executed)  # an uncertified motion was commanded
    assert any(m.certificate is not None and not m.certificate.certified for m in r.motions)
