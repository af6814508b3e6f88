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
