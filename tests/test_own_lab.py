"""A user's own lab end to end: their map (random, or a ROS occupancy grid), a 270° laser,
start and goal as coordinates, through the CLI in the default configuration.

The partial laser makes the field depend on the heading: the planner's rule (turn to
θ* = argmin_θ f before scanning) must be carried out by the tracker, and the run must not
collide. Grids are coarse and runs one leg long to keep the tests fast.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
import shapely
from shapely.geometry import Polygon

from experiments.cli import EXIT_CONFIG, EXIT_OK, StageDisplay, main
from experiments.config import load_config
from experiments.runner import STAGES, run_experiment
from setfusion.sets import wrap_angle
from setfusion.world.maps import random_map

COARSE = "  planner: {resolution_xy: 8.0, resolution_theta_deg: 30.0, cache: false}\n"


def _config(folder: Path, map_file: str, start: list[float], goal: list[float]) -> Path:
    cfg = folder / "lab.config.yaml"
    cfg.write_text(
        "extends: default\nname: lab\n"
        f"map: {map_file}\n"
        "sensor: {fov_deg: 270, n_beams: 271}\n"
        f"path:\n  start: {start}\n  goal: {goal}\n" + COARSE
        + "legs: 1\noutput: {figures: false}\n"
    )
    return cfg


def _random_map_file(folder: Path) -> Path:
    m = random_map(np.random.default_rng(7), n_obstacles=5, size=(200.0, 150.0))
    lines = ["name: random7", "boundary: {rectangle: [0, 0, 200, 150]}",
             "boundary_visible: true", "obstacles:"]
    for n, o in enumerate(m.obstacles):
        pts = [[float(x), float(y)] for x, y in list(o.exterior.coords)[:-1]]
        lines.append(f"  - {{name: o{n}, polygon: {pts}}}")
    path = folder / "random7.yaml"
    path.write_text("\n".join(lines) + "\n")
    return path


RES = 0.04  # m per cell: a coarse occupancy grid


def _ros_map_file(folder: Path) -> Path:
    """A 4 × 3 m room with a rotated desk and a triangle, rasterized to a PGM by hand."""
    boundary = Polygon([(0, 0), (4.0, 0), (4.0, 3.0), (0, 3.0)])
    c, s = math.cos(math.radians(30)), math.sin(math.radians(30))
    u, v = np.array([c, s]), np.array([-s, c])
    desk = Polygon([np.array([1.4, 1.3]) + a * 0.4 * u + b * 0.2 * v
                    for a, b in [(-1, -1), (1, -1), (1, 1), (-1, 1)]])
    tri = Polygon([(2.5, 0.6), (3.3, 0.8), (2.8, 1.5)])
    origin = (-0.2, -0.2)
    w_px, h_px = round(4.4 / RES), round(3.4 / RES)
    rows, cols = np.mgrid[0:h_px, 0:w_px]
    pts = shapely.points((origin[0] + (cols + 0.5) * RES).ravel(),
                         (origin[1] + (h_px - rows - 0.5) * RES).ravel())
    inside = shapely.contains(boundary, pts).reshape(h_px, w_px)
    occupied = (shapely.contains(desk, pts) | shapely.contains(tri, pts)).reshape(h_px, w_px)
    img = np.full((h_px, w_px), 205, dtype=np.uint8)  # unknown outside the walls
    img[inside] = 254
    img[inside & occupied] = 0
    (folder / "room.pgm").write_bytes(f"P5\n{w_px} {h_px}\n255\n".encode() + img.tobytes())
    path = folder / "room.yaml"
    path.write_text(f"image: room.pgm\nresolution: {RES}\norigin: [-0.2, -0.2, 0.0]\n"
                    "negate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n")
    return path


def _check_run(out: Path) -> None:
    run = json.loads((out / "run.json").read_text())
    assert run["status"] == "completed", run.get("reason")
    heads = run["path"]["sensing_headings"]
    assert len(heads) == run["path"]["n_waypoints"]
    legs = [json.loads(ln) for ln in (out / "legs.jsonl").read_text().splitlines()]
    records = [r for leg in legs for r in leg["records"]]
    assert len(records) == run["path"]["n_waypoints"]  # start + one leg
    for r in records:  # the robot scanned at the planner's heading (up to the turn errors)
        err = float(wrap_angle(r["true_pose"][2] - heads[r["waypoint"] - 1]))
        assert abs(err) < 0.1
    resolved = (out / "config.resolved.yaml").read_text()
    assert "fov_deg: 270" in resolved and "fov: null" in resolved


@pytest.mark.parametrize("kind", ["random", "ros"])
def test_own_map_with_a_270_degree_laser_runs_end_to_end_without_collision(tmp_path, kind):
    if kind == "random":
        map_file = _random_map_file(tmp_path)
        start, goal = [20.0, 20.0, 0.0], [180.0, 130.0, 90.0]
    else:
        map_file = _ros_map_file(tmp_path)  # metres → inches on import
        start, goal = [20.0, 20.0, 0.0], [140.0, 100.0, 180.0]
    cfg = _config(tmp_path, map_file.name, start, goal)
    out = tmp_path / "out"
    assert main(["run", str(cfg), "--out", str(out), "--no-progress"]) == EXIT_OK
    _check_run(out)


def test_fov_in_both_units_is_one_error_naming_the_key(tmp_path, capsys):
    cfg = tmp_path / "both.yaml"
    cfg.write_text("extends: default\nsensor: {fov_deg: 270, fov: 4.7}\n")
    assert main(["run", str(cfg), "--out", str(tmp_path / "o"), "--no-progress"]) == EXIT_CONFIG
    err = [ln for ln in capsys.readouterr().err.splitlines() if ln.strip()]
    assert len(err) == 1 and "sensor.fov_deg" in err[0] and "found both" in err[0]


def test_fov_deg_and_fov_give_the_same_sensor_and_a_child_may_switch_units(tmp_path):
    a = load_config("default", {"sensor": {"fov_deg": 180}})
    b = load_config("default", {"sensor": {"fov": math.pi}})
    assert a.sensor.overrides()["fov"] == b.sensor.overrides()["fov"] == math.pi
    assert load_config("paper_base").sensor.fov_deg is None  # it writes fov in radians
    with pytest.raises(ValueError, match="fov_deg"):
        load_config("default", {"sensor": {"fov_deg": 400}})


def test_a_run_names_its_stages_in_order(tmp_path):
    cfg = load_config("default", {"legs": 1, "output": {"figures": False},
                                  "sensor": {"n_beams": 90},
                                  "path": {"planner": {"resolution_xy": 15.0,
                                                       "resolution_theta_deg": 60.0,
                                                       "refine": False, "cache": False}}})
    seen: list[str] = []
    run_experiment(cfg, tmp_path / "o", on_stage=lambda stage, detail: seen.append(stage))
    assert seen == list(STAGES)
    lines: list[str] = []

    class _Stream:
        def write(self, text: str) -> None:
            lines.extend(t for t in text.splitlines() if t)

        def flush(self) -> None:
            pass

    show = StageDisplay(_Stream())  # type: ignore[arg-type]
    show("computing the field", "100 cells")
    show("tracking", "1 legs")
    assert lines[0] == "[computing the field] 100 cells"
    assert lines[1].startswith("[computing the field] done in ") and lines[2] == "[tracking] 1 legs"
    StageDisplay(_Stream(), enabled=False)("planning")  # --no-progress: nothing written
    assert len(lines) == 3
