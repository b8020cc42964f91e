"""Resuming a killed run: per-leg checkpoints as exact JSON, and the journal's checks.

A run journals one line per finished leg in ``legs.jsonl`` (:func:`leg_line`, appended with
:func:`experiments.persist.append_jsonl`). Each line holds

* ``leg`` and ``records``: the leg's visits as in ``summary.json`` (rounded, for readers);
* ``state``: the tracker's :class:`LegCheckpoint` with every float kept
  exactly (JSON's shortest round-trip text of a double): the robot's true pose, odometer and
  random streams, the beliefs the next leg starts from (the consensus' ellipse with its
  Cholesky factor, the orientation arc, or the EKF's mean and covariance), the leg's records,
  motion certificates, executed motions and trajectory; no wall times, so a seed always gives
  the same state;
* ``timings``: the wall times (the tracker's so far, each estimation's), for ``timings.json``;
* ``provenance``: what the line belongs to: the digest of the resolved config and of each of
  its sections, the seed, the package versions, the code digest and git commit
  (:mod:`experiments.provenance`);
* ``sha256``: the digest of the rest of the line, so an altered line is found.

``--resume`` (:func:`resume_checkpoints`) reads the journal back, refuses it with a
:class:`~experiments.provenance.ResumeError` naming the problem when it was written by other
code or belongs to another config, seed or set of versions, or was altered, and otherwise
returns the checkpoints; the tracker then continues from the last one and produces exactly
the legs and summary of the uninterrupted run (``docs/resume.md``). A torn last line (a kill
mid-write) is skipped: the run resumes from the last complete leg.
"""

from __future__ import annotations

import hashlib
import json
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from setfusion._typing import FloatArray
from setfusion.errors import SetFusionError, ValidationError
from setfusion.estimator.state import Consensus
from setfusion.sets import AngleInterval, Ellipsoid

from .localizers import Belief
from .monitor import MotionAction, MotionCertificate
from .provenance import ResumeError, provenance
from .records import (
    CollisionRecord,
    MotionKind,
    MotionRecord,
    TrackerResult,
    TrackerStatus,
    WaypointRecord,
)

__all__ = [
    "CHECKPOINT_FORMAT",
    "LegCheckpoint",
    "checkpoint_from_json",
    "checkpoint_to_json",
    "leg_line",
    "journal_provenance",
    "resume_checkpoints",
    "RunState",
]

CHECKPOINT_FORMAT: int = 1
"""Version of the ``state`` layout of a journal line; a journal of another format is refused."""


class CheckpointError(SetFusionError, ValueError):
    """A belief the journal cannot hold exactly (a localizer without a checkpoint format)."""


# ----------------------------------------------------------------------------- run state
@dataclass(frozen=True)
class LegCheckpoint:
    """The state of a tracking run at the end of one leg: everything needed to continue it.

    A run restored from its checkpoints (:meth:`experiments.tracker.PathTracker.run` with
    ``resume``) continues exactly as the uninterrupted run would have: the same robot (true
    pose, odometer, the states of its two random streams), the same beliefs, and the records,
    certificates and trajectory of the legs already done.

    Attributes
    ----------
    leg : int
        The leg just finished (1-based).
    legs_completed : int
        Legs finished without a stop (``leg``, or ``leg − 1`` when this leg ended the run).
    status, reason : str
        The run's status after this leg (``completed`` while it goes on) and why it stopped.
    where : dict
        ``{"leg", "waypoint"}`` of a stop (empty while the run goes on).
    collision : CollisionRecord or None
        The collision that ended the run on this leg, if any.
    records : tuple of WaypointRecord
        This leg's visits (the first leg's also holds the start's).
    certificates : tuple of MotionCertificate
        This leg's motion certificates.
    motions : tuple of MotionRecord
        This leg's executed motions.
    trajectory : ndarray, shape (T, 3)
        True configurations after this leg's motions (the first leg's starts at the start).
    predicted, estimated : Belief
        The maintained belief X̃ and the estimate X̂ the next leg starts from.
    robot : dict
        :meth:`experiments.robot.SimulatedRobot.state` after the leg.
    seconds : float
        Tracker wall time up to the end of this leg (over every process that ran it).
    """

    leg: int
    legs_completed: int
    status: str
    reason: str
    where: dict[str, int]
    collision: CollisionRecord | None
    records: tuple[WaypointRecord, ...]
    certificates: tuple[MotionCertificate, ...]
    trajectory: FloatArray
    predicted: Belief
    estimated: Belief
    robot: dict[str, Any]
    seconds: float
    motions: tuple[MotionRecord, ...] = ()

    @property
    def stopped(self) -> bool:
        """Whether the run ended on this leg (a collision or a safe halt)."""
        return self.status != TrackerStatus.COMPLETED.value


