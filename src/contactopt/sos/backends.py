"""Conic backends: Clarabel (default), SCS, and MOSEK when a licence is present.

Each backend takes a :class:`~contactopt.sos.conic.ConicProblem` and returns a
:class:`RawSolution` with the solver's status mapped to :class:`SolveStatus`, the last
iterate (always, also on failure), the duals and the solver's own statistics.
"""
from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from ..errors import SolverUnavailable
from .conic import ConicProblem
from .options import SolveOptions, Solver, SolveStatus


@dataclass(frozen=True)
class RawSolution:
    status: SolveStatus
    solver_status: str
    x: np.ndarray
    y: np.ndarray
    objective: float
    solve_time_s: float
    iterations: int
    solver: str


def run_backend(conic: ConicProblem, options: SolveOptions) -> RawSolution:
    """Solve ``conic`` with the backend named in ``options``."""
    run = {Solver.CLARABEL: _clarabel, Solver.SCS: _scs, Solver.MOSEK: _mosek}[options.solver]
    return run(conic, options)


_CLARABEL_STATUS = {
    "Solved": SolveStatus.SOLVED,
    "AlmostSolved": SolveStatus.INACCURATE,
    "InsufficientProgress": SolveStatus.INACCURATE,
    "PrimalInfeasible": SolveStatus.INFEASIBLE,
    "AlmostPrimalInfeasible": SolveStatus.INFEASIBLE,
    "MaxIterations": SolveStatus.ITERATION_LIMIT,
    "MaxTime": SolveStatus.ITERATION_LIMIT,
}


def _clarabel(conic: ConicProblem, options: SolveOptions) -> RawSolution:
    try:
        import clarabel
    except ImportError as err:  # pragma: no cover - a package dependency
        raise SolverUnavailable("Clarabel is not installed: pip install clarabel") from err
    settings = clarabel.DefaultSettings()
    settings.verbose = options.solver_log
    settings.max_iter = options.max_iter
    settings.tol_gap_abs = settings.tol_gap_rel = settings.tol_feas = options.tol
    if options.time_limit_s is not None:
        settings.time_limit = options.time_limit_s
    if hasattr(settings, "direct_solve_method"):
        settings.direct_solve_method = options.direct_solve_method
    cones = []
    if conic.n_zero:
        cones.append(clarabel.ZeroConeT(conic.n_zero))
    if conic.n_nonneg:
        cones.append(clarabel.NonnegativeConeT(conic.n_nonneg))
    cones += [clarabel.PSDTriangleConeT(k) for k in conic.psd_sizes]
    n = conic.n
    t0 = time.perf_counter()
    solver = clarabel.DefaultSolver(sp.csc_matrix((n, n)), conic.q, conic.A, conic.b, cones,
                                    settings)
    sol = solver.solve()
    elapsed = time.perf_counter() - t0
    name = str(sol.status).split(".")[-1]
    status = _CLARABEL_STATUS.get(name, SolveStatus.SOLVER_ERROR)
    return RawSolution(status, name, np.asarray(sol.x), np.asarray(sol.z),
                       float(sol.obj_val) + conic.offset, elapsed, int(sol.iterations),
                       "clarabel")


def _lower_colmajor_perm(size: int) -> np.ndarray:
    """Position in our upper-column-major svec of each entry in lower-column-major order
    (the SCS and MOSEK convention)."""
    rows, cols = np.tril_indices(size)          # row-major lower = column-major upper
    order = np.lexsort((rows, cols))            # sort by column, then row: lower col-major
    i, j = rows[order], cols[order]             # (i ≥ j), i.e. upper entry (j, i)
    return i * (i + 1) // 2 + j


def _psd_permutation(conic: ConicProblem) -> np.ndarray:
    perm = [np.arange(conic.n_zero + conic.n_nonneg)]
    offset = conic.n_zero + conic.n_nonneg
    for k in conic.psd_sizes:
        perm.append(offset + _lower_colmajor_perm(k))
        offset += k * (k + 1) // 2
    return np.concatenate(perm)


