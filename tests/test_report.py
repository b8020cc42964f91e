"""Reports: the Table-1 layout, the paper's transcription, deterministic JSON."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from experiments.localizers import Belief
from experiments.records import CollisionRecord, TrackerResult, WaypointRecord
from experiments.report import (
    clean_json,
    drift_table,
    dumps,
    paper_table1,
    round_inches,
    summary_dict,
    table_csv,
    table_markdown,
)
from experiments.tracker import leg_order


def _synthetic(m: int, legs: int, collision: tuple[int, int] | None = None) -> TrackerResult:
    """A tracker result with drift = leg + waypoint/10 at every visited waypoint."""
    wp = np.stack([np.linspace(0, 100, m), np.zeros(m)], axis=1)
    records = []
    coll = None
    done = 0
    for leg in range(1, legs + 1):
        order = leg_order(m, leg)
        visited = order if leg == 1 else order[1:]
        for idx in visited:
            if collision is not None and (leg, idx + 1) == collision:
                coll = CollisionRecord(leg, idx + 1, wp[idx], np.array([*wp[idx], 0.0]))
                break
            d = leg + (idx + 1) / 10
            pose = np.array([wp[idx, 0] + d, 0.0, 0.0])
            b = Belief(pose.copy(), None, None, None)
            records.append(WaypointRecord(leg, idx + 1, wp[idx].copy(), pose, d, d, 0.0, b, b,
                                          None, None, "none", 0, 0, 0.0))
        if coll is not None:
            break
        done = leg
    status = "collided" if coll is not None else "completed"
    where = {"leg": coll.leg, "waypoint": coll.waypoint} if coll is not None else {}
    return TrackerResult(status, "", where, wp, legs, done, tuple(records), coll,
                         np.zeros((1, 3)), "dead_reckoning")


def _pattern(cells):
    """Replace numbers by '#': the layout of a table (numbers, C, x, empty)."""
    return [["#" if c not in ("", "C", "x") else c for c in row] for row in cells]


def test_completed_run_has_the_layout_of_the_papers_test1():
    # Table 1, test 1 (path b, 9 waypoints, 8 legs, no collision): every cell filled except
    # waypoint 1 on odd legs >= 3 and waypoint 9 on even legs (shared end waypoints)
    paper = paper_table1()[1]
    ours = drift_table(_synthetic(9, 8))
    assert _pattern(ours) == _pattern(paper.cells)


def test_collision_marks_match_the_papers_test3_and_test4():
    # test 3: collision on leg 6 on the way to waypoint 2 (7 waypoints), then x
    # test 4: collision on leg 4 on the way to waypoint 2
    tables = paper_table1()
    for test, where in ((3, (6, 2)), (4, (4, 2))):
        ours = drift_table(_synthetic(7, 8, collision=where))
        assert _pattern(ours) == _pattern(tables[test].cells), test


def test_paper_transcription_values():
    # spot values of Table 1 of the seed paper (section 5)
    t = paper_table1()
    assert (t[1].path, t[2].path, t[3].path, t[4].path) == ("b", "b", "a", "a")
    assert len(t[1].cells) == 9 and len(t[3].cells) == 7
    assert t[1].cells[1] == ["2", "3", "4", "5", "5", "4", "6", "5"]
    assert t[2].cells[0][5] == "16"  # test 2 drift grows to 16 in
    assert t[4].cells[6][2] == "9"
    assert t[3].cells[1][5] == "C" and t[4].cells[1][3] == "C"


def test_rounding_and_csv_layout():
    assert [round_inches(x) for x in (0.49, 0.5, 1.5, 2.51)] == [0, 1, 2, 3]
    res = _synthetic(4, 3, collision=(3, 3))
    csv = table_csv(res, test=9, path="z").splitlines()
    assert csv[0] == "test,path,waypoint,leg1,leg2,leg3"
    # waypoint 1: leg1 1.1 -> 1, leg2 2.1 -> 2, leg 3 not visited (odd leg >= 3)
    assert csv[1] == "9,z,1,1,2,"
    assert csv[3] == "9,z,3,1,2,C"
    assert csv[4] == "9,z,4,1,,x"
    md = table_markdown(res, title="t")
    assert "| 3 | 1 | 2 | C |" in md


def test_markdown_table_pairs_this_run_and_the_paper_in_one_grid():
    # one grid, not two stacked: a single header row naming this run and the paper for every
    # leg, the paper's cells unchanged, this run with one decimal, the legend under it
    res = _synthetic(4, 3, collision=(3, 3))
    paper = paper_table1()[3]
    md = table_markdown(res, title="t", paper=paper, decimals=1)
    headers = [ln for ln in md.splitlines() if ln.startswith("| waypoint")]
    assert len(headers) == 1
    cols = [c.strip() for c in headers[0].strip("|").split("|")]
    assert cols[1:] == [f"leg {k}: {who}" for k in range(1, 9) for who in ("this run", "paper")]
    rows = [ln for ln in md.splitlines() if ln.startswith("| ") and ln[2].isdigit()]
    assert len(rows) == max(4, len(paper.cells))  # matched by index, to the longer table
    first = [c.strip() for c in rows[0].strip("|").split("|")]
    assert first[1:3] == ["1.1", paper.cells[0][0]] and first[3:5] == ["2.1", paper.cells[0][1]]
    assert [first[2 * k + 2] for k in range(8)] == paper.cells[0]  # the paper's numbers
    third = [c.strip() for c in rows[2].strip("|").split("|")]
    assert third[5] == "C"  # leg 3, waypoint 3: collided
    fifth = [c.strip() for c in rows[4].strip("|").split("|")]
    assert fifth[1] == "·" and fifth[2] == paper.cells[4][0]  # past the end of this run's table
    legend = md.split(rows[-1], 1)[1]
    assert "`C`: the robot collided on its way to that waypoint" in legend
    assert "`x`: the waypoint was not reached" in legend
    assert "a blank cell: the waypoint is not visited on that leg" in legend
    assert "Rows are matched by waypoint index" in legend
    assert "beside the paper's Table 1, test 3 (path a, 7 waypoints)" in md


def test_markdown_table_without_the_paper_has_the_legend_too():
    md = table_markdown(_synthetic(3, 2), decimals=1)
    assert "| 1 | 1.1 | 2.1 |" in md
    assert "`C`: the robot collided" in md and "Rows are matched" not in md


def test_clean_json_is_deterministic_and_plain():
    data = {"a": np.float64(1.0 / 3.0), "b": np.array([[1, 2]]), "c": -0.0, "d": math.nan,
            "e": (np.bool_(True), np.int64(4))}
    out = clean_json(data)
    assert out == {"a": 0.3333333333, "b": [[1, 2]], "c": 0.0, "d": None, "e": [True, 4]}
    assert json.loads(dumps(data)) == out
    assert dumps(data) == dumps(clean_json(out))


def test_summary_has_the_required_top_level_fields():
    res = _synthetic(5, 2, collision=(2, 3))
    s = summary_dict(res, name="x", paper_test=None, seed=1)
    assert s["collided"] is True and s["legs_completed"] == 1
    assert s["max_drift"] == pytest.approx(max(r.drift for r in res.records))
    assert [len(leg["waypoints"]) for leg in s["legs_detail"]] == [5, 1]
    first = s["legs_detail"][0]["waypoints"][0]
    assert set(first) >= {"true_pose", "estimate", "drift", "drift_x", "drift_y", "inside"}
