"""Jump Riccati through an impact: a point mass lands (3.3) and slides or sticks."""
import numpy as np
import pytest

from contactopt.control import ConstrainedDynamics, Nominal, design_lqr
from contactopt.control.design import linearize_nominal, saltation
from contactopt.robots import build_model

G, Z0, VX = 9.81, 1.0, 1.0
T_IMPACT = np.sqrt(2 * Z0 / G)


def landing_nominal(after: str, T: float = 1.0, n: int = 41) -> Nominal:
    """Free flight from (0, Z0) at speed VX, impact at T_IMPACT, then ``after`` (the
    active set: "ground" sticks, "ground/normal" slides without friction)."""
    t1 = np.linspace(0.0, T_IMPACT, n)
    t2 = np.linspace(T_IMPACT, T, n)
    q1 = np.c_[VX * t1, Z0 - 0.5 * G * t1 ** 2]
    v1 = np.c_[np.full(n, VX), -G * t1]
    x_land = VX * T_IMPACT
    if after == "ground":
        q2, v2 = np.c_[np.full(n, x_land), np.zeros(n)], np.zeros((n, 2))
    else:
        q2, v2 = np.c_[x_land + VX * (t2 - T_IMPACT), np.zeros(n)], np.c_[np.full(n, VX),
                                                                          np.zeros(n)]
    return Nominal.build(np.r_[t1, t2], np.r_[q1, q2], np.r_[v1, v2], np.zeros((2 * n, 1)),
                         [()] * n + [(after,)] * n, impact_times=[T_IMPACT])


def land_and_stick(x0):
    """The exact hybrid flow of the point mass: flight, inelastic sticking impact."""
    x, z, vx, vz = x0
    t_hit = (vz + np.sqrt(vz ** 2 + 2 * G * z)) / G
    return np.array([x + vx * t_hit, 0.0, 0.0, 0.0]), t_hit


def test_saltation_matrix_matches_finite_differences_of_the_hybrid_flow():
    system = build_model("point-mass")
    nominal = landing_nominal("ground")
    dyn = ConstrainedDynamics(system)
    segments, lins = linearize_nominal(dyn, nominal)
    before, after = segments
    Xi = saltation(dyn, nominal, before, after, lins[before.stop - 1], lins[after.start])
    x_minus = np.r_[nominal.q[before.stop - 1], nominal.v[before.stop - 1]]
    # state just before the impact, propagated through it: δx⁺ = Ξ δx⁻ (flight is linear)
    base, t_hit = land_and_stick(x_minus + np.r_[0, 1e-12, 0, 0])
    eps = 1e-6
    fd = np.zeros((4, 4))
    for i in range(4):
        dx = np.zeros(4)
        dx[i] = eps
        # compare at a common time after both impacts, with the flight shifted back
        plus, t_p = land_and_stick(x_minus + np.r_[0, 1e-12, 0, 0] + dx)
        minus, t_m = land_and_stick(x_minus + np.r_[0, 1e-12, 0, 0] - dx)
        fd[:, i] = (plus - minus) / (2 * eps)
    assert np.allclose(Xi, fd, atol=1e-5), (Xi, fd)
    # the saltation term matters: without it δz would survive the impact
    assert abs(Xi[0, 1] + VX / (-G * T_IMPACT)) < 1e-9 and abs(Xi[1, 1]) < 1e-12


def test_jump_riccati_carries_the_cost_to_go_through_the_impact():
    system = build_model("point-mass")
    nominal = landing_nominal("ground/normal")
    Q = np.diag([10.0, 10.0, 1.0, 1.0])
    lqr = design_lqr(system, nominal, Q, 0.1)
    assert lqr.jumps == (pytest.approx(T_IMPACT),)
    dyn = ConstrainedDynamics(system)
    segments, lins = linearize_nominal(dyn, nominal)
    before, after = segments
    Xi = saltation(dyn, nominal, before, after, lins[before.stop - 1], lins[after.start])
    a, b = before.stop - 1, after.start
    assert np.allclose(lqr.S[a], Xi.T @ lqr.S[b] @ Xi, rtol=1e-10, atol=1e-10)
    # after the impact the cost-to-go ignores directions off the manifold z = ż = 0
    off = np.array([0.0, 1.0, 0.0, 0.0])
    assert np.abs(lqr.S[b] @ off).max() < 1e-9
    # frictionless sliding: a height error just before landing is erased by it (Ξ's
    # saltation term), while earlier in flight it costs Q's running cost until landing
    assert abs(off @ lqr.S[a] @ off) < 1e-9
    assert off @ lqr.S[0] @ off > 1.0
    assert lqr.manifold_residual < 1e-8
    # the gain in flight acts on x, the only input direction
    assert np.abs(lqr.K[0]).max() > 0


def test_phase_reset_at_early_and_late_touchdowns():
    from contactopt.control import QPController
    system = build_model("point-mass")
    nominal = landing_nominal("ground/normal")
    lqr = design_lqr(system, nominal, np.diag([10.0, 10.0, 1.0, 1.0]), 0.1)
    early = QPController(system, lqr, resync_window=0.02)
    t = T_IMPACT - 0.01
    landed_q, landed_v = np.array([VX * t, 0.0]), np.array([VX, 0.0])
    assert early.clock(t, landed_q, landed_v, system.phi(landed_q)) == pytest.approx(
        T_IMPACT)
    assert early.clock(t + 0.005, landed_q, landed_v, system.phi(landed_q)) == \
        pytest.approx(T_IMPACT + 0.005)                     # the clock runs on, shifted
    late = QPController(system, lqr, resync_window=0.02)
    air_q, air_v = np.array([VX * T_IMPACT, 0.01]), np.array([VX, -4.0])
    held = late.clock(T_IMPACT + 0.005, air_q, air_v, system.phi(air_q))
    assert held < T_IMPACT and held == pytest.approx(T_IMPACT, abs=1e-8)
    assert late.lqr.nominal.active_at(held) == late.lqr.nominal.active[0]
    released = late.clock(T_IMPACT + 0.03, air_q, air_v, system.phi(air_q))
    assert released > T_IMPACT                               # held for the window only
    off = QPController(system, lqr)                          # default: no phase reset
    assert off.clock(t, landed_q, landed_v, system.phi(landed_q)) == pytest.approx(t)
