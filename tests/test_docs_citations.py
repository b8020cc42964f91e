"""The code cites only the repository: its own ``docs/`` sections, which must exist.

Two checks over the source, tests, benchmarks and docs: no citation of material outside the
repository (project notes, internal tags, issue numbers), and every ``docs/<file>.md``,
"<section>" reference names a heading that the file has (a prefix of it, since references
shorten long headings).
"""

from __future__ import annotations

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SOURCES = [p for d in ("setfusion", "planning", "experiments", "tests", "benchmarks", "docs")
           for p in (ROOT / d).rglob("*") if p.suffix in {".py", ".md", ".yaml"}]
SOURCES.append(ROOT / "README.md")
THIS = Path(__file__).resolve()

OUTSIDE = re.compile(r"shared/notes|notes\s+§|fusion-math\.md|\(H\d\)|\bissue\s+#?\d")
# ``docs/theory.md``, "Maintenance"  /  docs/theory.md, section "The gate"
REFERENCE = re.compile(r"docs/(\w+)\.md`{0,2},?\s+(?:section\s+)?\"([^\"]+)\"")


def _flat(text: str) -> str:
    """Join wrapped lines: newline, indentation and comment markers become one space."""
    return re.sub(r"\s*\n\s*(?:#\s*)?", " ", text)


def test_no_citation_outside_the_repository() -> None:
    found = []
    for path in SOURCES:
        if path.resolve() == THIS:
            continue
        for k, line in enumerate(path.read_text(encoding="utf-8").splitlines(), 1):
            if OUTSIDE.search(line):
                found.append(f"{path.relative_to(ROOT)}:{k}: {line.strip()}")
    assert not found, "\n".join(found)


def test_every_docs_section_reference_exists() -> None:
    headings: dict[str, list[str]] = {}
    for doc in (ROOT / "docs").glob("*.md"):
        headings[doc.stem] = [re.sub(r"^#+\s*", "", h) for h in
                              doc.read_text(encoding="utf-8").splitlines() if h.startswith("#")]
    checked, missing = 0, []
    for path in SOURCES:
        for doc, section in REFERENCE.findall(_flat(path.read_text(encoding="utf-8"))):
            checked += 1
            names = headings.get(doc)
            if names is None or not any(h.startswith(section.rstrip(".,; ")) for h in names):
                missing.append(f"{path.relative_to(ROOT)}: docs/{doc}.md \"{section}\"")
    assert checked >= 20  # the pattern still finds the references the code makes
    assert not missing, "\n".join(missing)


def test_every_literature_tag_is_in_the_reference_list() -> None:
    theory = (ROOT / "docs" / "theory.md").read_text(encoding="utf-8")
    listed = set(re.findall(r"^\* \[([A-Z][A-Za-z]*\d\d)\]", theory, flags=re.M))
    listed |= set(re.findall(r"; \[([A-Z][A-Za-z]*\d\d)\]", theory))  # two works on one line
    used = {tag for path in SOURCES if path.suffix == ".py"
            for tag in re.findall(r"\[([A-Z][A-Za-z]*\d\d)\]", path.read_text(encoding="utf-8"))}
    assert {"BGT81", "Tod82", "BV04"} <= used  # the pattern still finds the tags the code uses
    assert used <= listed, f"tags without an entry in docs/theory.md, References: {used - listed}"
