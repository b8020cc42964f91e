"""The shipped results: regenerated from their recorded command lines, and checked.

``python -m experiments results [--out DIR] [--only NAME ...] [--check] [--sample K]``
(``DIR`` defaults to ``docs/results``):

* without ``--check``: every result of :data:`RESULTS` (or those named by ``--only``) is run
  again, with the current code, into ``DIR/NAME``, by its command line (:class:`ResultSpec`);
  each folder then holds ``provenance.json``: the command (``{out}`` for its folder, ``{seeds}``
  for its seed count), the seeds, the git commit with its dirty flag, the digest of the package
  source, the package versions, the wall time and when it was made;
* with ``--check --sample K``: every result folder of ``DIR`` that holds a ``provenance.json``
  is run again from *that* command with the first ``K`` seeds, into a temporary folder, and its
  rows (:func:`result_rows`) are compared with the stored rows of those seeds, timings and
  provenance aside (:data:`TIMING_KEY`, :data:`PROVENANCE_KEYS`). The first difference is
  named and the command exits 1; a folder without ``provenance.json`` is not checkable (it
  was not made by this command) and exits 1 too, naming it.

What a row is, per result: a line of ``runs.jsonl`` (the robustness and certified studies), a
seed's entry of ``comparison.json`` (``{section: {localizer: {seed: row}}}``, the comparisons),
a scan's line of ``scans.jsonl`` (the real-data replays: each builds its map from the even
scans of a shared log into ``map/`` first, and replays the odd ones; skipped where the log is
not found), a ``(case, method)`` row of ``results.json`` (the fusion comparison, random
cases and reference problems), or a case of ``refine.json`` (the refinement study, whose
seeds are its random maps: ``--sample K`` re-runs the first ``K`` maps and the paper paths).

The replays and the fusion comparison have no seeds that ``--sample`` could take a prefix of
(a replay is one log; the fusion comparison's random cases of every M come from one generator
seeded by ``--seed``, so fewer cases are not the first cases of more): their check re-runs the
whole result (seconds for the fusion comparison), whatever ``K``.

After regenerating the certified study or a baseline comparison, their figures are drawn
from the new files (:func:`experiments.results_plots.write_figures`: ``certified.png``,
``compare/*/containment.png``).

Numbers compare within ``1e-9 + 1e-6·|stored|``: the same code on another machine of the same
kind gives the same rows to rounding.
"""

from __future__ import annotations

import datetime as _dt
import json
import math
import re
import shutil
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from setfusion.errors import ConfigError

from .persist import read_jsonl
from .provenance import provenance
from .real_targets import TARGET_BLOCK, target_block
from .report import package_versions, write_json

__all__ = ["RESULTS", "TEMPORARY_PREFIX", "ResultSpec", "check_results", "fill_real_block",
           "first_difference", "provenance_line", "real_results_block", "regenerate", "result_rows",
           "stale_temporaries", "write_provenance"]

PROVENANCE = "provenance.json"
"""The file of a result folder that records how it was made."""

TIMING_KEY = re.compile(r"(seconds|_ms|_s|time|times|timings)$")
"""Keys whose values are timings: never compared by ``--check``."""

PROVENANCE_KEYS = frozenset({"code_digest", "commit", "provenance", "versions"})
"""Keys that record which code made a row: a re-run of other code may differ there only."""

RTOL, ATOL = 1e-6, 1e-9
"""How close a re-run number must be to the stored one: ``|a − b| ≤ ATOL + RTOL·|b|``."""


