"""Named, documented numerical tolerances.

Every tolerance used by the toolkit lives here (never an inline magic number). Functions
that compare numbers take a tolerance argument whose default is one of these constants.
"""

from __future__ import annotations

SYMMETRY_RTOL: float = 1e-9
"""Relative asymmetry ``max|P - Pᵀ| / max(1, max|P|)`` accepted for a shape matrix.

A shape matrix that passes is symmetrized as ``(P + Pᵀ)/2``.
"""

PD_RTOL: float = 1e-14
"""Smallest accepted ratio ``λ_min / λ_max`` of a shape matrix (positive definiteness).

Below this the ellipsoid is numerically degenerate and is rejected as not positive definite.
"""

CONTAINS_TOL: float = 1e-9
"""Slack in membership tests: ``x`` is in E(c, P) when ``(x-c)ᵀP⁻¹(x-c) ≤ 1 + CONTAINS_TOL``."""

CUT_TOL: float = 1e-12
"""Slack on normalized strip offsets α: α₋ > 1 + CUT_TOL means empty, |α ∓ 1| ≤ CUT_TOL tangent."""

ANGLE_TOL: float = 1e-12
"""Slack (radians) when intersecting angle intervals on the circle."""

SHALLOW_CUT_MARGIN: float = 1e-6
"""A slab ``|aᵀ(t − c)| ≤ w`` with ``w ≥ (1 + SHALLOW_CUT_MARGIN)·√(aᵀPa)`` contains E(c, P) by far
more than any rounding of the cut: the cut certainly leaves E unchanged and may be skipped."""

SOLVER_FEAS_TOL: float = 1e-8
"""Feasibility tolerance requested from conic solvers (Clarabel)."""

EXACT_CERT_TOL: float = 1e-7
"""Certificate target of the exact 2-D fusion: stop when max over the region of the
candidate's quadratic form is ≤ 1 + EXACT_CERT_TOL."""

PARALLEL_STRIP_TOL: float = 1e-9
"""Two strips are merged (intersected) before fusion when the unit normals' angle has
``|sin| ≤ PARALLEL_STRIP_TOL`` (parallel or antiparallel), see
:mod:`setfusion.fusion.merge`. Soundness does not depend on it: unless the normals are exactly
equal or opposite vectors, the merged interval is widened by the extent of ``(a_r − λa_k)ᵀx``
over the prior ellipse (≈ ``PARALLEL_STRIP_TOL`` × its half-width, at most), so the merged strip
contains the exact intersection within the ellipse. Map edges with the same normal angle have
normals equal up to rounding (~1e-16; e.g. the +y and −y walls of the paper map's corridor,
``(cos(±π/2), ±1)``); 1e-9 merges those and nothing that differs by a real angle."""

# --------------------------------------------------------------------------- world
RAY_PARAM_TOL: float = 1e-12
"""Slack on the segment parameter of a ray hit: a ray hits segment ``p0 + t (p1 − p0)`` when
``−RAY_PARAM_TOL ≤ t ≤ 1 + RAY_PARAM_TOL`` (so a beam through a shared vertex is never lost
between the two edges that meet there)."""

RAY_MIN_RANGE: float = 1e-12
"""Hits closer than this to the beam origin (inches) are ignored: the origin lying on an edge
is not a return."""

RAY_ANGLE_PAD: float = 1e-9
"""Angular padding (radians) when selecting the candidate beams of an edge by its angular
interval seen from the origin; the exact intersection test then decides. Only makes the
candidate set larger, never changes a range."""

BEAM_UNIFORM_TOL: float = 1e-12
"""Beam angles ``a_i`` count as uniformly spaced (fast angular-binning path of the ray caster)
when ``|a_i − a_0 − i·δ| ≤ BEAM_UNIFORM_TOL · max(1, |a_0|)`` for every beam (radians)."""

COLLINEAR_TOL: float = 1e-12
"""A polygon vertex is dropped as collinear when the cross product of its two edges is at
most ``COLLINEAR_TOL · |e₁|·|e₂|`` (and the edges point the same way)."""

CONTACT_TOL: float = 1e-12
"""Bisection stops when the bracket on the first-contact fraction of a swept disk is shorter
than this (fraction of the motion, dimensionless)."""

SHAPE_PAD_RTOL: float = 1e-13
"""Representability floor of the padding of every fused shape: ``+ SHAPE_PAD_RTOL·tr(P⁺)·I``.

Soundness comes from the derived padding each kernel adds first: the 2-D kernel's computed
``P⁺`` errs by at most ``25u·tr(P⁺)`` in spectral norm and is padded by ``56u·tr(P⁺)``
(``u = 2⁻⁵³``, ``56u ≈ 6.2e-15``; ``docs/rounding.md``, "The 2-D parallel cut", step 3; the
n-D kernel pads by its own derived bound, step 5 of "The n-D parallel cut"). The floor keeps
``λ_min/λ_max ≥ ~SHAPE_PAD_RTOL/n`` above :data:`PD_RTOL`, so a cut by a very thin strip
(normalized width 1e-8, whose exact axis ratio is ~1e-8) still gives a valid
:class:`~setfusion.sets.Ellipsoid`; its thin semi-axis is then ``≈ √(SHAPE_PAD_RTOL·tr P⁺)``
instead of the exact one (a sound outer bound). The volume cost on ordinary cuts is a relative
``≈ SHAPE_PAD_RTOL·κ(P⁺)/2``.
"""

