"""Held-out soundness sweep of every fusion method against an independent high-precision oracle.

Random adversarial problems: priors with condition numbers up to 1e6 and offset
centres, M = 1..3 constraints among general, thin and half-space strips, wedges whose apex sits
at relative distance ``1 ± 10⁻ᵏ`` from the prior's boundary, and near-tangent caps with
normalized edge ``α = 1 ∓ 10⁻ᵏ`` (k = 6..14), built from the given doubles.

The oracle is independent of the toolkit (``tests/exact_region.py``, ``tests/exact_region_nd.py``,
60-digit decimal): points on the TRUE boundary of ``prior ∩ strips`` of the given doubles (strip
edges ∩ ellipse, edge ∩ edge, rims, cap tips and arc points). A result violates when a point is
outside it at 60 digits (``ORACLE_SLACK``); each such point is then *confirmed*, or not, by a
double witness: the nearest doubles of the point (and of the point moved a little toward the
region's centroid, which keeps it in the convex region), each decided in exact rationals
(:class:`fractions.Fraction`) to lie in the region and outside the result. ``EMPTY`` is wrong when
the oracle finds a point. Exceptions are counted per type; ``SolverError`` must not escape
``fuse`` (its default falls back to the sequential closed form, counted as "fallbacks").

Run (the package of the working tree is the one imported)::

    PYTHONPATH=. python tests/soundness_sweep.py --dim 2 --cases 10000 --seed 27
    PYTHONPATH=. python tests/soundness_sweep.py --dim 3 --cases 5000 --seed 28

``tests/test_soundness_sweep.py`` runs it at a small size.
"""

from __future__ import annotations

import argparse
import itertools
import math
import sys
import time
from collections import Counter, defaultdict
from collections.abc import Sequence
from dataclasses import dataclass, field
from decimal import Decimal, localcontext
from fractions import Fraction

import numpy as np
from exact_region import region_boundary_points
from exact_region_nd import max_dist, max_form, region_points

from setfusion import Ellipsoid, FusionResult, FusionStatus, Strip
from setfusion.errors import SolverError, ValidationError
from setfusion.fusion.api import fuse

METHODS_2D = ("closed_form", "sequential", "deller", "sdp", "exact")
METHODS_ND = ("closed_form", "sequential", "deller", "sdp")
ORACLE_SLACK = Decimal("1e-25")  # the oracle's own accuracy (see tests/test_rigor.py)
StripTuple = tuple[np.ndarray, float, float]


# ------------------------------------------------------------------------------ the cases
def _rotation(rng: np.random.Generator, n: int) -> np.ndarray:
    Q, R = np.linalg.qr(rng.standard_normal((n, n)))
    return Q * np.sign(np.diag(R))


def random_prior(rng: np.random.Generator, n: int) -> tuple[np.ndarray, np.ndarray]:
    """Centre and shape: axes up to 1e3, condition number 10^U(0, 6), centre up to 10 axes out."""
    big = 10.0 ** rng.uniform(-1, 3)
    cond = 10.0 ** rng.uniform(0, 6)
    lam = big**2 * np.concatenate([[1.0], 10.0 ** -rng.uniform(0, math.log10(cond), n - 2),
                                   [1.0 / cond]])
    Q = _rotation(rng, n)
    P = Q @ np.diag(lam) @ Q.T
    c = rng.uniform(-1.0, 1.0, n) * big * 10.0 ** rng.uniform(-2, 1)
    return c, 0.5 * (P + P.T)


def _edges(a: np.ndarray, c: np.ndarray, P: np.ndarray) -> tuple[float, float]:
    return math.sqrt(float(a @ P @ a)), float(a @ c)  # τ = √(aᵀPa), aᵀc


def _normal(rng: np.random.Generator, P: np.ndarray) -> np.ndarray:
    """A random normal, half the time near the prior's thinnest axis (where ``τ = √(aᵀPa)`` and
    the normalized edges lose most to rounding)."""
    n = P.shape[0]
    a = rng.standard_normal(n)
    if rng.random() < 0.5:
        thin = np.linalg.eigh(P)[1][:, 0]
        a = thin + 10.0 ** rng.uniform(-8, -1) * a
    return a / np.linalg.norm(a) * 10.0 ** rng.uniform(-2, 2)


