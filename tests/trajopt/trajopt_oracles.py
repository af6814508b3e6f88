"""Known answers computed without any NLP solver: the oracles of the trajopt tests."""
from __future__ import annotations

import numpy as np


def pushed_block_optimum(mass, mu, g, distance, duration, N):
    """Exact optimum of min Σ h u_k² for a point mass pushed ``distance`` from rest to rest
    in N backward-Euler steps (4.2) with Coulomb friction (4.4)–(4.6).

    While the block slides forward friction is −μmg. At the last step v_N = 0, so the
    friction force f_N may be anywhere in [−μmg, μmg]; the optimum is f_N = clip(w_N) for
    the net force w_N. Each case (f_N = −μmg, f_N = w_N, f_N = +μmg) is an equality QP
    in w; the self-consistent one is the global optimum (the problem is convex).
    """
    h, c = duration / N, mu * mass * g
    k = np.arange(1, N + 1)
    A = np.vstack([np.ones(N), (N - k + 1).astype(float)])      # Σ w = 0, x_N = d
    b = np.r_[0.0, distance * mass / h ** 2]
    for case in ("brake", "free", "push"):
        qlast, shift = {"brake": (2.0, c), "free": (0.0, 0.0), "push": (2.0, -c)}[case]
        Q = np.diag(np.r_[np.full(N - 1, 2.0), qlast])
        rhs = -2.0 * np.r_[np.full(N - 1, c), shift]
        K = np.block([[Q, -A.T], [A, np.zeros((2, 2))]])
        w = np.linalg.solve(K, np.r_[rhs, b])[:N]
        ok = {"brake": w[-1] <= -c, "free": abs(w[-1]) <= c, "push": w[-1] >= c}[case]
        if ok:
            break
    v = h / mass * np.cumsum(w)
    assert np.all(v[:-1] > 0), "the block would stop early: oracle not valid"
    f_last = np.clip(w[-1], -c, c)
    u = np.r_[w[:-1] + c, w[-1] - f_last]
    return float(h * np.sum(u ** 2)), u


def dropped_ball(z0, vx0, h, N, g, mu, mass=1.0):
    """Backward-Euler time-stepping (3.7)–(3.13) of a point mass on flat ground, solved by
    cases (free flight, or the impulse that stops it on the surface, with the friction
    impulse clipped to the cone). Returns x, z (N+1) and normal forces λ_N (N)."""
    x, z, vx, vz = 0.0, z0, vx0, 0.0
    xs, zs, lam = [x], [z], []
    for _ in range(N):
        vz_free = vz - h * g
        if z + h * vz_free >= 0:
            vz, ln = vz_free, 0.0
        else:
            vz = -z / h
            ln = mass * (vz - vz_free) / h
        fmax = mu * ln * h / mass
        vx = np.sign(vx) * max(abs(vx) - fmax, 0.0)
        x, z = x + h * vx, z + h * vz
        xs.append(x), zs.append(z), lam.append(ln)
    return np.array(xs), np.array(zs), np.array(lam)