MINKOWSKI_ROOT_RTOL: float = 1e-14
"""Relative tolerance (on p) of the root of the minimum-volume Minkowski-sum equation
``Σᵢ 1/(p + λᵢ) = n/(p(p + 1))``."""

MINKOWSKI_FIXED_POINT_TOL: float = 1e-12
"""Stop the fixed-point iteration of the minimum-volume Minkowski sum of several ellipsoids
when the weights βᵢ change by less than this (max abs change, the βᵢ sum to 1)."""

MINKOWSKI_MAX_ITER: int = 500
"""Iteration cap of that fixed-point iteration (every iterate is a sound outer bound)."""

# --------------------------------------------------------------------------- SDP / exact
SOLVER_GAP_TOL: float = 1e-9
"""Absolute and relative duality-gap tolerance requested from Clarabel (``tol_gap_abs`` and
``tol_gap_rel``) for the fusion SDP, the feasibility SOCP and the point-set MVEE."""

EMPTY_RADIUS_TOL: float = 1e-9
"""Joint emptiness of several strips in the prior: the region is declared empty when its
Chebyshev radius, in the prior's normalized units (the prior is the unit ball), is below
``−EMPTY_RADIUS_TOL`` (the SOCP solution is accurate to about the solver tolerance)."""

SDP_CERT_PAD: float = 1e-12
"""Smallest relative inflation δ of the SDP's ellipsoid (``P⁺ ← (1 + δ)P⁺``) tried before the
exact S-procedure check of its containment; it absorbs the rounding of the map from the SDP's
coordinates to ``x`` (see ``setfusion.fusion.sdp.certified_inflation``). Only the tightness
depends on it: the returned ellipsoid is the one that passed the exact check."""

SDP_CERT_TRIES: int = 5
"""Attempts of that check, each with a 16 times larger δ; if none passes, the solve is a
``SolverError`` (and the estimator falls back to a certified method)."""

SDP_CERT_MAX_PAD: float = 1e-6
"""Largest inflation δ the SDP may add to certify its ellipsoid. A solver point that needs more
(its LMI residual is that large) is a solver fault, ``SolverError``, not a loose result."""

UNCHANGED_VOLUME_RTOL: float = 1e-7
"""A joint method (SDP, exact) reports ``UNCHANGED`` and returns the prior itself when its
ellipsoid's volume is not below the prior's by at least this relative margin."""

EXACT_SEGMENT_TOL: float = 1e-12
"""Exact 2-D fusion: a piece of a strip line inside the region (normalized units) counts as
a boundary segment when its parameter interval is longer than this; shorter but non-negative
intervals mean the region degenerates to a point (``TANGENT``)."""

EXACT_NEWTON_TOL: float = 1e-14
"""Exact 2-D fusion: Newton polishing of the critical angles of the quadratic form on a circle
arc stops when the step is below this (radians)."""

EXACT_ARC_STEP: float = 0.2
"""Exact 2-D fusion: initial sampling step (radians) on each boundary arc of the region (the
cutting planes then add the worst points; only the start depends on it)."""

# --------------------------------------------------------------------------- estimator
MOTION_SET_PAD: float = 1e-9
"""Padding (relative to ``max(1, |coordinates|)``, in inches) added around the vertices of a
motion's displacement set before its enclosing ellipse is computed, so that a degenerate set
(a point or a segment, when some error bounds are zero) still gives a proper ellipse; it can only
make the maintained set larger."""

MOTION_MVEE_TOL: float = 1e-4
"""Convergence tolerance passed to ``khachiyan_mvee`` for the enclosing ellipse of a motion's
displacement polygon (maintenance). Only the tightness depends on it: the returned ellipse
contains every vertex exactly whatever the tolerance."""

MVEE_KHACHIYAN_TOL: float = 1e-9
"""Stopping gap of the Todd–Yildirim (Khachiyan) MVEE iteration: stop when every lifted
``ωⱼ ≤ (n+1)(1 + tol)`` and every support point has ``ωⱼ ≥ (n+1)(1 − tol)``."""

BEAM_PHASE_TOL: float = 1e-6
"""Two headings count as having the same beam phase (so that, for a full-circle laser, their
predicted constraints are shared; see ``setfusion.estimator.prediction``) when
``(θ mod δ)/δ`` agree within this (``δ`` the beam spacing): at 1° spacing, 1.7e-8 rad."""

