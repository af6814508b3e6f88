"""Time stepping (3.7)–(3.13) against closed forms, energy, constraints and files."""
import json

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from contactopt.errors import DimensionError, ModelError, SolveError
from contactopt.robots import (PendulumParams, all_models, ball, build_model,
                              pendulum_maximal, pendulum_state)
from contactopt.sim import (Disturbance, SimStatus, SimulationResult, TimeStepper,
                            TimeSteppingOptions, simulate)
from contactopt.sim.lcp import residual

from .sim_systems import ball_3d, cube_3d, limited_pendulum, planar_block, slider

G = 9.81


def _stop(result, axis=0, tol=1e-9):
    """(time, distance) at the first knot where the velocity along axis is ~0."""
    k = int(np.argmax(np.abs(result.v[:, axis]) <= tol))
    return result.t[k], result.q[k, axis] - result.q[0, axis]


@pytest.mark.parametrize("h", [1e-3, 1e-4])
def test_sliding_block_stops_within_first_order_error(block, h):
    mu, v0 = 0.5, 2.0
    r = simulate(block, [0, 0.1, 0], [v0, 0, 0], 0.6, h=h)
    t_stop, dist = _stop(r)
    t_exact, d_exact = v0 / (mu * G), v0 ** 2 / (2 * mu * G)
    assert abs(t_stop - t_exact) <= h
    assert abs(dist - d_exact) <= v0 * h        # first-order: the sum of v_k h
    assert abs(dist - d_exact) >= 0.1 * v0 * h  # ... and really first order, not exact
    assert np.abs(r.q[:, 2]).max() < 1e-12      # it slides without tipping
    assert np.abs(r.q[:, 1] - 0.1).max() < 1e-12
    assert r.active[-1].tolist() == [True, True, False, False]
    assert r.success and not r.fallback.any()


def test_dropped_ball_impact_time_penetration_and_rest():
    system = ball()                                  # radius 0.05, 1 m above the ground
    drop = system.phi(system.nominal_q)[0]
    h = 1e-3
    r = simulate(system, system.nominal_q, [0.0, 0.0], 1.0, h=h)
    phi = np.array([system.phi(q)[0] for q in r.q])
    k = int(np.argmax(r.active[:, 0]))
    assert abs(r.t[k] - np.sqrt(2 * drop / G)) <= 2 * h
    assert phi.min() >= -1e-9                        # never penetrates
    assert np.abs(r.v[k + 2:]).max() < 1e-9          # rests after the (inelastic) impact
    assert np.abs(phi[k + 2:]).max() < 1e-9
    np.testing.assert_allclose(r.lambda_n[-1], G * h, rtol=1e-9)  # then carries m g h


def test_native_and_casadi_paths_agree(block):
    a = TimeStepper(block, h=1e-3).simulate([0, 0.12, 0.2], [1.0, -0.5, 2.0], 0.3)
    b = TimeStepper(block, h=1e-3, native=False).simulate([0, 0.12, 0.2], [1.0, -0.5, 2.0],
                                                          0.3)
    assert a.options["backend"] == "native" and b.options["backend"] != "native"
    np.testing.assert_allclose(a.q, b.q, atol=1e-10)
    np.testing.assert_allclose(a.lambda_n, b.lambda_n, atol=1e-10)


@settings(max_examples=25, deadline=None)
@given(x=st.floats(-1, 1), z=st.floats(0.15, 0.6), th=st.floats(-np.pi, np.pi),
       vx=st.floats(-3, 3), vz=st.floats(-3, 3), w=st.floats(-10, 10),
       mu=st.sampled_from([0.0, 0.3, 0.8]))
def test_energy_never_increases_for_a_passive_block(x, z, th, vx, vz, w, mu):
    system = planar_block(mu=mu)
    q0 = np.array([x, z, th])
    if system.phi(q0).min() < 0:
        q0[1] -= system.phi(q0).min()
    r = _stepper(mu).simulate(q0, [vx, vz, w], 0.4)
    E = r.energy(system)
    assert np.diff(E).max() <= 1e-6 * (1 + abs(E[0]))
    assert min(system.phi(q).min() for q in r.q) >= -1e-4


_STEPPERS = {}


def _stepper(mu):
    if mu not in _STEPPERS:
        _STEPPERS[mu] = TimeStepper(planar_block(mu=mu), h=1e-3)
    return _STEPPERS[mu]


