"""The variable-height and impact models through (O1)/(O2); the limits said in words."""
import pytest

from contactopt.robots.capture_models import (impact_capture, lipm_capture,
                                              variable_height_capture)
from contactopt.verify.capture.inner import InnerOptions, balancing_inner
from contactopt.verify.capture.outer import OuterOptions, balancing_outer, stepping_outer
from contactopt.verify.capture.slices import Slice, area, basin_rows

SL = Slice((0, 2), (-1.0, -3.0), (1.0, 3.0), {1: 0.0, 3: 0.0}, rows=200)


@pytest.fixture(scope="module")
def vh_outer0():
    return balancing_outer(variable_height_capture(), OuterOptions(degree=2))


def test_variable_height_outer_is_certified_and_not_smaller_than_the_lipm_strip(vh_outer0):
    assert vh_outer0.verified, vh_outer0.message
    lipm_exact_0 = 0.5998           # the LIPM's exact 0-step area in the same box
    assert area(basin_rows([vh_outer0], SL), SL) >= lipm_exact_0 * 0.99


def test_W_is_nonnegative_on_the_whole_ball_not_only_on_the_safe_set(vh_outer0):
    """∫W runs over B_R, so W ≥ 0 must hold on all of B_R (with it only on the safe set
    X ⊂ B_R, (O1) of the variable-height model at degree 6 was unbounded: Clarabel
    "DualInfeasible"); W − V − 1 ≥ 0 stays on X (ball and |z − z̄| ≤ z_max)."""
    claims = {c.name: c for c in vh_outer0.certificate.claims}
    assert len(claims["W_nonneg"].ineqs) == 1                 # the ball only
    assert len(claims["W_above_V"].ineqs) == 2                # the ball and the height limit


def test_impact_outer_one_step_links_through_the_impulse(vh_outer0):
    """(O2) of the impact model: by default Λ is eliminated (Λ* = −h₀/h₁) and the linkage
    is over (x, s); with ``eliminate=False`` h(x, s, Λ) = 0 enters as an equality (7.8)."""
    model = impact_capture()
    o0 = balancing_outer(model, OuterOptions(degree=2))
    for eliminate, eqs in ((True, 0), (False, 1)):
        o1 = stepping_outer(model, o0, OuterOptions(degree=2, eliminate=eliminate))
        assert o1.verified, o1.message
        claim = [c for c in o1.certificate.claims if c.name == "step_linkage"][0]
        assert len(claim.eqs) == eqs
        assert ("lam" in claim.sos.expr.vars) == (not eliminate)
        assert o1.degrees.get("impulse") == (None if eliminate else "kept")
        assert area(basin_rows([o0, o1], SL), SL) >= area(basin_rows([o0], SL), SL)


def test_alternation_stopped_early_keeps_the_last_feasible_iterate_and_says_so():
    b = balancing_inner(lipm_capture(), InnerOptions(radius=6.0, max_iters=1))
    assert b.verified
    assert "iteration limit" in b.message and "kept" in b.message
    assert b.history and b.history[-1][1] == "B"
