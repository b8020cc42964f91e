"""The robustness study: map variants, the grid, reproducibility, and agreement with a direct run.

The default cell of the study must be the shipped configuration: its claims are checked here
against the four tests run directly (``prepare`` + ``simulate`` + ``paper_character``, no Dask,
no robustness code), on a small grid.
"""

from __future__ import annotations

import json
import math
import shutil

import numpy as np
import pytest
import shapely

from experiments.claims import CONCLUSION, CONCLUSION_PARTS, paper_character
from experiments.config import PAPER_TESTS, load_config
from experiments.persist import TornLineWarning
from experiments.robustness import (
    KNOBS,
    RUNS_JOURNAL,
    SEEDS_JOURNAL,
    grid_cells,
    paper_map_variant,
    robustness_markdown,
    run_robustness,
)
from experiments.runner import prepare, simulate
from setfusion.errors import ConfigError
from setfusion.world.maps import load_paper_map

SEEDS = (0, 1)
LEGS = 2
SMALL_GRID = {"floor_slope": [0.004]}


def _clearance(world, radius=9.0):
    """Lateral clearance of the robot on the corridor's centre line where both bars run."""
    line = shapely.LineString([(64.0, 23.0), (116.0, 23.0)])
    return min(line.distance(ob) for ob in world.obstacles) - radius


def test_calibrated_variant_is_the_shipped_paper_map():
    a, b = paper_map_variant(4.0), load_paper_map()
    assert len(a.obstacles) == len(b.obstacles)
    for pa, pb in zip(a.obstacles, b.obstacles, strict=True):
        assert pa.equals_exact(pb, 0.0)
    for key in b.areas:
        assert a.areas[key].equals_exact(b.areas[key], 0.0)
    np.testing.assert_array_equal(a.segments.p0, b.segments.p0)


@pytest.mark.parametrize("clearance", [2.5, 6.0, 8.0])
def test_variant_has_the_requested_clearance(clearance):
    world = paper_map_variant(clearance)
    # independent oracle: shapely's distance from the centre line to the bars
    assert _clearance(world) == pytest.approx(clearance, abs=1e-9)
    assert _clearance(load_paper_map()) == pytest.approx(4.0, abs=1e-9)
    # s and g stay free, and the areas still tile the surface
    for key in ("s", "g"):
        p = world.configurations[key][:2]
        assert all(shapely.Point(p).distance(ob) > 9.0 for ob in world.obstacles)
    total = sum(area.area for area in world.areas.values())
    assert total == pytest.approx(world.boundary.area)


def test_variant_rejects_a_clearance_that_removes_the_bottom_bar():
    with pytest.raises(ConfigError, match="corridor_clearance"):
        paper_map_variant(13.0)
    with pytest.raises(ConfigError, match="corridor_clearance"):
        paper_map_variant(0.0)


def test_grid_is_one_knob_at_a_time():
    cells = grid_cells()
    assert len(cells) == 1 + sum(len(k.values) - 1 for k in KNOBS.values())
    base = cells[0]
    assert base == {k.name: k.calibrated for k in KNOBS.values()}
    for cell in cells[1:]:
        assert sum(cell[k] != base[k] for k in base) == 1
    for k in KNOBS.values():
        assert k.calibrated in k.values and len(k.values) >= 3
    with pytest.raises(ConfigError, match="knob"):
        grid_cells({"wheel_size": [1.0]})


@pytest.fixture(scope="module")
def study(tmp_path_factory):
    out = tmp_path_factory.mktemp("robust")
    runs = []
    for name in ("a", "b"):
        data = run_robustness(out / name, seeds=SEEDS, legs=LEGS, values=SMALL_GRID,
                              processes=False, n_workers=1)
        runs.append((out / name, data))
    return runs


def test_same_seeds_same_bytes(study):
    (a, _), (b, _) = study
    assert (a / "robustness.json").read_bytes() == (b / "robustness.json").read_bytes()
    assert (a / "robustness.md").read_bytes() == (b / "robustness.md").read_bytes()
    assert (a / "robustness.png").stat().st_size > 0
    assert json.loads((a / "run.json").read_text())["wall_seconds"] > 0


