"""The exact reductions of the verification programs: elimination of the gap equality,
Gram bases modulo s² + c² = 1, the shifted cosine w = 1 − cos θ, the friction-cone
vertices λ_T = ±μ and the mirror symmetry of the rimless wheel."""
import math
import warnings

import numpy as np
import pytest

from contactopt.errors import ModelError
from contactopt.sos import SosProgram, variables
from contactopt.studies.rimless_wheel_lyapunov import (MIRROR, initial_sets, spoke_wheel,
                                                       wheel_form, wheel_options)
from contactopt.verify.contact import FormOptions, polynomial_form, verify_global
from contactopt.verify.contact.builder import Pieces, build, program_size
from contactopt.verify.contact.certify import certify
from contactopt.verify.contact.conditions import (circle_variable, contact_claim,
                                                  contact_claims, eliminate)
from contactopt.verify.contact.programs import VerifyOptions, _solve
from contactopt.verify.contact.symmetry import reflection

RNG = np.random.default_rng(3)


def _states(n=50):
    q = np.column_stack([np.zeros(n), 0.92 + RNG.uniform(-0.1, 0.1, n),
                         RNG.uniform(-0.5, 0.5, n)])
    return q, RNG.normal(size=(n, 3))


def test_shifted_cosine_gives_the_same_polynomials():
    plain = polynomial_form(spoke_wheel(2), FormOptions(drop=("hub_x",)))
    form = wheel_form(2)
    assert form.vars[:3] == ("hub_z", "s_hub_pitch", "w_hub_pitch") and form.cos_shift
    q, v = _states()
    a, b = plain.values(q, v), form.values(q, v)
    for p1, p2 in [(plain.phi[0], form.phi[1 - 1]), (plain.jn_v[1], form.jn_v[1]),
                   (plain.jt_v[0][0], form.jt_v[0][0]), (plain.energy, form.energy)]:
        np.testing.assert_allclose(p1.with_vars(plain.vars).evaluate(a),
                                   p2.with_vars(form.vars).evaluate(b), atol=1e-12)
    np.testing.assert_allclose(form.origin(), 0.0)
    assert circle_variable(form.equalities[0]) == "s_hub_pitch"     # s² + w² − 2w
    assert circle_variable(plain.equalities[0]) == "s_hub_pitch"    # s² + c² − 1


def test_eliminating_the_gap_equality_is_exact():
    form = wheel_form(2)
    claim = contact_claim(form, form.energy * 1.3, 0)
    target, ineqs, eqs, done = eliminate(claim.target, claim.ineqs, claim.eqs)
    assert [x for _, x, _ in done] == ["hub_z"]
    assert all("hub_z" not in g.vars or g.degree_in("hub_z") == 0 for _, g in ineqs)
    # on φ_0 = 0 the substituted target equals the original one
    value = done[0][2]
    pts = RNG.normal(size=(40, len(target.vars)))
    sub = dict(zip(target.vars, pts.T))
    z = value.with_vars(tuple(dict.fromkeys(value.vars + target.vars))).evaluate(
        {k: sub.get(k, np.zeros(40)) for k in dict.fromkeys(value.vars + target.vars)})
    full = dict(sub, hub_z=z)
    vars = claim.target.vars
    np.testing.assert_allclose(claim.target.evaluate({k: full.get(k, np.zeros(40))
                                                      for k in vars}),
                               target.evaluate(sub), atol=1e-9)


def test_friction_vertices_are_the_indeterminate_claim_at_lambda_plus_minus_mu():
    form = wheel_form(2)
    V = form.energy
    lam = contact_claim(form, V, 0)
    ends = contact_claims(form, V, 0, friction="vertices")
    assert [c.slip for c in ends] == [-1, 1] and all(c.contact == 0 for c in ends)
    mu = float(form.mu[0])
    x = RNG.normal(size=(30, len(form.vars)))
    for c in ends:
        vals = {**dict(zip(form.vars, x.T)), "lam_t_spoke0": np.full(30, c.slip * mu)}
        np.testing.assert_allclose(c.target.with_vars(form.vars).evaluate(x),
                                   lam.target.evaluate({k: vals[k] for k in lam.target.vars}),
                                   atol=1e-12)
    with pytest.raises(ModelError, match="friction must be one of"):
        contact_claims(form, V, 0, friction="cone")