def edge_at(a: np.ndarray, c: np.ndarray, P: np.ndarray, alpha: Decimal) -> float:
    """The double nearest ``aᵀc + α·√(aᵀPa)`` for the stored doubles (50 digits): its
    normalized edge is ``α`` up to the rounding of that one double (a float ``τ`` loses up
    to ``u·cond(P)`` relative for a normal along the thinnest axis)."""
    n = len(a)
    with localcontext() as ctx:
        ctx.prec = 50
        ad = [Decimal(float(v)) for v in a]
        tau2 = sum(ad[i] * Decimal(float(P[i, j])) * ad[j] for i in range(n) for j in range(n))
        ac = sum(ai * Decimal(float(ci)) for ai, ci in zip(ad, c, strict=True))
        return float(ac + alpha * tau2.sqrt())


def _cap(rng: np.random.Generator, c: np.ndarray, P: np.ndarray, outside: bool
         ) -> tuple[StripTuple, np.ndarray]:
    """``α₋ = 1 ∓ 10⁻ᵏ`` (k = 6..14) on a random side, the other edge beyond the prior or not;
    and the cap's tip ``c + Pa/τ``."""
    a = _normal(rng, P)
    tau, ac = _edges(a, c, P)
    alpha = 1 + (1 if outside else -1) * Decimal(10) ** -Decimal(rng.uniform(6, 14))
    edge = edge_at(a, c, P, alpha)
    far = math.inf if rng.random() < 0.5 else ac + tau * rng.uniform(1.0, 2.0)
    tip = c + P @ a / tau
    if rng.random() < 0.5:
        return (a, edge, far), tip
    return (-a, -far, -edge), tip


def _strip(rng: np.random.Generator, c: np.ndarray, P: np.ndarray) -> StripTuple:
    a = _normal(rng, P)
    tau, ac = _edges(a, c, P)
    kind = rng.integers(3)
    if kind == 0:  # thin
        w = 10.0 ** rng.uniform(-8, -1)
        mid = rng.uniform(-1.0, 1.0)
        return a, ac + tau * (mid - w), ac + tau * (mid + w)
    if kind == 1:  # half-space
        return a, -math.inf, ac + tau * rng.uniform(-0.9, 1.0)
    lo, hi = np.sort(rng.uniform(-1.3, 1.3, 2))
    return a, ac + tau * lo, ac + tau * max(hi, lo + 1e-3)


def _through(rng: np.random.Generator, c: np.ndarray, P: np.ndarray, x: np.ndarray
             ) -> StripTuple:
    """A strip or half-space through the point ``x``, ``10⁻⁸..1`` half-widths to either side."""
    a = _normal(rng, P)
    tau, ax = _edges(a, x, P)
    lo, hi = ax - tau * 10.0 ** rng.uniform(-8, 0), ax + tau * 10.0 ** rng.uniform(-8, 0)
    u = rng.random()
    return a, (-math.inf if u < 0.2 else lo), (math.inf if 0.2 <= u < 0.4 else hi)


def _wedge(rng: np.random.Generator, c: np.ndarray, P: np.ndarray
           ) -> tuple[list[StripTuple], np.ndarray]:
    """Two half-spaces, apex at ``c + r(b − c)`` (b on the boundary, r = 1 ± 10⁻ᵏ, k = 3..15),
    opening outward along the normal at b: empty for r > 1 (30 %), a tiny wedge for r < 1;
    and a point between the apex and b."""
    n = c.shape[0]
    L = np.linalg.cholesky(P)
    d = rng.standard_normal(n)
    b = c + L @ (d / np.linalg.norm(d))
    r = 1.0 + (1.0 if rng.random() < 0.3 else -1.0) * 10.0 ** rng.uniform(-15, -3)
    q = c + r * (b - c)
    nb = np.linalg.solve(P, b - c)
    nb /= np.linalg.norm(nb)  # outward normal at b
    t = rng.standard_normal(n)
    t -= (t @ nb) * nb
    t /= np.linalg.norm(t)  # a tangent direction
    half = rng.uniform(0.2, 1.3)
    out = []
    for sgn in (1.0, -1.0):
        ang = math.pi / 2 - half
        m = math.cos(ang) * nb + sgn * math.sin(ang) * t
        out.append((-m, -math.inf, float(-m @ q)))  # mᵀ(x − q) ≥ 0
    return out, 0.5 * (q + b)


