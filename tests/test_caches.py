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
        tmp_path / "numba")


def test_numba_cache_dir_env_is_honoured(tmp_path, monkeypatch):
    import numba.core.config as numba_config

    from setfusion._numba import configure_numba_cache

    monkeypatch.setattr(numba_config, "CACHE_DIR", numba_config.CACHE_DIR)
    monkeypatch.setenv("SETFUSION_CACHE", str(tmp_path / "root"))
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path / "mine"))
    assert configure_numba_cache() == str(tmp_path / "mine")
    assert numba_config.CACHE_DIR == str(tmp_path / "mine")
    monkeypatch.setenv("NUMBA_CACHE_DIR", "")  # empty: unset, the default beside the field cache
    assert configure_numba_cache() == str(tmp_path / "root" / "numba")
    assert numba_config.CACHE_DIR == str(tmp_path / "root" / "numba")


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