def test_3d_cube_polyhedral_friction_and_quaternion():
    system, mu, v0 = cube_3d(mu=0.5), 0.5, 1.5
    q0 = np.array([0, 0, 0.1, 0, 0, 0, 1.0])
    for d in (4, 8):
        r = TimeStepper(system, h=1e-3, friction_directions=d).simulate(
            q0, [v0, 0, 0, 0, 0, 0], 0.5)
        t_stop, dist = _stop(r)
        assert abs(t_stop - v0 / (mu * G)) <= 1e-3
        assert abs(dist - v0 ** 2 / (2 * mu * G)) <= v0 * 1e-3
    # spinning about the vertical while sliding: the quaternion stays on the unit sphere
    r = TimeStepper(system, h=1e-3).simulate(q0, [1.0, 0.5, 0, 0, 0, 3.0], 0.4)
    np.testing.assert_allclose(np.linalg.norm(r.q[:, 3:7], axis=1), 1.0, atol=1e-12)
    assert min(system.phi(q).min() for q in r.q) > -1e-6
    assert np.diff(r.energy(system)).max() <= 1e-9


def test_3d_ball_lands_and_rests():
    system = ball_3d()
    q0 = np.array([0, 0, 0.55, 0, 0, 0, 1.0])
    r = simulate(system, q0, np.zeros(6), 0.6, h=1e-3)
    assert min(system.phi(q)[0] for q in r.q) >= -1e-9
    assert np.abs(r.v[-1]).max() < 1e-9


def test_joint_limit_is_an_inelastic_unilateral_constraint():
    system = limited_pendulum(lower=-0.5, upper=0.5)
    names = [c.name for c in system.contacts]
    assert names == ["limit:pivot:lower", "limit:pivot:upper"]
    assert all(not c.tangent_rows for c in system.contacts)
    r = simulate(system, [0.0], [3.0], 1.0, h=1e-3)
    assert r.q[:, 0].max() <= 0.5 + 1e-9 and r.q[:, 0].min() >= -0.5 - 1e-9
    k = int(np.argmax(r.active[:, 1]))
    assert r.active_names(k) == ["limit:pivot:upper"]
    # the limit catches it within two steps (it activates while the gap is still open,
    # at J v = −φ/h) and there is no bounce: what is left is gravity pulling it back
    assert abs(r.v[k - 1, 0]) > 2.0 and abs(r.v[k + 2, 0]) < 0.05
    E = r.energy(system)
    # symplectic Euler makes a free pendulum's energy oscillate by O(h), without growth;
    # each hit of the limit dissipates all kinetic energy: left is the potential energy
    # at the limit, −m g (l/2) cos 0.5 (it then swings between the limits' heights)
    assert E.max() <= E[0] + 5e-3                       # kinetic energy at start: 1.5 J
    assert abs(E[-1] + G * 0.5 * np.cos(0.5)) < 5e-3


def test_loop_closure_pendulum_matches_the_minimal_coordinate_one():
    p = PendulumParams()
    closed = pendulum_maximal(p)
    theta0 = p.initial_angle
    h = 1e-3
    r = simulate(closed, pendulum_state(p, theta0), np.zeros(3), 1.5, h=h)
    drift = np.abs([closed.bilateral_phi(q) for q in r.q]).max()
    assert drift < 1e-5
    tree_pend = limited_pendulum(lower=-np.inf, upper=np.inf)   # same rod, pinned at its end
    ref = simulate(tree_pend, [theta0], [0.0], 1.5, h=h)
    np.testing.assert_allclose(r.q[:, 2], ref.q[:, 0], atol=2e-3)
    E = r.energy(closed)
    assert abs(E[-1] - E[0]) <= 0.02 * abs(E[0])


def test_spring_damper_matches_the_damped_oscillator():
    k, c = 100.0, 2.0
    r = simulate(slider(k, c), [0.1], [0.0], 1.0, h=1e-4)
    wn, zeta = np.sqrt(k), c / (2 * np.sqrt(k))
    wd = wn * np.sqrt(1 - zeta ** 2)
    t = r.t
    x = 0.1 * np.exp(-zeta * wn * t) * (np.cos(wd * t) + zeta / np.sqrt(1 - zeta ** 2)
                                         * np.sin(wd * t))
    assert np.abs(r.q[:, 0] - x).max() < 2e-3 * 0.1 * 10


