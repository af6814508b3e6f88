"""Impact laws: (3.2)–(3.3), Routh's method on the cases of Figure 3-1, Painlevé,
simultaneous impacts (3.2.2)."""
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from contactopt.errors import ModelError, SolveError
from contactopt.model import ContactSystem, KinematicTree, PointContact
from contactopt.sim.impact import (inelastic_impact, lcp_impact, routh_impact,
                                   simultaneous_impact)
from contactopt.sim.routh import routh_path

M_ROD, I_ROD = 1.0, 0.1


def rod(r, mu, inertia=I_ROD):
    """A planar body whose contact point sits at r = (r_x, r_z) from its centre of mass.

    At pitch 0: c_N = v_z − ω r_x, c_T = v_x + ω r_z, so with H = diag(m, m, I)
    W_NN = 1/m + r_x²/I, W_TT = 1/m + r_z²/I, W_NT = −r_x r_z / I.
    """
    tree = KinematicTree("planar", name="rod")
    tree.add_floating_base("rod", mass=M_ROD, inertia=inertia)
    return ContactSystem(tree, [PointContact("tip", "rod", (r[0], 0, r[1]), mu=mu)])


def _W(r, inertia=I_ROD):
    rx, rz = r
    return (1 / M_ROD + rx ** 2 / inertia, -rx * rz / inertia, 1 / M_ROD + rz ** 2 / inertia)


def _velocity(c_n, c_t, omega, r):
    """Generalized velocity (v_x, v_z, ω) with contact velocity (c_N, c_T)."""
    return np.array([c_t - omega * r[1], c_n + omega * r[0], omega])


def _v_plus(v, r, lam_n, lam_t, inertia=I_ROD):
    rx, rz = r
    return v + np.array([lam_t / M_ROD, lam_n / M_ROD, (-rx * lam_n + rz * lam_t) / inertia])


def test_frictionless_routh_reduces_to_inelastic_3_2_3_3():
    r = (0.3, -0.2)
    system = rod(r, mu=0.0)
    v = _velocity(-1.0, 0.4, 0.5, r)
    q = np.zeros(3)
    H, Jn = system.mass_matrix(q), system.J_n(q)
    Hi = np.linalg.inv(H)
    lam = -np.linalg.solve(Jn @ Hi @ Jn.T, Jn @ v)                          # (3.2)
    v_plus = (np.eye(3) - Hi @ Jn.T @ np.linalg.solve(Jn @ Hi @ Jn.T, Jn)) @ v  # (3.3)
    for out in (inelastic_impact(system, q, v, "tip"), routh_impact(system, q, v, 0),
                lcp_impact(system, q, v, [0])):
        np.testing.assert_allclose(out.impulse_n, lam, atol=1e-12)
        np.testing.assert_allclose(out.v_plus, v_plus, atol=1e-12)
        np.testing.assert_allclose(out.impulse_t, 0.0, atol=1e-12)
    assert abs(Jn @ v_plus).max() < 1e-12


def test_routh_sliding_to_sticking_figure_3_1a():
    r, mu = (0.2, -0.3), 0.6
    WNN, WNT, WTT = _W(r)
    cN0, cT0 = -1.0, -0.5                     # sliding backward: J_T v < 0
    # by hand: slip along the ray Λ' = (1, μ) until c_T = 0, then stick until c_N = 0
    s1 = -cT0 / (WNT + mu * WTT)
    k = -WNT / WTT
    assert abs(k) <= mu                       # sticking is inside the cone
    cN1 = cN0 + s1 * (WNN + mu * WNT)
    s2 = -cN1 / (WNN + k * WNT)
    lam_n, lam_t = s1 + s2, mu * s1 + k * s2
    v = _velocity(cN0, cT0, 0.0, r)
    out = routh_impact(rod(r, mu), np.zeros(3), v, "tip")
    assert out.path.phases == ("0:slip-", "0:stick")
    np.testing.assert_allclose(out.impulse_n, [lam_n], rtol=1e-12)
    np.testing.assert_allclose(out.impulse_t, [lam_t], rtol=1e-12)
    np.testing.assert_allclose(out.v_plus, _v_plus(v, r, lam_n, lam_t), atol=1e-12)
    np.testing.assert_allclose(out.path.velocity, [0.0, 0.0], atol=1e-12)
    np.testing.assert_allclose(out.path.c[1], [cN1, 0.0], atol=1e-12)   # the kink
    # a sticking end state: the velocity LCP (maximal dissipation) agrees here
    np.testing.assert_allclose(lcp_impact(rod(r, mu), np.zeros(3), v, [0]).v_plus,
                               out.v_plus, atol=1e-10)