@dataclass
class RunState:
    """What a tracking run has accumulated so far, and the beliefs it goes on from.

    A fresh run starts from its start pose; a resumed one from its checkpoints
    (:meth:`resumed`). At the end of each leg :meth:`end_leg` cuts that leg's records,
    certificates and trajectory into a :class:`LegCheckpoint`, and :meth:`result` makes the
    :class:`~experiments.records.TrackerResult` of the whole run.

    Attributes
    ----------
    records, certificates, trajectory, motions : list
        Every visit, motion certificate, true configuration and executed motion so far, in
        order.
    predicted, estimated : Belief or None
        The maintained belief X̃ and the estimate X̂ the next motion starts from.
    status, reason, where, collision, legs_completed
        The outcome so far (``completed`` while the run goes on).
    leg : int
        The last leg finished (0 before the first).
    seconds : float
        Tracker wall time spent by the processes that ran the restored legs.
    """

    trajectory: list[FloatArray]
    records: list[WaypointRecord] = field(default_factory=list)
    certificates: list[MotionCertificate] = field(default_factory=list)
    predicted: Belief | None = None
    estimated: Belief | None = None
    status: TrackerStatus = TrackerStatus.COMPLETED
    reason: str = ""
    where: dict[str, int] = field(default_factory=dict)
    collision: CollisionRecord | None = None
    legs_completed: int = 0
    leg: int = 0
    seconds: float = 0.0
    motions: list[MotionRecord] = field(default_factory=list)
    marks: tuple[int, int, int, int] = (0, 0, 0, 0)
    """Where this leg's records, certificates, trajectory and motions start."""

    @classmethod
    def resumed(cls, checkpoints: Sequence[LegCheckpoint]) -> RunState:
        """The state after the checkpoints of legs 1..k (in order).

        Raises
        ------
        ValidationError
            The checkpoints are not those of legs 1, 2, ... in order.
        """
        for n, cp in enumerate(checkpoints, start=1):
            if cp.leg != n:
                raise ValidationError(
                    f"resume: expected the checkpoints of legs 1, 2, ... in order, found "
                    f"leg {cp.leg} at position {n}")
        last = checkpoints[-1]
        state = cls(
            trajectory=[p.copy() for cp in checkpoints for p in cp.trajectory],
            records=[r for cp in checkpoints for r in cp.records],
            certificates=[c for cp in checkpoints for c in cp.certificates],
            predicted=last.predicted, estimated=last.estimated,
            status=TrackerStatus(last.status), reason=last.reason, where=dict(last.where),
            collision=last.collision, legs_completed=last.legs_completed, leg=last.leg,
            seconds=last.seconds, motions=[m for cp in checkpoints for m in cp.motions])
        state.marks = (len(state.records), len(state.certificates), len(state.trajectory),
                       len(state.motions))
        return state

    @property
    def stopped(self) -> bool:
        """Whether the run has ended early (a collision, a safe halt or a failure)."""
        return self.status is not TrackerStatus.COMPLETED

    def stop(self, status: TrackerStatus, reason: str, leg: int, index: int) -> None:
        """End the run with ``status`` on its way to waypoint ``index`` (0-based) of ``leg``."""
        self.status, self.reason = status, reason
        self.where = {"leg": leg, "waypoint": index + 1}

    def leg_records(self) -> list[WaypointRecord]:
        """The records of the leg under way (the first leg's also holds the start's)."""
        return self.records[self.marks[0]:]

    def end_leg(self, leg: int, robot: dict[str, Any], seconds: float) -> LegCheckpoint:
        """Close ``leg`` and return its checkpoint; the next leg's records start after it.

        ``robot`` is the robot's state, ``seconds`` this process's tracker wall time so far.
        """
        r0, c0, t0, m0 = self.marks
        if not self.stopped:
            self.legs_completed = leg
        assert self.predicted is not None and self.estimated is not None
        cp = LegCheckpoint(
            leg=leg, legs_completed=self.legs_completed, status=self.status.value,
            reason=self.reason, where=dict(self.where), collision=self.collision,
            records=tuple(self.records[r0:]), certificates=tuple(self.certificates[c0:]),
            trajectory=np.array(self.trajectory[t0:]).reshape(-1, 3),
            predicted=self.predicted, estimated=self.estimated, robot=robot,
            seconds=self.seconds + seconds, motions=tuple(self.motions[m0:]))
        self.leg = leg
        self.marks = (len(self.records), len(self.certificates), len(self.trajectory),
                      len(self.motions))
        return cp

    def result(self, waypoints: FloatArray, legs: int, localizer: str,
               seconds: float) -> TrackerResult:
        """The run's result (``seconds``: this process's tracker wall time)."""
        return TrackerResult(
            status=self.status, reason=self.reason, where=self.where,
            waypoints=waypoints.copy(), legs=legs, legs_completed=self.legs_completed,
            records=tuple(self.records), collision=self.collision,
            trajectory=np.array(self.trajectory), localizer=localizer,
            seconds=self.seconds + seconds, certificates=tuple(self.certificates),
            motions=tuple(self.motions))


