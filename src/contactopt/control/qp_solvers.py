"""Dense QP backends for the controller (5.19): one small interface, chosen by name.

Each backend solves

    minimize ½ zᵀ H z + fᵀ z   subject to  A z = b,  lb ≤ z ≤ ub

(the last ``n_ineq`` rows of A, if any, as inequalities A z ≥ b) and keeps its
workspace between calls, so consecutive control steps warm-start:

- ``"daqp"`` (default): DAQP's dense active-set method through ``daqp.Model``; the
  workspace is set up again only when the problem's size changes (a contact is made or
  broken), otherwise updated in place, keeping the previous working set.
- ``"osqp"``: OSQP (ADMM), set up once per sparsity pattern and warm-started from the
  previous primal and dual solution (optional: ``pip install osqp``).

proxsuite is not offered: DESIGN.md records a segfault when ``update()`` precedes the first
warm-started ``solve()``.
"""
from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from ..errors import SolverUnavailable

INF = 1e30


@dataclass(frozen=True)
class QPSolution:
    z: np.ndarray
    success: bool
    status: str
    iterations: int
    solve_time: float          # seconds inside the solver call


class DaqpBackend:
    """Dense QP backend on daqp (the default: dual active set, warm-started)."""
    name = "daqp"

    def __init__(self, **settings):
        try:
            import daqp
        except ImportError:
            raise SolverUnavailable("the QP solver daqp is not installed: pip install daqp"
                                    ) from None
        self._daqp = daqp
        self._settings = dict(settings)
        self._model = None
        self._shape = None

    def solve(self, H, f, A, b, lb, ub, n_ineq: int = 0) -> QPSolution:
        """min ½zᵀHz + fᵀz s.t. Az = b (the last ``n_ineq`` rows: Az ≥ b), lb ≤ z ≤ ub."""
        n, me = len(f), len(b)
        b_up = np.array(b, float)
        b_up[me - n_ineq:] = INF
        bu = np.ascontiguousarray(np.concatenate([np.minimum(ub, INF), b_up]), dtype=float)
        bl = np.ascontiguousarray(np.concatenate([np.maximum(lb, -INF), b]), dtype=float)
        H = np.ascontiguousarray(H, dtype=float)
        f = np.ascontiguousarray(f, dtype=float)
        A = np.ascontiguousarray(A.reshape(me, n), dtype=float)
        start = time.perf_counter()
        if self._model is None or self._shape != (n, me, n_ineq):
            sense = np.zeros(n + me, dtype=np.int32)
            sense[n:n + me - n_ineq] = 5                    # equality rows
            self._model = self._daqp.Model()
            self._model.setup(H, f, A, bu, bl, sense)
            for key, value in self._settings.items():
                self._model.settings = {key: value}
            self._shape = (n, me, n_ineq)
        else:
            self._model.update(H=H, f=f, A=A if me else None, bupper=bu, blower=bl)
        x, _, flag, info = self._model.solve()
        elapsed = time.perf_counter() - start
        x = np.asarray(x, float)
        ok = flag == 1 and np.all(np.isfinite(x))
        if not ok:
            self._model = None                              # set up afresh next time
        return QPSolution(x, bool(ok), f"daqp exitflag {flag}",
                          int(info.get("iterations", 0)) if isinstance(info, dict) else 0,
                          elapsed)


class OsqpBackend:
    """Sparse QP backend on OSQP (ADMM), for comparison."""
    name = "osqp"

    def __init__(self, **settings):
        try:
            import osqp
            import scipy.sparse as sp
        except ImportError:
            raise SolverUnavailable("the QP solver osqp is not installed: pip install osqp"
                                    ) from None
        self._osqp, self._sp = osqp, sp
        self._settings = dict(verbose=False, eps_abs=1e-7, eps_rel=1e-7, polishing=True,
                              max_iter=20000, **settings)
        self._solver = None
        self._shape = None

    def solve(self, H, f, A, b, lb, ub, n_ineq: int = 0) -> QPSolution:
        """min ½zᵀHz + fᵀz s.t. Az = b (the last ``n_ineq`` rows: Az ≥ b), lb ≤ z ≤ ub."""
        sp = self._sp
        n, me = len(f), len(b)
        # constraints: [A; I] z in [b; lb] … [b; ub]; dense patterns keep the structure fixed
        Hs = sp.csc_matrix(np.triu(H) + 1e-30 * np.triu(np.ones((n, n))))
        M = np.vstack([A.reshape(me, n), np.eye(n)])
        Ms = sp.csc_matrix(M + 1e-30 * (M == 0))
        lo = np.concatenate([b, np.maximum(lb, -np.inf)])
        hi = np.concatenate([b, np.minimum(ub, np.inf)])
        hi[me - n_ineq:me] = np.inf
        start = time.perf_counter()
        if self._solver is None or self._shape != (n, me):
            self._solver = self._osqp.OSQP()
            self._solver.setup(P=Hs, q=f, A=Ms, l=lo, u=hi, **self._settings)
            self._shape = (n, me)
        else:
            self._solver.update(q=f, l=lo, u=hi, Px=Hs.data, Ax=Ms.data)
        res = self._solver.solve(raise_error=False)
        elapsed = time.perf_counter() - start
        status = str(res.info.status)
        ok = status.lower().startswith("solved") and np.all(np.isfinite(res.x))
        return QPSolution(np.asarray(res.x, float), bool(ok), f"osqp {status}",
                          int(res.info.iter), elapsed)


BACKENDS = {"daqp": DaqpBackend, "osqp": OsqpBackend}


def make_backend(name: str, **settings):
    """A QP backend by name: ``"daqp"`` or ``"osqp"``."""
    if name not in BACKENDS:
        raise SolverUnavailable(f"unknown QP solver {name!r}; choose one of "
                                f"{', '.join(BACKENDS)}")
    return BACKENDS[name](**settings)
