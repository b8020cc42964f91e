"""Synthetic laser logs for the real-log commands' tests: a room simulated and written as CARMEN.

A full-circle laser (360 beams, bearings −180° + i·1°, the CARMEN layout of PARAM
``laser_front_laser_fov 360`` and ``laser_front_laser_resolution 1``) with bounded range and
bearing errors scans a walled room with three obstacles from poses along a loop; the scans,
the reference poses and the odometry become FLASER lines (metres), with ODOM lines and the
PARAMs. ``odometry="reference"`` writes the reference pose as the odometry (a corrected log);
``"drift"`` writes odometry that drifts from it (a raw log).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from setfusion.world import LaserSensor, WorldMap, compose_pose, relative_pose
from setfusion.world.rosmap import INCHES_PER_METRE

ROOM = {
    "name": "room",
    "boundary": {"rectangle": [0, 0, 200, 140]},
    "boundary_visible": True,
    "obstacles": [
        {"name": "box", "rectangle": [70, 50, 100, 80]},
        {"name": "triangle", "polygon": [[172, 60], [195, 62], [185, 90]]},
        {"name": "bar", "polygon": [[30, 105], [60, 112], [57, 120], [27, 113]]},
    ],
}
"""The simulated room (inches): a visible wall around three obstacles."""
MAX_RANGE_IN = 400.0
N_BEAMS = 360


def room_world() -> WorldMap:
    """The room as a polygon map."""
    return WorldMap.from_dict(ROOM)


def room_sensor() -> LaserSensor:
    """The simulated laser: CARMEN's full-circle layout, ±0.4 in and ±0.1° errors."""
    return LaserSensor.uniform(-math.pi, math.radians(1.0), N_BEAMS, max_range=MAX_RANGE_IN,
                               range_error=0.4, bearing_error=math.radians(0.1))


def loop_poses(n: int) -> np.ndarray:
    """``n`` poses (inches, radians) along a loop around the box, heading along the loop."""
    t = 2.0 * math.pi * np.arange(n) / n
    x = 100.0 + 62.0 * np.cos(t)
    y = 68.0 + 40.0 * np.sin(t)
    heading = np.arctan2(40.0 * np.cos(t), -62.0 * np.sin(t)) + 0.2 * np.sin(3.0 * t)
    return np.column_stack([x, y, heading])


def drifted_odometry(reference: np.ndarray) -> np.ndarray:
    """Odometry that drifts from the reference: each increment scaled by 1.03, turned 0.01 rad."""
    out = np.empty_like(reference)
    out[0] = reference[0] + np.array([5.0, -3.0, 0.1])
    u = relative_pose(reference[:-1], reference[1:])
    for k in range(u.shape[0]):
        v = u[k] * np.array([1.03, 1.03, 1.0]) + np.array([0.0, 0.0, 0.01])
        out[k + 1] = compose_pose(out[k], v)
    return out


def write_room_log(path: Path, n: int = 24, *, odometry: str = "reference", seed: int = 3,
                   offset: tuple[float, float] = (0.0, 0.0)) -> dict[str, np.ndarray]:
    """Write the room's CARMEN log; returns its reference and odometry poses (inches, rad).

    ``offset`` (inches) is added to every pose written (the scans are those of the room): a
    log whose reference frame is elsewhere.
    """
    world, sensor = room_world(), room_sensor()
    rng = np.random.default_rng(seed)
    ref = loop_poses(n)
    odo = ref.copy() if odometry == "reference" else drifted_odometry(ref)
    k = INCHES_PER_METRE
    shift = np.array([offset[0], offset[1], 0.0])
    lines = ["# CARMEN Laser Message File (synthetic: tests/replay_logs.py)",
             "PARAM laser_front_laser_fov 360 nohost 0",
             "PARAM laser_front_laser_resolution 1 nohost 0",
             f"PARAM robot_front_laser_max {MAX_RANGE_IN / k:.6f} nohost 0"]
    for i in range(n):
        scan = sensor.measure(world, ref[i], rng)
        r_m = np.where(scan.valid, scan.ranges / k, MAX_RANGE_IN / k)  # no return: the maximum
        p, o = (ref[i] + shift), (odo[i] + shift)
        pm = f"{p[0] / k:.9f} {p[1] / k:.9f} {p[2]:.9f}"
        om = f"{o[0] / k:.9f} {o[1] / k:.9f} {o[2]:.9f}"
        t = 100.0 + 0.5 * i
        lines.append(f"ODOM {om} 0 0 0 {t - 0.1:.6f} host {t - 0.1:.6f}")
        lines.append(f"FLASER {N_BEAMS} " + " ".join(f"{r:.6f}" for r in r_m)
                     + f" {pm} {om} {t:.6f} host {t:.6f}")
    path.write_text("\n".join(lines) + "\n", encoding="ascii")
    # what the reader gives back: the poses through the file's metres (9 decimals)
    back = {name: np.array([[round((v[0] + shift[0]) / k, 9) * k,
                             round((v[1] + shift[1]) / k, 9) * k, round(v[2], 9)] for v in a])
            for name, a in (("reference", ref), ("odometry", odo))}
    return back
