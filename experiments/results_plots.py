"""Figures of the shipped results, made from their result files (no study is re-run).

* :func:`save_certified_figure` — ``certified/certified.png`` from ``certified.json``: per
  config × error mode, the least guaranteed clearance of an executed motion and the least true
  clearance (bars, inches), with the share of runs that completed all their legs written above;
* :func:`save_containment_figure` — ``compare/<config>/containment.png`` from
  ``comparison.json``: per noise scenario × localizer, the fraction of cycles whose set holds
  the true pose, summed over the seeds, with its Wilson 95 % interval (:func:`wilson_interval`);
* :func:`write_figures` — both, for every such folder under a results root (what
  ``python -m experiments results`` calls after regenerating).

Takes results as input; no algorithm imports this module.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import matplotlib.pyplot as plt
import numpy as np

from setfusion.errors import ConfigError

__all__ = ["CERTIFIED_FIGURE", "CONTAINMENT_FIGURE", "containment_counts",
           "save_certified_figure", "save_containment_figure", "wilson_interval",
           "write_figures"]

CERTIFIED_FIGURE = "certified.png"
"""The certified study's figure, in its folder."""
CONTAINMENT_FIGURE = "containment.png"
"""A baseline comparison's figure, in its folder."""
Z95 = 1.959963984540054
"""The standard normal quantile of a two-sided 95 % interval."""


def wilson_interval(k: int, n: int, z: float = Z95) -> tuple[float, float]:
    """The Wilson score interval of a binomial proportion ``k / n``.

    Parameters
    ----------
    k : int
        Successes, ``0 <= k <= n``.
    n : int
        Trials, ``n >= 1``.
    z : float
        Normal quantile (default: two-sided 95 %).

    Returns
    -------
    (float, float)
        ``(p̃ − h, p̃ + h)`` with ``p̃ = (k + z²/2)/(n + z²)`` and
        ``h = z √(k(n − k)/n + z²/4) / (n + z²)``; within [0, 1].

    Raises
    ------
    ConfigError
        ``n < 1`` or ``k`` outside ``[0, n]`` (the argument is named).
    """
    if n < 1:
        raise ConfigError(f"n: expected an integer >= 1, found {n}")
    if not 0 <= k <= n:
        raise ConfigError(f"k: expected an integer in [0, {n}], found {k}")
    z2 = z * z
    centre = (k + z2 / 2.0) / (n + z2)
    half = z * math.sqrt(k * (n - k) / n + z2 / 4.0) / (n + z2)
    return max(0.0, centre - half), min(1.0, centre + half)


def _read(path: Path) -> Any:
    if not path.is_file():
        raise ConfigError(f"folder: expected {path.name} in {path.parent}, not found")
    return json.loads(path.read_text(encoding="utf-8"))


