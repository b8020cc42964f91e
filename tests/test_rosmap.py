"""ROS map_server import: a known polygon map rasterized by hand, imported back."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import shapely
from shapely.geometry import Point, Polygon

from setfusion.errors import ConfigError
from setfusion.world.loader import load_map
from setfusion.world.rosmap import INCHES_PER_METRE, is_ros_map, load_ros_map

RES = 0.02  # m per cell
ORIGIN = (-0.3, -0.2)  # m: the image reaches beyond the walls (unknown there)
W_PX, H_PX = 230, 170  # 4.6 m × 3.4 m image


def _truth_metres() -> tuple[Polygon, list[Polygon]]:
    boundary = Polygon([(0, 0), (4.0, 0), (4.0, 3.0), (0, 3.0)])
    c, s = math.cos(math.radians(30)), math.sin(math.radians(30))
    u, v = np.array([c, s]), np.array([-s, c])
    desk = Polygon([np.array([1.0, 1.0]) + a * 0.4 * u + b * 0.2 * v
                    for a, b in [(-1, -1), (1, -1), (1, 1), (-1, 1)]])
    tri = Polygon([(2.4, 0.5), (3.4, 0.7), (2.8, 1.5)])
    ang = np.radians(10) + 2 * np.pi * np.arange(5) / 5
    pent = Polygon(np.stack([2.9 + 0.35 * np.cos(ang), 2.2 + 0.35 * np.sin(ang)], axis=1))
    return boundary, [desk, tri, pent]


def _write_pgm(path: Path, pixels: np.ndarray) -> None:
    """Binary PGM (P5), written by hand (independent of the reader's Pillow)."""
    h, w = pixels.shape
    path.write_bytes(f"P5\n{w} {h}\n255\n".encode() + pixels.astype(np.uint8).tobytes())


def _rasterize(tmp_path: Path, yaml_extra: str = "") -> Path:
    boundary, obstacles = _truth_metres()
    rows, cols = np.mgrid[0:H_PX, 0:W_PX]
    # centre of the cell in image row r (0 at top), column c
    x = ORIGIN[0] + (cols + 0.5) * RES
    y = ORIGIN[1] + (H_PX - rows - 0.5) * RES
    pts = shapely.points(x.ravel(), y.ravel())
    inside = shapely.contains(boundary, pts).reshape(H_PX, W_PX)
    occupied = np.zeros((H_PX, W_PX), dtype=bool)
    for o in obstacles:
        occupied |= shapely.contains(o, pts).reshape(H_PX, W_PX)
    img = np.full((H_PX, W_PX), 205)  # unknown grey outside the walls
    img[inside] = 254  # free
    img[inside & occupied] = 0  # occupied
    _write_pgm(tmp_path / "lab.pgm", img)
    y_path = tmp_path / "lab.yaml"
    y_path.write_text(
        "image: lab.pgm\nresolution: 0.02\norigin: [-0.3, -0.2, 0.0]\nnegate: 0\n"
        "occupied_thresh: 0.65\nfree_thresh: 0.196\n" + yaml_extra
    )
    return y_path


def _inches(poly: Polygon) -> Polygon:
    return shapely.affinity.scale(poly, INCHES_PER_METRE, INCHES_PER_METRE, origin=(0, 0))


def _edge_points_away_from_vertices(ring, margin: float) -> list[Point]:
    coords = np.asarray(ring.coords)
    pts = []
    for a, b in zip(coords[:-1], coords[1:], strict=True):
        length = float(np.hypot(*(b - a)))
        for t in np.linspace(margin, length - margin, 25):
            if length > 2 * margin:
                pts.append(Point(*(a + (b - a) * t / length)))
    return pts


def test_import_recovers_areas_and_edges_within_resolution(tmp_path):
    m = load_ros_map(_rasterize(tmp_path))  # default: simplify at half a cell
    boundary, obstacles = _truth_metres()
    res_in = RES * INCHES_PER_METRE
    assert len(m.obstacles) == len(obstacles)
    pairs = [(m.boundary, _inches(boundary))]
    for truth in obstacles:
        t = _inches(truth)
        pairs.append((min(m.obstacles, key=lambda o: o.centroid.distance(t.centroid)), t))
    for got, t in pairs:
        # edges: away from the vertices (2 cells), every true edge point lies within one cell
        # of the recovered ring, and every recovered vertex within one cell of the true ring
        for pt in _edge_points_away_from_vertices(t.exterior, 2 * res_in):
            assert got.exterior.distance(pt) <= res_in
        for v in got.exterior.coords:
            assert t.exterior.distance(Point(v)) <= res_in
        # whole rings, vertices included: a vertex sharper than 90° loses up to one cell of
        # its tip in the raster, plus half a cell of simplification
        assert shapely.hausdorff_distance(got.exterior, t.exterior) <= 1.5 * res_in
        # area within perimeter × resolution
        assert abs(got.area - t.area) <= t.length * res_in
    for got, t in pairs[1:]:
        # simplification really simplified: far fewer vertices than boundary cells
        assert len(got.exterior.coords) < t.length / res_in / 2
    # the boundary's four walls stay four straight edges
    assert len(m.boundary.exterior.coords) - 1 == 4


def test_load_map_dispatches_on_ros_yaml(tmp_path):
    m = load_map(_rasterize(tmp_path))
    assert m.name == "lab" and len(m.obstacles) == 3 and m.boundary_visible
    assert is_ros_map({"image": "a.pgm", "resolution": 0.05})
    assert not is_ros_map({"image": "a.pgm"}) and not is_ros_map(["image", "resolution"])


def test_negate_and_origin_yaw(tmp_path):
    p = _rasterize(tmp_path)
    # same image, read negated: black cells become free, so the free region is now the
    # three obstacles (largest: the triangle)
    p.write_text(p.read_text().replace("negate: 0", "negate: 1"))
    m = load_ros_map(p)
    tri = _inches(_truth_metres()[1][1])
    tol = 1.5 * RES * INCHES_PER_METRE
    assert shapely.hausdorff_distance(m.boundary.exterior, tri.exterior) <= tol
    # a yaw of 90° turns the map about the origin: (x, y) -> (-y, x)
    text = p.read_text().replace("negate: 1", "negate: 0")
    p.write_text(text.replace("0.0]", "1.5707963267948966]"))
    m90 = load_ros_map(p)
    rotated = shapely.affinity.rotate(_inches(_truth_metres()[0]), 90, origin=(
        ORIGIN[0] * INCHES_PER_METRE, ORIGIN[1] * INCHES_PER_METRE))
    # the image origin is the pivot; the truth was rasterized about the same point
    assert shapely.hausdorff_distance(m90.boundary.exterior, rotated.exterior) <= (
        RES * INCHES_PER_METRE)


def test_unknown_cells_are_obstacles(tmp_path):
    p = _rasterize(tmp_path)
    from PIL import Image

    img = np.array(Image.open(tmp_path / "lab.pgm"))
    img[60:80, 20:40] = 205  # an unknown patch in the free space
    _write_pgm(tmp_path / "lab.pgm", img)
    m = load_ros_map(p)
    assert len(m.obstacles) == 4
    # the patch's centre (image row 70, column 30) is not free
    x = (ORIGIN[0] + 30 * RES) * INCHES_PER_METRE
    y = (ORIGIN[1] + (H_PX - 70) * RES) * INCHES_PER_METRE
    assert not m.free_space.contains(Point(x, y))


@pytest.mark.parametrize(
    ("extra", "key"),
    [
        ("mode: fancy\n", "mode"),
        ("colour: red\n", "colour"),
        ("resolution: 0.05\n", "resolution"),  # duplicate key
    ],
)
def test_bad_yaml_names_the_key(tmp_path, extra, key):
    with pytest.raises(ConfigError, match=key):
        load_ros_map(_rasterize(tmp_path, extra))


def test_bad_values_name_the_key(tmp_path):
    p = _rasterize(tmp_path)
    text = p.read_text()
    for old, new, key in [
        ("resolution: 0.02", "resolution: -1", "resolution"),
        ("origin: [-0.3, -0.2, 0.0]", "origin: [1, 2]", "origin"),
        ("negate: 0", "negate: 2", "negate"),
        ("free_thresh: 0.196", "free_thresh: 0.9", "free_thresh"),
        ("image: lab.pgm", "image: missing.pgm", "image"),
    ]:
        p.write_text(text.replace(old, new))
        with pytest.raises(ConfigError, match=key):
            load_ros_map(p)
    (tmp_path / "junk.pgm").write_bytes(b"not an image")
    p.write_text(text.replace("lab.pgm", "junk.pgm"))
    with pytest.raises(ConfigError, match="image"):
        load_ros_map(p)
    big = tmp_path / "big.yaml"
    big.write_text("image: lab.pgm\nresolution: 0.02\n" + "#" * 70_000)
    with pytest.raises(ConfigError, match="at most"):
        load_ros_map(big)


def test_rotated_rectangle_in_map_yaml(tmp_path):
    f = tmp_path / "m.yaml"
    f.write_text(
        "name: office\nboundary: [[0, 0], [100, 0], [100, 80], [0, 80]]\nobstacles:\n"
        "  - name: desk\n    rectangle: {center: [50, 40], size: [30, 10], rotation_deg: 30}\n"
    )
    m = load_map(f)
    desk = m.obstacles[0]
    assert desk.area == pytest.approx(300.0)
    c, s = math.cos(math.radians(30)), math.sin(math.radians(30))
    # a far corner: centre + 15·u + 5·v
    corner = (50 + 15 * c - 5 * s, 40 + 15 * s + 5 * c)
    assert min(Point(corner).distance(Point(v)) for v in desk.exterior.coords) < 1e-9
    f.write_text(f.read_text().replace("size: [30, 10]", "size: [30, -1]"))
    with pytest.raises(ConfigError, match=r"obstacles\[0\]\.rectangle\.size"):
        load_map(f)
    f.write_text(f.read_text().replace("size: [30, -1]", "size: [30, 10], angle: 3"))
    with pytest.raises(ConfigError, match=r"obstacles\[0\]\.rectangle\.angle: unknown key"):
        load_map(f)
