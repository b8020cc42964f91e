"""The cvxpy → Clarabel compiler and the solver status map (internal, shared by the conic methods).

A cvxpy problem written with :class:`cvxpy.Parameter` objects (DPP) is canonicalized once
(:meth:`cvxpy.Problem.get_problem_data`); :class:`CompiledConicProblem` then evaluates the affine
map parameters → conic data with one small matrix product per call and calls Clarabel's Python
API directly. Clarabel's statuses are mapped to :class:`SolverStatus`, whose values are cvxpy's
status names (a ``str`` enum: it compares equal to those strings and is written as them in JSON).
Used by :mod:`setfusion.fusion.sdp`, :mod:`setfusion.fusion.joint` (the Chebyshev radius) and
:mod:`setfusion.fusion.mvee`.
"""

from __future__ import annotations

import enum
import re
from dataclasses import dataclass

import cvxpy as cp
import numpy as np
import scipy.sparse as sp

from .._typing import FloatArray, Matrix
from ..errors import ShapeError, SolverError, ValidationError
from ..tolerances import (
    SDP_SELF_CHECK_ATOL,
    SOLVER_FEAS_TOL,
    SOLVER_GAP_TOL,
)

__all__ = [
    "ACCEPTED_STATUSES",
    "SolverStatus",
    "CompiledConicProblem",
    "ConicSolution",
    "svec_to_sym",
    "sym_from_svec",
    "sym_matrix",
]

_DENSE_LIMIT = 400_000  # parameter maps with fewer entries are stored dense


class SolverStatus(enum.StrEnum):
    """Status of a conic solve, named as cvxpy names it (a ``str``: ``== "optimal"`` holds).

    Attributes
    ----------
    OPTIMAL
        Clarabel ``Solved``, cvxpy ``optimal``.
    OPTIMAL_INACCURATE
        Clarabel ``AlmostSolved``: solved to a reduced accuracy. A caller uses such a point only
        after an independent check of what it is used for (see :data:`ACCEPTED_STATUSES`).
    INFEASIBLE, INFEASIBLE_INACCURATE
        Clarabel ``PrimalInfeasible``, ``AlmostPrimalInfeasible``.
    UNBOUNDED, UNBOUNDED_INACCURATE
        Clarabel ``DualInfeasible``, ``AlmostDualInfeasible``.
    MAX_ITERATIONS, MAX_TIME, NUMERICAL_ERROR, INSUFFICIENT_PROGRESS, CALLBACK_TERMINATED
        Clarabel's other terminations, under the same names.
    UNSOLVED
        Clarabel ``Unsolved``, or a status that none of the above names.
    SOLVER_ERROR
        The solver raised an exception.
    """

    OPTIMAL = "optimal"
    OPTIMAL_INACCURATE = "optimal_inaccurate"
    INFEASIBLE = "infeasible"
    INFEASIBLE_INACCURATE = "infeasible_inaccurate"
    UNBOUNDED = "unbounded"
    UNBOUNDED_INACCURATE = "unbounded_inaccurate"
    MAX_ITERATIONS = "max_iterations"
    MAX_TIME = "max_time"
    NUMERICAL_ERROR = "numerical_error"
    INSUFFICIENT_PROGRESS = "insufficient_progress"
    CALLBACK_TERMINATED = "callback_terminated"
    UNSOLVED = "unsolved"
    SOLVER_ERROR = "solver_error"

    @classmethod
    def from_name(cls, name: str) -> SolverStatus:
        """Map a Clarabel status name (``"AlmostSolved"``) or a cvxpy one to the enum."""
        raw = str(name).split(".")[-1]
        if raw in _CLARABEL_STATUS:
            return _CLARABEL_STATUS[raw]
        snake = re.sub(r"(?<!^)(?=[A-Z])", "_", raw).lower()
        try:
            return cls(snake)
        except ValueError:
            return cls.UNSOLVED


_CLARABEL_STATUS = {
    "Solved": SolverStatus.OPTIMAL,
    "AlmostSolved": SolverStatus.OPTIMAL_INACCURATE,
    "PrimalInfeasible": SolverStatus.INFEASIBLE,
    "AlmostPrimalInfeasible": SolverStatus.INFEASIBLE_INACCURATE,
    "DualInfeasible": SolverStatus.UNBOUNDED,
    "AlmostDualInfeasible": SolverStatus.UNBOUNDED_INACCURATE,
}
ACCEPTED_STATUSES: frozenset[SolverStatus] = frozenset(
    {SolverStatus.OPTIMAL, SolverStatus.OPTIMAL_INACCURATE})
"""Statuses whose point a caller may use, and only after checking it independently: the SDP
certifies its ellipsoid's containment in exact arithmetic (``setfusion.fusion.rigorous``), the
exact 2-D method bounds its candidate's violation by exact separation, and a joint emptiness
found by the feasibility SOCP is declared only once its Farkas multipliers pass the exact check.
Any other status raises :class:`~setfusion.errors.SolverError`."""


