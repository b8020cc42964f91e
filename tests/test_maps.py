"""Maps: YAML schema, shapely validation, segments (αₘ, rₘ) and their orientation."""

from __future__ import annotations

import math

import numpy as np
import pytest
import shapely
import yaml
from shapely.geometry import Point, Polygon

from setfusion.errors import ConfigError, ValidationError
from setfusion.world import WorldMap, load_map, load_paper_map
from setfusion.world.maps import random_map


def _base() -> dict:
    return {
        "name": "t",
        "boundary": {"rectangle": [0, 0, 100, 60]},
        "boundary_visible": True,
        "obstacles": [
            {"name": "box", "rectangle": [10, 10, 20, 30]},
            {"name": "tri", "polygon": [[40, 10], [60, 10], [50, 25]]},
            {"name": "hex", "regular": {"center": [80, 40], "radius": 8, "sides": 6,
                                         "rotation_deg": 15}},
        ],
        "configurations": {"s": [5, 5, 90], "g": [95, 55, -45]},
        "areas": {"left": {"rectangle": [0, 0, 50, 60]},
                  "right": [[50, 0], [100, 0], [100, 60], [50, 60]]},
    }


def _segments_on_lines(world: WorldMap) -> None:
    seg = world.segments
    n = seg.normal
    # Both end points satisfy cos αₘ·x + sin αₘ·y = rₘ.
    np.testing.assert_allclose(np.einsum("ij,ij->i", n, seg.p0), seg.distance, atol=1e-9)
    np.testing.assert_allclose(np.einsum("ij,ij->i", n, seg.p1), seg.distance, atol=1e-9)
    # The outward normal points into free space (step off the midpoint both ways).
    mid = 0.5 * (seg.p0 + seg.p1)
    eps = 1e-4
    for k in range(len(seg)):
        out = Point(*(mid[k] + eps * n[k]))
        inn = Point(*(mid[k] - eps * n[k]))
        assert world.free_space.contains(out), k
        if seg.owner[k] >= 0:
            assert world.obstacles[seg.owner[k]].contains(inn), k
        else:
            assert not world.boundary.contains(inn), k


def test_from_dict_parses_every_shape_and_converts_degrees() -> None:
    w = WorldMap.from_dict(_base())
    assert w.name == "t"
    assert w.obstacle_names == ("box", "tri", "hex")
    assert [len(p.exterior.coords) - 1 for p in w.obstacles] == [4, 3, 6]
    # Regular hexagon: vertex k at 15° + 60°k, radius 8 about (80, 40).
    hx = np.asarray(w.obstacles[2].exterior.coords)[:-1]
    np.testing.assert_allclose(np.hypot(hx[:, 0] - 80, hx[:, 1] - 40), 8.0, atol=1e-12)
    ang = np.sort(np.degrees(np.arctan2(hx[:, 1] - 40, hx[:, 0] - 80)) % 360)
    np.testing.assert_allclose(ang, 15 + 60 * np.arange(6), atol=1e-9)
    np.testing.assert_allclose(w.configurations["s"], [5, 5, math.pi / 2])
    np.testing.assert_allclose(w.configurations["g"], [95, 55, -math.pi / 4])
    assert set(w.areas) == {"left", "right"}
    # 4 + 3 + 6 obstacle edges + 4 boundary walls.
    assert len(w.segments) == 17
    assert (w.segments.owner == -1).sum() == 4
    _segments_on_lines(w)


def test_invisible_boundary_has_no_segments() -> None:
    d = _base()
    d["boundary_visible"] = False
    w = WorldMap.from_dict(d)
    assert len(w.segments) == 13
    assert (w.segments.owner >= 0).all()


def test_yaml_file_round_trip(tmp_path) -> None:
    f = tmp_path / "m.yaml"
    f.write_text(yaml.safe_dump(_base()))
    a, b = load_map(f), WorldMap.from_dict(_base())
    np.testing.assert_array_equal(a.segments.p0, b.segments.p0)
    np.testing.assert_array_equal(a.segments.distance, b.segments.distance)


def test_random_maps_segments_point_into_free_space() -> None:
    for seed in range(4):
        w = random_map(np.random.default_rng(seed), n_obstacles=5)
        assert len(w.obstacles) >= 3
        _segments_on_lines(w)