def save_certified_figure(folder: str | Path) -> Path:
    """Write ``folder/certified.png`` from ``folder/certified.json``; its path.

    One group per config × error mode: the least guaranteed clearance of an executed motion
    and the least true clearance over the cell's runs (inches; a negative bar would be a
    collision), with ``completed/runs`` (all legs completed) above each group.
    """
    base = Path(folder)
    cells = _read(base / "certified.json")["cells"]
    labels = [f"{c['config']}\n{c['mode']}" for c in cells]
    x = np.arange(len(cells))
    fig, ax = plt.subplots(figsize=(max(6.0, 1.5 * len(cells) + 2), 4.6), layout="constrained")
    guaranteed = [float(c["min_executed_clearance"]) for c in cells]
    true = [float(c["min_true_clearance"]) for c in cells]
    ax.bar(x - 0.2, guaranteed, 0.4, color="tab:blue",
           label="least guaranteed clearance (executed motions)")
    ax.bar(x + 0.2, true, 0.4, color="tab:green", alpha=0.7, label="least true clearance")
    top = max([*guaranteed, *true, 1.0])
    for xi, c in zip(x, cells, strict=True):
        ax.text(float(xi), max(c["min_executed_clearance"], c["min_true_clearance"]) + 0.03 * top,
                f"{c['all_legs_completed']}/{c['runs']} completed\n{c['collided']} collided",
                ha="center", va="bottom", fontsize=8)
    ax.axhline(0.0, color="k", lw=0.8)
    ax.set_xticks(x, labels, fontsize=9)
    ax.set_ylim(min(0.0, *guaranteed, *true), 1.3 * top)
    ax.set_ylabel("clearance (in)")
    data = _read(base / "certified.json")
    ax.set_title(f"Certified motion: {data['seeds']} seeds × {data['legs']} legs per cell, "
                 "least clearance over the runs")
    ax.legend(loc="upper left", fontsize=8)
    path = base / CERTIFIED_FIGURE
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def containment_counts(comparison: Mapping[str, Any]) -> dict[str, dict[str, tuple[int, int]]]:
    """Per noise scenario and localizer, ``(inside, with_set)`` summed over the seeds.

    From ``comparison.json``'s ``baselines`` section (``{noise: {localizer: {seed: row}}}``).
    """
    out: dict[str, dict[str, tuple[int, int]]] = {}
    for noise, locs in comparison["baselines"].items():
        out[noise] = {}
        for loc, seeds in locs.items():
            rows = [r for s, r in seeds.items() if str(s).lstrip("-").isdigit()]
            out[noise][loc] = (sum(int(r.get("inside", 0)) for r in rows),
                               sum(int(r.get("with_set", 0)) for r in rows))
    return out


def save_containment_figure(folder: str | Path) -> Path:
    """Write ``folder/containment.png`` from ``folder/comparison.json``; its path.

    Per noise scenario (groups) and localizer (bars): the fraction of cycles whose set holds
    the true pose, over every seed's cycles, with the Wilson 95 % interval of that count
    (:func:`wilson_interval`). Dead reckoning's set is its odometric set (hatched).
    """
    base = Path(folder)
    data = _read(base / "comparison.json")
    counts = containment_counts(data)
    noises = list(counts)
    locs = list(dict.fromkeys(loc for n in noises for loc in counts[n]))
    width = 0.8 / max(1, len(locs))
    colors = plt.get_cmap("tab10")
    fig, ax = plt.subplots(figsize=(11, 4.8), layout="constrained")
    for j, loc in enumerate(locs):
        xs, ps, lo, hi = [], [], [], []
        for i, noise in enumerate(noises):
            k, n = counts[noise].get(loc, (0, 0))
            if n < 1:
                continue
            a, b = wilson_interval(k, n)
            xs.append(i + (j - (len(locs) - 1) / 2) * width)
            ps.append(k / n)
            lo.append(max(0.0, k / n - a))
            hi.append(max(0.0, b - k / n))
        label = f"{loc} (odometric set)" if loc == "dead_reckoning" else loc
        ax.bar(xs, [100 * p for p in ps], width, color=colors(j % 10), label=label,
               hatch="//" if loc == "dead_reckoning" else None,
               yerr=[[100 * v for v in lo], [100 * v for v in hi]], capsize=2,
               error_kw={"lw": 0.8})
    ax.set_xticks(np.arange(len(noises)), noises)
    ax.set_ylim(0, 105)
    ax.set_ylabel("cycles whose set holds the true pose (%)")
    ax.set_title(f"Config {data.get('config', '?')}, {data.get('legs', '?')} legs, "
                 f"{len(data.get('seeds', []))} seeds: containment with Wilson 95 % intervals")
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8)
    path = base / CONTAINMENT_FIGURE
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def write_figures(root: str | Path) -> list[Path]:
    """The figures of every certified study and baseline comparison under ``root``; their paths.

    ``root/certified`` (if it holds ``certified.json``) and every ``root/compare/*`` holding a
    ``comparison.json``; made from the files alone, so the shipped folders get their figures
    without re-running a study.
    """
    base = Path(root)
    done = []
    if (base / "certified" / "certified.json").is_file():
        done.append(save_certified_figure(base / "certified"))
    for folder in sorted((base / "compare").glob("*")):
        if (folder / "comparison.json").is_file():
            done.append(save_containment_figure(folder))
    return done
