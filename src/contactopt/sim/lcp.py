"""Linear complementarity problems: find z with w = M z + q, 0 ≤ z ⊥ w ≥ 0 [25].

The time-stepping step (3.7)–(3.13) and the velocity-level impact law are LCPs. Solvers:

- :class:`Lemke` — Lemke's complementary pivoting method with a covering vector ``d``
  (default all ones) and the lexicographic minimum-ratio rule, which makes every pivot
  strictly decrease a perturbed objective, so the method terminates on degenerate
  problems too. For a copositive-plus M (P-matrices, positive semidefinite matrices and
  the contact LCP of (3.10)–(3.13)) ray termination proves that the LCP is infeasible.
  The pivoting runs in a small C kernel (``_lemke.c``, compiled at first use); a NumPy
  implementation of the same algorithm is the fallback and the test oracle.
- :func:`pgs` — projected Gauss–Seidel, for matrices with a positive diagonal.
- :func:`enumerate_solutions` — every solution by trying all 2ⁿ complementary bases
  (small n only): the oracle the tests compare Lemke against.

A failed solve raises :class:`~contactopt.errors.SolveError` carrying the problem
``(M, q)`` and the best iterate; no solver returns a silent wrong answer.
"""
from __future__ import annotations

import itertools
from dataclasses import dataclass
from enum import Enum

import numpy as np

from ..errors import DimensionError, SolveError
from ._native import load_kernel


class LCPStatus(Enum):
    """Outcome of an LCP solve."""
    SOLVED = "solved"
    INFEASIBLE = "infeasible"          # Lemke's ray termination
    ITERATION_LIMIT = "iteration_limit"
    INACCURATE = "inaccurate"          # ended, but the residual is above tolerance
    BAD_INPUT = "bad_input"


_STATUS = {0: LCPStatus.SOLVED, 1: LCPStatus.INFEASIBLE, 2: LCPStatus.ITERATION_LIMIT,
           3: LCPStatus.BAD_INPUT}


@dataclass(frozen=True)
class LCPSolution:
    """z, w = M z + q, how it was found, and its complementarity residual."""

    z: np.ndarray
    w: np.ndarray
    status: LCPStatus
    iterations: int
    method: str
    residual: float

    @property
    def success(self) -> bool:
        """True when the LCP was solved to tolerance."""
        return self.status is LCPStatus.SOLVED


def residual(M: np.ndarray, q: np.ndarray, z: np.ndarray) -> float:
    """max(−z, −w, |z ∘ w|) with w = M z + q, scaled by 1 + ‖q‖∞: zero at a solution."""
    w = M @ z + q
    viol = max(float(np.max(-z, initial=0.0)), float(np.max(-w, initial=0.0)),
               float(np.max(np.abs(z * w), initial=0.0)))
    return viol / (1.0 + float(np.max(np.abs(q), initial=0.0)))


def _check_problem(M, q):
    M = np.ascontiguousarray(M, dtype=float)
    q = np.ascontiguousarray(q, dtype=float).reshape(-1)
    n = q.size
    if M.shape != (n, n):
        raise DimensionError(f"LCP: M must be {n}×{n} to match q, got shape {M.shape}")
    if not (np.all(np.isfinite(M)) and np.all(np.isfinite(q))):
        raise DimensionError("LCP: M and q must be finite (got NaN or infinity)")
    return M, q


def _fail(message, status, z, M, q):
    return SolveError(message, status=status, last_iterate=z, problem=(M, q))