def test_routh_slip_reversal_figure_3_1b():
    r, mu = (0.5, -0.5), 0.3
    WNN, WNT, WTT = _W(r, 0.1)
    assert abs(WNT / WTT) > mu                # sticking would leave the cone
    cN0, cT0 = -1.0, -0.5
    s1 = -cT0 / (WNT + mu * WTT)              # along Λ' = (1, +μ) until c_T = 0
    cN1 = cN0 + s1 * (WNN + mu * WNT)
    s2 = -cN1 / (WNN - mu * WNT)              # reversed: along Λ' = (1, −μ)
    lam_n, lam_t = s1 + s2, mu * (s1 - s2)
    v = _velocity(cN0, cT0, 0.0, r)
    out = routh_impact(rod(r, mu), np.zeros(3), v, "tip")
    assert out.path.phases == ("0:slip-", "0:slip+")
    np.testing.assert_allclose(out.impulse_n, [lam_n], rtol=1e-12)
    np.testing.assert_allclose(out.impulse_t, [lam_t], rtol=1e-12)
    np.testing.assert_allclose(out.v_plus, _v_plus(v, r, lam_n, lam_t), atol=1e-12)
    assert out.path.velocity[1] == pytest.approx((WNT - mu * WTT) * s2)
    assert out.path.velocity[1] > 0           # it now slides forward


def test_painleve_impact_without_collision_follows_the_footnote():
    # c_N = 0 while sliding, and W_NN − μ σ W_NT < 0: consistency needs an impulse
    r, mu, inertia = (0.1, -0.1), 3.0, 0.01
    WNN, WNT, WTT = _W(r, inertia)
    assert WNN - mu * WNT < 0
    v = _velocity(0.0, 1.0, 0.0, r)
    out = routh_impact(rod(r, mu, inertia), np.zeros(3), v, "tip")
    s1 = 1.0 / (mu * WTT - WNT)               # slip (σ = +1) until c_T = 0
    k = -WNT / WTT
    s2 = -(s1 * (WNN - mu * WNT)) / (WNN + k * WNT)
    assert out.path.phases == ("0:slip+", "0:stick")
    np.testing.assert_allclose(out.impulse_n, [s1 + s2], rtol=1e-12)
    np.testing.assert_allclose(out.impulse_t, [-mu * s1 + k * s2], rtol=1e-12)
    # with little friction there is no paradox and no impulse
    calm = routh_impact(rod(r, 0.5, inertia), np.zeros(3), v, "tip")
    assert calm.impulse_n[0] == 0.0 and calm.path.phases == ()


def _flat_box(inertia, mu=0.0, w=0.1):
    tree = KinematicTree("planar", name="box")
    tree.add_floating_base("box", mass=1.0, inertia=inertia)
    return ContactSystem(tree, [PointContact("left", "box", (-w, 0, -w), mu=mu),
                                PointContact("right", "box", (w, 0, -w), mu=mu)])


def test_simultaneous_impacts_sequential_and_weighted_outcome_sets():
    box = _flat_box(inertia=0.02)     # W_NN,01 = 1/m − w²/I > 0: one corner's impulse lifts
                                      # the other
    q, v = np.zeros(3), np.array([0.0, -1.0, 0.0])
    seq = simultaneous_impact(box, q, v, ["left", "right"], mode="sequential")
    sim = simultaneous_impact(box, q, v, ["left", "right"], mode="simultaneous", samples=4)
    assert len(seq.outcomes) == 2 and not seq.unique          # mirror images
    assert seq.outcomes[0].v_plus[2] == pytest.approx(-seq.outcomes[1].v_plus[2])
    assert len(sim.outcomes) == 5                             # 5 weights, 5 outcomes
    H = box.mass_matrix(q)
    for out in seq.outcomes + sim.outcomes:
        assert (box.J_n(q) @ out.v_plus >= -1e-9).all()          # consistent
        assert out.v_plus @ H @ out.v_plus <= v @ H @ v + 1e-12   # dissipative
        assert (out.impulse_n >= -1e-12).all()
    symmetric = [o for o in sim.outcomes if abs(o.v_plus[2]) < 1e-12]
    assert len(symmetric) == 1
    np.testing.assert_allclose(symmetric[0].v_plus, 0.0, atol=1e-12)  # lands flat
    np.testing.assert_allclose(lcp_impact(box, q, v, [0, 1]).v_plus, 0.0, atol=1e-10)