def test_a_killed_study_keeps_its_runs_and_resumes_to_the_same_bytes(study, tmp_path):
    (a, data), _ = study
    lines = (a / RUNS_JOURNAL).read_text().splitlines()
    # every run journalled, seed by seed: all of seed 0 before any of seed 1
    assert len(lines) == len(data["cells"]) * len(PAPER_TESTS) * len(SEEDS)
    seeds = [json.loads(x)["seed"] for x in lines]
    assert seeds == sorted(seeds)
    walls = [json.loads(x) for x in (a / SEEDS_JOURNAL).read_text().splitlines()]
    assert [w["seed"] for w in walls] == list(SEEDS)
    assert json.loads((a / "run.json").read_text())["journal_wall_seconds"] == pytest.approx(
        sum(w["wall_seconds"] for w in walls))
    # a kill during seed 1: three of its runs finished, a fourth torn mid-line, no summary
    killed = tmp_path / "killed"
    shutil.copytree(a, killed)
    n0 = seeds.count(SEEDS[0])
    (killed / RUNS_JOURNAL).write_text("\n".join(lines[: n0 + 3]) + "\n" + lines[n0 + 3][:40])
    (killed / SEEDS_JOURNAL).write_text(json.dumps(walls[0]) + "\n")
    for name in ("robustness.json", "robustness.md", "run.json"):
        (killed / name).unlink()
    with pytest.warns(TornLineWarning, match="torn last line of 40") as torn:
        resumed = run_robustness(killed, seeds=SEEDS, legs=LEGS, values=SMALL_GRID,
                                 processes=False, n_workers=1, figures=False, resume=True)
    assert all(str(killed / RUNS_JOURNAL) in str(w.message) for w in torn)  # names the file
    assert resumed == data
    assert (killed / "robustness.json").read_bytes() == (a / "robustness.json").read_bytes()
    assert len((killed / RUNS_JOURNAL).read_text().splitlines()) == len(lines)
    # the seeds already complete summarize without running anything
    done = run_robustness(killed, seeds=SEEDS[:1], legs=LEGS, values=SMALL_GRID,
                          processes=False, figures=False, resume=True)
    assert all(c["n_seeds"] == 1 for c in done["cells"])


def test_default_cell_agrees_with_a_direct_run_of_the_four_tests(study):
    _, data = study[0]
    cell = data["cells"][0]
    assert cell["varied"] is None and cell["n_seeds"] == len(SEEDS)
    cache: dict = {}
    checks = []
    drifts: dict[str, list[float]] = {t: [] for t in PAPER_TESTS}
    for seed in SEEDS:
        results = {}
        for t in PAPER_TESTS:
            setup = prepare(load_config(t, {"legs": LEGS}), path_cache=cache)
            results[t] = simulate(setup, seed=seed)
            drifts[t].append(results[t].max_drift)
        ch = dict(paper_character(results).checks)
        ch[CONCLUSION] = all(ch[p] for p in CONCLUSION_PARTS)
        checks.append(ch)
    assert set(cell["claims"]) == set(checks[0])
    for claim, frac in cell["claims"].items():
        assert frac == pytest.approx(np.mean([c[claim] for c in checks])), claim
    for t in PAPER_TESTS:
        assert cell["tests"][t]["median_max_drift"] == pytest.approx(
            float(np.median(drifts[t])), rel=1e-5), t


def test_the_varied_cell_differs_only_in_its_knob(study):
    _, data = study[0]
    assert [c["varied"] for c in data["cells"]] == [None, "floor_slope"]
    a, b = (c["tests"]["test2"]["median_max_drift"] for c in data["cells"])
    # a slope of 0.4 % instead of 0.8 %: dead reckoning drifts less along x (same seeds)
    assert b < a


def test_markdown_is_made_of_the_json(study):
    path, data = study[0]
    md = (path / "robustness.md").read_text()
    assert md == robustness_markdown(json.loads((path / "robustness.json").read_text()))
    for c in data["cells"]:
        assert f"{c['claims'][CONCLUSION]:.2f}" in md
    assert "check of the calibration" in md
    assert math.isfinite(data["cells"][0]["tests"]["test1"]["max_max_drift"])
