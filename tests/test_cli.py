"""The command line, run in subprocesses: clear one-line errors (exit 2), runs and outputs."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

AREA_B = "[[30, 62], [60, 72], [92, 72], [124, 72], [150, 62]]"
ROOT = Path(__file__).resolve().parents[1]  # the subprocess runs this checkout's code


def _cli(args: list[str], cwd: Path) -> subprocess.CompletedProcess[str]:
    env = dict(os.environ, MPLBACKEND="Agg")
    env["PYTHONPATH"] = os.pathsep.join([str(ROOT), *filter(None, [env.get("PYTHONPATH")])])
    return subprocess.run([sys.executable, "-m", "experiments", *args], cwd=cwd,
                          capture_output=True, text=True, timeout=300, env=env)


def _config(tmp_path: Path, body: str) -> Path:
    p = tmp_path / "cfg.yaml"
    p.write_text(textwrap.dedent(body), encoding="utf-8")
    return p


@pytest.mark.parametrize(
    ("body", "needle"),
    [
        ("extends: test1\nodometry:\n  true:\n    distance_scale: 0.01\n",
         "odometry.true.distance_scale: extra inputs are not permitted"),
        ("extends: test1\nlegs: many\n", "legs: input should be a valid integer"),
        ("extends: test1\nmap: missing_map.yaml\n", "map: map file not found"),
        ("extends: test1\npath:\n  kind: waypoints\n  waypoints: [[20, 23], [90, 43], "
         "[160, 23]]\n", "path.waypoints[1]: waypoint (90, 43) is inside"),
    ],
    ids=["unknown-key", "wrong-type", "missing-map", "waypoint-in-obstacle"],
)
def test_bad_configs_give_one_line_and_exit_2(tmp_path, body, needle):
    cfg = _config(tmp_path, body)
    proc = _cli(["run", str(cfg), "--out", str(tmp_path / "out"), "--no-progress"], tmp_path)
    assert proc.returncode == 2, proc.stderr
    assert "Traceback" not in proc.stderr
    lines = [ln for ln in proc.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1 and needle in lines[0], proc.stderr
    if "waypoint" in needle:  # found after the run started: run.json says where and why
        run = json.loads((tmp_path / "out" / "run.json").read_text())
        assert run["status"] == "failed" and run["where"]["stage"] == "prepare"
        assert needle in run["reason"]


def test_bad_arguments_exit_2(tmp_path):
    proc = _cli(["sweep", "test1"], tmp_path)  # --seeds is required
    assert proc.returncode == 2 and "Traceback" not in proc.stderr
    assert "--seeds" in proc.stderr


def test_run_writes_its_outputs_from_any_directory(tmp_path):
    cfg = _config(tmp_path, f"""
        extends: test1
        name: cli-run
        legs: 2
        path:
          kind: waypoints
          waypoints: {AREA_B}
        output: {{figures: true}}
    """)
    work = tmp_path / "elsewhere"
    work.mkdir()
    proc = _cli(["run", str(cfg), "--out", "out", "--seed", "4", "--no-progress"], work)
    assert proc.returncode == 0, proc.stderr
    out = work / "out"
    for name in ("config.resolved.yaml", "run.json", "summary.json", "timings.json", "table.md",
                 "table.csv", "map.png", "drift.png", "drift_components.png"):
        assert (out / name).is_file(), name
    run = json.loads((out / "run.json").read_text())
    assert run["seed"] == 4 and run["status"] == "completed"
    assert run["versions"]["numpy"] and run["start_time"] <= run["end_time"]
    summary = json.loads((out / "summary.json").read_text())
    assert summary["legs_completed"] == 2 and summary["collided"] is False
    assert "seconds" not in (out / "summary.json").read_text()
    assert "cli-run: completed" in proc.stdout


def test_shipped_config_name_resolves_outside_the_repository(tmp_path):
    # `test4` is package data (importlib.resources), found from any working directory
    proc = _cli(["run", "test4", "--legs", "1", "--out", "o", "--no-figures", "--no-progress"],
                tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert json.loads((tmp_path / "o" / "summary.json").read_text())["name"] == "test4"


SWEEP_CONFIG = f"""
    extends: test1
    name: sweep-b
    legs: 1
    path:
      kind: waypoints
      waypoints: {AREA_B}
