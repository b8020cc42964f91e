"""README's and the docs' prose about shipped results is generated from the result files."""

from __future__ import annotations

import copy
import json
import os
import shutil
from pathlib import Path

import pytest

from experiments import findings, results
from experiments.findings import (
    BLOCKS,
    current_block,
    fill_blocks,
    range_error_test1,
    robustness_findings,
    shipped_block,
    table1_differences,
)

ROOT = Path(__file__).resolve().parents[1]
SHIPPED = ROOT / "docs" / "results"


def _load(name: str) -> dict:
    return json.loads((SHIPPED / "robustness" / name).read_text(encoding="utf-8"))


@pytest.mark.parametrize("block", BLOCKS, ids=[b.name for b in BLOCKS])
def test_each_prose_block_is_the_function_of_the_shipped_files(block: findings.Block) -> None:
    page = (ROOT / block.page).read_text(encoding="utf-8")
    assert page.count(block.markers[0]) == 1 and page.count(block.markers[1]) == 1
    assert current_block(page, block) == shipped_block(block, SHIPPED)


def test_the_readme_states_the_studys_headline_numbers() -> None:
    """The generated paragraph carries the numbers of robustness.json, not constants."""
    data, prov = _load("robustness.json"), _load("provenance.json")
    text = robustness_findings(data, prov)
    cal = next(c for c in data["cells"] if c["varied"] is None)
    n = len(data["seeds"])
    k3 = round(cal["tests"]["test3"]["fraction_collided"] * n)
    assert f"in only {k3} of {n} seeds" in text
    assert f"{n * len(data['cells']) * 4:,} runs" in text
    assert f"{prov['wall_seconds']:.0f} s wall" in text


def test_the_prose_follows_the_numbers_it_is_made_of() -> None:
    data, prov = _load("robustness.json"), _load("provenance.json")
    clearance = _load("leg_clearance.json")
    altered = copy.deepcopy(data)
    cal = next(c for c in altered["cells"] if c["varied"] is None)
    cal["tests"]["test3"]["fraction_collided"] = 0.6
    cal["tests"]["test2"]["fraction_collided"] = 0.9
    cal["tests"]["test2"]["median_drift_slope"] = 1.0  # below test 4's: reversed here
    worst = next(c for c in altered["cells"] if c["varied"] == "range_error"
                 and c["knobs"]["range_error"] == 1.5)
    worst["tests"]["test3"]["fraction_collided"] = 0.1  # no longer more often
    worst["tests"]["test1"]["max_max_drift"] = 7.5
    worst["tests"]["test1"]["fraction_collided"] = 0.05
    text = robustness_findings(altered, prov)
    assert "in only 12 of 20 seeds" in text and "test 2 collides in 18 of 20" in text
    assert "changes how often test 3 fails" in text and "more often" not in text
    assert "test 1 never collides" not in text and "collides in 1 of the 260 runs" in text
    diff = table1_differences(altered, clearance)
    assert "1.00 in/leg for test 2" in diff and "No cell of the grid reverses it" not in diff
    assert "7.50 in at 0.25 / 0.5 / 1 / 1.5 in" in diff and "No cell gives 0–6 in" not in diff
    assert "test 1 never collides" not in range_error_test1(altered, clearance)
    shipped = table1_differences(data, clearance)
    assert "No cell of the grid reverses it" in shipped and "No cell gives 0–6 in" in shipped


def test_fill_blocks_rewrites_a_stale_block_and_only_that(tmp_path: Path) -> None:
    (tmp_path / "docs").mkdir()
    for block in BLOCKS:
        dest = tmp_path / block.page
        if not dest.exists():
            shutil.copy(ROOT / block.page, dest)
    readme = tmp_path / "README.md"
    before = readme.read_text(encoding="utf-8")
    stale = before.replace("in only 8 of 20 seeds", "in only 9 of 20 seeds")
    assert stale != before
    readme.write_text(stale, encoding="utf-8")
    assert fill_blocks(tmp_path, SHIPPED) == [readme]
    assert readme.read_text(encoding="utf-8") == before
    assert fill_blocks(tmp_path, SHIPPED) == []
    readme.write_text(before.replace("<!-- robustness-findings:end -->", ""), encoding="utf-8")
    with pytest.raises(findings.ConfigError, match="robustness-findings:end"):
        fill_blocks(tmp_path, SHIPPED)


