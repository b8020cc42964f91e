"""The docs index lists every page of ``docs/``, and README links the index and the theory."""

from __future__ import annotations

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_the_index_lists_every_page_and_every_results_folder():
    index = (ROOT / "docs" / "index.md").read_text(encoding="utf-8")
    linked = set(re.findall(r"\]\(([^)]+)\)", index))
    pages = {p.name for p in (ROOT / "docs").glob("*.md")} - {"index.md"}
    assert pages and pages <= linked, sorted(pages - linked)
    assert all((ROOT / "docs" / link).exists() for link in linked), linked
    for folder in (ROOT / "docs" / "results").iterdir():
        if folder.is_dir():
            assert f"`{folder.name}/`" in index, folder.name


def test_readme_links_the_index_theory_and_rounding_and_is_not_a_timing_log():
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    for page in ("docs/index.md", "docs/theory.md", "docs/rounding.md"):
        assert f"]({page})" in readme, page
    assert not re.search(r"measured at [0-9a-f]{7}", readme)
    assert readme.count("## Timings") == 1