"""


def _serial_sweep_oracle(cfg_path: Path, seeds: list[int]):
    """The same runs serially in this process, and their aggregates."""
    from experiments.config import load_config
    from experiments.runner import prepare
    from experiments.sweep import aggregate, aggregates_dict, run_seed

    setup = prepare(load_config(str(cfg_path)))
    digests = [run_seed(setup, s) for s in seeds]
    return digests, json.loads(json.dumps(aggregates_dict(aggregate(digests)), default=str))


def _check_sweep_outputs(out: Path, cfg_path: Path, seeds: list[int]) -> None:
    for name in ("sweep.json", "sweep.md", "sweep.png"):
        assert (out / name).is_file(), name
    data = json.loads((out / "sweep.json").read_text())
    assert data["seeds"] == seeds and data["command"][:2] == ["python -m experiments", "sweep"]
    assert [(r["name"], r["seed"]) for r in data["runs"]] == [("sweep-b", s) for s in seeds]
    digests, aggregates = _serial_sweep_oracle(cfg_path, seeds)
    for run, d in zip(data["runs"], digests, strict=True):
        assert run["status"] == d.status == "completed" and run["legs_completed"] == 1
        assert run["max_drift"] == pytest.approx(d.max_drift, rel=1e-8)
        assert (run["inside"], run["with_set"]) == (d.inside, d.with_set)
    agg = data["aggregates"]["sweep-b"]
    want = aggregates["sweep-b"]
    assert agg["n_runs"] == 2 and agg["legs_completed"] == {"1": 2}
    assert agg["fraction_collided"] == 0.0 and agg["containment"] == 1.0
    for key in ("max_drift", "xy_ratio", "containment"):
        assert agg[key] == pytest.approx(want[key], rel=1e-8), key
    assert "| sweep-b | 2 |" in (out / "sweep.md").read_text()


def test_sweep_subprocess_two_seeds_on_a_local_cluster(tmp_path):
    cfg = _config(tmp_path, SWEEP_CONFIG)
    proc = _cli(["sweep", str(cfg), "--seeds", "2", "--workers", "1", "--out", "sw",
                 "--no-progress"], tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert "outputs in sw" in proc.stdout
    _check_sweep_outputs(tmp_path / "sw", cfg, [0, 1])


def test_sweep_subprocess_uses_a_given_scheduler(tmp_path):
    from distributed import Client, LocalCluster

    cfg = _config(tmp_path, SWEEP_CONFIG)
    # a threads-only cluster in this process, reachable over TCP by the CLI's subprocess
    with LocalCluster(n_workers=1, threads_per_worker=1, processes=False, protocol="tcp://",
                      dashboard_address=":0") as cluster, Client(cluster) as client:
        proc = _cli(["sweep", str(cfg), "--seeds", "2", "--first-seed", "3", "--scheduler",
                     cluster.scheduler_address, "--out", "sw", "--no-progress"], tmp_path)
        # the runs were executed by this cluster's worker (its task log names run_seed)
        ran = client.run_on_scheduler(
            lambda dask_scheduler: [str(t) for t in dask_scheduler.transition_log])
    assert proc.returncode == 0, proc.stderr
    assert any("run_seed" in r for r in ran)
    _check_sweep_outputs(tmp_path / "sw", cfg, [3, 4])


def test_compare_smallest_settings(tmp_path):
    proc = _cli(["compare", "--legs", "1", "--seeds", "1", "--out", "cmp", "--no-progress"],
                tmp_path)
    assert proc.returncode == 0, proc.stderr
    data = json.loads((tmp_path / "cmp" / "comparison.json").read_text())
    assert data["legs"] == 1 and data["seeds"] == [0]
    assert set(data["fusion"]) == {"closed_form", "sdp", "exact"}
    assert set(data["baselines"]) == {"uniform", "biased", "biased+sensor", "adversarial"}
    for method, rows in data["fusion"].items():
        row = rows["0"]
        assert row["status"] == "completed" and row["with_set"] > 0, method
        assert row["inside"] == row["with_set"] and row["containment"] == 1.0, method
    for noise, kinds in data["baselines"].items():
        assert set(kinds) == set(data["prior_knowledge"]) == {
            "c_estimator", "c_estimator/plain", "ekf/plain", "ekf/prior", "mcl", "dead_reckoning"}
        c = kinds["c_estimator"]["0"]
        # the set-membership guarantee: the true pose is in the set at every waypoint
        assert c["with_set"] > 0 and c["inside"] == c["with_set"] and c["containment"] == 1.0
        # the baselines' set containment is reported (a fraction, consistent with its counts)
        for kind in ("ekf/plain", "ekf/prior", "mcl"):
            e = kinds[kind]["0"]
            assert e["with_set"] > 0 and 0 <= e["inside"] <= e["with_set"], (noise, kind)
            assert e["containment"] == pytest.approx(e["inside"] / e["with_set"]), noise
    md = (tmp_path / "cmp" / "comparison.md").read_text()
    n_noise = len(data["baselines"])  # one row per noise scenario and localizer
    assert "3σ" in md and md.count("| ekf/prior |") == n_noise and md.count("| mcl |") == n_noise
    # dead reckoning's odometric set is in its own column, not the estimator's
    dead = [line for line in md.splitlines() if "| dead_reckoning |" in line]
    assert len(dead) == n_noise and all(line.split("|")[6].strip() == "–" for line in dead)
    assert "workspace prior" in md


def test_run_exit_status_says_collided_3_and_halted_safely_4(tmp_path):
    """``run`` exits 3 when the robot collides and 4 when the safety monitor halts it (README)."""
    collide = _config(tmp_path, """
        extends: test4
        name: cli-collides
        legs: 12
        output: {figures: false}
    """)
    proc = _cli(["run", str(collide), "--out", "c", "--no-progress"], tmp_path)
    run = json.loads((tmp_path / "c" / "run.json").read_text())
    assert run["status"] == "collided" and proc.returncode == 3, proc.stderr
    halt = tmp_path / "halt.yaml"
    halt.write_text(textwrap.dedent("""
        extends: test5
        name: cli-halts
        legs: 2
        path: {kind: waypoints, waypoints: [[25, 23], [155, 23]]}
        localization: {kind: dead_reckoning, initial: {position_radius: 5.0}}
        output: {figures: false}
    """), encoding="utf-8")
    proc = _cli(["run", str(halt), "--out", "h", "--no-progress"], tmp_path)
    run = json.loads((tmp_path / "h" / "run.json").read_text())
    assert run["status"] == "halted_safely" and proc.returncode == 4, proc.stderr
    assert "halted_safely" in proc.stdout


def test_a_closed_stdout_ends_quietly(tmp_path):
    # `schema | head`: the reader leaves before the output is written
    env = dict(os.environ, MPLBACKEND="Agg")
    env["PYTHONPATH"] = os.pathsep.join([str(ROOT), *filter(None, [env.get("PYTHONPATH")])])
    proc = subprocess.Popen([sys.executable, "-m", "experiments", "schema"], cwd=tmp_path,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, env=env)
    proc.stdout.close()
    _, err = proc.communicate(timeout=120)
    assert proc.returncode in (0, 141), err
    assert err.decode() == "", err


def test_plan_computes_the_field_tiles_on_a_dask_cluster(tmp_path):
    """``plan --scheduler local``: the field's tiles on a LocalCluster give the same plan."""
    body = """
        extends: test1
        name: dask-plan
        path:
          planner: {resolution_xy: 12.0, resolution_theta_deg: 90.0, refine: false, cache: false}
    """
    cfg = _config(tmp_path, body)
    here = _cli(["plan", str(cfg), "--out", "a", "--no-figures", "--no-progress"], tmp_path)
    assert here.returncode == 0, here.stderr
    dask = _cli(["plan", str(cfg), "--out", "b", "--no-figures", "--no-progress",
                 "--scheduler", "local"], tmp_path)
    assert dask.returncode == 0, dask.stderr
    a = json.loads((tmp_path / "a" / "plan.json").read_text())
    b = json.loads((tmp_path / "b" / "plan.json").read_text())
    assert a["waypoints"] == b["waypoints"] and a["path"] == b["path"]
