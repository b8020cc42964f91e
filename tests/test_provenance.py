"""Provenance: the code digest of the package source, the git commit, the refusal of other code."""

from __future__ import annotations

import hashlib
import subprocess
from pathlib import Path

import pytest

import experiments.provenance as provenance
from experiments.provenance import ResumeError, check_code, code_digest, git_commit

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture
def fake_packages(tmp_path, monkeypatch):
    """Three tiny packages in ``tmp_path`` standing for setfusion, planning and experiments."""
    files = {"setfusion/__init__.py": b"x = 1\n", "setfusion/world/maps/a.yaml": b"a: 1\n",
             "planning/k.json": b"{}", "experiments/__init__.py": b"",
             "experiments/notes.txt": b"not source", "setfusion/__pycache__/m.py": b"cache"}
    for rel, data in files.items():
        (tmp_path / rel).parent.mkdir(parents=True, exist_ok=True)
        (tmp_path / rel).write_bytes(data)
    monkeypatch.setattr(provenance, "_package_dir", lambda name: tmp_path / name)
    code_digest.cache_clear()
    git_commit.cache_clear()
    yield tmp_path
    code_digest.cache_clear()
    git_commit.cache_clear()


def _oracle(root: Path, rels: list[str]) -> str:
    h = hashlib.sha256()
    for rel in sorted(rels):
        data = (root / rel).read_bytes()
        h.update(f"{rel}\0{len(data)}\0".encode() + data)
    return h.hexdigest()


def test_the_digest_covers_the_sorted_source_files_and_nothing_else(fake_packages):
    root = fake_packages
    sources = ["experiments/__init__.py", "planning/k.json", "setfusion/__init__.py",
               "setfusion/world/maps/a.yaml"]
    assert code_digest() == _oracle(root, sources)
    (root / "experiments/notes.txt").write_text("changed")  # not source: the same digest
    code_digest.cache_clear()
    assert code_digest() == _oracle(root, sources)
    (root / "planning/k.json").write_bytes(b"{ }")  # one byte more in a source file
    code_digest.cache_clear()
    changed = code_digest()
    assert changed == _oracle(root, sources)
    (root / "planning/k.json").rename(root / "planning/l.json")  # a renamed file
    code_digest.cache_clear()
    assert code_digest() == _oracle(root, [*sources[:1], "planning/l.json", *sources[2:]])
    assert code_digest() != changed


def test_the_digest_is_computed_once_per_process(fake_packages):
    first = code_digest()
    (fake_packages / "setfusion/__init__.py").write_text("x = 2\n")
    assert code_digest() == first  # cached: what this process was started with


def test_outside_a_git_checkout_there_is_no_commit(fake_packages):
    assert git_commit() is None
    assert provenance.provenance() == {"commit": None, "code_digest": code_digest()}


def test_the_commit_is_the_checkouts_with_its_dirty_flag():
    git_commit.cache_clear()
    top = subprocess.run(["git", "-C", str(ROOT), "rev-parse", "--show-toplevel"],
                         capture_output=True, text=True, check=False)
    if top.returncode != 0 or Path(top.stdout.strip()).resolve() != ROOT:
        assert git_commit() is None  # an installed copy, not a checkout
        return
    head = subprocess.run(["git", "-C", str(ROOT), "rev-parse", "HEAD"], capture_output=True,
                          text=True, check=True).stdout.strip()
    status = subprocess.run(["git", "-C", str(ROOT), "status", "--porcelain",
                             "--untracked-files=no", "--", "setfusion", "planning",
                             "experiments", "pyproject.toml"], capture_output=True, text=True,
                            check=True).stdout
    assert git_commit() == {"sha": head, "dirty": bool(status.strip())}


def test_dirty_means_the_code_differs_not_the_results(fake_packages):
    """A changed result or doc leaves the flag clean; a changed package or pyproject sets it."""
    root = fake_packages
    (root / "docs").mkdir()
    (root / "docs" / "result.json").write_text("{}")
    (root / "pyproject.toml").write_text("[project]\n")
    git = ["git", "-C", str(root), "-c", "user.email=t@t", "-c", "user.name=t"]
    for args in (["init", "-q"], ["add", "-A"], ["commit", "-qm", "c"]):
        subprocess.run([*git, *args], check=True, capture_output=True)
    assert git_commit()["dirty"] is False
    (root / "docs" / "result.json").write_text('{"new": 1}')
    git_commit.cache_clear()
    assert git_commit()["dirty"] is False  # a regenerated result is not a code change
    (root / "pyproject.toml").write_text("[project]\nname = 'x'\n")
    git_commit.cache_clear()
    assert git_commit()["dirty"] is True
    subprocess.run([*git, "checkout", "-q", "--", "pyproject.toml"], check=True)
    (root / "planning" / "k.json").write_text('{"k": 2}')
    git_commit.cache_clear()
    assert git_commit()["dirty"] is True


def test_the_real_digest_reads_the_imported_packages():
    code_digest.cache_clear()
    rels = [f"{pkg}/{p.relative_to(ROOT / pkg).as_posix()}"
            for pkg in ("setfusion", "planning", "experiments")
            for p in (ROOT / pkg).rglob("*")
            if p.suffix in (".py", ".yaml", ".json") and "__pycache__" not in p.parts]
    assert code_digest() == _oracle(ROOT, rels)


def test_other_code_is_refused_in_one_line_naming_both_digests():
    check_code(code_digest(), "j.jsonl")  # this code: accepted
    with pytest.raises(ResumeError) as info:
        check_code("0" * 64, "runs/x/j.jsonl", "test1")
    msg = str(info.value)
    assert msg == (f"test1: --resume: runs/x/j.jsonl: written by other code (code digest "
                   f"{'0' * 64}, this code is {code_digest()}); run without --resume, or "
                   f"with another --out")
    with pytest.raises(ResumeError, match="code digest None"):
        check_code(None, "old.jsonl")  # a journal of code before provenance