def test_decoupled_simultaneous_impacts_are_unique():
    box = _flat_box(inertia=1.0 * 0.1 ** 2)             # I = m w²: W_NN is diagonal
    q, v = np.zeros(3), np.array([0.0, -1.0, 0.7])
    W = box.J_n(q) @ np.linalg.inv(box.mass_matrix(q)) @ box.J_n(q).T
    assert abs(W[0, 1]) < 1e-12
    for mode in ("sequential", "simultaneous"):
        res = simultaneous_impact(box, q, v, [0, 1], mode=mode)
        assert res.unique, mode
        np.testing.assert_allclose(box.J_n(q) @ res.outcomes[0].v_plus, 0.0, atol=1e-10)


def test_bad_contact_names_and_3d_are_refused():
    system = rod((0.1, -0.1), 0.5)
    with pytest.raises(ModelError, match="no contact 'toe'"):
        routh_impact(system, np.zeros(3), np.zeros(3), "toe")
    tree = KinematicTree("3d", name="b")
    tree.add_floating_base("b", mass=1.0, inertia=0.1)
    ball = ContactSystem(tree, [PointContact("g", "b", (0, 0, -0.1))])
    with pytest.raises(ModelError, match="planar"):
        routh_impact(ball, np.array([0, 0, 0.1, 0, 0, 0, 1.0]), np.zeros(6), "g")


@settings(max_examples=300, deadline=None)
@given(a=st.floats(0.2, 5), b=st.floats(-0.95, 0.95), c=st.floats(0.2, 5),
       cn=st.floats(-3, 0.0), ct=st.floats(-3, 3), mu=st.floats(0, 3))
def test_routh_paths_are_consistent_dissipative_and_inside_the_cone(a, b, c, cn, ct, mu):
    W = np.array([[a, b * np.sqrt(a * c)], [b * np.sqrt(a * c), c]])   # SPD Delassus
    c0 = np.array([cn, ct])
    path = routh_path(W, c0, np.array([mu]))
    lam_n, lam_t = path.impulse
    end = c0 + W @ path.impulse
    np.testing.assert_allclose(path.velocity, end, atol=1e-9)
    assert lam_n >= -1e-12 and abs(lam_t) <= mu * lam_n + 1e-9        # Coulomb
    assert end[0] >= -1e-9                                             # no approach
    if cn < -1e-9:
        assert abs(end[0]) <= 1e-9 * (1 + abs(cn))                     # inelastic
    Wi = np.linalg.inv(W)
    assert end @ Wi @ end <= c0 @ Wi @ c0 + 1e-9                       # dissipative
    for k in range(1, len(path.P)):                                    # Λ_N increases
        assert path.P[k, 0] >= path.P[k - 1, 0] - 1e-12


def test_simultaneous_routh_paths_are_consistent_or_refused():
    """Random 2–3 contact impacts with random weights: every returned outcome leaves no
    contact approaching, obeys Coulomb at each contact and dissipates; the rare
    configurations without a consistent impulse direction raise a SolveError."""
    rng = np.random.default_rng(11)
    refused = 0
    for _ in range(600):
        k = int(rng.integers(2, 4))
        A = rng.normal(size=(2 * k, 2 * k))
        W = A @ A.T + 0.05 * np.eye(2 * k)
        c0 = np.concatenate([-2 * rng.random(k), rng.normal(size=k)])
        if rng.random() < 0.3:
            c0[rng.integers(k)] = 0.0
        mu = 1.5 * rng.random(k)
        try:
            path = routh_path(W, c0, mu, weights=rng.random(k))
        except SolveError as err:
            assert err.status in ("inconsistent", "unbounded_impulse")
            refused += 1
            continue
        P, end = path.impulse, c0 + W @ path.impulse
        assert (end[:k] >= -1e-8).all() and (P[:k] >= -1e-10).all()
        assert (np.abs(P[k:]) <= mu * P[:k] + 1e-8).all()
        Wi = np.linalg.inv(W)
        assert end @ Wi @ end <= c0 @ Wi @ c0 + 1e-8
    assert refused <= 12