EXACT_DEGENERATE_AREA: float = 1e-14
"""Exact 2-D fusion: a region whose area, in the prior's normalized units (the prior is the
unit disk, area π), is at most this has empty interior; its minimum-area ellipse is not
attained, and the sequential closed-form bound is returned instead (with a message)."""

EXACT_MAX_PAD: float = 1e-3
"""Exact 2-D fusion: largest relative inflation of the semi-axes that the outward rounding of
its result may need (``setfusion.fusion.exact.outward_rounded``). A region so small, relative to
the prior, that float64 cannot locate it better than this gets the sequential closed-form bound
instead (certified in 2-D, see ``docs/rounding.md``)."""

# --------------------------------------------------------------------------- review (H10)
ZERO_GUARD: float = 1e-300
"""Magnitude at or below which a float is treated as exactly zero, only to guard a division
or to detect an all-zero coefficient vector (exact 2-D fusion: the arc-length total of a
boundary, the Newton denominator ``f″``, the critical-angle polynomial). Far below any value
the computations produce, and above the smallest subnormal (~5e-324)."""

EXACT_INSIDE_SLACK: float = 1e-12
"""Exact 2-D fusion: membership slack, in the prior's normalized units, of breakpoint
midpoints and segment ends in the half-planes ``nⱼᵀz ≤ βⱼ`` of the region (a point on a
boundary line counts as inside)."""

EXACT_PARALLEL_TOL: float = 1e-15
"""Exact 2-D fusion: two boundary lines (unit normals ``nⱼ``, ``nₖ``) count as parallel when
``|nⱼᵀn⊥ₖ| ≤ EXACT_PARALLEL_TOL``; line j then does not clip line k's segment, it either keeps
or removes it whole."""

FULL_CIRCLE_TOL: float = 1e-15
"""Exact 2-D fusion: a boundary arc ``[a₀, a₁]`` of the unit circle is the whole circle (no
strip cuts the prior) when ``a₁ − a₀ ≥ 2π − FULL_CIRCLE_TOL`` (radians)."""

EXACT_POLY_COEF_RTOL: float = 1e-14
"""Exact 2-D fusion: leading and trailing coefficients of the critical-angle polynomial below
``EXACT_POLY_COEF_RTOL × max|coefficient|`` are dropped before ``np.roots`` (a vanishing
leading coefficient would give spurious roots at infinity; the Newton polish then refines
the angles on the full expression)."""

EXACT_DUPLICATE_POINT_TOL: float = 1e-12
"""Exact 2-D fusion: a worst point of the separation step closer than this (Euclidean, the
prior's normalized units) to a point already in the MVEE's point set is not added again (the
cutting-plane loop then stops at the solver's accuracy)."""

SDP_SELF_CHECK_ATOL: float = 1e-12
"""Absolute tolerance of the one-time self-check of a compiled conic problem: its data
``(q, A, b)`` must agree elementwise with cvxpy's own ``apply_parameters`` within this."""

DECLARED_BOUND_RTOL: float = 1e-12
"""Relative slack of "true odometry errors within the declared bounds":
``worst ≤ declared·(1 + DECLARED_BOUND_RTOL) + DECLARED_BOUND_ATOL``, so a true model written
with the same decimals as the declared bound is not rejected for round-off (configs and the
simulated robot use the same test)."""

DECLARED_BOUND_ATOL: float = 1e-15
"""Absolute slack of the same test (for a declared bound of zero); see
:data:`DECLARED_BOUND_RTOL`."""

SINC_TAYLOR_CUTOFF: float = 1e-4
"""``sin(x)/x`` is evaluated as its Taylor polynomial ``1 − x²/6`` for ``|x|`` below this
(radians): the truncation error ``x⁴/120 < 1e-18`` is below double precision, and the direct
quotient would lose digits near 0."""

SUPPORT_ATOL: float = 1e-9
"""Absolute slack (in) added to the exact support ``max nᵀx`` over ``E ∩ C`` (location ellipse ∩
workspace half-planes, :func:`setfusion.estimator.matching.clipped_support`): the chord end
points are computed in floating point, so the returned value is rounded up by this much to stay
an upper bound (a facing test is then conservative)."""

WORKSPACE_INSIDE_TOL: float = 1e-9
"""Slack (in) of the inclusion test of the ellipse's own argmax in the workspace half-planes
``aᵢᵀx ≤ bᵢ + WORKSPACE_INSIDE_TOL`` and of the chord clipping (a point that far outside a
half-plane counts as inside, which can only enlarge the support)."""

# --------------------------------------------------------------------------- leg certificates
CERTIFY_CLEARANCE_TOL: float = 1e-9
"""Subtracted (inches) from every clearance a leg certificate reports: covers the round-off of
the polygons circumscribing the swept sets and of shapely's distance (≈ 1e-13 in on maps of a
few hundred inches), so a reported clearance ≥ 0 is a guarantee, not a rounding accident."""