def random_case(rng: np.random.Generator, n: int) -> tuple[np.ndarray, np.ndarray,
                                                           list[StripTuple]]:
    """One problem: a prior and M = 1..3 constraints (a wedge counts two).

    The first is a near-tangent cap (45 %), a wedge (20 %, M ≥ 2) or a general strip; the
    others pass through the cap's tip or the wedge's inside (half of them), are caps (a
    fifth) or general strips. The order is then shuffled.
    """
    c, P = random_prior(rng, n)
    m = int(rng.integers(1, 4))
    u = rng.random()
    anchor: np.ndarray | None = None
    if u < 0.45:
        cap, anchor = _cap(rng, c, P, outside=rng.random() < 0.1)
        strips = [cap]
    elif u < 0.65 and m >= 2:
        strips, anchor = _wedge(rng, c, P)
    else:
        strips = [_strip(rng, c, P)]
    while len(strips) < m:
        v = rng.random()
        if anchor is not None and v < 0.5:
            strips.append(_through(rng, c, P, anchor))
        elif v < 0.7:
            strips.append(_cap(rng, c, P, outside=rng.random() < 0.1)[0])
        else:
            strips.append(_strip(rng, c, P))
    order = rng.permutation(len(strips))
    return c, P, [strips[i] for i in order]


# ------------------------------------------------------------------------------ the oracle
def oracle_points(c: np.ndarray, P: np.ndarray, strips: Sequence[StripTuple],
                  rng: np.random.Generator) -> list[list[Decimal]]:
    """True boundary points of the region (2-D: both oracles' points)."""
    pts = region_points(c, P, strips, rng)
    if c.shape[0] == 2:
        pts += [list(p) for p in region_boundary_points(c, P, strips)]
    return pts


def _q(x: float) -> Fraction:
    return Fraction(float(x))


def _form_exact(center: Sequence[float], shape: np.ndarray, y: Sequence[float]) -> Fraction:
    """``(y − c)ᵀS⁻¹(y − c)`` in exact rationals for the stored doubles (``S`` symmetrized)."""
    n = len(y)
    S = 0.5 * (shape + shape.T)
    A = [[_q(S[i, j]) for j in range(n)] + [_q(y[i]) - _q(center[i])] for i in range(n)]
    d = [row[n] for row in A]
    for j in range(n):  # Gaussian elimination on [S | d]
        p = next(i for i in range(j, n) if A[i][j] != 0)
        A[j], A[p] = A[p], A[j]
        for i in range(j + 1, n):
            f = A[i][j] / A[j][j]
            A[i] = [x - f * v for x, v in zip(A[i], A[j], strict=True)]
    z = [Fraction(0)] * n
    for i in reversed(range(n)):
        z[i] = (A[i][n] - sum(A[i][k] * z[k] for k in range(i + 1, n))) / A[i][i]
    return sum((di * zi for di, zi in zip(d, z, strict=True)), Fraction(0))


def in_region_exact(c: np.ndarray, P: np.ndarray, strips: Sequence[StripTuple],
                    y: Sequence[float]) -> bool:
    """Whether the double point ``y`` lies in ``E(c, P) ∩ strips`` exactly."""
    for a, lo, hi in strips:
        s = sum((_q(ai) * _q(yi) for ai, yi in zip(a, y, strict=True)), Fraction(0))
        if (math.isfinite(lo) and s < _q(lo)) or (math.isfinite(hi) and s > _q(hi)):
            return False
    return _form_exact(c, P, y) <= 1


def outside_exact(res: FusionResult, y: Sequence[float]) -> bool:
    """Whether the double point ``y`` lies outside the result (a ball or an ellipsoid) exactly."""
    if res.status is FusionStatus.EMPTY:
        return True
    if res.status is FusionStatus.TANGENT:
        assert res.point is not None and res.radius is not None
        d2 = sum(((_q(yi) - _q(pi)) ** 2 for yi, pi in zip(y, res.point, strict=True)),
                 Fraction(0))
        return d2 > _q(res.radius) ** 2
    E = res.require_ellipsoid()
    return _form_exact(E.center, E.shape, y) > 1