def test_controller_is_called_each_step_and_saturated():
    system = slider(stiffness=0.0, damping=0.0)
    calls = []

    def pd(t, q, v):
        calls.append(t)
        return np.array([-400.0 * (q[0] - 1.0) - 40.0 * v[0]])

    r = simulate(system, [0.0], [0.0], 2.0, h=1e-3, controller=pd)
    assert len(calls) == r.n_steps
    np.testing.assert_allclose(calls, r.t[:-1])
    assert abs(r.q[-1, 0] - 1.0) < 1e-3
    unclipped = -400.0 * (r.q[:-1, 0] - 1.0) - 40.0 * r.v[:-1, 0]
    np.testing.assert_allclose(r.u[:, 0], unclipped)
    strong = simulate(slider(0.0, 0.0, effort=50.0), [0.0], [0.0], 0.05, h=1e-3,
                      controller=lambda t, q, v: np.array([1e6]))
    np.testing.assert_array_equal(strong.u, 50.0)
    np.testing.assert_allclose(strong.v[-1, 0], 50.0 * 0.05, rtol=1e-12)


def test_disturbance_impulse_is_applied_in_its_step(block):
    h, mu = 1e-3, 0.5
    push = Disturbance(0.1, np.array([1.0, 0.0, 0.0]))
    r = simulate(block, [0, 0.1, 0], np.zeros(3), 0.5, h=h, disturbances=[push])
    k = int(round(0.1 / h))
    assert np.abs(r.v[:k + 1]).max() < 1e-12
    assert abs(r.v[k + 1, 0] - (1.0 - mu * G * h)) < 1e-9
    after = np.flatnonzero((r.t > 0.1 + h) & (np.abs(r.v[:, 0]) <= 1e-9))[0]
    with pytest.warns(UserWarning, match="outside the simulated interval"):
        simulate(block, [0, 0.1, 0], np.zeros(3), 0.05, h=h, disturbances=[push])
    assert abs(r.t[after] - 0.1 - 1.0 / (mu * G)) <= 2 * h


def test_result_save_load_roundtrip_and_refuses_bad_files(block, tmp_path):
    r = simulate(block, [0, 0.1, 0], [1.0, 0, 0], 0.05, h=1e-3)
    path = r.save(tmp_path / "run")
    back = SimulationResult.load(path)
    for name in ("t", "q", "v", "u", "lambda_n", "lambda_t", "active"):
        np.testing.assert_array_equal(getattr(back, name), getattr(r, name))
    assert back.status is SimStatus.COMPLETED and back.contact_names == r.contact_names
    assert json.loads(path.read_text())["options"]["h"] == 1e-3
    np.savez(tmp_path / "evil.npz", t=np.array([object()], dtype=object))
    (tmp_path / "evil.json").write_text(json.dumps({"kind": "SimulationResult"}))
    with pytest.raises(ModelError, match="cannot read"):
        SimulationResult.load(tmp_path / "evil")
    (tmp_path / "other.json").write_text("[1, 2]")
    with pytest.raises(ModelError, match="not a saved"):
        SimulationResult.load(tmp_path / "other")


def test_failed_lcp_falls_back_or_raises_with_the_partial_result(block):
    args = ([0, 0.1, 0], [2.0, 0, 0], 0.1)
    ref = TimeStepper(block, h=1e-3).simulate(*args)
    fb = TimeStepper(block, h=1e-3, lcp_max_pivots=1).simulate(*args)
    assert fb.fallback.all()
    np.testing.assert_allclose(fb.v, ref.v, atol=1e-5)     # to the fallback tolerance
    with pytest.raises(SolveError, match="time step 0") as err:
        TimeStepper(block, h=1e-3, lcp_max_pivots=1, fallback=False).simulate(*args)
    partial = err.value.last_iterate
    assert isinstance(partial, SimulationResult) and partial.status is SimStatus.FAILED
    assert err.value.problem is not None


def test_options_and_inputs_are_validated(block):
    with pytest.raises(TypeError):
        TimeSteppingOptions(step=1e-3)
    with pytest.raises(DimensionError, match="positive"):
        TimeSteppingOptions(h=0.0)
    with pytest.raises(DimensionError, match="q must have 3"):
        simulate(block, [0, 0], [0, 0, 0], 0.1)
    with pytest.raises(DimensionError, match="shorter than one step"):
        simulate(block, [0, 0.1, 0], [0, 0, 0], 1e-5)


