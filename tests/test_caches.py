"""numba's cache directory, cache sizes and clearing (setfusion.caches, the cache command)."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

from experiments.cli import main
from setfusion import caches

ROOT = Path(__file__).resolve().parents[1]


def _numba_dir_in_fresh_interpreter(env_extra: dict[str, str]) -> str:
    env = {k: v for k, v in os.environ.items() if k not in ("NUMBA_CACHE_DIR", "SETFUSION_CACHE")}
    env.update(env_extra, PYTHONPATH=str(ROOT))
    code = "import setfusion, numba.core.config as c; print(c.CACHE_DIR)"
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True,
                         check=True)
    return out.stdout.strip()


def test_numba_cache_goes_beside_the_field_cache(tmp_path):
    assert _numba_dir_in_fresh_interpreter({"SETFUSION_CACHE": str(tmp_path)}) == str(
        tmp_path / "numba" / caches.kernel_code_tag())


def test_a_child_process_keeps_its_parents_folder(tmp_path):
    """The variable a process sets is its children's: they do not nest another folder in it."""
    tagged = str(tmp_path / "numba" / caches.kernel_code_tag())
    assert _numba_dir_in_fresh_interpreter({"NUMBA_CACHE_DIR": tagged}) == tagged


def test_each_version_of_the_kernels_source_has_its_own_folder(tmp_path, monkeypatch):
    """Copies of the packages differing by one byte get different tags; equal copies the same."""
    import shutil

    for name in ("a", "b"):
        for pkg in caches.KERNEL_PACKAGES:
            shutil.copytree(ROOT / pkg, tmp_path / name / pkg,
                            ignore=shutil.ignore_patterns("__pycache__"))
    edited = tmp_path / "b" / "planning" / "field.py"
    edited.write_bytes(edited.read_bytes() + b"\n")
    tags = []
    for name in ("a", "b"):
        monkeypatch.setattr(caches, "__file__", str(tmp_path / name / "setfusion" / "caches.py"))
        tags.append(caches.kernel_code_tag())
    monkeypatch.undo()
    assert tags[0] == caches.kernel_code_tag() != tags[1]
    assert all(t.startswith("code-") and len(t) == 21 for t in tags)


def test_numba_cache_dir_env_is_honoured(tmp_path, monkeypatch):
    import numba.core.config as numba_config

    from setfusion._numba import configure_numba_cache

    monkeypatch.setattr(numba_config, "CACHE_DIR", numba_config.CACHE_DIR)
    monkeypatch.setenv("SETFUSION_CACHE", str(tmp_path / "root"))
    tag = caches.kernel_code_tag()
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path / "mine"))
    assert configure_numba_cache() == str(tmp_path / "mine" / tag)
    assert numba_config.CACHE_DIR == str(tmp_path / "mine" / tag)
    assert caches.numba_cache_dir() == tmp_path / "mine"  # the root, for cache and --clear
    monkeypatch.setenv("NUMBA_CACHE_DIR", "")  # empty: unset, the default beside the field cache
    assert configure_numba_cache() == str(tmp_path / "root" / "numba" / tag)
    assert numba_config.CACHE_DIR == str(tmp_path / "root" / "numba" / tag)


def test_usage_and_clear(tmp_path, monkeypatch, capsys):
    monkeypatch.setenv("SETFUSION_CACHE", str(tmp_path))
    monkeypatch.delenv("NUMBA_CACHE_DIR", raising=False)
    (tmp_path / "ab.npz").write_bytes(b"x" * 1000)
    (tmp_path / "keep.txt").write_bytes(b"y" * 10)
    nd = tmp_path / "numba" / "world_1"
    nd.mkdir(parents=True)
    (nd / "k.nbi").write_bytes(b"z" * 100)
    (nd / "k.nbc").write_bytes(b"z" * 200)
    u = caches.cache_usage()
    assert (u.field_bytes, u.field_files, u.numba_bytes, u.numba_files) == (1010, 2, 300, 2)
    assert main(["cache"]) == 0
    out = capsys.readouterr().out
    assert "field cache:" in out and "1010 B" in out and "300 B" in out
    assert main(["cache", "--clear"]) == 0
    after = caches.cache_usage()
    assert (after.field_bytes, after.numba_bytes) == (10, 0)  # only cache files removed
    assert (tmp_path / "keep.txt").exists()
