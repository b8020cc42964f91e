"""``--resume`` restores a killed run from its per-leg checkpoints, exactly.

Oracle: the uninterrupted run of the same config and seed. A killed run is simulated by
cutting its journal (``legs.jsonl``) after leg k, or after leg k plus a torn part of the next
line, and removing what only a finished run writes; the resumed run must then give the
uninterrupted run's journal lines (records and state, not the wall times) and a byte-identical
``summary.json``, without running legs 1..k again.
"""

from __future__ import annotations

import contextlib
import json
import math
import shutil
import textwrap
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from experiments.cli import EXIT_CONFIG, main
from experiments.config import load_config
from experiments.persist import TornLineWarning, read_jsonl
from experiments.runner import LEGS_FILE, run_experiment
from experiments.tracker import PathTracker
from setfusion.errors import ValidationError
from setfusion.sets import AngleInterval, Ellipsoid, wrap_angle

AREA_B = "[[30, 62], [60, 72], [92, 72], [124, 72], [150, 62]]"
LEGS = 3
FINAL = ("summary.json", "timings.json", "table.md", "table.csv")


def _config(folder: Path, extra: str = "", legs: int = LEGS,
            waypoints: str = AREA_B) -> Path:
    p = folder / "cfg.yaml"
    p.write_text(textwrap.dedent(f"""
        extends: test1
        name: resumed
        legs: {legs}
        path:
          kind: waypoints
          waypoints: {waypoints}
        output: {{figures: false}}
    """) + textwrap.dedent(extra), encoding="utf-8")
    return p