def test_collinear_and_repeated_vertices_are_removed() -> None:
    sq = Polygon([(10, 10), (15, 10), (20, 10), (20, 20), (20, 20), (10, 20)])
    w = WorldMap(Polygon([(0, 0), (30, 0), (30, 30), (0, 30)]), [sq], boundary_visible=False)
    assert len(w.segments) == 4
    np.testing.assert_allclose(np.sort(np.degrees(w.segments.normal_angle)), [-180, -90, 0, 90])


def test_touching_obstacles_are_accepted() -> None:
    a = Polygon([(10, 10), (20, 10), (20, 20), (10, 20)])
    b = Polygon([(20, 12), (30, 12), (30, 18), (20, 18)])  # shares part of an edge with a
    w = WorldMap(Polygon([(0, 0), (40, 0), (40, 40), (0, 40)]), [a, b])
    assert len(w.obstacles) == 2


# --------------------------------------------------------------------------- bad input
@pytest.mark.parametrize(
    ("mutate", "expected"),
    [
        (lambda d: d.update(colour="red"), r"^colour: unknown key"),
        (lambda d: d["obstacles"][2].update(polgon=[[0, 0]]),
         r"obstacles\[2\]\.polgon: unknown key"),
        (lambda d: d["obstacles"][2]["regular"].update(sidez=3),
         r"obstacles\[2\]\.regular\.sidez: unknown key"),
        (lambda d: d["boundary"].update(circle=3), r"boundary\.circle: unknown key"),
        (lambda d: d.pop("boundary"), r"boundary: missing required key"),
        (lambda d: d["obstacles"][0].pop("name"), r"obstacles\[0\]\.name: expected"),
        (lambda d: d["obstacles"][0].update(polygon=[[1, 1], [2, 1], [2, 2]]),
         r"obstacles\[0\]: expected exactly one of"),
        (lambda d: d["obstacles"][1].update(polygon=[[40, 10], [60, 10], [50, "x"]]),
         r"obstacles\[1\]\.polygon\[2\]\[1\]: expected a number"),
        (lambda d: d["obstacles"][2]["regular"].update(radius=-1),
         r"obstacles\[2\]\.regular\.radius: expected a number > 0"),
        (lambda d: d["obstacles"][2]["regular"].update(sides=2),
         r"obstacles\[2\]\.regular\.sides: expected an integer in \[3, 1024\]"),
        (lambda d: d.update(robot_radius=-2.0), r"robot_radius: expected a number > 0"),
        (lambda d: d["configurations"].update(s=[5, float("nan"), 0]),
         r"configurations\.s\[1\]: expected a finite number"),
        (lambda d: d["configurations"].update(s=[5, 5]),
         r"configurations\.s: expected a list of 3"),
        (lambda d: d["configurations"].update(s=[15, 20, 0]),
         r"configurations\.s: expected a pose inside the boundary and outside every obstacle"),
        (lambda d: d.update(boundary_visible="yes"), r"boundary_visible: expected true or false"),
        (lambda d: d["areas"].update(bad={"rectangle": [0, 0, 500, 10]}),
         r"areas\.bad: expected an area inside the boundary"),
    ],
)
def test_bad_yaml_names_the_key_path(mutate, expected) -> None:
    d = _base()
    mutate(d)
    with pytest.raises(ConfigError, match=expected):
        WorldMap.from_dict(d)


def test_self_intersecting_obstacle_is_refused_by_name() -> None:
    d = _base()
    d["obstacles"][1] = {"name": "bowtie", "polygon": [[40, 10], [60, 30], [60, 10], [40, 30]]}
    with pytest.raises(ConfigError, match=r"obstacles\[1\] \('bowtie'\): invalid polygon \(Self-"):
        WorldMap.from_dict(d)


def test_obstacle_outside_the_boundary_is_refused() -> None:
    d = _base()
    d["obstacles"][0] = {"name": "out", "rectangle": [90, 50, 110, 70]}
    with pytest.raises(ConfigError, match=r"obstacles\[0\] \('out'\): expected an obstacle inside "
                                          r"the boundary, found 300 in"):
        WorldMap.from_dict(d)


