"""Outer basins whose V vanishes to within the certificate check's resolution, and the
linkage of (O2) for the impact model (7.13)–(7.14) with the impulse eliminated.

Regression: the degree-6 capture-impacts run fell back to a degree-2 (O2) whose V had
every coefficient ≤ 5e-9, five orders below the check's tolerance; its certificate passed,
and reading {V ≥ 0} from the noise left states outside the "outer basin" that a stepping
policy captures, e.g. (x, ẋ) = (0.216, 0.32) m, m/s (docs/capture.md)."""
import math

import numpy as np
import pytest

from contactopt.errors import ModelError
from contactopt.robots.capture_models import (impact_capture, lipm_capture,
                                              variable_height_capture)
from contactopt.verify.capture.basin import RESOLUTION
from contactopt.verify.capture.inner import InnerOptions
from contactopt.verify.capture.linkage import _eliminated_target
from contactopt.verify.capture.model import STEP_VAR
from contactopt.verify.capture.outer import (OuterOptions, balancing_outer, step_goal,
                                             stepping_outer)
from contactopt.verify.capture.pipeline import run_chain
from contactopt.verify.capture.policy import policy_family, simulate
from contactopt.verify.capture.slices import Slice, area, basin_rows

SL = Slice((0, 2), (-1.0, -3.0), (1.0, 3.0), {1: 0.0, 3: 0.0}, rows=200)
BOX = 2.0 * 6.0                  # the slice box; it lies inside the ball R = 1.5 (normalized)


@pytest.fixture(scope="module")
def impact_chain():
    m = impact_capture()
    o0 = balancing_outer(m, OuterOptions(degree=2))
    return m, o0, stepping_outer(m, o0, OuterOptions(degree=2))


def test_trivial_O2_certifies_nothing_so_its_outer_basin_is_all_of_X(impact_chain):
    m, o0, o1 = impact_chain
    assert o0.verified and o0.resolved
    # at degree 2 the impact model's (O2) only has V ≡ 0 (up to solver noise)
    assert o1.verified, o1.message
    assert np.abs(o1.value.const).max() < RESOLUTION
    assert not o1.resolved and "trivial certificate" in o1.message
    # read with δ = 0 the noise covered 9.6 of the box's 12; with δ the whole box
    assert area(basin_rows([o0, o1], SL), SL) == pytest.approx(BOX, abs=1e-9)
    # the state of the degree-6 run: captured by LQR with capture-point stepping (an
    # independent simulation), outside the 0-step outer basin, inside the 1-step one
    x = SL.points(0.216, 0.32, m.n)
    z = x / np.asarray(m.scale)
    pol = [p for p in policy_family(m) if p.name == "lqr, capture-point step"][0]
    assert simulate(m, z, pol, np.array([1]), o1.radius, 4.0, 2e-3)[0]
    assert not o0.contains(x)[0] and o1.contains(x)[0]


def test_eliminated_goal_has_the_sign_of_the_goal_after_the_simulated_impact(impact_chain):
    """g(x, s) = D^{2k} V₀(r(x, s, Λ*)) against V₀ at the post-impact state of
    ``CaptureModel.step`` (the impulse from h = 0 by its own root finding)."""
    m, o0, _ = impact_chain
    n = m.normalized()
    g, eqs = step_goal(n, o0)
    assert eqs == [] and g.vars == n.states + (STEP_VAR,)
    rng = np.random.default_rng(3)
    z = rng.uniform(-0.8, 0.8, size=(400, n.n))
    s = rng.uniform(-1.0, 1.0, 400)
    after = o0.at_start().evaluate(n.step(z, s)) + o0.tolerance
    gv = g.evaluate(np.column_stack([z, s]))
    assert np.all(np.sign(gv) == np.sign(after))
    # before scaling: D^{2k} (V₀(r) + δ) with D = h₁ = the new leg's length² and k = 1
    raw = _eliminated_target(n, o0.at_start() + o0.tolerance, 0.0)
    foot, height = z[:, 0] - m.parameters["r_step"] * s, 1.0 + m.scale[1] * z[:, 1]
    D = foot ** 2 + height ** 2
    assert np.allclose(raw.evaluate(np.column_stack([z, s])), D ** 2 * after, rtol=1e-9,
                       atol=1e-12)
    kept, eqs = step_goal(n, o0, eliminate=False)
    assert len(eqs) == 1 and "lam" in kept.vars


def test_discounted_O2_is_resolved_where_the_printed_one_is_trivial():
    m = variable_height_capture()
    o0 = balancing_outer(m, OuterOptions(degree=2))
    plain = stepping_outer(m, o0, OuterOptions(degree=2))
    beta = m.parameters["gravity"] ** 0.5 / m.parameters["height"] ** 0.5
    disc = stepping_outer(m, o0, OuterOptions(degree=2, step_discount=beta))
    assert plain.verified and not plain.resolved
    assert disc.verified and disc.resolved, disc.message
    assert np.abs(disc.value.const).max() > 0.1
    assert disc.degrees["step_discount"] == beta
    a0, a1 = area(basin_rows([o0], SL), SL), area(basin_rows([o0, disc], SL), SL)
    assert a0 < a1 < 0.7 * BOX
    for bad in (-1.0, math.inf):
        with pytest.raises(ModelError, match="step_discount"):
            OuterOptions(step_discount=bad)
    with pytest.raises(ModelError, match="goal_degree"):
        OuterOptions(goal_degree=0)


def test_goal_degree_links_O2_to_a_lower_degree_outer_basin(tmp_path):
    m = lipm_capture()
    o = [OuterOptions(degree=4), OuterOptions(degree=4, goal_degree=2)]
    logged = []
    _, outs = run_chain(m, 1, InnerOptions(), o, tmp_path, logged.append, inner_steps=-1)
    assert [b.degrees["V"] for b in outs] == [4, 4]
    assert outs[1].degrees["goal_V"] == 2 and outs[1].verified and outs[1].resolved
    assert (tmp_path / "outer0_goal2.json").exists()
    assert any("goal of the (O2) linkage" in line for line in logged)
    # linked to a looser goal: not smaller than (O2) linked to the degree-4 basin itself
    sl = Slice((0, 1), (-1.0, -3.0), (1.0, 3.0), rows=200)
    tight = stepping_outer(m, outs[0], OuterOptions(degree=4))
    assert area(basin_rows(outs, sl), sl) >= area(basin_rows([outs[0], tight], sl), sl) - 1e-3