def test_regenerating_the_study_rewrites_the_prose_from_the_new_files(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """``results --only robustness`` into a checkout's docs/results rewrites its README block."""
    monkeypatch.setenv("PYTHONPATH", os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH",
                                                                                   "")]))
    checkout = tmp_path / "checkout"
    (checkout / "docs" / "results").mkdir(parents=True)
    for page in {b.page for b in BLOCKS}:
        shutil.copy(ROOT / page, checkout / page)
    source = tmp_path / "made"  # what the study's command "makes": the shipped files, altered
    source.mkdir()
    for name in ("robustness.json", "leg_clearance.json", "seeds.jsonl"):
        shutil.copy(SHIPPED / "robustness" / name, source / name)
    data = _load("robustness.json")
    next(c for c in data["cells"] if c["varied"] is None)["tests"]["test3"][
        "fraction_collided"] = 0.55
    (source / "robustness.json").write_text(json.dumps(data), encoding="utf-8")
    copy_cmd = ("-c", "import shutil, sys; shutil.copytree(sys.argv[1], sys.argv[2], "
                "dirs_exist_ok=True)", str(source), "{out}")
    monkeypatch.setattr(results, "RESULTS", (results.ResultSpec("robustness", copy_cmd, 20,
                                                                "runs"),))
    said: list[str] = []
    results.regenerate(checkout / "docs" / "results", only=["robustness"], say=said.append)
    readme = (checkout / "README.md").read_text(encoding="utf-8")
    assert "in only 11 of 20 seeds" in readme and "in only 8 of 20 seeds" not in readme
    block = next(b for b in BLOCKS if b.name == "robustness-findings")
    assert current_block(readme, block) == shipped_block(block, checkout / "docs" / "results")
    assert any("README.md" in line for line in said), said


# ----------------------------------------------------------------------------- comparisons
def _comparison(name: str, file: str = "comparison.json") -> dict:
    return json.loads((SHIPPED / "compare" / name / file).read_text(encoding="utf-8"))


def _runs(data: dict, noise: str, kind: str) -> list[dict]:
    return list(data["baselines"][noise][kind].values())


def _held(data: dict, noise: str, kind: str) -> tuple[int, int]:
    rows = _runs(data, noise, kind)
    return sum(r["inside"] for r in rows), sum(r["with_set"] for r in rows)


def _hold_everywhere(data: dict, kind: str) -> None:
    for noise in data["baselines"]:
        for r in _runs(data, noise, kind):
            r["inside"], r["containment"] = r["with_set"], 1.0


def _pair() -> tuple[dict, dict, dict, dict]:
    """The shipped comparisons with the C-estimator holding everywhere and ``ekf/prior`` equal
    to ``ekf/plain`` (so the texts start from known words whatever the shipped files say)."""
    t1, t3 = _comparison("test1"), _comparison("test3")
    for d in (t1, t3):
        _hold_everywhere(d, "c_estimator")
        for noise in d["baselines"]:
            d["baselines"][noise]["ekf/prior"] = copy.deepcopy(d["baselines"][noise]["ekf/plain"])
    return t1, t3, _comparison("test1", "provenance.json"), _comparison("test3", "provenance.json")


def test_the_baseline_prose_states_the_comparisons_numbers() -> None:
    """The generated blocks carry the counts and percentages of both comparison.json files."""
    t1, t3 = _comparison("test1"), _comparison("test3")
    p1, p3 = _comparison("test1", "provenance.json"), _comparison("test3", "provenance.json")
    head = findings.baseline_findings(t1, t3, p1, p3)
    assert f"{t1['legs']} legs × {len(t1['seeds'])} seeds" in head
    assert f"`python -m experiments results --only {p1['name']} {p3['name']}`" in head
    details = findings.baseline_details(t1, t3, laser=(0.4, 0.5))
    k, n = _held(t1, "biased+sensor", "ekf/plain")
    if k < n:
        assert f"the set misses at {n - k} of {n}." in details
    docs = findings.baseline_comparison(t1, t3, p1, p3)
    k, n = _held(t3, "biased", "ekf/plain")
    if k < n:
        assert f"held it at {100 * k / n:.0f} % of waypoints under the biased odometry" in docs
    area = sum(r["mean_set_area"] for r in _runs(t3, "uniform", "c_estimator")) / len(t3["seeds"])
    assert f"mean set area is {area:,.0f} in² with the prior" in details