class Lemke:
    """Lemke's method with reusable workspace (one per simulator: no global state).

    Parameters
    ----------
    backend : "auto" (native if a C compiler exists, else NumPy), "native" or "numpy"
    tol : pivot tolerance; entries below it are not pivoted on
    accept : largest complementarity residual (see :func:`residual`) counted as solved
    """

    def __init__(self, backend: str = "auto", *, tol: float = 1e-12, accept: float = 1e-8,
                 max_iter: int | None = None):
        if backend not in ("auto", "native", "numpy"):
            raise ValueError(f"Lemke backend must be 'auto', 'native' or 'numpy', got {backend!r}")
        kernel = load_kernel() if backend != "numpy" else None
        if backend == "native" and kernel is None:
            from ..errors import SolverUnavailable
            raise SolverUnavailable("the native Lemke kernel needs a C compiler (gcc, cc or "
                                    "clang); use backend='numpy'")
        self._kernel = kernel
        self.backend = "native" if kernel is not None else "numpy"
        self.tol, self.accept, self.max_iter = tol, accept, max_iter
        self._work: dict[int, tuple] = {}

    def solve(self, M, q, d=None, *, check: bool = True) -> LCPSolution:
        """Solve LCP(M, q); raise SolveError (with the problem and iterate) on failure."""
        M = np.ascontiguousarray(M, dtype=float)
        q = np.ascontiguousarray(q, dtype=float).reshape(-1)
        n = q.size
        if M.shape != (n, n):
            raise DimensionError(f"LCP: M must be {n}×{n} to match q, got shape {M.shape}")
        if d is None:
            d = self._ones(n)
        else:
            d = np.ascontiguousarray(d, dtype=float).reshape(-1)
            if d.size != n or not np.all(d > 0):
                raise DimensionError(f"LCP: the covering vector d must be {n} positive entries")
        max_iter = self.max_iter or max(50, 10 * n)
        if self._kernel is not None:
            code, z, w, iters, res = self._native(M, q, d, max_iter)
        else:
            code, z, iters = lemke_numpy(M, q, d, max_iter=max_iter, tol=self.tol)
            w, res = M @ z + q, residual(M, q, z)
        status = _STATUS[code]
        if status is LCPStatus.SOLVED and not res <= self.accept:
            status = LCPStatus.INACCURATE
        sol = LCPSolution(z, w, status, iters, self.method, res)
        if check and status is not LCPStatus.SOLVED:
            raise _fail(f"Lemke's method failed on an LCP of size {n}: {status.value} after "
                        f"{iters} pivots (complementarity residual {res:.2e}). Ray "
                        "termination on a copositive-plus M means the LCP has no solution.",
                        status, z, M, q)
        return sol

    @property
    def method(self) -> str:
        """Name of the solver and its backend (native C or NumPy)."""
        return f"lemke/{self.backend}"

    def _ones(self, n):
        key = ("ones", n)
        if key not in self._work:
            self._work[key] = np.ones(n)
        return self._work[key]

    def _native(self, M, q, d, max_iter):
        n = q.size
        if n not in self._work:
            T = np.empty(max(n * (2 * n + 2), 1))
            basis = np.empty(max(n, 1), dtype=np.intc)
            ints = np.zeros(1, dtype=np.intc)
            out = np.empty(2 * n + 1)
            self._work[n] = (T, basis, ints, out, T.ctypes.data, basis.ctypes.data,
                             ints.ctypes.data, out.ctypes.data, out[n:].ctypes.data,
                             out[2 * n:].ctypes.data)
        T, basis, ints, out, pT, pb, pi, pz, pw, pr = self._work[n]
        code = self._kernel(n, M.ctypes.data, q.ctypes.data, d.ctypes.data, pz, pT, pb,
                            max_iter, self.tol, pi, pw, pr)
        return code, out[:n].copy(), out[n:2 * n].copy(), int(ints[0]), float(out[2 * n])


def lemke(M, q, d=None, *, backend: str = "auto", **options) -> LCPSolution:
    """Solve LCP(M, q) by Lemke's method (see :class:`Lemke`)."""
    return Lemke(backend, **options).solve(M, q, d)


def _lex_less(T, a, pa, b, pb, n):
    ra = np.concatenate(([T[a, -1]], T[a, :n])) / pa
    rb = np.concatenate(([T[b, -1]], T[b, :n])) / pb
    scale = 1e-12 * (1.0 + np.abs(ra) + np.abs(rb))
    for x, y, s in zip(ra, rb, scale):
        if x < y - s:
            return True
        if x > y + s:
            return False
    return False


