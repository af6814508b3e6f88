"""Backward Riccati sweep (5.12): time and accuracy against the LTI closed form.

Cases: random LTI systems with the stiff weights of 5.4.1 (Q = 100, R = 0.01) sampled on
a 20 ms grid over 1 s, n = 6 and n = 24 states (biped3d-tracked's reduced size), the
latter also with its states rescaled over two decades either way (``spread``). Each
method's S at every sample is compared with the exact solution (see
``tests/control/test_lqr.py::test_stiff_sweep_matches_the_closed_form``):

- ``contactopt``: :func:`contactopt.control.riccati_sweep` (adaptive RK45 per interval);
- ``fixed RK4``: the sweep it replaced (twelfth session), RK4 with sub-steps from
  h‖A − BR⁻¹BᵀS‖∞ ≤ 1, reproduced here for the record;
- ``scipy LSODA``: the peer, ``scipy.integrate.solve_ivp(method="LSODA")`` on the whole
  horizon at once (rtol 1e-8), S sampled by dense output.

    python bench/riccati.py
"""
from __future__ import annotations

import time

import numpy as np
import scipy.linalg as sla
from scipy.integrate import solve_ivp

from _table import report
from contactopt.control import riccati_sweep


def case(n: int, m: int, seed: int, spread: float = 0.0):
    """A random LTI case; ``spread`` > 0 rescales the states by T = diag(10^[−s, s])
    (A → T⁻¹AT, B → T⁻¹B): the same eigenvalues, but the badly scaled, non-normal
    matrices of mixed physical units, whose ‖A‖∞ is far above their spectral radius."""
    rng = np.random.default_rng(seed)
    A, B = rng.normal(size=(n, n)), rng.normal(size=(n, m))
    T = np.diag(np.logspace(-spread, spread, n))
    A, B = np.linalg.solve(T, A @ T), np.linalg.solve(T, B)
    return A, B, 100.0 * np.eye(n), 0.01 * np.eye(m), np.eye(n), np.arange(0, 1 + 1e-9, 0.02)


def exact(A, B, Q, R, S_T, t):
    S_inf = sla.solve_continuous_are(A, B, Q, R)
    G = B @ np.linalg.solve(R, B.T)
    A_c = A - G @ S_inf
    X = sla.solve_continuous_lyapunov(A_c, G)
    D = np.linalg.inv(S_T - S_inf)
    out = []
    for tk in t:
        E = sla.expm(A_c * (t[-1] - tk))
        out.append(S_inf + E.T @ np.linalg.solve(D - X + E @ X @ E.T, E))
    return np.array(out)


def fixed_rk4(A, B, Q, R, S_T, t):
    Rinv = np.linalg.inv(R)
    S = [S_T]
    Sk = S_T
    for k in range(len(t) - 2, -1, -1):
        H = t[k + 1] - t[k]
        a_cl = A - B @ Rinv @ (B.T @ Sk)
        n_sub = max(1, int(np.ceil(H * max(np.abs(a_cl).sum(axis=1).max(),
                                            np.abs(A).sum(axis=1).max()))))
        h = H / n_sub

        def rhs(X):
            XB = X @ B
            return Q + A.T @ X + X @ A - XB @ Rinv @ XB.T
        for _ in range(n_sub):
            k1 = rhs(Sk)
            k2 = rhs(Sk + 0.5 * h * k1)
            k3 = rhs(Sk + 0.5 * h * k2)
            k4 = rhs(Sk + h * k3)
            Sk = Sk + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
            Sk = 0.5 * (Sk + Sk.T)
        S.append(Sk)
    return np.array(S[::-1])


def lsoda(A, B, Q, R, S_T, t):
    n, Rinv = len(A), np.linalg.inv(R)

    def f(_, y):
        X = y.reshape(n, n)
        XB = X @ B
        return -(Q + A.T @ X + X @ A - XB @ Rinv @ XB.T).ravel()
    sol = solve_ivp(f, (t[-1], t[0]), S_T.ravel(), method="LSODA", rtol=1e-8,
                    atol=1e-8 * (1 + np.abs(S_T).max()), dense_output=True)
    return np.array([sol.sol(tk).reshape(n, n) for tk in t])


def main() -> None:
    methods = {
        "contactopt": lambda A, B, Q, R, S_T, t: riccati_sweep(
            t, np.broadcast_to(A, (len(t), *A.shape)), np.broadcast_to(B, (len(t), *B.shape)),
            Q, R, S_T),
        "fixed RK4": fixed_rk4,
        "scipy LSODA": lsoda,
    }
    rows = []
    for n, m, spread in ((6, 2, 0.0), (24, 12, 0.0), (24, 12, 2.0)):
        A, B, Q, R, S_T, t = case(n, m, seed=3, spread=spread)
        ref = exact(A, B, Q, R, S_T, t)
        for name, fn in methods.items():
            repeats = 1 if name != "contactopt" and n > 6 else 5
            times = []
            for _ in range(repeats):
                start = time.perf_counter()
                S = fn(A, B, Q, R, S_T, t)
                times.append(time.perf_counter() - start)
            err = float(np.abs(S - ref).max() / np.abs(ref).max())
            rows.append({"n": n, "spread": spread, "method": name, "median_s": float(np.median(times)),
                         "repeats": repeats, "rel_error": err})
    for r in rows:
        base = next(x for x in rows if (x["n"], x["spread"]) == (r["n"], r["spread"])
                    and x["method"] == "contactopt")
        r["time_vs_contactopt"] = r["median_s"] / base["median_s"]
    report("riccati", rows, ["n", "spread", "method", "median_s", "repeats", "rel_error",
                             "time_vs_contactopt"],
           notes="S at 51 samples over 1 s, Q = 100 I, R = 0.01 I; error: max |S − S_exact| "
                 "/ max |S_exact| over the samples")


if __name__ == "__main__":
    main()