_SCS_STATUS = {
    1: SolveStatus.SOLVED, 2: SolveStatus.INACCURATE, -2: SolveStatus.INFEASIBLE,
    -7: SolveStatus.INFEASIBLE,
}


def _scs(conic: ConicProblem, options: SolveOptions) -> RawSolution:
    try:
        import scs
    except ImportError as err:  # pragma: no cover - a package dependency
        raise SolverUnavailable("SCS is not installed: pip install scs") from err
    perm = _psd_permutation(conic)
    data = {"A": sp.csc_matrix(conic.A[perm]), "b": conic.b[perm], "c": conic.q}
    cone = {"z": conic.n_zero, "l": conic.n_nonneg, "s": list(conic.psd_sizes)}
    kwargs = dict(verbose=options.solver_log, max_iters=max(options.max_iter, 20000),
                  eps_abs=max(options.tol, 1e-6), eps_rel=max(options.tol, 1e-6))
    if options.time_limit_s is not None:
        kwargs["time_limit_secs"] = options.time_limit_s
    t0 = time.perf_counter()
    solver = scs.SCS(data, cone, **kwargs)
    sol = solver.solve()
    elapsed = time.perf_counter() - t0
    info = sol["info"]
    status = _SCS_STATUS.get(int(info["status_val"]), SolveStatus.SOLVER_ERROR)
    if status is SolveStatus.INACCURATE and int(info["iter"]) >= kwargs["max_iters"]:
        status = SolveStatus.ITERATION_LIMIT
    y = np.empty_like(sol["y"])
    y[perm] = sol["y"]
    x = np.nan_to_num(np.asarray(sol["x"]))
    return RawSolution(status, str(info["status"]), x, y,
                       float(info["pobj"]) + conic.offset, elapsed, int(info["iter"]), "scs")


def _mosek(conic: ConicProblem, options: SolveOptions) -> RawSolution:  # pragma: no cover
    """MOSEK Fusion backend (needs the ``mosek`` package and a licence)."""
    try:
        import mosek.fusion as mf
    except ImportError as err:
        raise SolverUnavailable("MOSEK is not installed: pip install 'contactopt[mosek]' and "
                                "install a licence, or use solver=Solver.CLARABEL") from err
    perm = _psd_permutation(conic)
    A = sp.coo_matrix(conic.A[perm])
    b = conic.b[perm]
    t0 = time.perf_counter()
    try:
        with mf.Model("sos") as model:
            z = model.variable(conic.n)
            mat = mf.Matrix.sparse(A.shape[0], A.shape[1], A.row.tolist(), A.col.tolist(),
                                   A.data.tolist())
            s = mf.Expr.sub(b.tolist(), mf.Expr.mul(mat, z))
            k0, k1 = conic.n_zero, conic.n_zero + conic.n_nonneg
            if k0:
                model.constraint(s.slice(0, k0), mf.Domain.equalsTo(0.0))
            if k1 > k0:
                model.constraint(s.slice(k0, k1), mf.Domain.greaterThan(0.0))
            off = k1
            for k in conic.psd_sizes:
                m = k * (k + 1) // 2
                model.constraint(s.slice(off, off + m), mf.Domain.inSVecPSDCone(m))
                off += m
            model.objective(mf.ObjectiveSense.Minimize, mf.Expr.dot(conic.q.tolist(), z))
            model.solve()
            prosta = str(model.getProblemStatus())
            x = np.asarray(z.level()) if "Feasible" in prosta else np.zeros(conic.n)
    except mf.FusionException as err:
        raise SolverUnavailable(f"MOSEK could not run: {err}") from err
    elapsed = time.perf_counter() - t0
    if "PrimalInfeasible" in prosta:
        status = SolveStatus.INFEASIBLE
    elif prosta.endswith("PrimalAndDualFeasible"):
        status = SolveStatus.SOLVED
    else:
        status = SolveStatus.SOLVER_ERROR
    return RawSolution(status, prosta, x, np.zeros(conic.m), float(conic.q @ x) + conic.offset,
                       elapsed, 0, "mosek")
