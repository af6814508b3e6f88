"""The step condition (7.7) by Appendix 7.A and program (R) of 7.3.1.3, each checked
against an independent sampling of the condition it certifies."""
import numpy as np
import pytest

from contactopt.errors import ModelError
from contactopt.robots.capture_models import impact_capture, lipm_capture
from contactopt.sos import SolveOptions, SosProgram, variables
from contactopt.verify.capture.frames import inertia_frame
from contactopt.verify.capture.inner import InnerOptions, balancing_inner
from contactopt.verify.capture.linkage import (GoalOptions, StepLinkage, goal_frame,
                                                goal_minimum, impact_goal)
from contactopt.verify.capture.outer import OuterOptions, balancing_outer


@pytest.fixture(scope="module")
def lipm_inner0():
    m = lipm_capture()
    o0 = balancing_outer(m, OuterOptions(degree=2))
    return balancing_inner(m, InnerOptions(radius=6.0, max_iters=3, frame=inertia_frame(o0)))


def _ellipse(w, L):
    """V_T = ξ²/w² + η²/L² in the normalized LIPM state (ξ = x + v the capture point)."""
    x, v = variables(("x", "xd"))
    return (x + v) ** 2 / w ** 2 + (x - v) ** 2 / L ** 2


def _linkage_slack(basin, VT, degree):
    lk = StepLinkage.build(lipm_capture().normalized(), basin, degree)
    prog = SosProgram("linkage")
    gamma = prog.new_scalar("gamma")
    lk.add(prog, VT, gamma)
    prog.add_inequality(gamma + 1.0)
    prog.minimize(gamma)
    res = prog.solve(SolveOptions(raise_on_failure=False))
    return float(res.value(gamma)), res


def _worst_step(basin, w, L, count=4000):
    """max over sampled states of {V_T < 1} of min_{|s| ≤ 1} V_0(0, r(x, s)) (< 1: (7.7))."""
    rng = np.random.default_rng(1)
    xi, eta = rng.uniform(-w, w, count), rng.uniform(-L, L, count)
    keep = (xi / w) ** 2 + (eta / L) ** 2 < 1
    z = np.column_stack([(xi + eta) / 2, (xi - eta) / 2])[keep]
    V0 = basin.at_start()
    return max(min(V0.evaluate(np.column_stack([p[0] - 0.7 * np.linspace(-1, 1, 801),
                                                 np.full(801, p[1])]))) for p in z)


def test_step_condition_needs_the_fixed_multiplier_of_appendix_7A(lipm_inner0):
    """At T the LIPM funnel may reach capture point 0.75 = r_step + r_foot. With q_V = 1
    (degree 2) the S-procedure only admits about 0.70 (= r_step); with q_V = (1 + zᵀz)³
    (degree 8) it certifies 0.74. Sampling confirms that 0.74 truly satisfies (7.7)."""
    assert lipm_inner0.verified
    VT = _ellipse(0.74, 3.0)
    assert _worst_step(lipm_inner0, 0.74, 3.0) < 1.0
    g2, _ = _linkage_slack(lipm_inner0, VT, 2)
    g8, res = _linkage_slack(lipm_inner0, VT, 8)
    assert g2 > 0 and g8 < 0
    assert res.check().valid
    # a funnel wider than the 1-step region at T is refused at any degree
    assert _worst_step(lipm_inner0, 0.80, 3.0) > 1.0
    assert _linkage_slack(lipm_inner0, _ellipse(0.80, 3.0), 8)[0] > 0


def test_program_R_certifies_a_goal_that_sampling_confirms_and_refuses_a_false_one():
    """Program (R) on the impact model (7.13)-(7.14), Λ eliminated and the S-procedure on
    the goal set: W = 10 W0 (W0 the zero-impact goal) is certified, and every sampled (x, s)
    with W < 1 lands, through the impulse of (7.14), inside the 0-step basin; W = 2 W0 is
    not a valid goal (sampled counterexamples) and is refused."""
    m = impact_capture()
    mn = m.normalized()
    o0 = balancing_outer(m, OuterOptions(degree=2))
    i0 = balancing_inner(m, InnerOptions(radius=3.0, max_iters=1, frame=inertia_frame(o0)))
    assert i0.verified
    goal = impact_goal(mn, i0, GoalOptions(kappa=10.0))
    assert goal.eliminated and goal.result.check().valid
    assert goal_minimum(goal.W) < 1.0
    rng = np.random.default_rng(2)
    M = goal_frame(mn, i0)
    g = rng.normal(size=(200000, 5))
    g /= np.linalg.norm(g, axis=1, keepdims=True)
    pts = (g * rng.random((g.shape[0], 1)) ** 0.2) @ M.T
    pts = pts[np.abs(pts[:, 4]) <= 1.0]
    V0 = i0.at_start()
    landed = V0.evaluate(mn.step(pts[:, :4], pts[:, 4]))
    inside = goal.W.evaluate(pts) < 1.0
    assert inside.sum() > 100
    assert np.all(landed[inside] < 1.0)
    false_goal = goal.W / 5.0                       # = 2 W0
    assert np.any(landed[false_goal.evaluate(pts) < 1.0] >= 1.0)
    with pytest.raises(ModelError, match="program \\(R\\)"):
        impact_goal(mn, i0, GoalOptions(kappa=2.0))