@pytest.mark.parametrize("case", ["block", "cube", "pendulum", "push"])
def test_result_check_recomputes_the_step_residuals(case):
    if case == "block":
        system = planar_block(mu=0.6)
        r = simulate(system, [0, 0.15, 0.3], [1.5, -1.0, 4.0], 0.5, h=1e-3)
    elif case == "cube":
        system = cube_3d()
        r = simulate(system, [0, 0, 0.1, 0, 0, 0, 1.0], [1.0, 0.5, 0, 0, 0, 2.0], 0.3, h=1e-3)
    elif case == "pendulum":
        p = PendulumParams()
        system = pendulum_maximal(p)
        r = simulate(system, pendulum_state(p, 1.0), np.zeros(3), 0.3, h=1e-3,
                     linearization="predicted")
    else:
        system = planar_block()
        r = simulate(system, [0, 0.1, 0], np.zeros(3), 0.2, h=1e-3,
                     disturbances=[Disturbance(0.05, [2.0, 0.0, 0.0])])
    report = r.check(system)
    assert report["passed"], report
    # and it can fail: tamper with the impulses, or with one velocity
    if system.n_contacts:
        bad = SimulationResult(**{**r.__dict__, "lambda_n": r.lambda_n * 1.5 + 1e-3})
        assert not bad.check(system)["passed"]
    v = r.v.copy()
    v[len(v) // 2] += 1e-3
    assert not SimulationResult(**{**r.__dict__, "v": v}).check(system)["passed"]


@pytest.mark.parametrize("name", list(all_models()))
def test_every_model_of_the_zoo_time_steps_and_passes_its_residual_check(name):
    system = build_model(name)
    r = TimeStepper(system, h=1e-3).simulate(system.nominal_q, np.zeros(system.nv), 0.2)
    report = r.check(system)
    assert report["passed"], report
    assert report["min_gap"] > -1e-6 and not r.fallback.any()


def test_native_run_loop_matches_the_step_by_step_loop():
    system = build_model("five-link-biped")
    q0 = system.nominal_q.copy()
    q0[1] += 0.05
    v0 = np.zeros(system.nv)
    v0[0] = 0.5
    stepper = TimeStepper(system, h=1e-3)
    fast = stepper.simulate(q0, v0, 0.3)                       # one native call per run
    zero = np.zeros(system.nu)
    single = stepper.simulate(q0, v0, 0.3, controller=lambda t, q, v: zero)  # one per step
    slow = TimeStepper(system, h=1e-3, native=False).simulate(q0, v0, 0.3)  # CasADi + Lemke
    np.testing.assert_array_equal(fast.q, single.q)
    np.testing.assert_allclose(fast.q, slow.q, atol=1e-10)
    np.testing.assert_allclose(fast.lambda_n, slow.lambda_n, atol=1e-10)
    np.testing.assert_array_equal(fast.lcp_iterations, slow.lcp_iterations)
    assert fast.active.any()
    # a failed LCP mid-run hands the step to the Python path (and its fallback)
    fb = TimeStepper(system, h=1e-3, lcp_max_pivots=4).simulate(q0, v0, 0.3)
    assert 0 < fb.fallback.sum() < fb.n_steps and not fb.fallback[:10].any()
    np.testing.assert_allclose(fb.q, fast.q, atol=1e-4)


def test_single_steps_agree_between_paths_including_the_slack(block):
    native, vm = TimeStepper(block, h=1e-3), TimeStepper(block, h=1e-3, native=False)
    for q, v in (([0, 0.3, 0.1], [1.0, -0.5, 2.0]),     # airborne: no pivoting, γ = |J_T v|
                 ([0, 0.1, 0.0], [1.5, 0.0, 0.0])):     # sliding on two corners
        a, b = native.step(q, v), vm.step(q, v)
        np.testing.assert_allclose(a.z, b.z, atol=1e-12)
        np.testing.assert_allclose(a.v, b.v, atol=1e-12)
        M, rhs, _, _ = vm.step_function(q, q, v, None, 1e-3, 1e3)
        assert residual(M, rhs, a.z) < 1e-10       # z, γ included, solves the LCP


@pytest.mark.parametrize("name", ["gripper-ball", "five-link-biped"])
def test_native_step_buffer_equals_the_casadi_function(name):
    # the C driver reads the step function's outputs by offset: they must be dense even
    # where the LCP has structural zeros (the gripper's fingertip rows miss the ball)
    system = build_model(name)
    stepper = TimeStepper(system, h=1e-3)
    sf = stepper.step_function
    q, v = system.nominal_q, np.zeros(system.nv)
    x = sf.pack(q, q, v, np.zeros(system.nu), 1e-3, 1e3, None)
    stepper._native(x, 100, 1e-12)
    np.testing.assert_allclose(stepper._native.buf, np.asarray(sf.function(x)).ravel(),
                               rtol=1e-12, atol=1e-12)
