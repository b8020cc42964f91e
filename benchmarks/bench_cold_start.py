"""Benchmark: the cold start of ``python -m experiments paper`` against the same command warm.

Run: ``python benchmarks/bench_cold_start.py`` (a few minutes). Prints

* the wall time of ``python -m experiments paper --out DIR --no-progress`` in a fresh
  environment: empty numba and field caches (``$SETFUSION_CACHE`` and ``$XDG_CACHE_HOME``
  pointed at a new temporary directory, ``$NUMBA_CACHE_DIR`` removed, so that both caches
  live in it) — the cold run, which compiles every kernel and computes the fields;
* the same command again in the same environment — the warm run, which loads both caches;
* the ratio cold/warm (target ≤ 2), of the wall times and of the CPU times (user + system of
  the child: on a shared, loaded machine the wall times of the two runs see different loads,
  the CPU times much less so).

``--top N`` also lists the N functions with the most numba compile time in the cold run: the run
is then made through :func:`experiments.cli.main` in a child process with a listener on numba's
``numba:compile`` event (self time: a function's compile time less that of the functions it
compiled on the way; a kernel compiled for two signatures counts twice). ``--legs`` and
``--no-figures`` are passed through, for a shorter run. Each run writes to its own output
directory; ``--keep`` keeps the temporary directory.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

_ROOT = Path(__file__).resolve().parent.parent


def _profile_child(report: Path, argv: list[str]) -> int:
    """Run ``experiments.cli.main(argv)`` and write the compile self times to ``report``."""
    import numba.core.event as ev  # after the environment is set: a fresh cache

    stack: list[list[float]] = []  # [start, time spent compiling callees]
    self_time: dict[str, float] = {}
    count: dict[str, int] = {}

    class _Compile(ev.Listener):
        def on_start(self, event: ev.Event) -> None:
            stack.append([time.perf_counter(), 0.0])

        def on_end(self, event: ev.Event) -> None:
            t0, inner = stack.pop()
            total = time.perf_counter() - t0
            if stack:
                stack[-1][1] += total
            disp = event.data["dispatcher"]
            name = f"{disp.py_func.__module__}.{disp.py_func.__qualname__}"
            self_time[name] = self_time.get(name, 0.0) + total - inner
            count[name] = count.get(name, 0) + 1

    ev.register("numba:compile", _Compile())
    from experiments.cli import main

    try:
        code = main(argv)
    finally:
        report.write_text(json.dumps({"self": self_time, "count": count}))
    return int(code or 0)


def _run(env: dict[str, str], argv: list[str], profile: Path | None) -> tuple[float, float]:
    """Wall and CPU time (s, user + system) of one run of the paper command in a child."""
    if profile is None:
        cmd = [sys.executable, "-m", "experiments", *argv]
    else:
        cmd = [sys.executable, str(Path(__file__).resolve()), "--child", str(profile), *argv]
    r0 = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    proc = subprocess.run(cmd, env=env, cwd=_ROOT, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (r1.ru_utime - r0.ru_utime) + (r1.ru_stime - r0.ru_stime)
    if proc.returncode != 0:
        sys.exit(f"command failed ({proc.returncode}): {' '.join(cmd)}\n{proc.stderr[-3000:]}")
    return wall, cpu


def main() -> None:
    """Cold run, warm run, ratio (and optionally the compile profile of the cold run)."""
    if len(sys.argv) > 2 and sys.argv[1] == "--child":
        sys.exit(_profile_child(Path(sys.argv[2]), sys.argv[3:]))
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--top", type=int, default=0, help="list the N costliest compiles (cold)")
    ap.add_argument("--legs", type=int, default=None, help="legs per test (default: all)")
    ap.add_argument("--no-figures", action="store_true", help="pass --no-figures")
    ap.add_argument("--keep", action="store_true", help="keep the temporary directory")
    args = ap.parse_args()

    tmp = Path(tempfile.mkdtemp(prefix="bench-cold-"))
    env = {k: v for k, v in os.environ.items() if k != "NUMBA_CACHE_DIR"}
    env["SETFUSION_CACHE"] = str(tmp / "cache")  # field cache, and numba's in cache/numba
    env["XDG_CACHE_HOME"] = str(tmp / "xdg")  # anything else that caches per user
    env["PYTHONPATH"] = os.pathsep.join(filter(None, [str(_ROOT), env.get("PYTHONPATH")]))
    extra = [] if args.legs is None else ["--legs", str(args.legs)]
    extra += ["--no-figures"] if args.no_figures else []
    print(f"command: {sys.executable} -m experiments paper --out DIR --no-progress "
          f"{' '.join(extra)}".rstrip())
    print(f"caches: {tmp} (fresh); numba threads {os.environ.get('NUMBA_NUM_THREADS', 'default')}"
          f", {os.cpu_count()} cores")
    try:
        profile = tmp / "compile.json" if args.top else None
        cold = _run(env, ["paper", "--out", str(tmp / "cold"), "--no-progress", *extra], profile)
        numba_files = sum(1 for p in (tmp / "cache" / "numba").rglob("*") if p.is_file())
        warm = _run(env, ["paper", "--out", str(tmp / "warm"), "--no-progress", *extra], None)
        print("                       wall      CPU (user + system)")
        print(f"cold (empty caches)   {cold[0]:7.1f} s {cold[1]:7.1f} s   "
              f"({numba_files} numba cache files written)")
        print(f"warm (caches filled)  {warm[0]:7.1f} s {warm[1]:7.1f} s")
        print(f"cold / warm           {cold[0] / warm[0]:7.2f}   {cold[1] / warm[1]:7.2f}     "
              f"(target <= 2, wall)")
        if args.top and profile is not None:
            rep = json.loads(profile.read_text())
            total = sum(rep["self"].values())
            print(f"\nnumba compile time in the cold run: {total:.1f} s "
                  f"({len(rep['self'])} functions)")
            top = sorted(rep["self"].items(), key=lambda kv: -kv[1])[: args.top]
            for name, t in top:
                print(f"  {t:6.1f} s  x{rep['count'][name]:<2d} {name}")
    finally:
        if args.keep:
            print(f"kept {tmp}")
        else:
            shutil.rmtree(tmp, ignore_errors=True)


if __name__ == "__main__":
    main()
