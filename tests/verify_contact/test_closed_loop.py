"""The closed-loop condition (6.27) with a fixed polynomial feedback law."""
from contactopt.robots import PointMassParams, point_mass
from contactopt.verify.contact import FormOptions, flow_claim, polynomial_form, verify_global


def _pushed_mass():
    return polynomial_form(point_mass(PointMassParams(actuated=("x",), mu=0.5)),
                           FormOptions(drop=("x",)))


def test_damping_feedback_keeps_energy_a_lyapunov_function():
    form = _pushed_mass()
    u = (-2.0 * form.var("v_x"),)
    claim = flow_claim(form, form.energy, u)
    assert claim.name == "closed-loop flow (6.27)"
    assert claim.target.to_string() == "2*v_x^2"          # −dE/dt = 2 ẋ²
    res = verify_global(form, form.energy, u=u)
    assert res.verified, res.summary()


def test_pumping_feedback_is_refused():
    form = _pushed_mass()
    res = verify_global(form, form.energy, u=(2.0 * form.var("v_x"),))
    assert not res.verified


def test_algorithm_6_1_designs_a_certified_feedback_law():
    import numpy as np

    from contactopt.sim import simulate
    from contactopt.verify.contact.control import design_controller, feedback
    from contactopt.verify.contact.programs import VerifyOptions
    from contactopt.verify.contact.validation import in_region

    system = point_mass(PointMassParams(actuated=("x",), mu=0.5))
    form = polynomial_form(system, FormOptions(drop=("x",)))
    G_O0 = np.diag([1.0, 0.25, 0.25])
    G_I0 = np.diag([400.0, 4.0, 4.0])
    res = design_controller(form, u0=(-1.0 * form.var("v_x"),), degree_V=2, degree_u=1,
                            G_I0=G_I0, G_O0=G_O0, options=VerifyOptions(max_iters=2))
    assert res.verified, res.summary()
    assert len(res.u) == 1 and res.u[0].degree <= 1
    ctrl = feedback(form, res.u)
    q0, v0 = np.array([0.0, 0.02]), np.array([0.3, -0.2])
    assert in_region(form, res.V, q0[None], v0[None])[0]
    traj = simulate(system, q0, v0, 1.0, controller=ctrl)
    values = res.V.with_vars(form.vars).evaluate(form.values(traj.q, traj.v))
    assert np.all(np.diff(values) <= 1e-2)
