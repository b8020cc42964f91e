"""The q-relaxed choice of constraints: what to fuse when the constraints are jointly inconsistent.

Given M constraints, each consistent with the maintained consensus alone but not all together,
the C-estimator finds the smallest m ≥ 0 such that some subsets of M − m of them are
consistent, and fuses the constraints common to *all* those subsets: whichever m constraints are
wrong, the fused ones are then among the right ones, so the result still contains the pose
whenever at most m constraints are wrong. The search is exponential in m (the subsets of M − m
of M), which is sensible for the few lines of one scan; ``max_drop`` caps m (the estimator's
``max_rejected`` minus the constraints already rejected alone).

The consistency test of a subset is the caller's (the estimator's orientation fusion, strips and
sequential closed-form cuts, see ``docs/theory.md``, "One estimation cycle, one
implementation").
"""

from __future__ import annotations

import itertools
from collections.abc import Callable
from dataclasses import dataclass

__all__ = ["SubsetChoice", "q_relaxed_choice"]


@dataclass(frozen=True)
class SubsetChoice:
    """Outcome of the q-relaxed search.

    Attributes
    ----------
    common : tuple of int or None
        Indices fused: those in every consistent subset of the smallest relaxation (None: no
        consistent subset within ``max_drop``).
    dropped : int
        m, the number of constraints left out of each consistent subset.
    n_subsets : int
        How many consistent subsets of size M − m there are.
    why : str
        Why all M together are inconsistent (the test's message; empty when they are not).
    """

    common: tuple[int, ...] | None
    dropped: int
    n_subsets: int
    why: str


def q_relaxed_choice(M: int, consistent: Callable[[tuple[int, ...]], tuple[bool, str]],
                     max_drop: int | None) -> SubsetChoice:
    """The smallest relaxation with a consistent subset, and the indices common to all of them.

    Parameters
    ----------
    M : int
        Number of constraints (indices ``0 … M−1``).
    consistent : callable
        ``consistent(S) → (ok, message)`` for a subset ``S`` (sorted indices).
    max_drop : int or None
        Largest m tried (None: up to M − 1).

    Returns
    -------
    SubsetChoice
    """
    why = ""
    for m in range(M):
        if max_drop is not None and m > max_drop:
            break
        good = []
        for S in itertools.combinations(range(M), M - m):
            ok, msg = consistent(S)
            if ok:
                good.append(S)
            elif m == 0:
                why = msg  # why all of them together are inconsistent
        if good:
            common = tuple(sorted(set.intersection(*(set(S) for S in good))))
            return SubsetChoice(common, m, len(good), why)
    return SubsetChoice(None, 0, 0, why)
