"""The polynomial form (6.2.5) agrees with the model the simulator evaluates."""
import numpy as np
import pytest

from contactopt.errors import ModelError
from contactopt.model import ContactSystem, KinematicTree, revolute
from contactopt.robots import balancing_robot, bean_bag, build_model
from contactopt.verify.contact import FormOptions, polynomial_form
from contactopt.verify.contact.algebra import reduce_trig
from contactopt.sos.polynomial import variables


def _eval(form, polys, x):
    return np.array([p.with_vars(form.vars).evaluate(x)[0] for p in polys])


def _agrees(system, form, rng, tol, spread=0.1):
    q = system.nominal_q + spread * rng.normal(size=system.nq)
    v = rng.normal(size=system.nv)
    x = form.values(q, v)
    D = form.denominator.with_vars(form.vars).evaluate(x)[0]
    vdot = np.linalg.solve(system.mass_matrix(q), -system.bias(q, v))
    assert np.allclose(_eval(form, form.drift, x) / D, vdot, atol=tol)
    rows = [c.index for c in system.contacts]
    assert np.allclose(_eval(form, form.phi, x), system.phi(q)[rows], atol=tol)
    Minv = np.linalg.inv(system.mass_matrix(q))
    for i, c in enumerate(system.contacts):
        Jn = system.J_n(q)[c.index]
        assert np.allclose(_eval(form, form.normal[i], x) / D, Minv @ Jn, atol=tol)
        assert np.isclose(_eval(form, [form.jn_v[i]], x)[0], Jn @ v, atol=tol)
    e0 = system.energy(form.q0, np.zeros(system.nv))
    assert np.isclose(_eval(form, [form.energy], x)[0], system.energy(q, v) - e0, atol=tol)


def test_bean_bag_form_is_exact(rng):
    form = polynomial_form(bean_bag(), FormOptions(drop=("x",)))
    assert form.vars == ("z", "v_x", "v_z")
    assert form.phi[0].to_string() == "1*z"
    _agrees(bean_bag(), form, rng, 1e-12)


@pytest.mark.parametrize("name", ["rimless-wheel", "acrobot"])
def test_trig_form_is_exact(name, rng):
    system = build_model(name)
    form = polynomial_form(system)
    assert form.trig and form.equalities
    for _ in range(3):
        _agrees(system, form, rng, 1e-9, spread=0.5)


def test_mass_matrix_cleared_by_its_determinant(rng):
    system = balancing_robot()
    form = polynomial_form(system, FormOptions(drop=("hub_x",)))
    assert form.denominator.degree > 0
    _agrees(system, form, rng, 1e-9, spread=0.5)


def test_taylor_form_is_accurate_near_the_equilibrium(rng):
    system = balancing_robot()
    form = polynomial_form(system, FormOptions(mode="taylor", degree=3, drop=("hub_x",)))
    assert form.mode == "taylor" and not form.trig
    assert max(p.degree for p in form.drift) <= 3
    _agrees(system, form, rng, 5e-3, spread=0.05)


def test_shifted_origin_is_the_equilibrium():
    system = build_model("rimless-wheel")
    form = polynomial_form(system)
    x0 = form.origin()
    assert np.allclose(_eval(form, form.phi[:2], x0[None]), 0.0, atol=1e-12)
    assert np.isclose(_eval(form, [form.energy], x0[None])[0], 0.0)


def test_reduce_trig_is_canonical_on_the_circle():
    s, c = variables("s c")
    p = s ** 4 + 2 * s ** 2 * c ** 2 + c ** 4     # = 1 on the circle
    assert reduce_trig(p, [("s", "c")]).to_string() == "1"


def _spring_pendulum():
    tree = KinematicTree("fixed", name="spring-pendulum")
    tree.add_body("rod", parent="world", mass=1.0, com=(0, 0, -0.5), inertia=0.1,
                  joint=revolute("hinge", "y", stiffness=2.0))
    return ContactSystem(tree, planar=True)


def test_raw_angle_is_refused_with_the_term_named():
    with pytest.raises(ModelError, match=r"the bias C contains the angle 'hinge'.*spring"):
        polynomial_form(_spring_pendulum())
    form = polynomial_form(_spring_pendulum(), FormOptions(angle_degree=3))
    assert "s_hinge" in form.vars


def test_non_polynomial_model_is_refused_with_the_operation_named():
    with pytest.raises(ModelError, match="not polynomial"):
        polynomial_form(build_model("finger-ellipse"))


def test_max_degree_refusal_names_the_highest_terms():
    with pytest.raises(ModelError, match=r"above FormOptions.max_degree = 1.*highest terms"):
        polynomial_form(balancing_robot(), FormOptions(max_degree=1, drop=("hub_x",)))


def test_dropping_a_coordinate_the_model_depends_on_is_refused():
    with pytest.raises(ModelError, match="depends on 'hub_x'"):
        polynomial_form(build_model("rimless-wheel"), FormOptions(drop=("hub_x",)))


def test_truncated_lagrangian_balances_energy_exactly():
    from contactopt.robots.glider import perching_glider
    from contactopt.verify.contact.conditions import flow_claim

    form = polynomial_form(perching_glider(),
                           FormOptions(mode="taylor", degree=3, inertia="constant"))
    target = flow_claim(form, form.energy).target
    # −dE/dt is exactly the hip damper's b·θ̇2² (b = 0.05), up to round-off
    from contactopt.verify.contact.algebra import clean
    assert clean(target, 1e-12).to_string() == "0.05*v_hip^2"