def test_reflection_of_the_wheel_and_refusal_of_an_asymmetric_one():
    R = reflection(wheel_form(2), MIRROR)
    assert R.contacts == (1, 0) and R.tangent == (-1.0, -1.0)
    with pytest.raises(ModelError, match="not symmetric"):
        reflection(wheel_form(3), MIRROR)        # spokes ±α and +3α: no mirror of +3α


def test_symmetric_program_is_smaller_and_certifies_the_same_region():
    form = wheel_form(2)
    G_I0, G_O0 = initial_sets()
    opts = wheel_options(form)
    sizes, verified = {}, {}
    for name, R, friction in (("plain", None, "indeterminate"),
                              ("reduced", opts.symmetry, "vertices")):
        pieces = Pieces(V=2, G_O=G_O0, G_I=G_I0, boost=2, symmetry=R, friction=friction)
        sizes[name] = program_size(build(form, pieces).prog)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            built, res, check, _ = _solve(form, pieces, VerifyOptions(symmetry=R), name)
        verified[name] = check.verified
        if R is not None:
            mirrored = [c for c in check.conditions if "mirror image" in c.detail]
            assert len(mirrored) == 2 and all(c.passed for c in mirrored)
            # a V that is not invariant makes the mirror conditions fail
            odd = certify(res, built.imposed, trivial=built.trivial,
                          images=tuple((n, o, 1e-3) for n, o in built.images))
            assert not odd.verified
    assert verified == {"plain": True, "reduced": True}
    assert sizes["reduced"]["psd_block_max"] < sizes["plain"]["psd_block_max"]
    assert sizes["reduced"]["variables"] < 0.6 * sizes["plain"]["variables"]


def test_energy_of_the_wheel_is_certified_with_the_reductions():
    form = wheel_form(2)
    opts = wheel_options(form, ball_radius=0.3)
    res = verify_global(form, form.energy, opts)
    assert res.verified, res.summary()


def test_gram_basis_bound_modulo_the_circle_is_lossless():
    # min x + y on x² + y² = 1 is −√2; with Gram bases at most linear in x it still is
    x, y = variables("x y")
    prog = SosProgram("circle, bounded basis")
    t = prog.new_scalar("t")
    prog.add_nonnegative_on(x + y - t, eqs=[x ** 2 + y ** 2 - 1], eq_multiplier_degree=0,
                            multiplier_degree=2, max_exponent={"x": 1})
    prog.maximize(t)
    res = prog.solve()
    assert res.objective == pytest.approx(-math.sqrt(2), abs=1e-6)
    assert all(g.basis[:, 0].max() <= 1 for g in prog.sos_constraints[0].grams)


def test_balancing_robot_reflection_needs_an_equivariant_feedback_law():
    from contactopt.robots import balancing_robot
    form = polynomial_form(balancing_robot(), FormOptions(mode="taylor", degree=3,
                                                          drop=("hub_x",), inertia="constant"))
    R = reflection(form, [v for v in form.vars if v not in ("hub_z", "v_hub_z")])
    assert R.contacts == (1, 0) and R.inputs == (-1.0,)       # the torque changes sign
    G = np.eye(len(form.vars))
    pd = (-10.0 * form.var("torso") - form.var("v_torso"),)
    built = build(form, Pieces(V=2, G_O=G, G_I=10 * G, u=pd, symmetry=R, friction="vertices"))
    assert len(built.images) == 2                             # the right foot's conditions
    with pytest.raises(ModelError, match="not equivariant"):
        build(form, Pieces(V=2, G_O=G, G_I=10 * G, u=(form.var("v_hub_z"),), symmetry=R,
                           friction="vertices"))