@dataclass(frozen=True)
class ResultSpec:
    """One shipped result: its folder under ``DIR`` and the command that makes it.

    Attributes
    ----------
    name : str
        Folder name under ``DIR`` (may contain ``/``).
    argv : tuple of str
        The command after ``python``: ``{out}`` is replaced by the result's folder and
        ``{seeds}`` by the seed count.
    seeds : int
        Seeds of the shipped result (seeds ``0 .. seeds − 1``).
    rows : {"runs", "comparison", "replay", "refine", "fusion"}
        Where its rows are (:func:`result_rows`).
    before : tuple of str
        A command run first into the same folder (the replays' map), or empty.
    needs : str or None
        A file the result needs (the replays' log): skipped where it is not found.
    keep : tuple of str
        Files of the shipped folder that the command does not make and that the regenerated
        folder keeps (copied over before the swap): records of earlier code, and the scripts
        that made them.
    """

    name: str
    argv: tuple[str, ...]
    seeds: int
    rows: str
    before: tuple[str, ...] = ()
    needs: str | None = None
    keep: tuple[str, ...] = ()

    def command(self, out: Path, seeds: int) -> list[str]:
        """The command line for ``out`` and ``seeds``."""
        return _fill(self.argv, out, seeds)


def _fill(argv: Sequence[str], out: Path, seeds: int) -> list[str]:
    return [a.replace("{out}", str(out)).replace("{seeds}", str(seeds)) for a in argv]


REAL_LOGS = Path(__file__).resolve().parents[2] / "shared" / "real" / "logs"
"""Where the real logs of the replays are read (the CARMEN logs beside the checkout)."""


def _replay(log: str, mode: str) -> ResultSpec:
    """The replay of ``log`` in ``mode`` on the map built from its even scans (in the folder)."""
    path = str(REAL_LOGS / f"{log}.log.gz")
    return ResultSpec(
        f"real/{log}-{mode}",
        ("-m", "experiments", "replay", path, "--map", "{out}/map/map.yaml", "--out", "{out}",
         "--mode", mode, "--split", "odd", "--no-progress"), 1, "replay",
        before=("-m", "experiments", "map-from-log", path, "--split", "even", "--out",
                "{out}/map"),
        needs=path)


RESULTS: tuple[ResultSpec, ...] = (
    ResultSpec("robustness", ("-m", "experiments", "robustness", "--seeds", "{seeds}", "--out",
                              "{out}", "--no-progress"), 20, "runs",
               # test 1's leg clearances before the margin fix (995cc27) and now: a record of
               # earlier code that the study cannot remake, read by docs/robustness.md
               keep=("leg_clearance.py", "leg_clearance.json")),
    ResultSpec("certified", ("-m", "experiments.certified", "--configs", "test5",
                             "certified_doors", "certified_pillars", "--modes", "random",
                             "adversarial", "adversarial_declared", "--seeds", "{seeds}",
                             "--legs", "4", "--out", "{out}", "--quiet"), 50, "runs"),
    ResultSpec("compare/test1", ("-m", "experiments", "compare", "test1", "--legs", "4",
                                 "--seeds", "{seeds}", "--out", "{out}", "--no-progress"), 5,
               "comparison"),
    ResultSpec("compare/test3", ("-m", "experiments", "compare", "test3", "--legs", "4",
                                 "--seeds", "{seeds}", "--out", "{out}", "--no-progress"), 5,
               "comparison"),
    *(_replay(log, mode) for log in ("intel", "aces") for mode in ("single", "track", "global")),
    ResultSpec("refine", ("-m", "experiments", "refine-study", "--maps", "{seeds}", "--pairs",
                          "5", "--out", "{out}"), 10, "refine"),
    ResultSpec("fusion", ("-m", "experiments", "fusion-compare", "--out", "{out}", "--seed", "0",
                          "--cases", "20"), 1, "fusion"),
)
"""The results shipped in ``docs/results`` that this command makes (seeded studies)."""


def _spec(name: str) -> ResultSpec:
    for s in RESULTS:
        if s.name == name:
            return s
    names = ", ".join(s.name for s in RESULTS)
    raise ConfigError(f"--only: expected one of {names}, found {name!r}")


def _run(argv: Sequence[str]) -> float:
    """Run ``python argv`` (this interpreter); its wall time. A failure is a ConfigError."""
    t0 = time.perf_counter()
    proc = subprocess.run([sys.executable, *argv], capture_output=True, text=True, check=False)
    if proc.returncode != 0:
        tail = (proc.stderr.strip().splitlines() or ["(no output)"])[-1]
        raise ConfigError(f"python {' '.join(argv)}: exit {proc.returncode}: {tail}")
    return time.perf_counter() - t0


