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

SOLVER_FEAS_TOL: float = 1e-8
"""Feasibility tolerance requested from conic solvers (Clarabel)."""

EXACT_CERT_TOL: float = 1e-7
"""Certificate target of the exact 2-D fusion: stop when max over the region of the
candidate's quadratic form is ≤ 1 + EXACT_CERT_TOL."""

THIN_STRIP_SWITCH: float = 1e-2
"""When ``1 − σ`` of a parallel cut falls below this, the update is computed in information
form (``P⁺⁻¹ = (P⁻¹ + σ/(1−σ)·aaᵀ/τ²)/δ``), which stays accurate for very thin strips."""
