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
