"""``map_options``: how a ROS map file becomes the world model (speckle, lines, region)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import shapely

from experiments.config import ConfigError, load_config
from experiments.runner import load_world
from setfusion.world.loader import MapOptions, load_map
from setfusion.world.rosmap import INCHES_PER_METRE

RES = 0.05  # m per cell


def _write_map(tmp_path: Path) -> Path:
    """Two rooms (not connected) on a 5 cm grid: the large one with a 1-cell speck and a
    4 × 4-cell pillar, the small one empty; a slanted staircase wall in the large room."""
    h, w = 80, 120
    img = np.full((h, w), 205, dtype=np.uint8)  # unknown
    img[5:75, 5:80] = 254  # large room (rows from the top)
    img[5:40, 90:115] = 254  # small room
    img[30, 30] = 0  # speck: one cell, 3.9 in²
    img[50:54, 50:54] = 0  # pillar: 16 cells, 62 in²
    for k in range(60):  # a slanted wall from the top wall: a staircase of occupied cells
        img[5 + k // 4, 20 + k] = 0
    pgm = tmp_path / "lab.pgm"
    pgm.write_bytes(f"P5\n{w} {h}\n255\n".encode() + img.tobytes())
    y = tmp_path / "lab.yaml"
    y.write_text("image: lab.pgm\nresolution: 0.05\norigin: [0.0, 0.0, 0.0]\nnegate: 0\n"
                 "occupied_thresh: 0.65\nfree_thresh: 0.196\n")
    return y


def _areas(world) -> list[float]:
    return sorted(o.area for o in world.obstacles)


def test_speckle_filter_drops_only_the_obstacles_below_the_area(tmp_path: Path) -> None:
    y = _write_map(tmp_path)
    cell = (RES * INCHES_PER_METRE) ** 2
    keep_all = load_map(y, MapOptions(min_obstacle_area=0.0, simplify=0.0))
    filtered = load_map(y, MapOptions(min_obstacle_area=4.0, simplify=0.0))
    assert min(_areas(keep_all)) < 4.0  # the speck is an obstacle without the filter
    assert all(a > 4.0 for a in _areas(filtered))
    assert len(filtered.obstacles) == len(keep_all.obstacles) - 1
    assert max(_areas(filtered)) == pytest.approx(max(_areas(keep_all)))
    assert max(_areas(filtered)) == pytest.approx(16 * cell, rel=0.05)  # the pillar stays


def test_line_map_has_fewer_segments_and_region_selection_picks_the_room(tmp_path: Path
                                                                         ) -> None:
    y = _write_map(tmp_path)
    rings = load_map(y, MapOptions(min_obstacle_area=4.0))
    lines = load_map(y, MapOptions(min_obstacle_area=4.0, line_tolerance=2.0))
    assert len(lines.segments) < len(rings.segments)
    small = (102 * RES * INCHES_PER_METRE, 60 * RES * INCHES_PER_METRE)  # inside the small room
    other = load_map(y, MapOptions(free_point=small))
    assert other.boundary.area < rings.boundary.area
    assert other.boundary.covers(shapely.Point(small))


def test_config_map_options_reach_the_world_and_bad_values_name_the_key(tmp_path: Path
                                                                         ) -> None:
    y = _write_map(tmp_path)
    base = {"map": str(y), "robot": {"radius": 3.0}, "path": {"kind": "waypoints",
            "waypoints": [[40, 40], [60, 40]]}}
    dflt = load_world(load_config("default", base))
    assert all(o.area > 4.0 for o in dflt.obstacles)  # the default drops SLAM speckle
    raw = load_world(load_config("default", {**base, "map_options": {"min_obstacle_area": 0.0}}))
    assert len(raw.obstacles) == len(dflt.obstacles) + 1
    with pytest.raises(ConfigError, match=r"map_options\.simplify"):
        load_config("default", {**base, "map_options": {"simplify": 3.0}})
    with pytest.raises(ConfigError, match=r"map_options\.min_obstacle_area"):
        load_config("default", {**base, "map_options": {"min_obstacle_area": -1.0}})
    with pytest.raises(ConfigError, match=r"map_options\.speckle"):
        load_config("default", {**base, "map_options": {"speckle": 1.0}})
