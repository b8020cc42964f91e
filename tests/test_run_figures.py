"""Run figures people can read: tiny sets get a marker, a collision shows the disk, the legend
sits outside the map."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
from matplotlib.patches import Circle

from experiments.plotting import draw_collision, draw_sets
from setfusion import Ellipsoid
from setfusion.plot_layout import outside_legend
from setfusion.world.maps import load_paper_map
from setfusion.world.plotting import plot_map


def test_small_sets_get_markers_and_legend_entries():
    fig, ax = plt.subplots()
    sets = [Ellipsoid.ball([10.0, 10.0], 0.2), Ellipsoid.ball([30.0, 10.0], 5.0),
            Ellipsoid.ball([50.0, 50.0], 100.0), None]
    n_small, n_skipped = draw_sets(ax, sets, largest=45.0, smallest=1.0)
    assert (n_small, n_skipped) == (1, 1)
    labels = ax.get_legend_handles_labels()[1]
    assert any("smaller than 1 in (marker)" in s for s in labels)
    assert any("1 sets larger than 45 in" in s for s in labels)
    assert labels.count("estimated location set") == 1
    marker = [ln for ln in ax.get_lines() if ln.get_marker() == "D"][0]
    assert tuple(marker.get_xydata()[0]) == (10.0, 10.0)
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
