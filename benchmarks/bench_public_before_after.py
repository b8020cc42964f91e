"""Benchmark: the public closed-form calls of an earlier revision against this tree, same run.

Run: ``python benchmarks/bench_public_before_after.py [--before REV] [--rounds 3]``
(about 1-2 min; the first round compiles the earlier revision's kernels into a temporary cache).

What a user calls, before and after outward rounding (default ``--before b42cc32``, the last
revision without it): the single 2-D ``parallel_cut(E, S)`` (a validated ``Ellipsoid`` and
``Strip`` in, a ``FusionResult`` out) and ``parallel_cut_batch`` on 100k 2-D rows, one numba
thread. The earlier revision's ``setfusion`` package is extracted with ``git archive`` into a
temporary folder; each side runs in its own child process (``PYTHONPATH`` pointing at its
package), and the sides alternate for ``--rounds`` rounds on the same seeded inputs, so that a
change of load hits both. Each figure is a child's best of 7 repeats; the best over the rounds
is compared. Goal (outward rounding): at most 10 % slower.

The kernels alone (the compiled 2-D cut, before and after, inside one process) are compared by
``bench_closed_form.py``, which also shows what the rounding costs inside today's loop.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tarfile
import tempfile
from io import BytesIO
from pathlib import Path
from typing import Any

REPO = Path(__file__).resolve().parents[1]
BENCH = Path(__file__).resolve().parent

# The child: times the public calls of whichever ``setfusion`` is first on its path.
CHILD = r"""
import json, sys, timeit
import numba
import numpy as np
numba.set_num_threads(1)
from setfusion import Ellipsoid, Strip
from setfusion.fusion import parallel_cut, parallel_cut_batch

sys.path.insert(0, sys.argv[1])  # benchmarks/: the shared seeded rows
from cut_rows import cut_rows

B = 100_000
C, P, A, lo, hi = cut_rows(np.random.default_rng(0), B)  # the inputs of bench_closed_form.py
E = Ellipsoid(C[0], P[0])
S = Strip(A[0], lo[0], hi[0])
r = parallel_cut(E, S)
assert r.status.name == "REDUCED", r.status
res = parallel_cut_batch(C, P, A, lo, hi, parallel=False)
single = min(timeit.repeat(lambda: parallel_cut(E, S), number=20000, repeat=7)) / 20000
batch = min(timeit.repeat(lambda: parallel_cut_batch(C, P, A, lo, hi, parallel=False),
                          number=3, repeat=7)) / 3
print(json.dumps({"single": single, "batch": batch,
                  "status": np.bincount(res.status, minlength=4).tolist()}))
"""


def extract(rev: str, dest: Path) -> Path:
    """The ``setfusion`` package of revision ``rev``, extracted below ``dest``."""
    blob = subprocess.run(["git", "-C", str(REPO), "archive", rev, "setfusion"], check=True,
                          capture_output=True).stdout
    with tarfile.open(fileobj=BytesIO(blob)) as tar:
        # the repository's own archive; the "data" filter where this Python has it (3.11.4+)
        tar.extractall(dest, **({"filter": "data"} if hasattr(tarfile, "data_filter") else {}))
    return dest


def child(path: Path, cache: Path) -> dict[str, Any]:
    """Run :data:`CHILD` with ``path`` first on ``PYTHONPATH`` and its own numba cache."""
    env = dict(os.environ, PYTHONPATH=str(path), NUMBA_CACHE_DIR=str(cache),
               NUMBA_NUM_THREADS="1")
    out = subprocess.run([sys.executable, "-c", CHILD, str(BENCH)], check=True, capture_output=True,
                         text=True, env=env, cwd=path).stdout
    result: dict[str, Any] = json.loads(out.strip().splitlines()[-1])
    return result


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--before", default="b42cc32", help="the earlier revision (default b42cc32)")
    ap.add_argument("--rounds", type=int, default=3, help="alternating rounds (default 3)")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        old = extract(args.before, Path(tmp) / "before")
        caches = {"before": Path(tmp) / "cache-before", "after": Path(tmp) / "cache-after"}
        paths = {"before": old, "after": REPO}
        best: dict[str, dict[str, float]] = {}
        statuses = {}
        for k in range(args.rounds):
            for side in ("before", "after") if k % 2 == 0 else ("after", "before"):
                r = child(paths[side], caches[side])
                statuses[side] = r["status"]
                b = best.setdefault(side, {"single": float("inf"), "batch": float("inf")})
                for key in ("single", "batch"):
                    b[key] = min(b[key], float(r[key]))
                print(f"  round {k + 1}, {side:6s}: single {float(r['single']) * 1e6:6.2f} µs, "
                      f"batch {float(r['batch']) * 1e3:6.2f} ms", flush=True)
    print(f"\npublic closed-form calls, {args.before} (before outward rounding) vs this tree, "
          "1 thread, best of the rounds")
    print(f"  status mix of the 100k rows (reduced, unchanged, tangent, empty): before "
          f"{statuses['before']}, after {statuses['after']}")
    for key, unit, scale in (("single", "µs", 1e6), ("batch", "ms", 1e3)):
        b, a = best["before"][key], best["after"][key]
        name = "parallel_cut (one 2-D strip)" if key == "single" else \
            "parallel_cut_batch (100k rows)"
        print(f"  {name:32s} before {b * scale:8.2f} {unit}  after {a * scale:8.2f} {unit}  "
              f"after/before {a / b:.2f} ({100 * (a / b - 1):+.0f} %; goal <= +10 %)")


if __name__ == "__main__":
    main()
