"""Run figures people can read: tiny sets get a marker, a collision shows the disk, the legend
sits outside the map."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
import pytest
import shapely
from matplotlib.patches import Circle, Polygon

from experiments.localizers import Belief
from experiments.plotting import (
    MAX_WAYPOINT_LABELS,
    SMALL_SET_FRACTION,
    draw_collision,
    draw_sets,
    plot_drift,
    plot_run_map,
)
from experiments.records import TrackerResult, WaypointRecord
from setfusion import Ellipsoid
from setfusion.plot_layout import outside_legend
from setfusion.world.maps import WorldMap, load_paper_map
from setfusion.world.plotting import MAX_OBSTACLE_LABELS, plot_map


def test_small_sets_get_markers_and_legend_entries():
    fig, ax = plt.subplots()
    sets = [Ellipsoid.ball([10.0, 10.0], 0.2), Ellipsoid.ball([30.0, 10.0], 5.0),
            Ellipsoid.ball([50.0, 50.0], 100.0), None]
    n_small, n_skipped = draw_sets(ax, sets, largest=45.0, smallest=1.0)
    assert (n_small, n_skipped) == (1, 1)
    labels = ax.get_legend_handles_labels()[1]
    assert any("smaller than 1 in (diamond of that size)" in s for s in labels)
    # the skipped sets are named with their estimator's label (several share one figure)
    assert "estimated location set: 1 of 3 sets larger than 45 in (not drawn)" in labels
    assert labels.count("estimated location set") == 1
    (diamond,) = [p for p in ax.patches if isinstance(p, Polygon) and len(p.get_xy()) == 5]
    np.testing.assert_allclose(diamond.get_xy()[:4],
                               [[11.0, 10.0], [10.0, 11.0], [9.0, 10.0], [10.0, 9.0]])
    plt.close(fig)


def test_small_set_diamonds_scale_with_the_map_not_the_page():
    # the same run drawn on a map 10x larger: the diamonds are 10x larger in map units (a
    # marker of fixed points would keep its size on the page and cover 10x more of the map)
    spans = []
    for scale in (1.0, 10.0):
        fig, ax = plt.subplots()
        size = 180.0 * scale
        draw_sets(ax, [Ellipsoid.ball([20.0 * scale, 20.0 * scale], 0.1)], largest=0.25 * size,
                  smallest=SMALL_SET_FRACTION * size)
        (diamond,) = [p for p in ax.patches if isinstance(p, Polygon)]
        xy = diamond.get_xy()
        spans.append(float(xy[:, 0].max() - xy[:, 0].min()))
        plt.close(fig)
    assert spans[0] == pytest.approx(2 * SMALL_SET_FRACTION * 180.0)
    assert spans[1] == pytest.approx(10.0 * spans[0])


def _many_obstacles_map(n: int) -> WorldMap:
    boxes = [shapely.box(10 + 20 * (i % 10), 10 + 20 * (i // 10), 16 + 20 * (i % 10),
                         16 + 20 * (i // 10)) for i in range(n)]
    rows = (n + 9) // 10
    return WorldMap(shapely.box(0, 0, 210, 20 * rows + 10), boxes, name="grid",
                    obstacle_names=[f"o{i}" for i in range(n)])


def test_obstacle_labels_are_off_past_a_few_dozen_obstacles():
    for n, labelled in ((MAX_OBSTACLE_LABELS, True), (80, False)):
        fig, ax = plt.subplots()
        plot_map(_many_obstacles_map(n), ax, show_areas=False, show_configurations=False)
        names = [t for t in ax.texts if t.get_text().startswith("o")]
        assert len(names) == (n if labelled else 0), n
        plt.close(fig)
    fig, ax = plt.subplots()
    plot_map(_many_obstacles_map(80), ax, max_names=None)  # asked for: drawn
    assert len([t for t in ax.texts if t.get_text().startswith("o")]) == 80
    plt.close(fig)


def _halted_result() -> TrackerResult:
    wp = np.array([[30.0, 62.0], [60.0, 72.0], [92.0, 72.0]])
    recs = []
    for i in range(2):
        pose = np.array([*wp[i], 0.0])
        b = Belief(pose.copy(), Ellipsoid.ball(wp[i], 0.05), None, None)
        recs.append(WaypointRecord(1, i + 1, wp[i].copy(), pose, 0.1, 0.1, 0.0, b, b,
                                   True, True, "ok", 3, 0, 0.0))
    traj = np.array([[*wp[0], 0.0], [*wp[1], 0.0], [75.0, 72.0, 0.0]])
    return TrackerResult("halted_safely", "no certified motion", {"leg": 1, "waypoint": 3},
                         wp, 2, 0, tuple(recs), None, traj, "c_estimator")


def test_a_safe_halt_is_marked_on_the_run_figures():
    result = _halted_result()
    fig = plot_run_map(load_paper_map(), result, robot_radius=9.0)
    ax = fig.axes[0]
    text = "halted safely (leg 1, toward waypoint 3)"
    assert text in ax.get_legend_handles_labels()[1]
    (disk,) = [p for p in ax.patches if isinstance(p, Circle)]
    assert tuple(disk.center) == (75.0, 72.0) and disk.get_radius() == 9.0
    plt.close(fig)
    fig = plot_drift(result)
    assert text in fig.axes[0].get_legend_handles_labels()[1]
    plt.close(fig)


def test_waypoint_numbers_are_off_on_long_paths():
    result = _halted_result()
    fig = plot_run_map(load_paper_map(), result, robot_radius=9.0)
    assert {t.get_text() for t in fig.axes[0].texts} >= {"1", "2", "3"}
    plt.close(fig)
    long = np.stack([np.linspace(20, 160, MAX_WAYPOINT_LABELS + 1), np.full(41, 60.0)], axis=1)
    result = TrackerResult(result.status, result.reason, result.where, long, 2, 0,
                           result.records, None, result.trajectory, result.localizer)
    fig = plot_run_map(load_paper_map(), result, robot_radius=9.0)
    assert not [t for t in fig.axes[0].texts if t.get_text().isdigit()]
    plt.close(fig)


def test_collision_draws_the_robot_disk_and_legend_is_outside():
    world = load_paper_map()
    fig, ax = plt.subplots()
    plot_map(world, ax, show_names=False, robot_radius=0.0)
    draw_collision(ax, [40.0, 46.0, 0.3], 9.0, leg=6)
    outside_legend(ax, fontsize=7)
    disks = [p for p in ax.patches if isinstance(p, Circle)]
    assert len(disks) == 1 and disks[0].get_radius() == 9.0
    assert tuple(disks[0].center) == (40.0, 46.0)
    fig.canvas.draw()
    leg = ax.get_legend().get_window_extent()
    axes_box = ax.get_window_extent()
    assert leg.x0 >= axes_box.x1  # entirely to the right of the map
    assert "robot at the collision (leg 6)" in [t.get_text() for t in ax.get_legend().texts]
    plt.close(fig)