TEMPORARY_PREFIX = ".new-"
"""How the temporary folder of a regeneration begins: ``.new-NAME.XXXXXXXX`` beside the
result ``NAME`` (``XXXXXXXX``: :mod:`tempfile`'s eight random characters). A dot folder, so no
result is named like it; a killed regeneration leaves it behind, and the next regeneration
of the same result removes it (:func:`stale_temporaries`)."""

_RANDOM = "[a-z0-9_]{8}"  # tempfile's random part of a name


def _temporary_prefix(target: Path) -> str:
    return f"{TEMPORARY_PREFIX}{target.name}."


def stale_temporaries(target: str | Path) -> list[Path]:
    """The temporary folders a killed regeneration of the result ``target`` left beside it.

    Parameters
    ----------
    target : str or Path
        A result's folder (``DIR/NAME``); it need not exist.

    Returns
    -------
    list of Path
        The folders ``.new-NAME.XXXXXXXX`` of ``target``'s parent, and the unnamed
        ``.new-XXXXXXXX`` of earlier versions of this command (which named no result), sorted.
        Temporary folders of other results are not listed: their regeneration may be running.
    """
    t = Path(target)
    if not t.parent.is_dir():
        return []
    pattern = re.compile(rf"{re.escape(_temporary_prefix(t))}{_RANDOM}|"
                         rf"{re.escape(TEMPORARY_PREFIX)}{_RANDOM}")
    return sorted(p for p in t.parent.iterdir() if p.is_dir() and pattern.fullmatch(p.name))


def regenerate(out_dir: str | Path, only: Sequence[str] | None = None,
               say: Callable[[str], None] | None = None) -> list[Path]:
    """Make every result of :data:`RESULTS` (or ``only``) in ``out_dir``; their folders.

    Each folder's ``provenance.json`` records the command (placeholders kept), the seeds,
    :func:`experiments.provenance.provenance` (commit, dirty flag, code digest), the versions
    and the wall time. A result is written into a fresh temporary folder first and replaces
    the old one only when its command succeeded: a failure keeps the shipped result. The
    certified study's and the comparisons' figures are then redrawn from their files, and
    when ``out_dir`` is a checkout's ``docs/results``, the prose blocks of README and docs that
    quote a regenerated result are rewritten from it (:func:`experiments.findings.fill_blocks`).

    A regeneration killed before its swap leaves its temporary folder beside the result
    (:data:`TEMPORARY_PREFIX`); the next regeneration of that result removes it first
    (:func:`stale_temporaries`).
    """
    specs = RESULTS if not only else tuple(_spec(n) for n in only)
    root = Path(out_dir)
    done = []
    for spec in specs:
        target = root / spec.name
        target.parent.mkdir(parents=True, exist_ok=True)
        for stale in stale_temporaries(target):
            if say is not None:
                say(f"[results] {spec.name}: removing {stale.name}, left by a killed run")
            shutil.rmtree(stale)
        with tempfile.TemporaryDirectory(dir=target.parent, prefix=_temporary_prefix(target)
                                         ) as tmp:
            fresh = Path(tmp) / "result"
            if spec.needs is not None and not Path(spec.needs).is_file():
                if say is not None:
                    say(f"[results] {spec.name}: skipped, {spec.needs} not found")
                continue
            if say is not None:
                say(f"[results] {spec.name}: {' '.join(spec.command(target, spec.seeds))}")
            seconds = _run_spec(spec.before, spec.argv, fresh, spec.seeds)
            write_provenance(fresh, spec.name, spec.argv, spec.seeds, seconds, spec.before)
            for name in spec.keep:  # records the command does not make stay with the result
                if (target / name).is_file() and not (fresh / name).exists():
                    shutil.copy2(target / name, fresh / name)
            if target.exists():
                target.rename(Path(tmp) / "old")  # removed with the temporary folder
            fresh.rename(target)
        done.append(target)
    if any(s.name == "certified" or s.rows == "comparison" for s in specs):
        from .results_plots import write_figures

        for path in write_figures(root):
            if say is not None:
                say(f"[results] figure {path}")
    doc = root.parent / "real_data.md"
    if doc.is_file() and any(s.rows == "replay" for s in specs):
        fill_real_block(doc, root)
    checkout = root.parent.parent
    if root.parent.name == "docs" and (checkout / "README.md").is_file():
        from .findings import fill_blocks

        made = [s.name for s in specs if root / s.name in done]
        for page in fill_blocks(checkout, root, only=made):
            if say is not None:
                say(f"[results] prose rewritten from the new files: {page}")
    return done