def _kill(full: Path, dest: Path, k: int, *, torn: bool = False) -> Path:
    """A copy of the finished run ``full`` as a run killed after leg ``k`` (torn: mid-line)."""
    shutil.copytree(full, dest)
    lines = (full / LEGS_FILE).read_text(encoding="utf-8").splitlines(keepends=True)
    kept = "".join(lines[:k]) + (lines[k][: len(lines[k]) // 2] if torn else "")
    (dest / LEGS_FILE).write_text(kept, encoding="utf-8")
    for name in FINAL:
        (dest / name).unlink()
    run = json.loads((dest / "run.json").read_text())
    run.update(status="running", legs_done=k)
    (dest / "run.json").write_text(json.dumps(run))
    return dest


def _without_timings(lines: list[dict]) -> list[dict]:
    return [{k: v for k, v in ln.items() if k not in ("timings", "sha256")} for ln in lines]


@pytest.fixture
def legs_run(monkeypatch: pytest.MonkeyPatch) -> list[int]:
    """The leg of every localization the tracker performs (to see which legs were run)."""
    seen: list[int] = []
    original = PathTracker._localize

    def spy(self, leg, index, predicted):  # noqa: ANN001, ANN202
        seen.append(leg)
        return original(self, leg, index, predicted)

    monkeypatch.setattr(PathTracker, "_localize", spy)
    return seen


@pytest.fixture(scope="module")
def finished(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path, Any]:
    """An uninterrupted run of LEGS legs (C-estimator, safety monitor on, estimation delay)."""
    folder = tmp_path_factory.mktemp("resume")
    cfg = _config(folder, """
        monitor: {enabled: true}
        delay: {distance: 4.0}
    """)
    out = folder / "full"
    outcome = run_experiment(load_config(cfg), out)
    assert outcome.status == "completed" and outcome.result.legs_completed == LEGS
    return cfg, out, outcome.result


@pytest.mark.parametrize(("k", "torn"), [(1, False), (2, True)])
def test_a_resumed_run_continues_exactly_and_does_not_rerun_the_journalled_legs(
        finished, tmp_path, legs_run, k, torn) -> None:
    cfg, full, uninterrupted = finished
    killed = _kill(full, tmp_path / "killed", k, torn=torn)
    with pytest.warns(TornLineWarning) if torn else contextlib.nullcontext():
        outcome = run_experiment(load_config(cfg), killed, resume=True)
    assert outcome.status == "completed"
    assert sorted(set(legs_run)) == list(range(k + 1, LEGS + 1))  # legs 1..k not run again
    full_lines, resumed = read_jsonl(full / LEGS_FILE), read_jsonl(killed / LEGS_FILE)
    assert [ln["leg"] for ln in resumed] == list(range(1, LEGS + 1))
    assert _without_timings(resumed) == _without_timings(full_lines)
    assert (killed / "summary.json").read_bytes() == (full / "summary.json").read_bytes()
    assert (killed / "table.csv").read_bytes() == (full / "table.csv").read_bytes()
    run = json.loads((killed / "run.json").read_text())
    assert run["resumed_from_leg"] == k and run["legs_done"] == LEGS
    # the trajectory (figures) and the certificates are the uninterrupted run's
    np.testing.assert_array_equal(outcome.result.trajectory, uninterrupted.trajectory)
    assert outcome.result.certificates == uninterrupted.certificates


def test_the_ekf_baseline_resumes_exactly(tmp_path, legs_run) -> None:
    cfg = _config(tmp_path, "localization: {kind: ekf}\n", legs=2)
    full = tmp_path / "full"
    run_experiment(load_config(cfg), full)
    killed = _kill(full, tmp_path / "killed", 1)
    legs_run.clear()
    run_experiment(load_config(cfg), killed, resume=True)
    assert set(legs_run) == {2}
    assert (_without_timings(read_jsonl(killed / LEGS_FILE))
            == _without_timings(read_jsonl(full / LEGS_FILE)))
    assert (killed / "summary.json").read_bytes() == (full / "summary.json").read_bytes()


def test_a_run_that_stopped_on_its_last_journalled_leg_resumes_as_it_stopped(
        tmp_path, legs_run) -> None:
    # the straight line between the two waypoints crosses the obstacle (40..140, 36..46)
    cfg = _config(tmp_path, waypoints="[[90, 25], [90, 62]]", legs=2)
    full = tmp_path / "full"
    assert run_experiment(load_config(cfg), full).status == "collided"
    assert len(read_jsonl(full / LEGS_FILE)) == 1
    killed = _kill(full, tmp_path / "killed", 1)
    legs_run.clear()
    outcome = run_experiment(load_config(cfg), killed, resume=True)
    assert outcome.status == "collided" and legs_run == []  # nothing moved, nothing sensed
    assert (killed / "summary.json").read_bytes() == (full / "summary.json").read_bytes()


# ----------------------------------------------------------------------------- refusals
@pytest.fixture
def one_leg(finished, tmp_path: Path) -> tuple[Path, Path]:
    """The finished run killed after its first leg (its config copied, to be edited)."""
    cfg, full, _ = finished
    shutil.copy(cfg, tmp_path / "cfg.yaml")
    return tmp_path / "cfg.yaml", _kill(full, tmp_path / "killed", 1)


def _refused(args: list[str], out: Path, capsys: pytest.CaptureFixture[str]) -> str:
    """Run ``args``; check exit 2, one line on stderr, and nothing in ``out`` changed."""
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    capsys.readouterr()
    assert main(args) == EXIT_CONFIG
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--resume" in err and "Traceback" not in err
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before
    return err


def test_resume_refuses_another_seed(one_leg, capsys) -> None:
    cfg, out = one_leg
    err = _refused(["run", str(cfg), "--out", str(out), "--seed", "7", "--resume",
                    "--no-progress"], out, capsys)
    assert "leg 1: written for seed 0, this run has seed 7" in err


def test_resume_refuses_another_config_and_names_its_sections(one_leg, capsys) -> None:
    cfg, out = one_leg
    cfg.write_text(cfg.read_text() + "odometry: {true: {mode: adversarial}}\n")
    err = _refused(["run", str(cfg), "--out", str(out), "--resume", "--no-progress"], out,
                   capsys)
    assert "different config (sections that differ: odometry)" in err


def test_resume_refuses_other_package_versions(one_leg, capsys, monkeypatch) -> None:
    import experiments.runner as runner

    real = runner.package_versions

    def newer() -> dict[str, str | None]:
        return {**real(), "numpy": "99.0"}

    monkeypatch.setattr(runner, "package_versions", newer)
    cfg, out = one_leg
    err = _refused(["run", str(cfg), "--out", str(out), "--resume", "--no-progress"], out,
                   capsys)
    assert "other package versions (numpy" in err and "99.0 now" in err


def test_run_and_journal_record_the_code(finished) -> None:
    from experiments.provenance import code_digest, git_commit

    _, full, _ = finished
    prov = json.loads((full / "run.json").read_text())["provenance"]
    assert prov == {"commit": git_commit(), "code_digest": code_digest()}
    assert len(prov["code_digest"]) == 64
    for line in read_jsonl(full / LEGS_FILE):
        assert line["provenance"]["code_digest"] == code_digest()
        assert line["provenance"]["commit"] == git_commit()


def test_resume_refuses_a_journal_written_by_other_code(one_leg, capsys, monkeypatch) -> None:
    import experiments.provenance as provenance

    written = provenance.code_digest()
    monkeypatch.setattr(provenance, "code_digest", lambda: "f" * 64)
    cfg, out = one_leg
    err = _refused(["run", str(cfg), "--out", str(out), "--resume", "--no-progress"], out,
                   capsys)
    assert f"leg 1: written by other code (code digest {written}, this code is {'f' * 64})" in err


@pytest.mark.parametrize("change", ["record", "state", "old_format"])
def test_resume_refuses_an_altered_or_old_journal(one_leg, capsys, change) -> None:
    cfg, out = one_leg
    line = read_jsonl(out / LEGS_FILE)[0]
    if change == "record":
        line["records"][0]["drift"] += 1.0
    elif change == "state":
        line["state"]["robot"]["pose"][0] += 1e-9
    else:
        line = {"leg": 1, "records": line["records"]}  # a journal without checkpoints
    (out / LEGS_FILE).write_text(json.dumps(line) + "\n")
    err = _refused(["run", str(cfg), "--out", str(out), "--resume", "--no-progress"], out,
                   capsys)
    assert ("older toolkit" if change == "old_format" else "the line was altered") in err


# ----------------------------------------------------------------------------- exact state
def test_exact_rebuilds_of_the_sets_keep_every_bit() -> None:
    # an arc is rebuilt by its constructor, which wraps the stored (wrapped) centre again:
    # wrapping must be idempotent to the bit, near ±π and 0 too
    rng = np.random.default_rng(3)
    raw = np.concatenate([rng.uniform(-40.0, 40.0, 200000), rng.uniform(-1e-12, 1e-12, 1000),
                          np.nextafter(-math.pi, 0.0) + rng.uniform(0.0, 1e-9, 1000),
                          [math.pi, -math.pi, np.nextafter(math.pi, 0.0), 5e-324, -5e-324,
                           3 * math.pi, 1e-17, -1e-17]])
    once = wrap_angle(raw)
    assert wrap_angle(once).tobytes() == once.tobytes()
    for t in raw[::1000]:
        a = AngleInterval(float(t), 0.1)
        assert AngleInterval(a.center, a.halfwidth).center == a.center
    P = np.array([[4.0, 1.0], [1.0, 3.0]])
    L = np.linalg.cholesky(P)
    L2 = L.copy()
    L2[1, 1] = np.nextafter(L2[1, 1], 2.0)  # another factor, equally valid to the last bit
    E = Ellipsoid.from_factor([1.0, 2.0], P, L2)
    assert np.array_equal(E.cholesky(), L2) and np.array_equal(E.shape, P)
    with pytest.raises(ValidationError, match="chol: expected the Cholesky factor"):
        Ellipsoid.from_factor([1.0, 2.0], P, 1.01 * L)
    with pytest.raises(ValidationError, match="chol: expected a lower-triangular"):
        Ellipsoid.from_factor([1.0, 2.0], P, L.T)


def test_a_restored_robot_moves_and_senses_as_the_original() -> None:
    from experiments.robot import OdometryErrorModel, SimulatedRobot
    from setfusion.world.laser import paper_sensor
    from setfusion.world.maps import load_paper_map
    from setfusion.world.odometry import MotionCommand

    errors = OdometryErrorModel(np.full(6, 1e-3), np.full(6, 2e-3))
    world, sensor = load_paper_map(), paper_sensor()

    def robot() -> SimulatedRobot:
        return SimulatedRobot(world, sensor, np.array([30.0, 62.0, 0.0]), errors, seed=11)

    a = robot()
    a.move(MotionCommand(turn=0.3, distance=12.0))
    a.scan()
    b = robot()
    b.restore(json.loads(json.dumps(a.state())))  # through JSON, as in the journal
    for _ in range(2):
        cmd = MotionCommand(turn=-0.2, distance=8.0)
        assert np.array_equal(a.move(cmd).end, b.move(cmd).end)
        assert np.array_equal(a.scan().ranges, b.scan().ranges)
    assert np.array_equal(a.odometer, b.odometer)
    with pytest.raises(ValidationError, match="robot state: motion_rng: expected a PCG64"):
        b.restore({**a.state(), "motion_rng": {"bit_generator": "MT19937"}})
