"""Benchmark of the CasADi refinement: the refinement study, printed.

Run: ``python benchmarks/bench_refine.py [--maps 10] [--pairs 5] [--no-paper] [--out DIR]``.

The study (its cases, rows and summary) is :mod:`experiments.refine_study`, also the command
``python -m experiments refine-study``; the shipped result, ``docs/results/refine``, is made by
``python -m experiments results --only refine``. This script prints its table and, with
``--out``, writes ``refine.md`` and ``refine.json`` there.
"""

from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

from experiments.refine_study import run_refine_study


def main(argv: list[str] | None = None) -> int:
    """Run the study and print its table; write it to ``--out`` when given."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--maps", type=int, default=10)
    ap.add_argument("--pairs", type=int, default=5)
    ap.add_argument("--no-paper", action="store_true", help="random maps only")
    ap.add_argument("--out", type=Path, default=None, help="write refine.md/.json here")
    args = ap.parse_args(argv)
    with tempfile.TemporaryDirectory(prefix="bench-refine-") as tmp:
        data = run_refine_study(args.out if args.out is not None else Path(tmp),
                                maps=args.maps, pairs=args.pairs, paper=not args.no_paper)
    print(data["markdown"], end="")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
