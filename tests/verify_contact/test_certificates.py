"""Known answers for the conditions of 6.2 and the independent check of certificates."""
import dataclasses

import pytest

from contactopt.errors import ModelError
from contactopt.robots import bean_bag
from contactopt.sos import SolveOptions
from contactopt.verify.contact import (FormOptions, Verification, certify, contact_claim,
                                       flow_claim, polynomial_form, verify_global)
from contactopt.verify.contact.builder import Pieces, build
from contactopt.studies.bean_bag import quartic_candidate


@pytest.fixture(scope="module")
def form():
    return polynomial_form(bean_bag(), FormOptions(drop=("x",)))


def test_energy_conditions_are_the_thesis_expressions(form):
    # (6.28): the flow condition of energy vanishes identically
    assert flow_claim(form, form.energy).target.is_zero(1e-12)
    # (6.29): −ẏ λ_T − ż λ_N with λ_N = 1 on D (6.12)–(6.17)
    claim = contact_claim(form, form.energy, 0)
    assert claim.target.to_string() == "-1*v_z + -1*v_x*lam_t_ground"
    labels = [label for label, _ in claim.ineqs] + [label for label, _ in claim.eqs]
    for eq in ("6.12", "6.13", "6.14", "6.15", "6.16"):
        assert any(eq in label for label in labels)


def test_energy_is_a_global_lyapunov_function(form):
    res = verify_global(form, form.energy)
    assert res.verified, res.summary()
    assert {c.name for c in res.check.conditions} >= {"flow (6.2)", "contact ground (6.11)"}


def test_quartic_of_the_thesis_is_certified(form):
    res = verify_global(form, quartic_candidate(form))
    assert res.verified, res.summary()


def test_a_function_that_increases_is_refused(form):
    # V = E − ½ż² + ½(ż − z)²: increases in free flight for some states
    z, vz = form.var("z"), form.var("v_z")
    bad = form.energy + 3.0 * z * vz
    res = verify_global(form, bad)
    assert not res.verified
    assert "unverified" in res.summary()


def test_corrupted_certificate_is_reported_with_condition_and_margin(form):
    built = build(form, Pieces(V=form.energy, positivity="ball"))
    res = built.prog.solve(SolveOptions(raise_on_failure=False))
    assert certify(res, built.imposed).verified
    imp = built.imposed["contact ground (6.11)"]
    gram = imp.handle.sigma_grams[0]
    x = res.x.copy()
    x[gram.start] -= 5.0                    # a negative diagonal entry in a multiplier
    bad = certify(dataclasses.replace(res, x=x), built.imposed)
    assert not bad.verified
    failed = {c.name: c for c in bad.failures()}
    assert "contact ground (6.11)" in failed
    assert failed["contact ground (6.11)"].margin < 0      # at the solver's point
    assert failed["contact ground (6.11)"].residual > 1e-3   # after the PSD projection
    assert "contact ground (6.11)" in bad.summary()


def test_bilinear_product_without_fixed_multiplier_is_refused(form):
    with pytest.raises(ModelError, match="give the multiplier in Pieces.fixed"):
        build(form, Pieces(V=2, G_O="decision", G_I="decision"))


def test_verification_round_trips(form, tmp_path):
    res = verify_global(form, form.energy)
    res.save(tmp_path / "v")
    back = Verification.load(tmp_path / "v")
    assert back.verified == res.verified and back.V == res.V
    assert [c.name for c in back.check.conditions] == [c.name for c in res.check.conditions]
    (tmp_path / "w.json").write_text('{"format": "other"}')
    with pytest.raises(ModelError, match="not a saved verification"):
        Verification.load(tmp_path / "w")
