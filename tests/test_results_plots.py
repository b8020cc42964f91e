"""The shipped results' figures: drawn from the result files, with Wilson intervals."""

from __future__ import annotations

import json
import math
import shutil
from pathlib import Path

import matplotlib
import pytest

matplotlib.use("Agg")

from experiments.results_plots import (  # noqa: E402
    CERTIFIED_FIGURE,
    CONTAINMENT_FIGURE,
    containment_counts,
    wilson_interval,
    write_figures,
)
from setfusion.errors import ConfigError  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
SHIPPED = ROOT / "docs" / "results"


def test_wilson_interval_matches_a_hand_computed_value() -> None:
    # k = 224, n = 245 (mcl, biased, test 1), z = 1.96: p̃ = (224 + 1.9208)/248.8416
    z = 1.96
    centre = (224 + z * z / 2) / (245 + z * z)
    half = z * math.sqrt(224 * 21 / 245 + z * z / 4) / (245 + z * z)
    lo, hi = wilson_interval(224, 245, z=z)
    assert lo == pytest.approx(centre - half, abs=1e-12)
    assert hi == pytest.approx(centre + half, abs=1e-12)
    assert (round(lo, 4), round(hi, 4)) == (0.8725, 0.9433)
    lo0, hi0 = wilson_interval(0, 10)
    assert lo0 == 0.0 and hi0 == pytest.approx(0.2775, abs=1e-4)
    assert wilson_interval(10, 10)[1] == pytest.approx(1.0)
    with pytest.raises(ConfigError, match="n:"):
        wilson_interval(0, 0)
    with pytest.raises(ConfigError, match="k:"):
        wilson_interval(5, 4)


def test_figures_are_written_from_a_result_folder_alone(tmp_path: Path) -> None:
    (tmp_path / "certified").mkdir()
    shutil.copy(SHIPPED / "certified" / "certified.json", tmp_path / "certified")
    for cfg in ("test1", "test3"):
        (tmp_path / "compare" / cfg).mkdir(parents=True)
        shutil.copy(SHIPPED / "compare" / cfg / "comparison.json", tmp_path / "compare" / cfg)
    paths = write_figures(tmp_path)
    assert paths == [tmp_path / "certified" / CERTIFIED_FIGURE,
                     tmp_path / "compare" / "test1" / CONTAINMENT_FIGURE,
                     tmp_path / "compare" / "test3" / CONTAINMENT_FIGURE]
    for p in paths:
        assert p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert write_figures(tmp_path / "empty") == []


def test_containment_counts_sum_the_seeds_of_comparison_json() -> None:
    data = json.loads((SHIPPED / "compare" / "test1" / "comparison.json").read_text())
    counts = containment_counts(data)
    rows = data["baselines"]["biased"]["mcl"]
    assert counts["biased"]["mcl"] == (sum(r["inside"] for r in rows.values()),
                                       sum(r["with_set"] for r in rows.values()))


def test_the_shipped_folders_hold_their_figures() -> None:
    assert (SHIPPED / "certified" / CERTIFIED_FIGURE).is_file()
    for cfg in ("test1", "test3"):
        assert (SHIPPED / "compare" / cfg / CONTAINMENT_FIGURE).is_file()
