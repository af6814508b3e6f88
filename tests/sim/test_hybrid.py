"""Event-driven simulation: exact event times, modes, impact laws, energy."""
import numpy as np
import pytest

from contactopt.errors import ModelError
from contactopt.robots import ball
from contactopt.sim.hybrid import HybridSimulator, Mode, simulate_hybrid
from contactopt.sim.impact import InelasticLaw, LCPLaw, RouthLaw

from .sim_systems import cube_3d, planar_block

G = 9.81


def test_sliding_block_sticks_at_the_exact_time(block):
    mu, v0 = 0.5, 2.0
    sim = HybridSimulator(block)
    assert sim.find_mode(np.array([0, 0.1, 0]), np.array([v0, 0, 0]), np.zeros(0)) == \
        Mode(closed=(0, 1), slide=(1, 1))
    r = sim.simulate([0, 0.1, 0], [v0, 0, 0], 0.6)
    stick = [e for e in r.events if e["kind"] == "stick"]
    assert len(stick) == 1
    assert abs(stick[0]["t"] - v0 / (mu * G)) < 1e-9
    k = int(np.argmin(np.abs(r.t - stick[0]["t"])))
    assert abs(r.q[k, 0] - v0 ** 2 / (2 * mu * G)) < 1e-9
    assert np.abs(r.v[-1]).max() < 1e-9 and np.abs(r.q[:, 2]).max() < 1e-12


@pytest.mark.parametrize("law", [InelasticLaw(), RouthLaw(), LCPLaw()])
def test_dropped_ball_impacts_at_the_exact_time_and_rests(law):
    system = ball()
    r = simulate_hybrid(system, system.nominal_q, [0.3, 0.0], 1.0, law=law)
    impact = r.events[0]
    assert impact["kind"] == "impact"
    drop = system.phi(system.nominal_q)[0]
    assert abs(impact["t"] - np.sqrt(2 * drop / G)) < 1e-9
    assert min(system.phi(q)[0] for q in r.q) > -1e-9
    assert abs(r.v[-1, 1]) < 1e-9
    assert abs(r.v[-1, 0]) < 1e-9
    if isinstance(law, InelasticLaw):   # a frictionless impact keeps v_x; it then slides
        stick = [e["t"] for e in r.events if e["kind"] == "stick"]
        mu = system.contacts[0].mu
        assert stick == [pytest.approx(impact["t"] + 0.3 / (mu * G), abs=1e-9)]
    else:                               # the frictional impulse μ Λ_N stops it at once
        assert len(r.events) == 1


def test_energy_is_conserved_between_events_and_lost_at_impacts():
    system = planar_block(mu=0.8)
    q0, v0 = np.array([0, 0.4, 0.3]), np.array([0.5, 0.0, 4.0])
    r = simulate_hybrid(system, q0, v0, 0.8, output_dt=1e-3)
    E = r.energy(system)
    assert np.diff(E).max() <= 1e-7
    assert any(e["kind"] == "impact" for e in r.events)
    assert min(system.phi(q).min() for q in r.q) > -1e-7


def test_3d_models_are_refused_with_advice():
    with pytest.raises(ModelError, match="time stepping"):
        HybridSimulator(cube_3d())


def test_loop_closures_and_joint_limits_in_hybrid_simulation():
    from contactopt.robots import PendulumParams, pendulum_maximal, pendulum_state

    from .sim_systems import limited_pendulum

    p = PendulumParams()
    closed = pendulum_maximal(p)
    r = simulate_hybrid(closed, pendulum_state(p, p.initial_angle), np.zeros(3), 1.5)
    assert np.ptp(r.energy(closed)) < 1e-7
    assert np.abs([closed.bilateral_phi(q) for q in r.q]).max() < 1e-8
    limited = limited_pendulum(-0.5, 0.5)
    r = simulate_hybrid(limited, [0.0], [3.0], 0.5)
    assert [(e["kind"], e["contact"]) for e in r.events] == [("impact", "limit:pivot:upper")]
    assert r.q.max() <= 0.5 + 1e-9
    # the limit is frictionless and inelastic: all kinetic energy is lost at the stop
    assert r.energy(limited)[-1] == pytest.approx(-G * 0.5 * np.cos(0.5), abs=1e-7)


def test_penetrating_initial_states_are_refused(block):
    with pytest.raises(ModelError, match="penetrates 'c0'"):
        simulate_hybrid(block, [0, 0.05, 0], np.zeros(3), 0.1)


def test_a_pinned_rod_falls_onto_the_floor_and_rests():
    """Loop closure and contact together: a rod pinned at one end (maximal coordinates)
    swings down onto a floor under its free end; it must come to rest on it."""
    from contactopt.model import ContactSystem, FlatTerrain, KinematicTree, LoopClosure, \
        PointContact

    tree = KinematicTree("planar", name="rod-on-floor")
    tree.add_floating_base("rod", mass=1.0, inertia=1 / 12)
    pin = LoopClosure("pivot", "rod", (0, 0, 0.5), axes=("x", "z"))
    floor = FlatTerrain(height=-0.5)           # the tip touches it where cos θ = 1/2
    tip = PointContact("tip", "rod", (0, 0, -0.5), mu=0.8, terrain=floor)
    system = ContactSystem(tree, [tip], bilateral=[pin])
    theta0 = 1.2                                      # released from rest at 1.2 rad
    q0 = np.array([-0.5 * np.sin(theta0), -0.5 * np.cos(theta0), theta0])
    r = simulate_hybrid(system, q0, np.zeros(3), 1.5)
    kinds = [e["kind"] for e in r.events]
    assert kinds[0] == "impact" and len(kinds) <= 5    # no chattering between modes
    # the tip reaches the floor (height −0.5 below the pin at height 0): cos θ = 0.5
    assert abs(abs(r.q[-1, 2]) - np.pi / 3) < 1e-6
    assert np.abs(r.v[-1]).max() < 1e-8
    assert np.abs([system.bilateral_phi(q) for q in r.q]).max() < 1e-8
    assert np.diff(r.energy(system)).max() <= 1e-7


def test_a_block_landing_flat_impacts_on_both_corners_at_once():
    system = planar_block(mu=0.5)
    r = simulate_hybrid(system, [0, 0.3, 0], [0, 0, 0], 0.5)
    impacts = [e for e in r.events if e["kind"] == "impact"]
    assert len(impacts) == 1                               # one simultaneous impact
    assert np.count_nonzero(impacts[0]["impulse_n"]) == 2
    assert impacts[0]["t"] == pytest.approx(np.sqrt(2 * 0.2 / G), abs=1e-9)
    assert np.abs(r.v[-1]).max() < 1e-9 and np.abs(r.q[:, 2]).max() < 1e-9


def test_the_five_link_biped_collapses_passively_without_gaining_energy():
    from contactopt.robots import build_model

    system = build_model("five-link-biped")
    q0 = system.nominal_q.copy()
    q0[1] += 0.02
    v0 = np.zeros(system.nv)
    v0[0] = 0.3
    r = simulate_hybrid(system, q0, v0, 0.3, max_events=200)
    kinds = {(e["kind"], e["contact"]) for e in r.events}
    assert ("impact", "left_foot") in kinds and ("impact", "right_foot") in kinds
    assert any(c.startswith("limit:") for _, c in kinds)      # the knees hit their limits
    assert min(system.phi(q).min() for q in r.q) > -1e-9
    assert np.diff(r.energy(system)).max() <= 1e-8
