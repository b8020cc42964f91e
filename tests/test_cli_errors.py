"""User-caused CLI failures: one line on stderr naming the user's key or option, exit 2.

Run in-process through ``experiments.cli.main`` (the subprocess path is covered by
``tests/test_cli.py``); every case checks the status, that stderr is a single line, and its text.
"""

from __future__ import annotations

import json
import textwrap
from pathlib import Path

import pytest

from experiments.cli import EXIT_CONFIG, EXIT_FAILED, EXIT_OK, main

AREA_B = "[[30, 62], [60, 72], [92, 72], [124, 72], [150, 62]]"
PAPER_MAP = Path(__file__).resolve().parents[1] / "setfusion" / "world" / "maps" / "paper.yaml"
# a coarse grid keeps the planning cases fast (the field is computed once per session)
COARSE = "    resolution_xy: 12.0\n    resolution_theta_deg: 90.0\n    refine: false\n"


def _cfg(tmp_path: Path, body: str, name: str = "cfg.yaml") -> Path:
    p = tmp_path / name
    p.write_text(textwrap.dedent(body), encoding="utf-8")
    return p


def _one_line_error(capsys: pytest.CaptureFixture[str], argv: list[str], code: int) -> str:
    assert main(argv) == code
    err = capsys.readouterr().err
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert len(lines) == 1 and "Traceback" not in err, err
    return lines[0]