@dataclass(frozen=True)
class ConicSolution:
    """Raw output of one :meth:`CompiledConicProblem.solve`.

    Attributes
    ----------
    values : dict of str to ndarray
        Values of the requested variables, by name.
    status : SolverStatus
        The mapped status (``"optimal"``, ``"optimal_inaccurate"``, ``"infeasible"``, ...).
    raw_status : str
        Clarabel's own status name.
    z : ndarray
        Clarabel's dual vector (cone order), for dual read-outs.
    iterations : int
        Interior-point iterations.
    """

    values: dict[str, FloatArray]
    status: SolverStatus
    raw_status: str
    z: FloatArray
    iterations: int


def _clarabel_solve(P, q, A, b, cones, settings):  # untyped: Clarabel objects
    """Call Clarabel (the single place the solver is invoked, so tests can replace it)."""
    import clarabel

    solver = clarabel.DefaultSolver(P, q, A, b, cones, settings)
    return solver.solve()


class CompiledConicProblem:
    """A DPP cvxpy problem canonicalized once and solved by calling Clarabel directly.

    Parameters
    ----------
    problem : cvxpy.Problem
        A DPP problem whose parameters all have values (used for the one-time check).
    parameters : dict of str to cvxpy.Parameter
        The parameters, by name, set on every :meth:`solve`.
    variables : dict of str to cvxpy.Variable
        Variables to read out of the solution, by name (they must carry no attributes such as
        ``symmetric``, so that cvxpy keeps them as plain columns).
    constraints_for_duals : dict of str to cvxpy.Constraint, optional
        Constraints whose row offset in Clarabel's dual vector is recorded (see
        :meth:`dual_offset`).

    Notes
    -----
    The canonical data ``(q, A, b)`` of a DPP problem are affine in the parameter vector θ:
    cvxpy stores the maps as sparse tensors (``ParamConeProg.q`` and ``.A``, with the stacked
    ``[A | b]`` flattened column-major). Only their nonzero rows are kept, as a dense matrix, so
    a solve costs one matrix-vector product, a CSC assembly with a fixed pattern, and the
    Clarabel call. At construction the result is checked against cvxpy's own
    ``apply_parameters``; a mismatch raises :class:`~setfusion.errors.SolverError`.
    """

    def __init__(
        self,
        problem: cp.Problem,
        parameters: dict[str, cp.Parameter],
        variables: dict[str, cp.Variable],
        constraints_for_duals: dict[str, cp.Constraint] | None = None,
    ) -> None:
        import clarabel
        from cvxpy.reductions.solvers.conic_solvers.clarabel_conif import dims_to_solver_cones

        if not problem.is_dcp(dpp=True):  # type: ignore[call-arg]
            raise ValidationError(
                "problem: expected a DPP-compliant problem, found one that is not")
        try:
            data, _chain, _inv = problem.get_problem_data(cp.CLARABEL)
        except cp.error.SolverError as exc:  # pragma: no cover - canonicalization failure
            raise SolverError(f"canonicalization failed: {exc}") from exc
        prog = data[cp.settings.PARAM_PROB]
        self._params = parameters
        self._nx = int(prog.x.size)
        self._m = int(data[cp.settings.A].shape[0])
        self._theta_size = int(prog.total_param_size) + 1
        self._param_cols = {}
        for name, p in parameters.items():
            if p.id not in prog.param_id_to_col:
                raise ValidationError(f"parameters[{name!r}]: not a parameter of the problem")
            self._param_cols[name] = (int(prog.param_id_to_col[p.id]), int(p.size), p.shape)
        self._const_col = int(prog.param_id_to_col[-1])  # the constant-offset column
        # A and b: rows r = i + j·m of the column-major flattening of [A | b] (m × (nx + 1))
        T = sp.csr_array(prog.A)
        rows = np.unique(T.nonzero()[0])
        T_red = T[rows]
        if rows.size * self._theta_size <= _DENSE_LIMIT:  # small maps: dense products
            T_red = T_red.toarray()
        i_idx, j_idx = rows % self._m, rows // self._m
        is_a = j_idx < self._nx
        self._TA = T_red[is_a]
        self._TB = T_red[~is_a]
        self._b_rows = i_idx[~is_a]
        self._a_indices = i_idx[is_a].astype(np.int64)
        counts = np.bincount(j_idx[is_a], minlength=self._nx)
        self._a_indptr = np.concatenate([[0], np.cumsum(counts)]).astype(np.int64)
        Q = sp.csr_array(prog.q)[: self._nx]
        self._Tq = Q.toarray() if self._nx * self._theta_size <= _DENSE_LIMIT else Q
        self._P = sp.csc_array((self._nx, self._nx))
        self._cones = dims_to_solver_cones(data[cp.settings.DIMS])
        settings = clarabel.DefaultSettings()
        settings.verbose = False
        settings.tol_feas = SOLVER_FEAS_TOL
        settings.tol_gap_abs = SOLVER_GAP_TOL
        settings.tol_gap_rel = SOLVER_GAP_TOL
        self._settings = settings
        self._var_slices = {}
        for name, v in variables.items():
            if v.id not in prog.var_id_to_col:
                raise ValidationError(f"variables[{name!r}]: not a plain variable of the problem")
            col = int(prog.var_id_to_col[v.id])
            self._var_slices[name] = (col, int(v.size), v.shape)
        self._dual_offsets = {}
        if constraints_for_duals:
            offsets: dict[int, int] = {}
            acc = 0
            for con in prog.constraints:
                offsets[con.id] = acc
                acc += int(con.size)
            for name, con in constraints_for_duals.items():
                if con.id not in offsets:
                    raise ValidationError(
                        f"constraints_for_duals[{name!r}]: not kept as is by canonicalization")
                self._dual_offsets[name] = offsets[con.id]
        # one-time self-check against cvxpy's own parameter application
        values = {name: np.asarray(p.value, dtype=np.float64) for name, p in parameters.items()}
        q_ref, _d, A_ref, b_ref = prog.apply_parameters()
        q, A, b = self._data(self._theta(values))
        atol = SDP_SELF_CHECK_ATOL
        if not (np.allclose(q, q_ref, atol=atol) and np.allclose(b, b_ref, atol=atol)
                and np.allclose(A.toarray(), -A_ref.toarray(), atol=atol)):
            raise SolverError("compiled conic data disagree with cvxpy's apply_parameters")

    def dual_offset(self, name: str) -> int:
        """Row offset of a recorded constraint in Clarabel's dual vector ``z``."""
        return self._dual_offsets[name]

    def _theta(self, values: dict[str, FloatArray]) -> FloatArray:
        theta = np.zeros(self._theta_size)
        for name, (col, size, shape) in self._param_cols.items():
            v = np.asarray(values[name], dtype=np.float64)
            if v.shape != shape:
                raise ShapeError(f"{name}: expected shape {shape}, found {v.shape}")
            theta[col:col + size] = v.ravel(order="F")  # cvxpy flattens column-major
        theta[self._const_col] = 1.0
        return theta

    def _data(self, theta: FloatArray) -> tuple[FloatArray, sp.csc_array, FloatArray]:
        q = self._Tq @ theta
        a_vals = -(self._TA @ theta)  # Clarabel's A is −A of cvxpy's A x + b ∈ K
        A = sp.csc_array((a_vals, self._a_indices, self._a_indptr), shape=(self._m, self._nx))
        b = np.zeros(self._m)
        b[self._b_rows] = self._TB @ theta
        return q, A, b

    def solve(self, values: dict[str, FloatArray]) -> ConicSolution:
        """Solve with the given parameter values.

        Raises
        ------
        SolverError
            Clarabel raised; chained ``from`` the original exception.
        """
        q, A, b = self._data(self._theta(values))
        try:
            sol = _clarabel_solve(self._P, q, A, b, self._cones, self._settings)
        except Exception as exc:  # any failure inside the solver is a SolverError
            raise SolverError(f"Clarabel failed: {exc}",
                              status=SolverStatus.SOLVER_ERROR) from exc
        raw = str(sol.status).split(".")[-1]
        status = SolverStatus.from_name(raw)
        x = np.asarray(sol.x, dtype=np.float64)
        out = {}
        for name, (col, size, shape) in self._var_slices.items():
            out[name] = x[col:col + size].reshape(shape, order="F")
        return ConicSolution(out, status, raw, np.asarray(sol.z, dtype=np.float64),
                             int(sol.iterations))


def svec_to_sym(n: int) -> FloatArray:
    """Constant ``S`` (n², n(n+1)/2) with ``vec(X) = S·s`` for a symmetric X (column-major vec).

    Using ``X = reshape(S s)`` with a plain vector variable ``s`` keeps X symmetric by
    construction and keeps ``s`` a plain column of the canonical problem.
    """
    k = 0
    S = np.zeros((n * n, n * (n + 1) // 2))
    for j in range(n):
        for i in range(j, n):
            S[i + j * n, k] = 1.0
            S[j + i * n, k] = 1.0
            k += 1
    return S


def sym_matrix(s: cp.Expression, n: int) -> cp.Expression:
    """Return the symmetric n × n expression of the vector ``s`` (see :func:`svec_to_sym`)."""
    return cp.reshape(svec_to_sym(n) @ s, (n, n), order="F")


def sym_from_svec(s: FloatArray, n: int) -> Matrix:
    """Numeric inverse of :func:`sym_matrix`."""
    return (svec_to_sym(n) @ s).reshape((n, n), order="F")

