"""``python -m experiments replay``: a log's scans through the estimators, against its references.

End to end on a simulated room (``tests/replay_logs.py``), as a CARMEN log and as the ROS 2 bag
converted from it: ``map-from-log --split even`` then ``replay --split odd`` in each mode writes
one record per scan of the split and every named field. The replay's own bookkeeping (the
increments it feeds, the synthetic odometry's bounds, containment, informativeness, runs, the
global starts, refusals) is checked with test localizers whose sets are known, against values
computed here from the poses written into the log.
"""

from __future__ import annotations

import json
import math
from collections import Counter
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from replay_logs import write_room_log

from experiments.cli import main
from experiments.config import ReplayOdometryBounds, load_config
from experiments.localizers import Belief, Correction, GlobalPrior
from experiments.replay import ReplayOptions, replay_log
from setfusion.errors import ValidationError
from setfusion.io import carmen_to_rosbag2, read_log
from setfusion.sets import AngleInterval, Ellipsoid
from setfusion.world import OdometryIncrement, compose_pose, relative_pose
from setfusion.world.rosmap import INCHES_PER_METRE

N = 24
ODD = list(range(1, N, 2))
SUMMARY_KEYS = {"containment", "informative", "median_max_semi_axis_in",
                "p95_max_semi_axis_in", "median_heading_halfwidth_deg", "median_error_in",
                "cycle_ms_median", "longest_uninformative_run", "statuses"}
GLOBAL_KEYS = {"starts", "converged", "converged_without_reference",
               "informative_without_reference", "median_scans_to_converge"}
TOP_KEYS = {"log", "map", "mode", "split", "scans", "odometry", "declared_bounds", "estimators",
            "provenance"}
ESTIMATOR_KEYS = {"status", "centre", "shape", "heading", "cycle_ms"}


@pytest.fixture(scope="module")
def room(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Any]:
    d = tmp_path_factory.mktemp("room")
    poses = write_room_log(d / "room.log", N)
    drift = write_room_log(d / "drift.log", N, odometry="drift")
    elsewhere = write_room_log(d / "elsewhere.log", N, offset=(3000.0, 0.0))
    bag = carmen_to_rosbag2(d / "room.log", d / "room_bag")
    assert main(["map-from-log", str(d / "room.log"), "--out", str(d / "map"),
                 "--split", "even"]) == 0
    return {"dir": d, "carmen": d / "room.log", "bag": bag, "drift": d / "drift.log",
            "elsewhere": d / "elsewhere.log", "map": d / "map" / "map.yaml", "poses": poses,
            "drift_poses": drift, "elsewhere_poses": elsewhere}


def _records(out: Path) -> list[dict[str, Any]]:
    return [json.loads(line) for line in (out / "scans.jsonl").read_text().splitlines()]


def _one_error_line(capsys: pytest.CaptureFixture[str]) -> str:
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1, err
    assert err[0].startswith("error: ")
    return err[0]


