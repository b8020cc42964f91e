"""``python -m experiments map-from-log``: a ROS map from a CARMEN log or a ROS 2 bag of it.

The logs are simulated in a known room (``tests/replay_logs.py``), so the map is checked
against the room itself: its free space holds the reference poses, its extent is the room's
within the cells the grid and its import may lose or add.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import shapely
from PIL import Image
from replay_logs import ROOM, write_room_log

from experiments.cli import main
from setfusion.io import carmen_to_rosbag2
from setfusion.world.rosmap import INCHES_PER_METRE, load_ros_map

N_SCANS = 24
ROOM_X1, ROOM_Y1 = ROOM["boundary"]["rectangle"][2:]


@pytest.fixture(scope="module")
def logs(tmp_path_factory: pytest.TempPathFactory) -> dict[str, object]:
    d = tmp_path_factory.mktemp("logs")
    poses = write_room_log(d / "room.log", N_SCANS)
    bag = carmen_to_rosbag2(d / "room.log", d / "room_bag")
    return {"carmen": d / "room.log", "bag": bag, "poses": poses}


def _one_error_line(capsys: pytest.CaptureFixture[str]) -> str:
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1, err
    assert err[0].startswith("error: ")
    return err[0]


def test_map_from_a_carmen_log_is_the_room(logs: dict, tmp_path: Path,
                                           capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "map"
    assert main(["map-from-log", str(logs["carmen"]), "--out", str(out), "--split", "even",
                 "--resolution-m", "0.05"]) == 0
    assert "map of" in capsys.readouterr().out
    for name in ("map.yaml", "map.pgm", "map.png", "map.json"):
        assert (out / name).is_file(), name
    data = json.loads((out / "map.json").read_text())
    assert data["split"] == "even" and data["resolution_m"] == 0.05
    assert data["scans"] == {"read": N_SCANS, "in_split": N_SCANS // 2, "used": N_SCANS // 2,
                             "without_reference": 0}
    assert data["beams_used"] == 360 * N_SCANS // 2
    assert data["log_counts"]["FLASER"] == N_SCANS
    size = data["size_cells"]
    assert sum(data["cells"].values()) == size["width"] * size["height"]
    img = np.asarray(Image.open(out / "map.pgm"))
    assert img.shape == (size["height"], size["width"])
    assert set(np.unique(img)) <= {0, 205, 254}
    assert set(data["seconds"]) == {"read", "build", "write", "total"}
    # the toolkit's ROS import reads it back: the room, to within two cells of its walls
    world = load_ros_map(out / "map.yaml")
    cell = 0.05 * INCHES_PER_METRE
    x0, y0, x1, y1 = world.boundary.bounds
    assert abs(x0) <= 2 * cell and abs(y0) <= 2 * cell
    assert abs(x1 - ROOM_X1) <= 2 * cell and abs(y1 - ROOM_Y1) <= 2 * cell
    # every reference pose, the odd ones too (not in the map), lies in its free space
    xy = logs["poses"]["reference"][:, :2]
    assert shapely.contains(world.free_space, shapely.points(xy)).all()


def test_the_bag_of_the_log_makes_the_same_map(logs: dict, tmp_path: Path) -> None:
    a, b = tmp_path / "a", tmp_path / "b"
    assert main(["map-from-log", str(logs["carmen"]), "--out", str(a)]) == 0
    assert main(["map-from-log", str(logs["bag"]), "--out", str(b),
                 "--reference-topic", "/reference"]) == 0
    da, db = (json.loads((d / "map.json").read_text()) for d in (a, b))
    assert db["format"] == "ros2"
    assert db["scans"] == da["scans"] == {"read": N_SCANS, "in_split": N_SCANS,
                                          "used": N_SCANS, "without_reference": 0}
    ia, ib = (np.asarray(Image.open(d / "map.pgm")) for d in (a, b))
    assert ia.shape == ib.shape
    # the bag holds the ranges and bearings as float32: a beam may end in the next cell
    assert np.count_nonzero(ia != ib) <= 0.01 * ia.size


def test_a_log_without_reference_poses_is_refused(logs: dict, tmp_path: Path,
                                                  capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["map-from-log", str(logs["bag"]), "--out", str(tmp_path / "m")]) == 2
    line = _one_error_line(capsys)
    assert "expected reference poses, found none" in line and "--reference-topic" in line
    assert not (tmp_path / "m" / "map.yaml").exists()


def test_bad_inputs_get_one_line_and_status_2(logs: dict, tmp_path: Path,
                                             capsys: pytest.CaptureFixture[str]) -> None:
    junk = tmp_path / "junk.txt"
    junk.write_text("not a log\n")
    assert main(["map-from-log", str(junk), "--out", str(tmp_path / "m")]) == 2
    assert "found none of these" in _one_error_line(capsys)
    assert main(["map-from-log", str(logs["bag"]), "--out", str(tmp_path / "m"),
                 "--scan-topic", "/laser"]) == 2
    line = _one_error_line(capsys)  # the bag's topics are listed
    assert "/laser: not in the bag" in line
    assert all(t in line for t in ("/scan", "/odom", "/reference", "/tf_static"))
    assert main(["map-from-log", str(logs["carmen"]), "--out", str(tmp_path / "m"),
                 "--resolution-m", "0"]) == 2
    assert "resolution_m" in _one_error_line(capsys)