# ----------------------------------------------------------------------------- sets, beliefs
def _floats(a: Any) -> Any:
    """Nested lists of Python floats (exact in JSON)."""
    return np.asarray(a, dtype=np.float64).tolist()


def _ellipsoid_json(E: Ellipsoid) -> dict[str, Any]:
    return {"center": _floats(E.center), "shape": _floats(E.shape),
            "chol": _floats(E.cholesky())}


def _ellipsoid(d: Mapping[str, Any]) -> Ellipsoid:
    return Ellipsoid.from_factor(d["center"], d["shape"], d["chol"])


def _arc_json(a: AngleInterval) -> dict[str, float]:
    return {"center": float(a.center), "halfwidth": float(a.halfwidth)}


def _arc(d: Mapping[str, Any]) -> AngleInterval:
    # the stored centre is already wrapped and wrapping is idempotent on wrapped values
    # (Sterbenz: c + π and m − π are exact), so the constructor keeps every bit
    return AngleInterval(float(d["center"]), float(d["halfwidth"]))


def _belief_json(b: Belief) -> dict[str, Any]:
    if type(b) is not Belief:
        raise CheckpointError(f"belief: expected a Belief the journal can hold, found "
                              f"{type(b).__name__}")
    st = b.state
    state: dict[str, Any] | None
    if st is None:
        state = None
    elif isinstance(st, Consensus):
        state = {"kind": "consensus"}
        if st.location is not b.location or st.orientation is not b.orientation:
            state.update(location=_ellipsoid_json(st.location),
                         orientation=_arc_json(st.orientation))
    elif isinstance(st, tuple) and len(st) == 2:  # the EKF's (mean, covariance)
        state = {"kind": "gaussian", "mean": _floats(st[0]), "covariance": _floats(st[1])}
    else:
        raise CheckpointError(f"belief: expected a Consensus, an EKF (mean, covariance) or no "
                              f"state, found {type(st).__name__}")
    return {
        "pose": _floats(b.pose),
        "location": None if b.location is None else _ellipsoid_json(b.location),
        "orientation": None if b.orientation is None else _arc_json(b.orientation),
        "state": state,
    }