def test_the_baseline_prose_follows_the_numbers_it_is_made_of() -> None:
    t1, t3, p1, p3 = _pair()
    total = sum(_held(d, n, "c_estimator")[1] for d in (t1, t3) for n in d["baselines"])
    head = findings.baseline_findings(t1, t3, p1, p3)
    docs = findings.baseline_comparison(t1, t3, p1, p3)
    details = findings.baseline_details(t1, t3, laser=(0.4, 0.5))
    assert "held the true pose at every waypoint of every run" in head
    assert f"In all {total:,} waypoint checks" in docs
    assert "changes none of these figures" in details
    assert "changed none of its figures on either path" in docs

    a1, a3 = copy.deepcopy(t1), copy.deepcopy(t3)
    row = _runs(a3, "adversarial", "c_estimator")[0]
    row["inside"] = row["with_set"] - 5  # containment 1.0 → below
    row["containment"] = row["inside"] / row["with_set"]
    _runs(a3, "adversarial", "ekf/prior")[0]["inside"] -= 1  # the prior changes the EKF's figure
    for r in _runs(a1, "uniform", "mcl"):
        r["mean_estimate_ms"] = 99.0  # every run slow: the median is 99
    n = _held(a3, "adversarial", "c_estimator")[1]
    head = findings.baseline_findings(a1, a3, p1, p3)
    assert "held the true pose at every waypoint" not in head
    assert (f"missed the true pose at 5 of the {total:,} waypoints (5 of {n} on path a under the "
            "adversary)") in head
    docs = findings.baseline_comparison(a1, a3, p1, p3)
    assert "In all" not in docs and f"In 5 of the {total:,} waypoint checks" in docs
    assert "changed none of its figures" not in docs
    details = findings.baseline_details(a1, a3, laser=(0.3, 0.45))
    assert "changes none of these figures" not in details
    assert "path a under the adversary" in details
    assert "–99.0 ms" in details
    assert "laser range bias of 0.3 in, inside the declared 0.45 in" in details

    # the EKF holds the truth on path b with the laser bias; the particle filter never misses
    b1, b3 = copy.deepcopy(t1), copy.deepcopy(t3)
    for d in (b1, b3):
        _hold_everywhere(d, "mcl")
    for r in _runs(b1, "biased+sensor", "ekf/plain"):
        r["inside"] = r["with_set"]
    details = findings.baseline_details(b1, b3, laser=(0.4, 0.5))
    assert "still holds the truth at every waypoint" in details and "misses at" not in details
    assert "held the truth at every waypoint on both paths" in details
    assert "It weighs raw beams" not in details
    docs = findings.baseline_comparison(b1, b3, p1, p3)
    assert "The particle filter's hull held it at every waypoint on both paths" in docs

    # the particle filter misses only under the adversary, on path a only
    for r in _runs(b3, "adversarial", "mcl"):
        r["inside"] = r["with_set"] - 1
    details = findings.baseline_details(b1, b3, laser=(0.4, 0.5))
    assert "misses under adversarial errors (it holds the truth at 100 % of waypoints on path b" \
        in details

    # without its prior the C-estimator's set is hardly larger
    c3 = copy.deepcopy(t3)
    prior = _runs(c3, "uniform", "c_estimator")
    for r, q in zip(_runs(c3, "uniform", "c_estimator/plain"), prior, strict=True):
        r["mean_set_area"] = q["mean_set_area"] * 1.2
    details = findings.baseline_details(t1, c3, laser=(0.4, 0.5))
    assert "it matters little for the C-estimator itself" in details
    for r, q in zip(_runs(c3, "uniform", "c_estimator/plain"), prior, strict=True):
        r["mean_set_area"] = q["mean_set_area"] * 80
    details = findings.baseline_details(t1, c3, laser=(0.4, 0.5))
    assert "it matters for the C-estimator itself" in details


