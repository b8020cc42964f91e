"""The background compile of a first run and its manifest (setfusion.precompile, `compile`)."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from experiments.cli import main
from setfusion import precompile
from setfusion._numba import search_left
from setfusion.errors import ConfigError

ROOT = Path(__file__).resolve().parents[1]
STALE = ("the kernel manifest is stale: record it again with "
         "`python benchmarks/bench_cold_start.py --record`")


# ----------------------------------------------------------------------------- the manifest
def test_manifest_names_the_current_kernels_with_their_parameters():
    m = precompile.load_manifest()
    assert m.kernels and sorted(m.background) == list(range(len(m.kernels)))
    for k in m.kernels:
        disp = k.dispatcher()  # raises if renamed or removed
        assert len(k.args) == precompile.kernel_arity(k), f"{k.name}: {STALE}"
        for a in k.args:
            assert precompile.encode_type(precompile.decode_type(a)) == a
        assert all(i > m.kernels.index(k) for i in k.calls)  # callees start after their caller
        assert disp.py_func.__module__ + "." + disp.py_func.__qualname__ == k.name
    recorded = {k.name for k in m.kernels} | set(m.others)
    assert set(precompile.toolkit_kernels()) == recorded, STALE


def test_manifest_round_trips_and_bad_files_are_config_errors(tmp_path):
    m = precompile.load_manifest()
    p = tmp_path / "k.json"
    p.write_text(m.to_json(), encoding="utf-8")
    assert precompile.load_manifest(p) == m
    json.loads(m.to_json())  # plain JSON
    p.write_text('{"kernels": [}', encoding="utf-8")
    with pytest.raises(ConfigError, match="kernel manifest"):
        precompile.load_manifest(p)
    with pytest.raises(ConfigError, match="cannot read the argument type"):
        precompile.decode_type({"record": 1})
    with pytest.raises(ConfigError, match="unknown scalar type"):
        precompile.decode_type("float65")
    with pytest.raises(ConfigError, match="not a compiled kernel"):
        precompile.Kernel("setfusion.caches.cache_root", (), 0, 0).dispatcher()


def test_types_round_trip_through_their_json():
    from numba.core import types

    from setfusion.estimator.records import LineParams

    lp = types.BaseTuple.from_types([types.int64, types.float64], LineParams)
    for t in (types.float64, types.int8, types.boolean, types.Array(types.float64, 2, "C"),
              types.Array(types.int64, 1, "C", readonly=True), lp,
              types.UniTuple(types.float64, 3), types.Tuple((types.int64, types.boolean))):
        spec = precompile.encode_type(t)
        assert precompile.decode_type(json.loads(json.dumps(spec))) == t
    with pytest.raises(ConfigError, match="cannot record"):
        precompile.encode_type(types.unicode_type)


def test_recorder_sees_a_compilation_with_its_callee(tmp_path):
    from numba import njit

    inner = njit(lambda x: x + 1.0)
    outer = njit(lambda x: inner(x) * 2.0)
    with precompile.CompileRecorder(package=__name__) as rec:
        assert outer(1.0) == 4.0
    ks = rec.kernels()
    assert [k.name.rpartition(".")[2] for k in ks] == ["<lambda>", "<lambda>"]
    assert ks[0].calls == (1,) and ks[1].calls == () and ks[0].args == ("float64",)
    assert ks[0].start == 0.0 <= ks[1].start and all(k.seconds > 0 for k in ks)


def test_schedule_model():
    # a run that needs a (with callee b) at once, then c after 4 s of its own work
    ks = [precompile.Kernel("a", (), 0.0, 2.0, (1,)), precompile.Kernel("b", (), 0.0, 3.0),
          precompile.Kernel("c", (), 9.0, 4.0)]
    alone = precompile.simulate_cold_compile(ks, [], lead=1e9)
    assert alone == pytest.approx(13.0)  # 5 s, 4 s of work, 4 s
    # the background process takes c while the run compiles a and b: the run ends after its work
    assert precompile.simulate_cold_compile(ks, [2], lead=0.0) == pytest.approx(9.0)
    # b first: the run has started b, so the background process passes over it and takes c
    assert precompile.simulate_cold_compile(ks, [1, 2], lead=0.0) == pytest.approx(9.0)
    assert precompile.background_order(ks)[0] == 2


# ----------------------------------------------------------------------------- background
def _manifest(tmp_path: Path, kernels: list[precompile.Kernel]) -> Path:
    p = tmp_path / "kernels.json"
    p.write_text(precompile.Manifest(tuple(kernels), tuple(range(len(kernels)))).to_json(),
                 encoding="utf-8")
    return p


SEARCH_LEFT = precompile.Kernel("setfusion._numba.search_left",
                                ("array(float64, 1d, C)", "float64"), 0.0, 0.1)
MISSING = precompile.Kernel("setfusion.no_such_module.kernel", ("float64",), 0.0, 0.1)


@pytest.fixture
def cold_numba_cache(tmp_path, monkeypatch):
    cache = tmp_path / "numba"
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(cache))
    monkeypatch.setenv(precompile.ENV_VAR, "1")
    return cache


def test_background_compiles_into_the_cache_the_next_process_loads(tmp_path, cold_numba_cache,
                                                                  capfd):
    with precompile.background(_manifest(tmp_path, [MISSING, SEARCH_LEFT])) as proc:
        assert proc is not None
        assert proc.wait(timeout=120) == 1  # the missing kernel fails; the other is compiled
    assert capfd.readouterr() == ("", "")  # the child's output reaches no terminal
    assert list(cold_numba_cache.rglob("_numba.search_left-*.nbi"))
    code = ("import numpy as np; from setfusion._numba import search_left as f; "
            "assert f(np.arange(4.0), 2.5) == 3; print(f.stats.cache_hits)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True, env={**os.environ, "PYTHONPATH": str(ROOT)}).stdout
    assert "1" in out  # loaded, not compiled
    # now the cache holds a kernel: a later run starts no child
    with precompile.background(_manifest(tmp_path, [SEARCH_LEFT])) as proc:
        assert proc is None


def test_background_is_off_by_the_environment_variable(tmp_path, cold_numba_cache,
                                                       monkeypatch):
    monkeypatch.setenv(precompile.ENV_VAR, "0")
    assert not precompile.enabled()
    with precompile.background(_manifest(tmp_path, [SEARCH_LEFT]), force=True) as proc:
        assert proc is None
    assert not cold_numba_cache.exists()


def test_a_failing_child_fails_nothing_and_a_running_one_is_killed(tmp_path, cold_numba_cache,
                                                                   capfd):
    bad = tmp_path / "bad.json"
    bad.write_text("not json", encoding="utf-8")
    with precompile.background(bad) as proc:
        assert proc is not None
        assert proc.wait(timeout=120) == 1  # its traceback went nowhere
        assert search_left(np.arange(4.0), 2.5) == 3  # the run goes on
    with precompile.background() as proc:  # the shipped manifest: tens of seconds of work
        assert proc is not None
    assert proc.returncode == -signal.SIGKILL  # killed and reaped when the block ended
    assert capfd.readouterr() == ("", "")


def test_child_leaves_to_its_parent_what_it_compiles_and_stops_when_told(tmp_path,
                                                                         cold_numba_cache):
    manifest = _manifest(tmp_path, [MISSING, SEARCH_LEFT])
    proc = precompile.start_background(manifest)
    assert proc is not None and proc.stdin is not None
    proc.stdin.write(b"setfusion.no_such_module.kernel\nsetfusion._numba.search_left\n")
    proc.stdin.flush()  # before the child's first kernel: it passes over both
    assert proc.wait(timeout=120) == 0
    proc = precompile.start_background(manifest)
    assert proc is not None and proc.stdin is not None
    proc.stdin.close()  # the parent is done: the child stops before its first kernel
    assert proc.wait(timeout=120) == 0
    assert not list(cold_numba_cache.rglob("*.nbi"))  # compiled nothing


def _alive(pid: int) -> bool:
    """Whether ``pid`` runs (a zombie, exited but not yet reaped by its init, does not)."""
    import psutil  # a dependency of dask.distributed: portable, no /proc parsing

    try:
        return psutil.Process(pid).status() != psutil.STATUS_ZOMBIE
    except psutil.NoSuchProcess:
        return False


def test_child_exits_when_its_parent_is_killed(tmp_path, cold_numba_cache):
    code = ("import sys, time; from setfusion import precompile; "
            "p = precompile.start_background(); print(p.pid, flush=True); time.sleep(120)")
    parent = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, text=True,
                              env={**os.environ, "PYTHONPATH": str(ROOT)})
    assert parent.stdout is not None
    child = int(parent.stdout.readline())
    time.sleep(1.5)  # the child is compiling the shipped manifest (tens of seconds)
    assert _alive(child)
    parent.kill()
    parent.wait()
    deadline = time.monotonic() + 20
    while _alive(child) and time.monotonic() < deadline:
        time.sleep(0.1)
    assert not _alive(child)


def test_compile_command(tmp_path, monkeypatch, capsys):
    # in this process (whose numba cache was fixed when the kernels were decorated)
    monkeypatch.setattr(precompile, "MANIFEST", _manifest(tmp_path, [SEARCH_LEFT, MISSING]))
    monkeypatch.setenv(precompile.ENV_VAR, "0")
    assert main(["compile", "--no-progress"]) == 1  # one kernel is missing
    out, err = capsys.readouterr()
    assert "1/2 kernels compiled or loaded" in out
    assert "not compiled: setfusion.no_such_module.kernel: ConfigError" in err
    assert precompile.cached_kernels([SEARCH_LEFT, MISSING]) == 1