def _belief(d: Mapping[str, Any]) -> Belief:
    location = None if d["location"] is None else _ellipsoid(d["location"])
    orientation = None if d["orientation"] is None else _arc(d["orientation"])
    st = d["state"]
    state: Any
    if st is None:
        state = None
    elif st["kind"] == "consensus":
        if "location" in st:
            state = Consensus(_ellipsoid(st["location"]), _arc(st["orientation"]))
        else:
            if location is None or orientation is None:
                raise CheckpointError("belief: expected the consensus' sets, found none")
            state = Consensus(location, orientation)
    elif st["kind"] == "gaussian":
        state = (np.array(st["mean"], dtype=np.float64),
                 np.array(st["covariance"], dtype=np.float64))
    else:
        raise CheckpointError(f"belief: expected state kind 'consensus' or 'gaussian', found "
                              f"{st['kind']!r}")
    return Belief(np.array(d["pose"], dtype=np.float64), location, orientation, state)


def _record_json(r: WaypointRecord) -> dict[str, Any]:
    return {
        "leg": r.leg, "waypoint": r.waypoint, "target": _floats(r.target),
        "true_pose": _floats(r.true_pose), "drift": float(r.drift),
        "drift_x": float(r.drift_x), "drift_y": float(r.drift_y),
        "predicted": _belief_json(r.predicted), "estimated": _belief_json(r.estimated),
        "inside_predicted": r.inside_predicted, "inside_estimated": r.inside_estimated,
        "estimation_status": r.estimation_status, "n_constraints": int(r.n_constraints),
        "n_rejected": int(r.n_rejected), "solver_fallback": bool(r.solver_fallback),
    }


def _record(d: Mapping[str, Any], seconds: float) -> WaypointRecord:
    return WaypointRecord(
        leg=int(d["leg"]), waypoint=int(d["waypoint"]),
        target=np.array(d["target"], dtype=np.float64),
        true_pose=np.array(d["true_pose"], dtype=np.float64), drift=float(d["drift"]),
        drift_x=float(d["drift_x"]), drift_y=float(d["drift_y"]),
        predicted=_belief(d["predicted"]), estimated=_belief(d["estimated"]),
        inside_predicted=d["inside_predicted"], inside_estimated=d["inside_estimated"],
        estimation_status=str(d["estimation_status"]), n_constraints=int(d["n_constraints"]),
        n_rejected=int(d["n_rejected"]), estimate_seconds=float(seconds),
        solver_fallback=bool(d["solver_fallback"]),
    )


def _certificate_json(c: MotionCertificate) -> dict[str, Any]:
    return {"leg": c.leg, "waypoint": c.waypoint, "action": c.action.value,
            "certified": bool(c.certified), "min_clearance": float(c.min_clearance),
            "executed": bool(c.executed)}


def _certificate(d: Mapping[str, Any]) -> MotionCertificate:
    return MotionCertificate(int(d["leg"]), int(d["waypoint"]), MotionAction(d["action"]),
                             bool(d["certified"]), float(d["min_clearance"]),
                             bool(d["executed"]))


def _motion_json(m: MotionRecord) -> dict[str, Any]:
    return {"kind": m.kind.value, "leg": m.leg, "waypoint": m.waypoint,
            "certificate": None if m.certificate is None else _certificate_json(m.certificate)}


def _motion(d: Mapping[str, Any]) -> MotionRecord:
    c = d["certificate"]
    return MotionRecord(MotionKind(d["kind"]), int(d["leg"]), int(d["waypoint"]),
                        None if c is None else _certificate(c))


def checkpoint_to_json(cp: LegCheckpoint) -> dict[str, Any]:
    """A :class:`LegCheckpoint` as JSON-ready data, every float exact.

    Wall times are left out (:func:`checkpoint_timings`): the same seed gives the same state.

    Raises
    ------
    CheckpointError
        A belief of a localizer whose state has no journal format (e.g. particles).
    """
    c = cp.collision
    return {
        "format": CHECKPOINT_FORMAT,
        "leg": cp.leg, "legs_completed": cp.legs_completed, "status": cp.status,
        "reason": cp.reason, "where": dict(cp.where),
        "collision": None if c is None else {
            "leg": c.leg, "waypoint": c.waypoint, "position": _floats(c.position),
            "true_pose": _floats(c.true_pose), "obstacle": c.obstacle},
        "records": [_record_json(r) for r in cp.records],
        "certificates": [_certificate_json(x) for x in cp.certificates],
        "motions": [_motion_json(m) for m in cp.motions],
        "trajectory": _floats(cp.trajectory),
        "predicted": _belief_json(cp.predicted), "estimated": _belief_json(cp.estimated),
        "robot": cp.robot,
    }