def test_regenerating_either_comparison_refreshes_the_blocks_quoting_both(
        tmp_path: Path) -> None:
    """A block quoting ``compare/test1`` and ``compare/test3`` follows a new ``compare/test3``."""
    (tmp_path / "docs").mkdir()
    for page in {b.page for b in BLOCKS}:
        shutil.copy(ROOT / page, tmp_path / page)
    made = tmp_path / "results"
    for name in ("test1", "test3"):
        shutil.copytree(SHIPPED / "compare" / name, made / "compare" / name)
    data = _comparison("test3")
    for r in _runs(data, "adversarial", "c_estimator"):
        r["inside"] = r["with_set"] - 1
    (made / "compare" / "test3" / "comparison.json").write_text(json.dumps(data),
                                                                encoding="utf-8")
    assert fill_blocks(tmp_path, made, only=["robustness"]) == []
    changed = fill_blocks(tmp_path, made, only=["compare/test3"])
    assert sorted(changed) == sorted([tmp_path / "README.md", tmp_path / "docs" / "robustness.md"])
    readme = (tmp_path / "README.md").read_text(encoding="utf-8")
    assert "held the true pose at every waypoint of every run" not in readme
    assert "The C-estimator's set missed the true pose at" in readme
    quoting = [b for b in BLOCKS if "compare/test3" in b.results]
    assert {b.name for b in quoting} == {"baseline-findings", "baseline-details",
                                         "baseline-comparison"}
    for block in quoting:
        page = (tmp_path / block.page).read_text(encoding="utf-8")
        assert current_block(page, block) == shipped_block(block, made)
    shutil.rmtree(made / "compare" / "test1")  # no block is made without every file it quotes
    shutil.copy(ROOT / "README.md", tmp_path / "README.md")
    assert fill_blocks(tmp_path, made, only=["compare/test3"]) == []


def test_regenerating_compare_test3_rewrites_the_baseline_prose(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """``results --only compare/test3`` rewrites the blocks that quote it beside compare/test1."""
    monkeypatch.setenv("PYTHONPATH", os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH",
                                                                                   "")]))
    checkout = tmp_path / "checkout"
    (checkout / "docs" / "results" / "compare").mkdir(parents=True)
    for page in {b.page for b in BLOCKS}:
        shutil.copy(ROOT / page, checkout / page)
    shutil.copytree(SHIPPED / "compare" / "test1", checkout / "docs" / "results" / "compare" /
                    "test1")
    source = tmp_path / "made"
    source.mkdir()
    data = _comparison("test3")
    for r in _runs(data, "biased", "ekf/plain"):
        r["inside"] = r["with_set"] // 2
    k, n = _held(data, "biased", "ekf/plain")
    (source / "comparison.json").write_text(json.dumps(data), encoding="utf-8")
    copy_cmd = ("-c", "import shutil, sys; shutil.copytree(sys.argv[1], sys.argv[2], "
                "dirs_exist_ok=True)", str(source), "{out}")
    monkeypatch.setattr(results, "RESULTS", (results.ResultSpec("compare/test3", copy_cmd, 5,
                                                                "comparison"),))
    said: list[str] = []
    results.regenerate(checkout / "docs" / "results", only=["compare/test3"], say=said.append)
    doc = " ".join((checkout / "docs" / "robustness.md").read_text(encoding="utf-8").split())
    assert f"held it at {100 * k / n:.0f} % of waypoints under the biased odometry" in doc
    for block in BLOCKS:
        if "compare/test3" in block.results:
            page = (checkout / block.page).read_text(encoding="utf-8")
            assert current_block(page, block) == shipped_block(block, checkout / "docs" /
                                                               "results")
    assert any("robustness.md" in line for line in said), said