def double_witnesses(x: Sequence[Decimal], toward: Sequence[Decimal]) -> list[tuple[float, ...]]:
    """Doubles next to ``x`` and to ``x`` moved toward ``toward`` by 1e-12 .. 1e-3 of the way."""
    out: set[tuple[float, ...]] = set()
    with localcontext() as ctx:
        ctx.prec = 60
        for t in ("0", "1e-12", "1e-9", "1e-6", "1e-3"):
            y = [xi + Decimal(t) * (ti - xi) for xi, ti in zip(x, toward, strict=True)]
            base = [float(v) for v in y]
            for steps in itertools.product((-1, 0, 1), repeat=len(base)):
                out.add(tuple(v if s == 0 else math.nextafter(v, s * math.inf)
                              for v, s in zip(base, steps, strict=True)))
    return sorted(out)


def excess(res: FusionResult, pts: Sequence[Sequence[Decimal]]) -> list[Decimal]:
    """Per point: how far outside the result it is (form − 1, or (distance − radius)/(1 + |p|))."""
    if res.status is FusionStatus.TANGENT:
        assert res.point is not None and res.radius is not None
        scale = Decimal(1 + float(np.max(np.abs(res.point))))
        r = Decimal(res.radius)
        return [(max_dist(res.point, [x]) - r) / scale for x in pts]
    E = res.require_ellipsoid()
    return [max_form(E.center, E.shape, [x]) - 1 for x in pts]


# ------------------------------------------------------------------------------ the sweep
@dataclass
class MethodTally:
    """Counts of one method over the sweep."""

    statuses: Counter[str] = field(default_factory=Counter)
    violations: Counter[str] = field(default_factory=Counter)  # cases, per status, 60 digits
    confirmed: Counter[str] = field(default_factory=Counter)  # cases with a double witness
    confirmed_points: int = 0  # distinct double witnesses
    wrong_empty: int = 0
    wrong_empty_confirmed: int = 0
    errors: Counter[str] = field(default_factory=Counter)  # exception type names
    fallbacks: int = 0  # results that record a solver failure
    seconds: float = 0.0
    examples: list[str] = field(default_factory=list)


def check_case(c: np.ndarray, P: np.ndarray, strips: Sequence[StripTuple], method: str,
               pts: list[list[Decimal]], tally: MethodTally) -> None:
    """Fuse one case with one method and add the verdict to ``tally``."""
    E = Ellipsoid(c, P)
    items = [Strip(a, lo, hi) for a, lo, hi in strips]
    t0 = time.perf_counter()
    try:
        res = fuse(E, items, method=method)
    except (ValidationError, SolverError, ArithmeticError, ValueError, RuntimeError) as exc:
        tally.errors[type(exc).__name__] += 1
        if len(tally.examples) < 5:
            tally.examples.append(f"{type(exc).__name__}: {exc} | c={c.tolist()} "
                                  f"P={P.tolist()} strips={_fmt(strips)}")
        return
    finally:
        tally.seconds += time.perf_counter() - t0
    tally.fallbacks += "solver failure" in res.message
    judge(c, P, strips, res, pts, tally)


def judge(c: np.ndarray, P: np.ndarray, strips: Sequence[StripTuple], res: FusionResult,
          pts: list[list[Decimal]], tally: MethodTally) -> None:
    """Decide one result against the oracle's points and add the verdict to ``tally``."""
    st = res.status.name
    tally.statuses[st] += 1
    if not pts:
        return
    with localcontext() as ctx:
        ctx.prec = 60
        n = len(pts[0])
        centroid = [sum(p[i] for p in pts) / len(pts) for i in range(n)]
    if res.status is FusionStatus.EMPTY:
        tally.wrong_empty += 1
        if any(in_region_exact(c, P, strips, y) for x in pts[:8]
               for y in double_witnesses(x, centroid)):
            tally.wrong_empty_confirmed += 1
        if len(tally.examples) < 5:
            tally.examples.append(f"wrong EMPTY: c={c.tolist()} P={P.tolist()} "
                                  f"strips={_fmt(strips)}")
        return
    ex = excess(res, pts)
    bad = [x for x, e in zip(pts, ex, strict=True) if e > ORACLE_SLACK]
    if not bad:
        return
    tally.violations[st] += 1
    witnesses = {y for x in bad for y in double_witnesses(x, centroid)
                 if in_region_exact(c, P, strips, y) and outside_exact(res, y)}
    if witnesses:
        tally.confirmed[st] += 1
        tally.confirmed_points += len(witnesses)
    if len(tally.examples) < 5:
        tally.examples.append(f"{st} misses {len(bad)} points (worst excess {max(ex):.3g}, "
                              f"{len(witnesses)} double witnesses): c={c.tolist()} "
                              f"P={P.tolist()} strips={_fmt(strips)}")