def checkpoint_timings(cp: LegCheckpoint) -> dict[str, Any]:
    """The wall times of a checkpoint: the tracker's so far and each estimation's of the leg."""
    return {"tracker_seconds": float(cp.seconds),
            "estimate_seconds": [float(r.estimate_seconds) for r in cp.records]}


def checkpoint_from_json(d: Mapping[str, Any],
                         timings: Mapping[str, Any] | None = None) -> LegCheckpoint:
    """The inverse of :func:`checkpoint_to_json` and :func:`checkpoint_timings` (bit for bit).

    ``timings`` missing: wall times of zero.

    Raises
    ------
    CheckpointError
        Another format, a missing key or a value that does not rebuild (the key is named).
    """
    if d.get("format") != CHECKPOINT_FORMAT:
        raise CheckpointError(f"state.format: expected {CHECKPOINT_FORMAT}, found "
                              f"{d.get('format')!r}")
    try:
        t = timings if timings is not None else {}
        secs = list(t.get("estimate_seconds", [0.0] * len(d["records"])))
        if len(secs) != len(d["records"]):
            raise CheckpointError(f"timings.estimate_seconds: expected {len(d['records'])} "
                                  f"values, found {len(secs)}")
        c = d["collision"]
        collision = None if c is None else CollisionRecord(
            int(c["leg"]), int(c["waypoint"]), np.array(c["position"], dtype=np.float64),
            np.array(c["true_pose"], dtype=np.float64),
            None if c.get("obstacle") is None else int(c["obstacle"]))
        return LegCheckpoint(
            leg=int(d["leg"]), legs_completed=int(d["legs_completed"]), status=str(d["status"]),
            reason=str(d["reason"]), where={str(k): int(v) for k, v in d["where"].items()},
            collision=collision,
            records=tuple(_record(r, x) for r, x in zip(d["records"], secs, strict=True)),
            certificates=tuple(_certificate(x) for x in d["certificates"]),
            trajectory=np.array(d["trajectory"], dtype=np.float64).reshape(-1, 3),
            predicted=_belief(d["predicted"]), estimated=_belief(d["estimated"]),
            robot=dict(d["robot"]), seconds=float(t.get("tracker_seconds", 0.0)),
            motions=tuple(_motion(m) for m in d["motions"]))
    except KeyError as exc:
        raise CheckpointError(f"state: expected key {exc.args[0]!r}, found none") from None
    except (TypeError, ValueError) as exc:  # toolkit validation errors subclass ValueError
        raise CheckpointError(f"state: {exc}") from None


# ----------------------------------------------------------------------------- the journal
def _canonical(value: Any) -> str:
    return json.dumps(value, sort_keys=True, separators=(",", ":"), ensure_ascii=False,
                      allow_nan=True)


def _sha256(value: Any) -> str:
    return hashlib.sha256(_canonical(value).encode("utf-8")).hexdigest()


def journal_provenance(config_text: str, sections: Mapping[str, Any], seed: int,
                       versions: Mapping[str, str | None]) -> dict[str, Any]:
    """What a journal line belongs to: code, config (whole and per section), seed, versions.

    Parameters
    ----------
    config_text : str
        The resolved config as written to ``config.resolved.yaml``.
    sections : mapping
        The resolved config's top-level sections as JSON-ready data (digested one by one, so a
        refusal can name the sections that changed).
    seed : int
        The run's seed.
    versions : mapping
        Package versions (:func:`experiments.report.package_versions`).
    """
    return {
        "format": CHECKPOINT_FORMAT,
        "config_sha256": hashlib.sha256(config_text.encode("utf-8")).hexdigest(),
        "sections": {str(k): _sha256(v)[:16] for k, v in sections.items()},
        "seed": int(seed),
        "versions": dict(versions),
        **provenance(),
    }