REAL_BLOCK = ("<!-- real-results:start -->", "<!-- real-results:end -->")
"""The markers of the block of ``docs/real_data.md`` that :func:`real_results_block` fills."""

_COLUMNS = (("containment", "containment", "pct"), ("informative", "informative", "pct"),
            ("median_max_semi_axis_in", "median largest semi-axis (in)", ".3g"),
            ("median_heading_halfwidth_deg", "median heading ± (°)", ".3g"),
            ("median_error_in", "median centre error (in)", ".3g"),
            ("cycle_ms_median", "median cycle (ms)", ".3g"),
            ("longest_uninformative_run", "longest uninformative run", "d"))


def _cell(value: Any, spec: str) -> str:
    if value is None:
        return "–"
    if spec == "pct":
        return f"{100.0 * float(value):.1f} %"
    return f"{int(value)}" if spec == "d" else f"{float(value):{spec}}"


def real_results_block(root: str | Path) -> str:
    """The Markdown table of the real-data replays in ``root/real`` (from their ``replay.json``).

    One row per replay and estimator, with the command that made it (from its
    ``provenance.json``): what ``docs/real_data.md`` shows between :data:`REAL_BLOCK`.
    """
    base = Path(root)
    head = "| replay | estimator | " + " | ".join(c[1] for c in _COLUMNS) + " |"
    lines = [REAL_BLOCK[0],
             "Generated by `python -m experiments results` from `docs/results/real/*/replay.json`"
             " (do not edit by hand); each folder's `provenance.json` holds its commands, commit"
             " and code digest.", "", head, "|" + "---|" * (len(_COLUMNS) + 2)]
    for spec in RESULTS:
        if spec.rows != "replay" or not (base / spec.name / "replay.json").is_file():
            continue
        data = json.loads((base / spec.name / "replay.json").read_text(encoding="utf-8"))
        for est, summ in data["estimators"].items():
            cells = " | ".join(_cell(summ.get(key), fmt) for key, _, fmt in _COLUMNS)
            lines.append(f"| `{spec.name}` | {est} | {cells} |")
    lines += ["", "Commands (`LOG` = the shared log, `DIR` = the result's folder):", "",
              "```bash", "python -m experiments map-from-log LOG --split even --out DIR/map",
              "python -m experiments replay LOG --map DIR/map/map.yaml --out DIR --mode MODE "
              "--split odd", "```", REAL_BLOCK[1]]
    return "\n".join(lines)


def fill_real_block(doc: str | Path, root: str | Path) -> bool:
    """Rewrite the generated blocks of ``doc``; whether it changed.

    The replays' table between :data:`REAL_BLOCK`, and, where ``doc`` has it, the targets judged
    between :data:`~experiments.real_targets.TARGET_BLOCK`.
    """
    path = Path(doc)
    text = path.read_text(encoding="utf-8")
    new = text
    for marks, block in ((REAL_BLOCK, real_results_block),
                         (TARGET_BLOCK, target_block)):  # the second is optional in ``doc``
        if marks[0] not in new and marks is TARGET_BLOCK:
            continue
        start, end = new.index(marks[0]), new.index(marks[1]) + len(marks[1])
        new = new[:start] + block(root) + new[end:]
    if new != text:
        path.write_text(new, encoding="utf-8")
    return new != text


