"""The maps of other character (doors, pillars with unseen obstacles) and invisible obstacles.

Invisible obstacles (``visible: false``): the laser neither sees them nor is blocked by them
(no segments), every collision check and the leg certificates treat them as any obstacle.
Oracles: ranges and clearances in closed form on axis-aligned rectangles.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import shapely

from experiments.config import load_config, shipped_map_names
from experiments.records import TrackerStatus
from experiments.runner import load_world, prepare, simulate
from planning.certify import certify_leg
from planning.field import world_geometry_key
from setfusion.errors import ConfigError, ValidationError
from setfusion.estimator.state import Consensus
from setfusion.sets import AngleInterval, Ellipsoid
from setfusion.world.collision import clearance, in_collision, swept_disk_collision
from setfusion.world.maps import WorldMap
from setfusion.world.odometry import OdometryErrorBounds
from setfusion.world.raycast import cast_scan

NEW_MAPS = ("doors", "pillars")
BOUNDS = OdometryErrorBounds(distance_scale=0.01, distance_noise=0.05, drift_per_inch=0.0002,
                             turn_scale=0.005, turn_noise=0.002, heading_noise=0.001)


def _hall(visible: bool) -> dict:
    """A 100 x 60 hall with one 10 x 20 box at x in [60, 70], y in [20, 40]."""
    return {"name": "hall", "boundary": {"rectangle": [0, 0, 100, 60]}, "robot_radius": 5.0,
            "obstacles": [{"name": "box", "rectangle": [60, 20, 70, 40], "visible": visible}],
            "configurations": {"s": [20, 30, 0]}}


# ----------------------------------------------------------------------------- the maps
@pytest.mark.parametrize("name", NEW_MAPS)
def test_new_maps_are_shipped_and_valid(name: str) -> None:
    assert name in shipped_map_names()
    cfg = load_config(f"certified_{name}")
    assert cfg.map == name and cfg.monitor.enabled
    assert cfg.path.planner.certified
    world = load_world(cfg)
    assert world.name == name and world.robot_radius == cfg.robot.radius
    # s and g are free for the robot's disk (clearance computed by the numba kernel,
    # independent of the loader's shapely check)
    for key in ("s", "g"):
        q = world.configuration(key)
        assert clearance(world, q[None, :2])[0] >= cfg.robot.radius
    # every segment belongs to a visible obstacle or to the (visible) boundary
    owners = set(world.segments.owner.tolist())
    visible = {i for i, v in enumerate(world.obstacle_visible) if v}
    assert owners <= visible | {-1}
    assert len(world.segments) == sum(
        len(p.exterior.coords) - 1 for p, v in zip(world.obstacles, world.obstacle_visible,
                                                   strict=True) if v) + 4


def test_doors_are_two_robot_diameters_wide() -> None:
    world = load_world(load_config("certified_doors"))
    gaps = []
    for low, high in (("wall_ab_low", "wall_ab_high"), ("wall_bc_low", "wall_bc_high")):
        a = world.obstacles[world.obstacle_index(low)]
        b = world.obstacles[world.obstacle_index(high)]
        gaps.append(a.distance(b))
    assert gaps == [36.0, 36.0] == [4 * world.robot_radius] * 2


def test_pillars_map_has_obstacles_the_laser_cannot_see() -> None:
    world = load_world(load_config("certified_pillars"))
    hidden = [n for n, v in zip(world.obstacle_names, world.obstacle_visible, strict=True)
              if not v]
    assert hidden == ["glass", "crate", "bench"]
    glass = world.obstacles[world.obstacle_index("glass")]
    # s and g are on either side of the glass: the straight line between them crosses it
    s, g = world.configuration("s"), world.configuration("g")
    assert shapely.LineString([s[:2], g[:2]]).intersects(glass)


# ----------------------------------------------------------------------------- the flag
def test_invisible_obstacle_is_not_seen_by_the_laser_but_is_a_collision() -> None:
    seen, unseen = WorldMap.from_dict(_hall(True)), WorldMap.from_dict(_hall(False))
    assert unseen.obstacle_visible == (False,) and seen.obstacle_visible == (True,)
    assert len(seen.segments) == 8 and len(unseen.segments) == 4  # only the hall's walls
    assert set(unseen.segments.owner.tolist()) == {-1}
    # a beam along +x from (20, 30): the box's face at x = 60 when seen, else the wall at 100
    pose = np.array([20.0, 30.0, 0.0])
    beams = np.array([0.0, math.pi / 2])
    r_seen, _ = cast_scan(seen, pose, beams, 500.0)
    r_unseen, seg = cast_scan(unseen, pose, beams, 500.0)
    assert r_seen[0] == pytest.approx(40.0) and r_unseen[0] == pytest.approx(80.0)
    assert r_unseen[1] == pytest.approx(30.0) and unseen.segments.owner[seg[0]] == -1
    # collisions: identical for both maps (closed form: distance to the box)
    pts = np.array([[50.0, 30.0], [65.0, 30.0], [75.0, 45.0], [20.0, 30.0]])
    expected = [10.0, 0.0, math.hypot(5.0, 5.0), 20.0]
    for world in (seen, unseen):
        assert clearance(world, pts) == pytest.approx(expected)
        assert in_collision(world, [56.0, 30.0], 5.0)
        assert not in_collision(world, [54.0, 30.0], 5.0)
        hit = swept_disk_collision(world, [20.0, 30.0], [90.0, 30.0], 5.0)
        assert hit.collided and hit.point[0] == pytest.approx(55.0)


def test_leg_certificates_see_the_invisible_obstacle() -> None:
    unseen = WorldMap.from_dict(_hall(False))
    start = Consensus(Ellipsoid.ball([20.0, 30.0], 0.5), AngleInterval(0.0, 0.005))
    into = certify_leg(unseen, start, [58.0, 30.0], BOUNDS, 5.0)  # ends 3 in inside the box
    beside = certify_leg(unseen, start, [20.0, 10.0], BOUNDS, 5.0)  # away from it
    assert not into.certified and into.min_clearance < 0.0
    assert beside.certified
    # the certificate is a lower bound of the true clearance: the box is 40 in away on +x
    short = certify_leg(unseen, start, [40.0, 30.0], BOUNDS, 5.0)
    assert short.certified and short.min_clearance <= 60.0 - 40.0 - 5.0


def test_field_cache_key_tells_visible_from_invisible() -> None:
    a = world_geometry_key(WorldMap.from_dict(_hall(True)))
    b = world_geometry_key(WorldMap.from_dict(_hall(False)))
    assert a["segments_p0"].shape != b["segments_p0"].shape


@pytest.mark.parametrize(
    ("edit", "match"),
    [
        ({"visible": "no"}, r"obstacles\[0\]\.visible: expected true or false, found 'no'"),
        ({"visible": 0}, r"obstacles\[0\]\.visible: expected true or false"),
        ({"visibel": False}, r"obstacles\[0\]\.visibel: unknown key"),
    ],
)
def test_visible_flag_is_validated(edit: dict, match: str) -> None:
    data = _hall(False)
    del data["obstacles"][0]["visible"]
    data["obstacles"][0].update(edit)
    with pytest.raises(ConfigError, match=match):
        WorldMap.from_dict(data)


def test_invisible_obstacles_keep_the_map_checks() -> None:
    data = _hall(False)
    data["configurations"]["g"] = [64, 30, 0]  # inside the invisible box
    with pytest.raises(ConfigError, match="configurations.g"):
        WorldMap.from_dict(data)
    data = _hall(False)
    data["obstacles"].append({"name": "other", "rectangle": [65, 30, 80, 50]})
    with pytest.raises(ConfigError, match="overlapping"):
        WorldMap.from_dict(data)
    box = shapely.box(60, 20, 70, 40)
    with pytest.raises(ValidationError, match="obstacle_visible: expected 1 flags"):
        WorldMap(shapely.box(0, 0, 100, 60), [box], obstacle_visible=[True, False])


# ----------------------------------------------------------------------------- short runs
@pytest.mark.parametrize("name", NEW_MAPS)
def test_short_certified_run_on_each_new_map_never_collides(name: str) -> None:
    """One seed, one leg (s to g), adversarial odometry errors: it completes or halts safely,
    and every executed motion was certified with the set the tracker held."""
    # a coarser planner grid than the shipped 4 in x 15 deg keeps the field (computed afresh in
    # the test session's cache) to a few seconds; the planner must still certify every leg
    cfg = load_config(f"certified_{name}", {
        "odometry": {"true": {"mode": "adversarial"}}, "output": {"figures": False},
        "path": {"planner": {"resolution_xy": 8.0, "resolution_theta_deg": 30.0}}})
    setup = prepare(cfg)
    assert setup.path_info["certification"]["certified"] is True
    r = simulate(setup, seed=0, legs=1)
    assert not r.collided
    assert r.status in (TrackerStatus.COMPLETED, TrackerStatus.HALTED_SAFELY)
    executed = [c for c in r.certificates if c.executed]
    assert executed and all(c.certified and c.min_clearance >= 0.0 for c in executed)
    # the executed trajectory never came within the robot's radius of any obstacle, seen or not
    assert (clearance(setup.world, r.trajectory[:, :2]) >= cfg.robot.radius).all()


# ----------------------------------------------------------------------------- the sweep
def test_certified_sweep_resumes_from_its_journal(tmp_path, capsys) -> None:
    import json

    from experiments.certified import JOURNAL, main

    area_b = [[30.0, 62.0], [60.0, 72.0], [92.0, 72.0]]
    cfg = tmp_path / "t5w.yaml"
    cfg.write_text("extends: test5\nname: t5w\npath:\n  kind: waypoints\n  waypoints: "
                   + json.dumps(area_b) + "\n")
    out = tmp_path / "out"
    args = ["--configs", str(cfg), "--modes", "adversarial", "--legs", "1", "--out", str(out),
            "--quiet"]
    assert main([*args, "--seeds", "1"]) == 0
    first = (out / JOURNAL).read_text().splitlines()
    assert len(first) == 1
    assert main([*args, "--seeds", "2", "--resume"]) == 0
    lines = (out / JOURNAL).read_text().splitlines()
    assert len(lines) == 2 and lines[0] == first[0]  # seed 0 kept, only seed 1 run
    data = json.loads((out / "certified.json").read_text())
    (cell,) = data["cells"]
    assert cell["runs"] == 2 and cell["seeds"] == [0, 1] and cell["collided"] == 0
    assert cell["all_legs_completed"] + cell["halted_safely"] + cell["failed"] == 2
    assert len(json.loads((out / "run.json").read_text())["sessions"]) == 2
    # a journal made with another config is refused, naming it
    cfg.write_text(cfg.read_text() + "monitor: {enabled: true, step: 3.0}\n")
    capsys.readouterr()
    assert main([*args, "--seeds", "2", "--resume"]) == 2
    assert "--resume" in capsys.readouterr().err
    assert (out / JOURNAL).read_text().splitlines() == lines


def test_shipped_sweep_results_are_the_numbers_in_the_docs() -> None:
    """docs/results/certified: the summary is made of the journalled rows, and the docs and the
    README show that summary (not hand-typed numbers)."""
    import json
    from pathlib import Path

    from experiments.certified import cell_summary, headline, results_markdown
    from experiments.report import dumps

    root = Path(__file__).resolve().parents[1]
    res = root / "docs" / "results" / "certified"
    data = json.loads((res / "certified.json").read_text(encoding="utf-8"))
    rows = json.loads((res / "certified_sweep.json").read_text(encoding="utf-8"))
    cells = json.loads((res / "cells.json").read_text(encoding="utf-8"))
    assert json.loads(dumps(cell_summary(rows, cells))) == data["cells"]
    journal = [json.loads(line) for line in
               (res / "runs.jsonl").read_text(encoding="utf-8").splitlines()]
    assert len(journal) == len(rows) == sum(c["runs"] for c in data["cells"])
    key = ("config", "mode", "seed", "status", "legs_completed", "uncertified_executed")
    assert sorted(tuple(r[k] for k in key) for r in journal) == sorted(
        tuple(r[k] for k in key) for r in rows)
    assert (res / "summary.md").read_text(encoding="utf-8") == results_markdown(data)
    assert results_markdown(data) in (root / "docs" / "certified_motion.md").read_text(
        encoding="utf-8")
    assert headline(data) in (root / "README.md").read_text(encoding="utf-8")
    # the certificates are lower bounds: the robot's true clearance at the end of every
    # motion is at least the least guaranteed clearance of the executed motions
    for r in rows:
        if r["min_executed_clearance"] is not None:  # None: no motion was executed
            assert r["min_true_clearance"] >= r["min_executed_clearance"], r


def test_headline_states_a_per_cell_threshold_only_when_it_says_something() -> None:
    """No "at least 100% in every cell": the least completed cell is named only when the
    cells differ."""
    from experiments.certified import headline

    def cell(cfg: str, mode: str, done: int, runs: int = 10) -> dict:
        return {"config": cfg, "map": "paper", "mode": mode, "runs": runs, "collided": 0,
                "halted_safely": runs - done, "failed": 0, "all_legs_completed": done,
                "all_legs_completed_fraction": done / runs, "min_executed_clearance": 1.0}

    def data(*cells: dict) -> dict:
        return {"cells": list(cells), "seeds": 10, "modes": ["random", "adversarial"],
                "legs": 4}

    full = headline(data(cell("a", "random", 10), cell("a", "adversarial", 10)))
    assert "all 20 runs completed all their legs;" in full
    assert "at least" not in full and "every cell" not in full and "fewest" not in full
    same = headline(data(cell("a", "random", 8), cell("a", "adversarial", 8)))
    assert "16 of 20 runs (80%) completed all their legs;" in same and "fewest" not in same
    mixed = headline(data(cell("a", "random", 10), cell("a", "adversarial", 7)))
    assert ("17 of 20 runs (85%) completed all their legs, the fewest in a adversarial: "
            "7 of 10 (70%);") in mixed