def leg_line(records: list[Any], checkpoint: LegCheckpoint,
             prov: Mapping[str, Any]) -> dict[str, Any]:
    """The journal line of one finished leg (see the module docstring).

    ``records`` is the leg's visits as ``summary.json`` writes them (already JSON-ready).
    """
    body = {"leg": checkpoint.leg, "records": records, "state": checkpoint_to_json(checkpoint),
            "timings": checkpoint_timings(checkpoint), "provenance": dict(prov)}
    return {**body, "sha256": _sha256(body)}


def _mismatch(found: Mapping[str, Any], expected: Mapping[str, Any]) -> str | None:
    """Why a journal line's provenance is not this run's (``None``: it is)."""
    if found.get("format") != expected["format"]:
        return (f"written in checkpoint format {found.get('format')!r}, this toolkit writes "
                f"{expected['format']}")
    if found.get("code_digest") != expected["code_digest"]:
        return (f"written by other code (code digest {found.get('code_digest')}, this code is "
                f"{expected['code_digest']})")
    if found.get("seed") != expected["seed"]:
        return f"written for seed {found.get('seed')!r}, this run has seed {expected['seed']}"
    old, new = found.get("sections", {}), expected["sections"]
    changed = sorted(k for k in set(old) | set(new) if old.get(k) != new.get(k))
    if changed:
        return f"written by a different config (sections that differ: {', '.join(changed)})"
    if found.get("config_sha256") != expected["config_sha256"]:
        return "written by a different config (its config.resolved.yaml digest differs)"
    vold, vnew = found.get("versions", {}), expected["versions"]
    diff = sorted(k for k in set(vold) | set(vnew) if vold.get(k) != vnew.get(k))
    if diff:
        k = diff[0]
        return (f"written with other package versions ({k} {vold.get(k)} in the journal, "
                f"{vnew.get(k)} now" + (f", and {len(diff) - 1} more" if len(diff) > 1 else "")
                + ")")
    return None


def resume_checkpoints(lines: Sequence[Any], prov: Mapping[str, Any], journal: Path,
                       name: str) -> list[LegCheckpoint]:
    """Check a run's journal against this run and return its checkpoints, legs 1..k.

    Parameters
    ----------
    lines : sequence
        The journal's complete lines (:func:`experiments.persist.read_jsonl`, which skips a
        torn last line).
    prov : mapping
        This run's :func:`journal_provenance`.
    journal : Path
        The journal (named in messages).
    name : str
        The config's name (named in messages).

    Raises
    ------
    ResumeError
        A line of other code, another config, seed, version set or checkpoint format, a line
        without a checkpoint, an altered line (its digest), or legs out of order; one line
        naming the journal, the leg and the problem.
    """
    out: list[LegCheckpoint] = []

    def refuse(n: int, why: str) -> ResumeError:
        return ResumeError(f"{name}: --resume: {journal}: leg {n}: {why}; run without "
                           f"--resume, or with another --out")

    for n, line in enumerate(lines, start=1):
        if not isinstance(line, Mapping) or "state" not in line or "provenance" not in line:
            raise refuse(n, "no checkpoint in the line (written by an older toolkit)")
        why = _mismatch(line["provenance"], prov)
        if why is not None:
            raise refuse(n, why)
        body = {k: v for k, v in line.items() if k != "sha256"}
        if line.get("sha256") != _sha256(body):
            raise refuse(n, "its sha256 does not match its content (the line was altered)")
        if line.get("leg") != n:
            raise refuse(n, f"expected the legs in order, found leg {line.get('leg')!r}")
        try:
            cp = checkpoint_from_json(line["state"], line.get("timings"))
        except CheckpointError as exc:
            raise refuse(n, str(exc)) from None
        if cp.leg != n:
            raise refuse(n, f"its state is of leg {cp.leg}")
        out.append(cp)
        if cp.stopped and n < len(lines):
            raise refuse(n + 1, f"the run stopped on leg {n} ({cp.status})")
    return out