def _run_spec(before: Sequence[str], argv: Sequence[str], out: Path, seeds: int) -> float:
    """Run the preparing command (if any) and the command into ``out``; the wall time."""
    out.mkdir(parents=True, exist_ok=True)
    seconds = _run(_fill(before, out, seeds)) if before else 0.0
    return seconds + _run(_fill(argv, out, seeds))


def write_provenance(folder: Path, name: str, argv: Sequence[str], seeds: int,
                     seconds: float, before: Sequence[str] = ()) -> Path:
    """Write ``folder/provenance.json``: how the result in ``folder`` was made."""
    path = folder / PROVENANCE
    write_json(path, {
        "name": name, "command": ["python", *argv], "seeds": seeds,
        "before": ["python", *before] if before else None,
        "provenance": provenance(), "versions": package_versions(), "wall_seconds": seconds,
        "generated": _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds")})
    return path


def provenance_line(folder: str | Path) -> str:
    """One line saying how the result in ``folder`` was made, from its ``provenance.json``.

    The commit (with ``+dirty`` when the tree had uncommitted changes), the date it was
    generated and the seeds: what a notebook prints above a shipped result it shows. A folder
    without ``provenance.json`` gives a line saying so.
    """
    path = Path(folder) / PROVENANCE
    if not path.is_file():
        return f"{Path(folder).name}: no {PROVENANCE} (not made by `python -m experiments results`)"
    record = json.loads(path.read_text(encoding="utf-8"))
    commit = (record.get("provenance") or {}).get("commit") or {}
    sha = str(commit.get("sha") or "unknown")[:10] + ("+dirty" if commit.get("dirty") else "")
    return (f"{record.get('name', Path(folder).name)}: made by `python -m experiments results` "
            f"at commit {sha}, generated {record.get('generated', 'unknown')}, "
            f"{record.get('seeds')} seed(s)")


# ----------------------------------------------------------------------------- rows
def result_rows(folder: str | Path, kind: str) -> dict[tuple[Any, ...], dict[str, Any]]:
    """The rows of a result folder, keyed by what identifies them (their seed included).

    ``kind = "runs"``: each line of ``runs.jsonl``, keyed by its non-numeric identity fields
    (``name``, ``config``, ``map``, ``mode``) and ``seed``. ``kind = "comparison"``: each
    ``comparison.json[section][localizer][seed]`` entry, keyed ``(section, localizer, seed)``.
    ``kind = "replay"``: each line of a replay's ``scans.jsonl``, keyed by the scan's index
    (one seed, 0: a replay is re-run whole). ``kind = "fusion"``: each row of
    ``results.json``'s ``random`` and ``reference`` tables, keyed ``(case, method)`` (one seed,
    0: the comparison is re-run whole). ``kind = "refine"``: each case of ``refine.json``,
    keyed by its name and its random map as the seed (the paper paths: seed 0, re-run always).
    """
    f = Path(folder)
    if kind == "runs":
        out: dict[tuple[Any, ...], dict[str, Any]] = {}
        for row in read_jsonl(f / "runs.jsonl"):
            key = tuple((k, row[k]) for k in ("name", "config", "map", "mode") if k in row)
            out[(*key, ("seed", int(row["seed"])))] = row
        return out
    if kind == "comparison":
        data = json.loads((f / "comparison.json").read_text(encoding="utf-8"))
        return {(section, loc, ("seed", int(seed))): dict(row)
                for section, locs in data.items() if isinstance(locs, Mapping)
                for loc, seeds in locs.items() if isinstance(seeds, Mapping)
                for seed, row in seeds.items()
                if isinstance(row, Mapping) and str(seed).lstrip("-").isdigit()}
    if kind == "replay":
        return {(("index", int(row["index"])), ("seed", 0)): row
                for row in read_jsonl(f / "scans.jsonl")}
    if kind == "refine":
        data = json.loads((f / "refine.json").read_text(encoding="utf-8"))
        return {(("case", row["case"]), ("seed", int(row.get("map", 0)))): row
                for row in data["rows"]}
    if kind == "fusion":
        data = json.loads((f / "results.json").read_text(encoding="utf-8"))
        return {(("case", row["case"]), ("method", row["method"]), ("seed", 0)): row
                for part in ("random", "reference") if data.get(part)
                for row in data[part]["rows"]}
    raise ConfigError(f"rows: expected 'runs', 'comparison', 'replay', 'refine' or 'fusion', "
                      f"found {kind!r}")


def _leaves(value: Any, path: str = "") -> Iterator[tuple[str, Any]]:
    """``(key path, leaf)`` of a JSON value, timing and provenance keys left out."""
    if isinstance(value, Mapping):
        for k, v in value.items():
            if not TIMING_KEY.search(str(k)) and str(k) not in PROVENANCE_KEYS:
                yield from _leaves(v, f"{path}.{k}" if path else str(k))
    elif isinstance(value, list):
        for i, v in enumerate(value):
            yield from _leaves(v, f"{path}[{i}]")
    else:
        yield path, value


def _same(a: Any, b: Any) -> bool:
    if isinstance(a, bool) or isinstance(b, bool) or not isinstance(a, (int, float)) \
            or not isinstance(b, (int, float)):
        return a == b
    if math.isnan(a) or math.isnan(b):
        return math.isnan(a) and math.isnan(b)
    return abs(a - b) <= ATOL + RTOL * abs(b)


def first_difference(stored: Mapping[tuple[Any, ...], Mapping[str, Any]],
                     rerun: Mapping[tuple[Any, ...], Mapping[str, Any]], seeds: int
                     ) -> str | None:
    """The first difference between the stored rows of seeds ``< seeds`` and the re-run's."""
    for key in sorted(stored, key=repr):
        if dict(key[-1:]).get("seed", 0) >= seeds:
            continue
        if key not in rerun:
            return f"row {key}: stored, not made by the re-run"
        a, b = dict(_leaves(rerun[key])), dict(_leaves(stored[key]))
        for path in sorted(set(a) | set(b)):
            if path not in a or path not in b or not _same(a[path], b[path]):
                return (f"row {key}, {path}: stored {b.get(path, '(missing)')!r}, "
                        f"re-run {a.get(path, '(missing)')!r}")
    return None


def check_results(root: str | Path, sample: int, say: Callable[[str], None] | None = None,
                  only: Sequence[str] | None = None) -> list[str]:
    """Re-run the first ``sample`` seeds of every result in ``root``; the problems found.

    Returns an empty list when every result folder with a ``provenance.json`` reproduces its
    stored rows and every shipped result of :data:`RESULTS` (or of ``only``) present in
    ``root`` has one.
    """
    if sample < 1:
        raise ConfigError(f"--sample: expected an integer >= 1, found {sample}")
    base = Path(root)
    problems = []
    for spec in RESULTS if not only else tuple(_spec(n) for n in only):
        folder = base / spec.name
        if not folder.is_dir():
            continue
        prov = folder / PROVENANCE
        if not prov.is_file():
            problems.append(f"{spec.name}: no {PROVENANCE}: not made by `results`, not checkable")
            continue
        record = json.loads(prov.read_text(encoding="utf-8"))
        argv = list(record["command"][1:])
        before = list(record.get("before") or [None])[1:]
        k = min(sample, int(record["seeds"]))
        if spec.needs is not None and not Path(spec.needs).is_file():
            problems.append(f"{spec.name}: {spec.needs} not found, not checkable here")
            continue
        with tempfile.TemporaryDirectory(prefix="results-check-") as tmp:
            rerun_dir = Path(tmp) / "result"
            if say is not None:
                whole = spec.rows in ("replay", "fusion")
                say(f"[results] check {spec.name}: "
                    + ("the whole result" if whole else f"first {k} seed(s)"))
            _run_spec(before, argv, rerun_dir, k)
            diff = first_difference(result_rows(folder, spec.rows),
                                    result_rows(rerun_dir, spec.rows), k)
        if diff is not None:
            problems.append(f"{spec.name}: {diff}")
    return problems