# ----------------------------------------------------------------------------- end to end
@pytest.mark.parametrize("source", ["carmen", "bag"])
@pytest.mark.parametrize("mode", ["track", "single", "global"])
def test_replay_writes_a_record_per_scan_and_every_field(
        room: dict[str, Any], tmp_path: Path, mode: str, source: str,
        capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "out"
    topics = ["--reference-topic", "/reference"] if source == "bag" else []
    assert main(["replay", str(room[source]), "--map", str(room["map"]), "--out", str(out),
                 "--mode", mode, "--split", "odd", "--baselines", "ekf,mcl", *topics]) == 0
    io = capsys.readouterr()
    assert "c_estimator: containment" in io.out
    assert "using synthetic odometry" in io.err
    assert f"[replay] {len(ODD)}/{len(ODD)} scans" in io.err  # line progress off a terminal
    for name in ("scans.jsonl", "replay.json", "replay.md", "replay.png"):
        assert (out / name).is_file(), name
    data = json.loads((out / "replay.json").read_text())
    assert TOP_KEYS <= set(data)
    assert (data["mode"], data["split"]) == (mode, "odd")
    assert data["log_format"] == ("carmen" if source == "carmen" else "ros2")
    assert data["odometry"]["source"] == "synthetic"
    assert set(data["odometry"]["bounds"]) == set(ReplayOdometryBounds().to_bounds()
                                                  .__dataclass_fields__)
    sc = data["scans"]
    assert (sc["read"], sc["in_split"], sc["used"], sc["records"]) == (N, len(ODD), len(ODD),
                                                                        len(ODD))
    assert sc["with_reference"] == len(ODD) and sc["not_used_every"] == 0
    assert data["poses"]["reference_records"] == N
    # the declared range bound: the laser's 0.06 m plus the line map's computed error ε,
    # at most tolerance (1 + 0.06 / 0.05 cells, derived) + 1 + 1/32 cells of 0.05 m (inches)
    k = INCHES_PER_METRE
    db = data["declared_bounds"]
    assert db["range_in"] == pytest.approx(0.06 * k + db["range_map_in"])
    lm = db["line_map"]
    assert lm["tolerance_cells"] == pytest.approx(2.2)
    assert db["range_map_in"] == pytest.approx(lm["error_in"])
    assert 1.0 * 0.05 * k <= lm["error_in"] <= (2.2 + 1 + 1 / 32) * 0.05 * k + 1e-9
    assert lm["error_in"] == pytest.approx(lm["raster_error_in"] + 0.05 * k)
    assert set(data["estimators"]) == {"c_estimator", "beam_set", "ekf", "mcl"}
    records = _records(out)
    assert [r["index"] for r in records] == ODD
    for r in records:  # every estimator on every scan: the baselines run on the same scans
        assert set(r["estimators"]) == {"c_estimator", "beam_set", "ekf", "mcl"}
    for name, s in data["estimators"].items():
        assert SUMMARY_KEYS <= set(s), name
        assert sum(s["statuses"].values()) == len(ODD)
        assert Counter(r["estimators"][name]["status"] for r in records) == s["statuses"]
        for r in records:
            e = r["estimators"][name]
            assert set(e) == {"status"} or ESTIMATOR_KEYS <= set(e)
        if mode == "global":
            assert GLOBAL_KEYS <= set(s["global"])
            assert s["global"]["starts"] == min(10, len(ODD))
            # MCL starts from particles over the whole free space; the EKF reports the prior
            assert s["global"]["initialization"] == ("initial_global" if name != "ekf" else
                                                     "none: the free-space prior is reported")
        else:
            assert "global" not in s
    # the set-membership guarantee on a log inside its declared bounds: the C-estimator takes
    # every scan of the log and holds every reference pose
    c = data["estimators"]["c_estimator"]
    assert c["refused"] is None and "refused" not in c["statuses"]
    assert c["containment"] == 1.0
    # so does the beam set, whose ε_map is the field's seed gap + replay.beams.map_error_m
    b = data["estimators"]["beam_set"]
    assert b["refused"] is None and b["containment"] == 1.0
    bs = db["beam_set"]
    assert bs["map_error_in"] == pytest.approx(bs["seed_gap_in"] + 0.05 * k)
    if mode != "global":  # from the prior, the scans narrow the set
        assert b["median_max_semi_axis_in"] < db["prior"]["radius_in"], b
    md = (out / "replay.md").read_text()
    assert all(name in md for name in data["estimators"])


def test_every_kth_scan_is_used_and_the_rest_counted(room: dict[str, Any],
                                                     tmp_path: Path) -> None:
    cfg = load_config("replay_default")
    data = replay_log(room["carmen"], room["map"], tmp_path, config=cfg, figure=False,
                      options=ReplayOptions(mode="single", split="odd", every=3, baselines=()))
    used = ODD[::3]
    assert [r["index"] for r in _records(tmp_path)] == used
    assert data["scans"]["used"] == data["scans"]["records"] == len(used)
    assert data["scans"]["not_used_every"] == len(ODD) - len(used)
    # the map is a grid: the beam set runs too
    assert set(data["estimators"]) == {"c_estimator", "beam_set"}


def test_synthetic_odometry_stays_inside_the_declared_bounds(room: dict[str, Any],
                                                             tmp_path: Path) -> None:
    cfg = load_config("replay_default")
    replay_log(room["carmen"], room["map"], tmp_path, config=cfg, figure=False,
               options=ReplayOptions(mode="track", split="all", baselines=(), seed=7))
    odo = np.array([r["odometry"] for r in _records(tmp_path)])
    ref = room["poses"]["reference"]
    bounds = cfg.replay.odometry.to_bounds()
    assert np.allclose(odo[0], ref[0], atol=1e-6)  # it starts at the first reference pose
    errors = []
    for k in range(1, N):
        reported = OdometryIncrement.between(odo[k - 1], odo[k])
        true = OdometryIncrement.between(ref[k - 1], ref[k])
        # the JSON keeps 10 significant digits: the bounds hold with that much slack
        slack = OdometryIncrement(reported.dx, reported.dy, reported.dtheta)
        b = bounds.limits(slack)
        e = np.abs(true.as_array() - reported.as_array())
        e[2] = abs(math.remainder(true.dtheta - reported.dtheta, 2 * math.pi))
        assert np.all(e <= np.array(b) + 1e-6), (k, e, b)
        errors.append(e)
    assert np.max(errors) > 0.1  # errors were drawn, not zero


def test_a_log_with_its_own_odometry_is_replayed_with_it(room: dict[str, Any],
                                                         tmp_path: Path) -> None:
    cfg = load_config("replay_default")
    notes: list[str] = []
    data = replay_log(room["drift"], room["map"], tmp_path, config=cfg, figure=False,
                      notify=notes.append,
                      options=ReplayOptions(mode="single", split="odd", baselines=()))
    assert data["odometry"]["source"] == "log"
    assert not any("synthetic" in n for n in notes)
    odo = np.array([r["odometry"] for r in _records(tmp_path)])
    assert np.allclose(odo, room["drift_poses"]["odometry"][ODD], atol=1e-6)


# ----------------------------------------------------------------------------- the bookkeeping
class _Fake:
    """A test localizer: its sets are disks of scheduled radii, its calls are recorded.

    ``initial`` gives a disk of 20 in about the pose; ``predict`` moves the set by the
    increment (its centre to ``pose ⊕ u``); ``correct`` gives the disk of the next scheduled
    radius about the belief's centre (or, with ``truth``, about the reference pose of the
    scan); every heading interval is the whole circle.
    """

    def __init__(self, name: str, radii: list[float], *, truth: dict[bytes, np.ndarray] | None
                 = None, refuse_predict: bool = False, wrong_start: int | None = None) -> None:
        self.name = name
        self.radii = radii
        self.truth = truth
        self.refuse_predict = refuse_predict
        self.wrong_start = wrong_start
        self.increments: list[OdometryIncrement] = []
        self.calls = 0
        self.starts = -1
        self.since = 0

    @staticmethod
    def _disk(pose: np.ndarray, r: float) -> Belief:
        return Belief(np.asarray(pose, dtype=float), Ellipsoid.ball(pose[:2], r),
                      AngleInterval(float(pose[2]), math.pi))

    def initial(self, pose: np.ndarray) -> Belief:
        return self._disk(pose, 20.0)

    def predict(self, belief: Belief, command: OdometryIncrement) -> Belief:
        if self.refuse_predict:
            raise ValidationError("command: expected no motion, found one")
        self.increments.append(command)
        pose = command.apply(belief.pose)  # the set moved along, its shape kept
        return Belief(pose, Ellipsoid(pose[:2], belief.location.shape), belief.orientation)

    def correct(self, belief: Belief, scan: Any) -> Correction:
        r = self.radii[self.calls % len(self.radii)]
        self.calls += 1
        self.since += 1
        centre = belief.pose
        if self.truth is not None:
            centre = self.truth[scan.ranges.tobytes()]
            if self.since < 3:
                return Correction(belief, "prior kept")
            if self.starts == self.wrong_start:
                centre = centre + np.array([200.0, 0.0, 0.0])
        return Correction(self._disk(centre, r), "fake")


class _GlobalFake(_Fake):
    def initial_global(self, prior: GlobalPrior) -> Belief:
        self.starts += 1
        self.since = 0
        c = prior.location.center
        return Belief(np.array([c[0], c[1], 0.0]), prior.location, prior.orientation)


def _install(monkeypatch: pytest.MonkeyPatch, fakes: dict[str, _Fake]) -> None:
    monkeypatch.setattr("experiments.replay.make_localizer",
                        lambda setup, name=None, seed=0: fakes[name or "c_estimator"])


def test_track_feeds_the_log_increments_and_judges_each_set(
        room: dict[str, Any], tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    radii = [30.0, 10.0, 30.0, 30.0, 30.0, 10.0]
    fake = _Fake("c_estimator", radii)
    _install(monkeypatch, {"c_estimator": fake})
    data = replay_log(room["drift"], room["map"], tmp_path, config=load_config("replay_default"),
                      figure=False, options=ReplayOptions(mode="track", split="odd",
                                                          baselines=()))
    ref = room["drift_poses"]["reference"][ODD]
    odo = room["drift_poses"]["odometry"][ODD]
    # the increments are those of the log's odometry between consecutive used scans
    assert len(fake.increments) == len(ODD) - 1
    for k, u in enumerate(fake.increments, start=1):
        assert np.allclose(u.as_array(), relative_pose(odo[k - 1], odo[k]), atol=1e-7)
    # the fake's centre is the first reference carried by the odometry: ref₀ ⊕ (o₀⁻¹ ⊕ o_k)
    centres = np.array([compose_pose(ref[0], relative_pose(odo[0], o)) for o in odo])
    r = np.array([radii[k % len(radii)] for k in range(len(ODD))])
    d = np.hypot(*(centres[:, :2] - ref[:, :2]).T)
    s = data["estimators"]["c_estimator"]
    assert s["containment"] == pytest.approx(np.mean(d <= r))
    assert 0.0 < s["containment"] < 1.0  # the drift takes the reference out of some sets
    assert s["informative"] == pytest.approx(np.mean(r <= 24.0))
    assert s["longest_uninformative_run"] == 3  # 30, 30, 30 of the schedule
    assert s["median_max_semi_axis_in"] == pytest.approx(np.median(r))
    assert s["median_error_in"] == pytest.approx(np.median(d))
    assert s["median_heading_halfwidth_deg"] == pytest.approx(180.0)
    assert s["statuses"] == {"fake": len(ODD)}


def test_single_judges_informative_by_the_prior_area(
        room: dict[str, Any], tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    radii = [5.0, 7.0, 30.0, 6.0]  # informative iff πr² ≤ 0.1·π·20², r ≤ √40 ≈ 6.32
    _install(monkeypatch, {"c_estimator": _Fake("c_estimator", radii)})
    data = replay_log(room["carmen"], room["map"], tmp_path, config=load_config("replay_default"),
                      figure=False, options=ReplayOptions(mode="single", split="odd",
                                                          baselines=()))
    r = np.array([radii[k % len(radii)] for k in range(len(ODD))])
    s = data["estimators"]["c_estimator"]
    assert s["informative"] == pytest.approx(np.mean(r <= math.sqrt(40.0)))
    assert s["containment"] == 1.0  # each disk is about its own reference pose
    assert s["longest_uninformative_run"] == 2  # 7 and 30 of the schedule


def _truth(path: Path) -> dict[bytes, np.ndarray]:
    return {s.scan.ranges.tobytes(): s.reference for s in read_log(path).scans}


def test_global_counts_the_starts_that_converge(
        room: dict[str, Any], tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    cfg = load_config("replay_default", {"replay": {"global_mode": {"starts": 4,
                                                                    "window": 5}}})
    hook = _GlobalFake("c_estimator", [8.0], truth=_truth(room["carmen"]), wrong_start=2)
    plain = _Fake("ekf", [8.0])
    _install(monkeypatch, {"c_estimator": hook, "ekf": plain})
    data = replay_log(room["carmen"], room["map"], tmp_path, config=cfg, figure=False,
                      options=ReplayOptions(mode="global", split="all", baselines=("ekf",)))
    g = data["estimators"]["c_estimator"]["global"]
    # 4 starts over 24 scans, 6 each: informative from each start's 3rd scan, start 2 elsewhere
    assert g == {"initialization": "initial_global", "starts": 4, "window": 5, "converged": 3,
                 "converged_without_reference": 1, "informative_without_reference": 1,
                 "median_scans_to_converge": 3.0}
    records = _records(tmp_path)
    assert [r["start"] for r in records] == [k // 6 for k in range(N)]
    assert [r["since_start"] for r in records] == [k % 6 + 1 for k in range(N)]
    # the EKF fake has no initial_global: it reports the free-space prior, which holds every pose
    e = data["estimators"]["ekf"]
    assert e["statuses"] == {"prior": N} and plain.calls == 0
    assert e["containment"] == 1.0 and e["informative"] == 0.0
    assert e["global"]["initialization"].startswith("none")
    assert e["global"]["converged"] == 0 and e["global"]["converged_without_reference"] == 0
    assert e["global"]["informative_without_reference"] == 0


def test_a_refusal_is_recorded_and_the_others_go_on(
        room: dict[str, Any], tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    _install(monkeypatch, {"c_estimator": _Fake("c_estimator", [10.0], refuse_predict=True),
                           "mcl": _Fake("mcl", [10.0])})
    notes: list[str] = []
    data = replay_log(room["carmen"], room["map"], tmp_path, config=load_config("replay_default"),
                      figure=False, notify=notes.append,
                      options=ReplayOptions(mode="track", split="odd", baselines=("mcl",)))
    c, m = data["estimators"]["c_estimator"], data["estimators"]["mcl"]
    assert c["statuses"] == {"fake": 1, "refused": len(ODD) - 1}
    assert "expected no motion" in c["refused"]
    assert m["statuses"] == {"fake": len(ODD)} and m["refused"] is None
    assert [n for n in notes if "refused" in n] == [
        f"c_estimator: refused at scan {ODD[1]}: ValidationError: command: expected no motion, "
        "found one"]
    assert c["longest_uninformative_run"] == len(ODD) - 1


# ----------------------------------------------------------------------------- bad input
def test_bad_inputs_get_one_line_and_status_2(room: dict[str, Any], tmp_path: Path,
                                              capsys: pytest.CaptureFixture[str]) -> None:
    out = str(tmp_path / "out")
    base = ["--map", str(room["map"]), "--out", out]
    junk = tmp_path / "junk.log"
    junk.write_text("hello\n")
    cases = [
        (["replay", str(junk), *base], "found none of these"),
        (["replay", str(room["bag"]), *base, "--scan-topic", "/laser"], "its topics: /odom"),
        (["replay", str(room["elsewhere"]), *base], "expected a map that covers"),
        (["replay", str(room["bag"]), *base, "--mode", "single"],
         "expected reference poses for the prior"),
        (["replay", str(room["bag"]), *base, "--odom-topic", "none", "--reference-topic",
          "/reference"], "--mode track: expected odometry, found none"),
        (["replay", str(room["carmen"]), *base, "--every", "0"], "--every"),
        (["replay", str(room["carmen"]), *base, "--baselines", "ekf,pf"], "--baselines"),
        (["replay", str(room["carmen"]), "--map", str(tmp_path / "none.yaml"), "--out", out],
         "none.yaml"),
    ]
    for argv, expected in cases:
        assert main(argv) == 2, argv
        assert expected in _one_error_line(capsys), argv
    bad = tmp_path / "bad.yaml"
    bad.write_text("extends: replay_default\nreplay:\n  sensor:\n    range_err_m: 0.1\n")
    assert main(["replay", str(room["carmen"]), *base, "--config", str(bad)]) == 2
    assert "replay.sensor.range_err_m: extra inputs are not permitted" in _one_error_line(capsys)


def test_the_replay_config_converts_to_increment_bounds() -> None:
    cfg = load_config("replay_default")
    assert cfg.replay.prior.radius == 20.0 and cfg.replay.prior.heading_halfwidth_deg == 5.0
    assert cfg.replay.global_mode.starts >= 10
    b = ReplayOdometryBounds(dx_noise_m=0.0254, dx_scale=0.1, dy_noise_m=0.0508, dy_scale=0.2,
                             dtheta_noise_deg=180.0, dtheta_scale=0.3,
                             dtheta_per_m_deg=0.0254 * 180.0 / math.pi).to_bounds()
    assert (b.dx_noise, b.dx_scale, b.dy_noise, b.dy_scale) == pytest.approx((1, 0.1, 2, 0.2))
    assert (b.dtheta_noise, b.dtheta_scale) == pytest.approx((math.pi, 0.3))
    assert b.dtheta_per_inch == pytest.approx(0.0254 / INCHES_PER_METRE)  # 0.0254 rad/m


def test_the_global_prior_holds_the_free_space_and_the_c_estimator_starts_from_it() -> None:
    from replay_logs import room_world

    from experiments.localizers import SetMembershipLocalizer
    from experiments.replay import global_prior

    world = room_world()
    prior = global_prior(world)
    free = world.free_space
    rings = [free.exterior, *free.interiors]
    pts = np.concatenate([np.asarray(r.coords) for r in rings])
    assert np.all(prior.location.contains(pts))  # every vertex, hence the hull and free space
    assert prior.orientation.is_full
    belief = SetMembershipLocalizer(None, ReplayOdometryBounds().to_bounds()).initial_global(prior)
    assert belief.location is prior.location and belief.orientation is prior.orientation
    assert belief.contains(np.array([150.0, 20.0, -3.0]))


def test_the_beam_sets_cells_and_relocalization_come_from_the_config(
        room: dict[str, Any], tmp_path: Path) -> None:
    """``replay.beams.cell_m``, ``cell_deg`` and ``relocalize_semi_axis_m`` reach the estimator
    (recorded in ``replay.json``), and a bad value names its key."""
    from setfusion.errors import ConfigError

    cfg = load_config("replay_default", {"replay": {"beams": {
        "cell_m": 0.2, "cell_deg": 3.0, "relocalize_semi_axis_m": None}}})
    data = replay_log(room["carmen"], room["map"], tmp_path, config=cfg, figure=False,
                      options=ReplayOptions(mode="single", split="all", every=12,
                                            baselines=()))
    rec = data["declared_bounds"]["beam_set"]
    assert rec["cell_in"] == pytest.approx(0.2 * INCHES_PER_METRE)
    assert rec["cell_deg"] == 3.0 and rec["relocalize_semi_axis_in"] is None
    default = load_config("replay_default").replay.beams
    assert default.cell_m * INCHES_PER_METRE == pytest.approx(4.0)
    assert default.relocalize_semi_axis_m * INCHES_PER_METRE == pytest.approx(48.0)
    with pytest.raises(ConfigError, match=r"replay\.beams\.cell_m"):
        load_config("replay_default", {"replay": {"beams": {"cell_m": 0.0}}})