def test_out_naming_an_existing_file(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    f = tmp_path / "taken"
    f.write_text("x")
    for argv in (["run", "test1", "--out", str(f)], ["sweep", "test1", "--seeds", "1",
                                                       "--out", str(f)],
                 ["plan", "test1", "--out", str(f)], ["paper", "--out", str(f)]):
        line = _one_line_error(capsys, [*argv, "--no-progress"], EXIT_CONFIG)
        assert line == f"error: --out: expected a directory, found an existing file: {f}"
    assert f.read_text() == "x"


def test_out_in_an_unwritable_place(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    f = tmp_path / "file"
    f.write_text("x")
    line = _one_line_error(capsys, ["run", "test1", "--out", str(f / "sub"), "--no-progress"],
                           EXIT_CONFIG)
    assert line.startswith(f"error: --out: cannot create directory {f / 'sub'} (")


def test_theta_step_is_checked_at_config_time(tmp_path: Path,
                                              capsys: pytest.CaptureFixture[str]) -> None:
    cfg = _cfg(tmp_path, "extends: test1\npath:\n  planner:\n    resolution_theta_deg: 7\n")
    line = _one_line_error(capsys, ["run", str(cfg), "--out", str(tmp_path / "o"),
                                    "--no-progress"], EXIT_CONFIG)
    assert "path.planner.resolution_theta_deg: expected a step in degrees that divides 360, " \
           "found 7" in line
    assert not (tmp_path / "o").exists()  # refused before anything is written


def test_map_errors_name_the_file_once(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    bad = tmp_path / "lab.yaml"
    bad.write_text(PAPER_MAP.read_text(encoding="utf-8").replace("obstacles:", "obstacle:"))
    cfg = _cfg(tmp_path, "extends: test1\nmap: lab.yaml\n")
    line = _one_line_error(capsys, ["run", str(cfg), "--out", str(tmp_path / "o"),
                                    "--no-progress"], EXIT_CONFIG)
    assert line.count(str(bad)) == 1 and "obstacle: unknown key" in line, line


def test_unreachable_start_names_radius_and_margin_separately(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    cfg = _cfg(tmp_path, "extends: test3\npath:\n  planner:\n" + COARSE
               + "    path_margin: 40.0\n")
    line = _one_line_error(capsys, ["plan", str(cfg), "--out", str(tmp_path / "o"),
                                    "--no-progress"], EXIT_CONFIG)
    assert "path.start: expected a free configuration for a robot of radius 9 in " \
           "(robot.radius) keeping a margin of 40 in (path.planner.path_margin)" in line, line
    assert "49" not in line  # never the sum radius + margin


def test_radius_disagreeing_with_the_map(tmp_path: Path,
                                         capsys: pytest.CaptureFixture[str]) -> None:
    cfg = _cfg(tmp_path, "extends: test1\nrobot: {radius: 12.0}\n")
    line = _one_line_error(capsys, ["run", str(cfg), "--out", str(tmp_path / "o"),
                                    "--no-progress"], EXIT_CONFIG)
    assert "robot.radius: expected the radius of map 'paper' (robot_radius: 9" in line
    assert "found 12" in line


def test_failed_run_prints_its_reason(tmp_path: Path, capsys: pytest.CaptureFixture[str],
                                      monkeypatch: pytest.MonkeyPatch) -> None:
    from experiments import localizers
    from setfusion.errors import InfeasibleError

    def broken(self, belief, scan):  # noqa: ANN001, ANN202 - a fault injected for the test
        raise InfeasibleError("the consensus became empty")

    monkeypatch.setattr(localizers.SetMembershipLocalizer, "correct", broken)
    cfg = _cfg(tmp_path, f"extends: test1\nlegs: 1\npath:\n  kind: waypoints\n"
                         f"  waypoints: {AREA_B}\n")
    assert main(["run", str(cfg), "--out", str(tmp_path / "o"), "--no-figures",
                 "--no-progress"]) == EXIT_FAILED
    out = capsys.readouterr().out
    assert out.startswith("test1: failed; legs completed 0/1")
    assert "InfeasibleError: the consensus became empty (at leg 1, waypoint 1)" in out


def test_schema_command_prints_the_schema(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["schema"]) == EXIT_OK
    schema = json.loads(capsys.readouterr().out)
    assert schema["additionalProperties"] is False
    planner = schema["$defs"]["PlannerSettings"]["properties"]
    assert "divides 360" in planner["resolution_theta_deg"]["description"] or \
        "θ" in planner["resolution_theta_deg"]["description"]


def test_plan_command_writes_path_waypoints_refinement_and_figure(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    cfg = _cfg(tmp_path, "extends: test3\npath:\n  start: [20.0, 23.0, 0.0]\n  planner:\n"
               + COARSE.replace("refine: false", "refine: true"))
    out = tmp_path / "plan"
    assert main(["plan", str(cfg), "--out", str(out), "--no-progress"]) == EXIT_OK
    assert "shortest path of" in capsys.readouterr().out
    plan = json.loads((out / "plan.json").read_text())
    assert plan["kind"] == "shortest" and plan["lambda"] == 0.0
    wps = plan["waypoints"]
    assert len(wps) == plan["n_waypoints"] >= 2 and all(w["reason"] for w in wps)
    assert wps[0]["x"] == pytest.approx(20.0) and wps[0]["y"] == pytest.approx(23.0)
    assert plan["path"][0] == pytest.approx([20.0, 23.0])
    assert plan["refinement"]["solver_status"] and "accepted" in plan["refinement"]
    png = (out / "plan.png").read_bytes()
    assert png[:8] == b"\x89PNG\r\n\x1a\n" and len(png) > 10_000


def test_plan_certifies_each_user_leg_and_names_the_one_that_clips_an_obstacle(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """``plan`` with ``path.kind: waypoints`` certifies each leg as given (no repair).

    Oracle: shapely's distance from each straight leg to the obstacles, the robot's radius
    subtracted: a leg whose disk sweeps into an obstacle can never certify, and a certified
    leg's guaranteed clearance is no more than the nominal leg's.
    """
    import shapely

    from experiments.config import load_config
    from experiments.runner import load_world

    # area B's waypoints, then a straight leg past the middle obstacle's corner (140, 46)
    wps = [[30, 62], [60, 72], [92, 72], [124, 72], [150, 62], [130, 23], [90, 23]]
    body = f"extends: default\npath: {{kind: waypoints, waypoints: {wps}}}\n"
    cfg = _cfg(tmp_path, body)
    out = tmp_path / "plan"
    assert main(["plan", str(cfg), "--out", str(out), "--no-progress"]) == EXIT_OK
    text = capsys.readouterr().out
    plan = json.loads((out / "plan.json").read_text())
    cert = plan["certification"]
    assert plan["kind"] == "waypoints" and plan["n_waypoints"] == len(wps)
    assert cert["repairs"] == 0 and len(cert["certificates"]) == len(wps) - 1
    world = load_world(load_config(str(cfg)))
    radius = load_config(str(cfg)).robot.radius
    obstacles = shapely.union_all([*world.obstacles, world.boundary.exterior])
    nominal = [shapely.LineString([a, b]).distance(obstacles) - radius
               for a, b in zip(wps[:-1], wps[1:], strict=True)]
    assert min(nominal) < 0.0  # the test's premise: one leg sweeps the disk into an obstacle
    assert any(c["certified"] for c in cert["certificates"])  # and the others can certify
    for leg, (c, d) in enumerate(zip(cert["certificates"], nominal, strict=True)):
        if d < 0.0:
            assert not c["certified"], leg
        if c["certified"]:
            assert c["min_clearance"] <= d + 1e-9, leg
    bad = next(k for k, c in enumerate(cert["certificates"]) if not c["certified"])
    assert not cert["certified"] and f"leg {bad + 1} (" in cert["reason"] and cert["reason"] in text


def test_an_empty_config_file_is_one_line_and_exit_2(tmp_path: Path,
                                                    capsys: pytest.CaptureFixture[str]) -> None:
    cfg = _cfg(tmp_path, "# nothing yet\n")
    line = _one_line_error(capsys, ["run", str(cfg), "--out", str(tmp_path / "o")], EXIT_CONFIG)
    assert line == (f"error: {cfg.resolve()}: expected a mapping of config keys, found an "
                    "empty file (only comments or null)")
    assert not (tmp_path / "o").exists()  # refused before anything runs


def test_an_unknown_config_name_lists_the_shipped_ones(tmp_path: Path,
                                                       capsys: pytest.CaptureFixture[str],
                                                       monkeypatch: pytest.MonkeyPatch) -> None:
    from experiments.config import SHIPPED_CONFIGS

    monkeypatch.chdir(tmp_path)
    line = _one_line_error(capsys, ["run", "test9", "--out", str(tmp_path / "o")], EXIT_CONFIG)
    assert line.startswith("error: test9: config file not found: ")
    assert all(name in line for name in SHIPPED_CONFIGS)
    assert "did you mean 'test1', 'test2', 'test3', 'test4' or 'test5'?" in line


def test_run_help_lists_every_shipped_config(capsys: pytest.CaptureFixture[str]) -> None:
    from experiments.config import SHIPPED_CONFIGS

    with pytest.raises(SystemExit) as exc:
        main(["run", "--help"])
    assert exc.value.code == 0
    text = " ".join(capsys.readouterr().out.split())  # argparse wraps the help
    assert all(name in text for name in SHIPPED_CONFIGS)
