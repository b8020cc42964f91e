"""Accuracy comparison: function, tables, ``python -m experiments fusion-compare`` and plots."""

from __future__ import annotations

import csv
import io
import json
import math
import statistics
import subprocess
import sys

import numpy as np
import pytest

from experiments.cli import EXIT_CONFIG, main
from experiments.fusion_plots import plot_ratio_distributions
from setfusion import FusionStatus
from setfusion.comparison import compare_methods, random_cases
from setfusion.fusion.api import fuse
from setfusion.fusion.reference import reference_problems
from setfusion.plotting import plot_case_geometry, sample_region


@pytest.fixture(scope="module")
def table():  # type: ignore[no-untyped-def]
    return compare_methods(random_cases(41, 3, [1, 3]))


def test_rows_and_ratios(table) -> None:  # type: ignore[no-untyped-def]
    assert len(table.rows) == 6 * 3
    for r in table.rows:
        assert r.status == "reduced" or r.status == "unchanged"
        if r.method == "exact":
            assert r.ratio == pytest.approx(1.0, abs=1e-12)
            assert r.cert_gap < 1e-6
        elif r.n_strips == 1:
            assert r.ratio == pytest.approx(1.0, rel=1e-6)  # all exact for one strip
        else:
            gap = next(x.cert_gap for x in table.rows if x.case == r.case and x.method == "exact")
            assert r.ratio >= 1.0 - gap  # nothing beats the certified optimum
        # the area in the row is the area of the fused ellipse
        case = next(c for c in random_cases(41, 3, [1, 3]) if c.name == r.case)
        assert r.area == pytest.approx(fuse(case.ellipsoid, case.strips, method=r.method).volume,
                                       rel=1e-6)


def test_summary_statistics_match_rows(table) -> None:  # type: ignore[no-untyped-def]
    for s in table.summary:
        ratios = [r.ratio for r in table.rows if r.method == s.method and r.n_strips == s.n_strips]
        assert s.count == len(ratios) == 3
        assert s.mean_ratio == pytest.approx(statistics.fmean(ratios))
        assert s.median_ratio == pytest.approx(statistics.median(ratios))
        assert s.max_ratio == pytest.approx(max(ratios))
    assert {(s.method, s.n_strips) for s in table.summary} == {
        (m, M) for m in ("closed_form", "sdp", "exact") for M in (1, 3)}


def test_csv_and_markdown(table) -> None:  # type: ignore[no-untyped-def]
    rows = list(csv.DictReader(io.StringIO(table.to_csv())))
    assert len(rows) == len(table.rows)
    assert float(rows[0]["area"]) == pytest.approx(table.rows[0].area)
    md = table.summary_markdown().splitlines()
    assert md[0].startswith("| method | M |") and len(md) == 2 + len(table.summary)
    assert "random_s41_M3_0" in table.rows_markdown()


def test_reference_problems_in_the_comparison() -> None:
    refs = reference_problems()
    t = compare_methods(refs, warmup=False)
    by = {(r.case, r.method): r for r in t.rows}
    for p in refs:
        for m in ("sdp", "exact"):
            assert by[(p.name, m)].status == p.expected_status.value
        if p.expected_area is not None and p.expected_status is FusionStatus.REDUCED:
            assert by[(p.name, "exact")].area == pytest.approx(p.expected_area, rel=2e-8)
        if p.expected_status is FusionStatus.EMPTY:
            assert math.isnan(by[(p.name, "exact")].ratio)


def test_bad_method_and_baseline() -> None:
    with pytest.raises(ValueError, match="methods"):
        compare_methods(random_cases(0, 1, [1]), ("closed_form", "magic", "exact"))
    with pytest.raises(ValueError, match="baseline"):
        compare_methods(random_cases(0, 1, [1]), ("closed_form",))


def test_random_cases_are_seeded_and_nonempty() -> None:
    a = random_cases(5, 4, [2, 3])
    b = random_cases(5, 4, [2, 3])
    c = random_cases(6, 4, [2, 3])
    assert [x.name for x in a] == [x.name for x in b]
    for x, y in zip(a, b, strict=True):
        assert np.array_equal(x.ellipsoid.shape, y.ellipsoid.shape)
        assert all(np.array_equal(s.normal, t.normal) and s.lo == t.lo
                   for s, t in zip(x.strips, y.strips, strict=True))
    assert not np.array_equal(a[0].ellipsoid.shape, c[0].ellipsoid.shape)
    for x in a:  # built around a common point: never empty
        assert len(sample_region(x, 20000)) > 0


def test_command_line_writes_everything(tmp_path, capsys) -> None:  # type: ignore[no-untyped-def]
    out = tmp_path / "cmp"
    assert main(["fusion-compare", "--seed", "3", "--cases", "2", "--strips", "1", "2",
                 "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "| method | M |" in printed and "Reference problems" in printed
    for name in ("table.md", "table.csv", "results.json", "ratios.png", "geometry.png"):
        assert (out / name).stat().st_size > 0, name
    res = json.loads((out / "results.json").read_text())
    assert res["seed"] == 3 and res["arguments"]["strips"] == [1, 2]
    assert res["arguments"]["cases"] == 2
    assert "cvxpy" in res["versions"] and "numpy" in res["versions"]
    assert len(res["random"]["rows"]) == 2 * 2 * 3
    assert main(["fusion-compare", "--strips", "0", "--out", str(out)]) == EXIT_CONFIG
    assert "--strips: expected integers >= 1, found [0]" in capsys.readouterr().err
    assert main(["fusion-compare", "--methods", "sdp", "--out", str(out)]) == EXIT_CONFIG
    assert "--methods: expected 'exact' among them" in capsys.readouterr().err


def test_module_entry_point(tmp_path) -> None:  # type: ignore[no-untyped-def]
    out = tmp_path / "m"
    proc = subprocess.run(
        [sys.executable, "-m", "experiments", "fusion-compare", "--cases", "1", "--strips", "2",
         "--no-reference", "--no-plots", "--out", str(out)],
        capture_output=True, text=True, check=False, timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert "| sdp | 2 |" in proc.stdout
    assert (out / "table.csv").exists() and not (out / "ratios.png").exists()


def test_console_script_runs_the_subcommand(tmp_path, monkeypatch, capsys) -> None:  # type: ignore[no-untyped-def]
    from experiments.cli import fusion_compare_main

    out = tmp_path / "s"
    monkeypatch.setattr(sys, "argv", ["setfusion-compare", "--cases", "1", "--strips", "1",
                                      "--no-reference", "--no-plots", "--out", str(out)])
    assert fusion_compare_main() == 0
    assert "| closed_form | 1 |" in capsys.readouterr().out
    assert json.loads((out / "results.json").read_text())["arguments"]["strips"] == [1]


def test_plots(table) -> None:  # type: ignore[no-untyped-def]
    ax = plot_ratio_distributions(table)
    labels = [t.get_text() for t in ax.get_legend().get_texts()]
    assert labels == ["closed_form", "sdp"]
    case = random_cases(41, 3, [1, 3])[4]
    res = {m: table.results[(case.name, m)] for m in table.methods}
    fig = plot_case_geometry(case, res, n_samples=2000)
    labels = [t.get_text() for t in fig.axes[0].get_legend().get_texts()]
    assert labels[:2] == ["prior", "true region"]
    assert sum(lab.startswith(("closed_form", "sdp", "exact")) for lab in labels) == 3