def lemke_numpy(M, q, d, *, max_iter: int, tol: float = 1e-12):
    """The reference Lemke pivoting, identical to the C kernel: (code, z, pivots).

    On failure z is the almost-complementary iterate with the smallest artificial
    variable z0 met along the path (the best iterate).
    """
    n = q.size
    T = np.hstack([np.eye(n), -M, -d.reshape(-1, 1), q.reshape(-1, 1)])
    basis = list(range(n))
    r = None
    for i in range(n):
        if q[i] < 0 and (r is None or _lex_less(T, i, d[i], r, d[r], n)):
            r = i
    if r is None:
        return 0, np.zeros(n), 0
    enter, code, k = 2 * n, 2, 0
    best_z0, z = np.inf, np.zeros(n)
    for k in range(max_iter):
        T[r] /= T[r, enter]
        col = T[:, enter].copy()
        col[r] = 0.0
        T -= np.outer(col, T[r])
        leaving, basis[r] = basis[r], enter
        if leaving == 2 * n:
            code = 0
            break
        z0 = T[basis.index(2 * n), -1]
        if z0 < best_z0:                  # the best almost-complementary iterate so far
            best_z0, z = z0, _read_z(T, basis, n)
        enter = leaving + n if leaving < n else leaving - n
        rows = [i for i in range(n) if T[i, enter] > tol]
        if not rows:
            code = 1
            break
        r = rows[0]
        for i in rows[1:]:
            if _lex_less(T, i, T[i, enter], r, T[r, enter], n):
                r = i
        z0 = [i for i in rows if basis[i] == 2 * n]
        if z0 and z0[-1] != r:
            a = T[z0[-1], -1] / T[z0[-1], enter]
            b = T[r, -1] / T[r, enter]
            if a <= b + 1e-12 * (1.0 + abs(b)):
                r = z0[-1]
    if code == 0:
        z = _read_z(T, basis, n)
    return code, z, (max_iter if code == 2 else k + 1)


def _read_z(T, basis, n) -> np.ndarray:
    z = np.zeros(n)
    for i, b in enumerate(basis):
        if n <= b < 2 * n:
            z[b - n] = T[i, -1]
    return z


def pgs(M, q, z0=None, *, max_iter: int = 2000, tol: float = 1e-10,
        relaxation: float = 1.0, check: bool = True) -> LCPSolution:
    """Projected Gauss–Seidel: z_i ← max(0, z_i − ω (M_i z + q_i) / M_ii).

    Converges for symmetric positive definite M (and for H-matrices with a positive
    diagonal); needs M_ii > 0. Stops when :func:`residual` is below ``tol``.
    """
    M, q = _check_problem(M, q)
    n = q.size
    diag = np.diag(M).copy()
    if np.any(diag <= 0):
        raise _fail("projected Gauss–Seidel needs a positive diagonal; rows "
                    f"{np.flatnonzero(diag <= 0).tolist()} have M_ii ≤ 0 (use Lemke)",
                    LCPStatus.BAD_INPUT, np.zeros(n), M, q)
    z = np.zeros(n) if z0 is None else np.maximum(np.asarray(z0, float).reshape(-1), 0)
    res, k = residual(M, q, z), 0
    for k in range(1, max_iter + 1):
        for i in range(n):
            z[i] = max(0.0, z[i] - relaxation * (M[i] @ z + q[i]) / diag[i])
        res = residual(M, q, z)
        if res <= tol:
            return LCPSolution(z, M @ z + q, LCPStatus.SOLVED, k, "pgs", res)
    sol = LCPSolution(z, M @ z + q, LCPStatus.ITERATION_LIMIT, k, "pgs", res)
    if check:
        raise _fail(f"projected Gauss–Seidel did not converge in {max_iter} sweeps "
                    f"(residual {res:.2e} > {tol:.0e})", sol.status, z, M, q)
    return sol


def enumerate_solutions(M, q, *, tol: float = 1e-9) -> list[np.ndarray]:
    """Every solution of LCP(M, q) with a nonsingular complementary basis (n ≤ 12).

    For each index set S, solve M_SS z_S = −q_S with z elsewhere 0 and keep it when
    z ≥ 0 and w ≥ 0; degenerate duplicates are merged. Exhaustive and exponential: the
    oracle for tests.
    """
    M, q = _check_problem(M, q)
    n = q.size
    if n > 12:
        raise DimensionError(f"enumerate_solutions is exponential; n = {n} > 12")
    found = []
    for r in range(n + 1):
        for S in itertools.combinations(range(n), r):
            z = np.zeros(n)
            if S:
                idx = list(S)
                try:
                    z[idx] = np.linalg.solve(M[np.ix_(idx, idx)], -q[idx])
                except np.linalg.LinAlgError:
                    continue
            if residual(M, q, z) <= tol and not any(np.allclose(z, f, atol=1e-9)
                                                     for f in found):
                found.append(z)
    return found