def _fmt(strips: Sequence[StripTuple]) -> str:
    return str([(np.asarray(a).tolist(), lo, hi) for a, lo, hi in strips])


def sweep(dim: int, cases: int, seed: int, methods: Sequence[str] | None = None
          ) -> dict[str, MethodTally]:
    """Run ``cases`` random problems in dimension ``dim`` through ``methods``."""
    rng = np.random.default_rng(seed)
    names = tuple(methods) if methods else (METHODS_2D if dim == 2 else METHODS_ND)
    tallies: dict[str, MethodTally] = defaultdict(MethodTally)
    for _ in range(cases):
        c, P, strips = random_case(rng, dim)
        pts = oracle_points(c, P, strips, rng)
        for m in names:
            check_case(c, P, strips, m, pts, tallies[m])
    return dict(tallies)


def failures(tallies: dict[str, MethodTally]) -> list[str]:
    """What breaks the contract (empty when the sweep passes): a violation, a wrong EMPTY, an
    exception (``SolverError`` included: ``fuse`` falls back by default)."""
    out = []
    for m, t in tallies.items():
        if sum(t.violations.values()):
            out.append(f"{m}: violations {dict(t.violations)}")
        if t.wrong_empty:
            out.append(f"{m}: {t.wrong_empty} wrong EMPTY")
        if t.errors:
            out.append(f"{m}: exceptions {dict(t.errors)}")
    return out


def report(tallies: dict[str, MethodTally], dim: int, cases: int, seed: int) -> str:
    """A plain-text table of the sweep."""
    lines = [f"soundness sweep: dim {dim}, {cases} cases, seed {seed}",
             f"{'method':12s} {'statuses':46s} {'viol.':>5s} {'conf.':>5s} {'pts':>5s} "
             f"{'wrongE':>6s} {'errors':>6s} {'fallb.':>6s} {'ms/case':>8s}"]
    for m, t in tallies.items():
        sts = " ".join(f"{k}={v}" for k, v in sorted(t.statuses.items()))
        lines.append(f"{m:12s} {sts:46s} {sum(t.violations.values()):5d} "
                     f"{sum(t.confirmed.values()):5d} {t.confirmed_points:5d} "
                     f"{t.wrong_empty:6d} {sum(t.errors.values()):6d} {t.fallbacks:6d} "
                     f"{1e3 * t.seconds / max(cases, 1):8.2f}")
    for m, t in tallies.items():
        if t.violations or t.errors or t.wrong_empty:
            lines.append(f"  {m}: violations {dict(t.violations)}, confirmed "
                         f"{dict(t.confirmed)}, wrong EMPTY {t.wrong_empty} (confirmed "
                         f"{t.wrong_empty_confirmed}), errors {dict(t.errors)}")
        lines += [f"  {m} example: {e}" for e in t.examples]
    return "\n".join(lines)


def main(argv: Sequence[str] | None = None) -> int:
    """Command line: ``--dim``, ``--cases``, ``--seed``, ``--methods``; exit 1 on a failure."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--dim", type=int, default=2)
    ap.add_argument("--cases", type=int, default=200)
    ap.add_argument("--seed", type=int, default=27)
    ap.add_argument("--methods", nargs="*", default=None)
    args = ap.parse_args(argv)
    t0 = time.perf_counter()
    tallies = sweep(args.dim, args.cases, args.seed, args.methods)
    print(report(tallies, args.dim, args.cases, args.seed))
    bad = failures(tallies)
    print(f"{time.perf_counter() - t0:.0f} s; " + ("; ".join(bad) if bad else "no failure"))
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