def test_overlapping_obstacles_are_refused_naming_both() -> None:
    d = _base()
    d["obstacles"].append({"name": "over", "rectangle": [15, 20, 25, 40]})
    with pytest.raises(ConfigError, match=r"obstacles\[0\] \('box'\) and obstacles\[3\] "
                                          r"\('over'\): overlapping obstacles are refused "
                                          r"\(overlap area 50 in"):
        WorldMap.from_dict(d)


def test_duplicate_obstacle_names_are_refused() -> None:
    d = _base()
    d["obstacles"][1]["name"] = "box"
    with pytest.raises(ConfigError, match=r"obstacles\[1\]\.name: expected a unique name"):
        WorldMap.from_dict(d)


def test_configuration_too_close_for_the_robot_radius() -> None:
    d = _base()
    d["robot_radius"] = 6.0
    with pytest.raises(ConfigError, match=r"configurations\.s: expected a pose collision-free for "
                                          r"a disk of radius 6.0, found .* \(clearance 5\)"):
        WorldMap.from_dict(d)
    d["configurations"]["s"] = [30, 30, 0]
    d["configurations"]["g"] = [90, 10, 0]
    assert WorldMap.from_dict(d).robot_radius == 6.0


def test_file_errors_name_the_file(tmp_path) -> None:
    with pytest.raises(ConfigError, match=r"missing\.yaml: file not found"):
        load_map(tmp_path / "missing.yaml")
    f = tmp_path / "broken.yaml"
    f.write_text("name: [unclosed\n")
    with pytest.raises(ConfigError, match=r"broken\.yaml: line 2, column 1: invalid YAML"):
        load_map(f)
    g = tmp_path / "typo.yaml"
    d = _base()
    d["obstacles"][2]["polgon"] = d["obstacles"][2].pop("regular")
    g.write_text(yaml.safe_dump(d))
    with pytest.raises(ConfigError, match=r"typo\.yaml: obstacles\[2\]\.polgon: unknown key"):
        load_map(g)


def test_direct_construction_validates() -> None:
    bnd = Polygon([(0, 0), (10, 0), (10, 10), (0, 10)])
    with pytest.raises(ValidationError, match="boundary: invalid polygon"):
        WorldMap(Polygon([(0, 0), (10, 10), (10, 0), (0, 10)]))
    with pytest.raises(ValidationError, match=r"obstacles\[0\] \('obstacle0'\): expected a "):
        WorldMap(bnd, [shapely.Point(1, 1)])
    with pytest.raises(ValidationError, match=r"configurations\.s: expected finite values"):
        WorldMap(bnd, configurations={"s": [1.0, math.nan, 0.0]})
    with pytest.raises(ValidationError, match="robot_radius: expected a number > 0"):
        WorldMap(bnd, robot_radius=-1.0)


def test_paper_map_loads() -> None:
    w = load_paper_map()
    assert w.name == "paper"
    assert not w.boundary_visible
    assert w.boundary.bounds == (0.0, 0.0, 180.0, 120.0)
    assert len(w.segments) == sum(len(p.exterior.coords) - 1 for p in w.obstacles)
    _segments_on_lines(w)


def test_plotting_draws_every_obstacle_area_robot_and_scan_point() -> None:
    import matplotlib.pyplot as plt

    from setfusion.world import paper_sensor
    from setfusion.world.plotting import plot_map, plot_scan

    w = load_paper_map()
    fig, ax = plt.subplots()
    plot_map(w, ax)
    # one patch per area, per obstacle and per configuration's robot disk
    assert len(ax.patches) == len(w.areas) + len(w.obstacles) + len(w.configurations)
    q = w.configurations["s"]
    scan = paper_sensor().ideal_scan(w, q)
    n_lines = len(ax.lines)
    plot_scan(ax, q, scan)
    pts = ax.lines[n_lines].get_xydata()
    assert len(pts) == scan.n_valid
    # the drawn points are the scan's world-frame hit points: on the bars' horizontal edges
    assert set(np.round(pts[:, 1], 9)) <= {10.0, 36.0}
    plt.close(fig)
