"""Own-lab defaults on building-scale ROS maps: seeds under random and adversarial odometry.

Usage::

    python benchmarks/bench_safety.py [--maps tb3,depot,warehouse] [--seeds 20] [--legs 2]
                                      [--ring-import] [--out runs/safety] [--resume]

For each map a config is written to ``--out/configs/`` that extends ``default`` (the own-lab
defaults: the certified planner and the safety monitor, the neutral laser and odometry bounds)
and changes only ``map`` (absolute path), ``path.start`` and ``path.goal``; ``--ring-import``
also sets ``map_options.line_tolerance_cells: null`` (the ring import instead of the default's line
map). Then
``python -m experiments.certified`` runs every config under ``random`` and ``adversarial``
odometry for seeds ``0 .. N-1`` (``--legs`` legs each), and this script prints the table and the
targets:

* 0 collisions;
* every executed motion certified (no uncertified motion executed);
* at least 80 % of the runs of each (map, mode) complete all their legs.

Maps: ``tb3`` and ``depot`` from ``/work/shared/real/rosmaps`` (``--rosmaps``), and
``warehouse``: depot's occupancy image tiled 2 × 4 with doorways
(``bench_field_scale.warehouse_map``).

The start and goal are chosen by one rule, the same on every map and not tuned to any: 400
points drawn uniformly (seed 0) in the imported free space, those with a clearance of at least
the robot's radius plus 12 in kept, and the pair of them farthest apart (Euclidean); headings 0
and 180°. A run executes only its first ``--legs`` legs of that path.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

import numpy as np

ROSMAPS = "/work/shared/real/rosmaps"
HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
MARGIN = 12.0  # in, beyond the robot's radius, for the start and goal


def _map_path(name: str, rosmaps: str, out: Path) -> Path:
    if name == "tb3":
        return Path(rosmaps) / "tb3" / "map.yaml"
    if name == "depot":
        return Path(rosmaps) / "depot" / "depot.yaml"
    if name == "warehouse":
        sys.path.insert(0, str(HERE))
        from bench_field_scale import warehouse_map

        target = out / "maps" / "warehouse"
        if not (target / "warehouse.yaml").is_file():
            warehouse_map(str(Path(rosmaps) / "depot" / "depot.yaml"), target)
        return target / "warehouse.yaml"
    raise SystemExit(f"--maps: expected tb3, depot or warehouse, found {name!r}")


def _endpoints(map_path: Path, radius: float) -> tuple[list[float], list[float]]:
    """The start and goal of the module docstring's rule."""
    import shapely

    from setfusion.world.collision import clearance
    from setfusion.world.loader import MapOptions, load_map

    world = load_map(map_path, MapOptions(min_obstacle_area=4.0))  # default.yaml's import
    x0, y0, x1, y1 = world.free_space.bounds
    rng = np.random.default_rng(0)
    pts = rng.uniform([x0, y0], [x1, y1], size=(400, 2))
    inside = np.array([world.free_space.contains(shapely.Point(*p)) for p in pts])
    pts = pts[inside]
    pts = pts[np.asarray(clearance(world, pts)) >= radius + MARGIN]
    if pts.shape[0] < 2:
        raise SystemExit(f"{map_path}: fewer than 2 points with {radius + MARGIN} in clearance")
    d = np.linalg.norm(pts[:, None, :] - pts[None, :, :], axis=2)
    i, j = np.unravel_index(np.argmax(d), d.shape)
    return ([round(float(pts[i, 0]), 1), round(float(pts[i, 1]), 1), 0.0],
            [round(float(pts[j, 0]), 1), round(float(pts[j, 1]), 1), 180.0])


def write_config(name: str, map_path: Path, out: Path, ring_import: bool = False) -> Path:
    """The own-lab config of one map (module docstring)."""
    import yaml

    radius = 9.0  # default.yaml's robot
    start, goal = _endpoints(map_path, radius)
    cfg: dict[str, object] = {
        "extends": "default", "name": f"safety_{name}",
        "description": f"Own-lab defaults on {name} (benchmarks/bench_safety.py).",
        "map": str(map_path.resolve()), "path": {"start": start, "goal": goal}}
    if ring_import:
        cfg["map_options"] = {"line_tolerance_cells": None}
    path = out / "configs" / f"safety_{name}.yaml"
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(yaml.safe_dump(cfg, sort_keys=False), encoding="utf-8")
    return path


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--maps", default="tb3,depot,warehouse")
    p.add_argument("--seeds", type=int, default=20)
    p.add_argument("--legs", type=int, default=2)
    p.add_argument("--out", type=Path, default=Path("runs/safety"))
    p.add_argument("--rosmaps", default=ROSMAPS)
    p.add_argument("--ring-import", action="store_true",
                   help="map_options.line_tolerance_cells: null (default: the line map)")
    p.add_argument("--resume", action="store_true")
    a = p.parse_args()
    sys.path.insert(0, str(ROOT))
    from experiments import certified

    a.out.mkdir(parents=True, exist_ok=True)
    configs = [str(write_config(m, _map_path(m, a.rosmaps, a.out), a.out, a.ring_import))
               for m in a.maps.split(",")]
    argv = ["--configs", *configs, "--seeds", str(a.seeds), "--legs", str(a.legs),
            "--out", str(a.out)] + (["--resume"] if a.resume else [])
    code = certified.main(argv)
    if code != 0:
        return code
    data = json.loads((a.out / "certified.json").read_text(encoding="utf-8"))
    ok = True
    print("\ntargets (0 collisions, 0 uncertified motions executed, >= 80 % complete):")
    for c in data["cells"]:
        frac = c["all_legs_completed_fraction"]
        good = c["collided"] == 0 and c["uncertified_executed"] == 0 and frac >= 0.8
        ok &= good
        least = c["min_executed_clearance"]
        print(f"  {c['config']:>16} {c['mode']:>11}: {c['runs']} runs, {c['collided']} "
              f"collided, {c['halted_safely']} halted safely, {c['failed']} failed, "
              f"{frac:.0%} complete, {c['uncertified_executed']} uncertified executed, least "
              f"guaranteed clearance "
              f"{'n/a' if least is None or not math.isfinite(least) else f'{least:.2f} in'}"
              f" -> {'met' if good else 'NOT met'}")
    print("all targets met" if ok else "some target not met")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
