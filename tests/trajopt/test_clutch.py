"""The binary clutch (4.25)–(4.26) on a slider with a clutchable spring: the switching knot
and the states are known in closed form."""
from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from contactopt.errors import ModelError
from contactopt.model import ContactSystem, KinematicTree, prismatic
from contactopt.trajopt import ContactImplicitProblem, Relaxation
from contactopt.trajopt.clutch import add_clutch, clutch_residuals, clutch_state

H, N, K, M = 0.01, 12, 100.0, 1.0
X0, V0 = -0.05, 1.0          # free flight reaches the spring's neutral x = 0 at knot 5


def _slider():
    """The clutched slider ``x`` and, independent of it, a motorized x–z carriage: IPOPT
    refuses a program with more equalities than free variables, and the lone slider
    (its input bound to the spring, c fixed by (4.25)) would have exactly that."""
    tree = KinematicTree("fixed", name="clutch-slider")
    tree.add_body("mass", parent="world", mass=M, inertia=0.1,
                  joint=prismatic("x", "x", gear=1.0))
    tree.add_body("carriage", parent="world", mass=1.0, joint=prismatic("cx", "x", gear=1.0))
    tree.add_body("helper", parent="carriage", mass=1.0, joint=prismatic("cz", "z", gear=1.0))
    return ContactSystem(tree, name="clutch-slider")


def _expected():
    """Backward Euler (4.2) by hand: free flight to knot 5, the spring engaged after."""
    x, v, xs, cs = X0, V0, [X0], []
    for k in range(1, N + 1):
        c = 1.0 if k >= 5 else 0.0
        A = np.array([[1.0, -H], [H * K * c / M, 1.0]])   # x_k − h v_k, v_k + h K c x_k / m
        x, v = np.linalg.solve(A, [x, v])
        xs.append(x)
        cs.append(c)
    return np.array(xs), np.array(cs)


# ε ≥ 1/4 leaves c(1 − c) ≤ ε slack everywhere on [0, 1]: the first stage can place the
# switch; from ε = 1e-2 on (the default schedule) c cannot cross between its roots
SCHEDULE = (1.0, 0.1, 1e-2, 1e-4, 0.0)


def _solve(binary, guess):
    system = _slider()
    prob = ContactImplicitProblem(system, N, duration=N * H)
    prob.set_initial_state(q=[X0, 0, 0], v=[V0, 0, 0])
    clutch = add_clutch(prob, "x", stiffness=K, binary=binary, engaged=guess)
    prob.program.set_bounds(clutch.block, 0.0, 0.0, knots=1)     # disengaged at first
    prob.program.set_bounds(clutch.block, 1.0, 1.0, knots=N)     # engaged at the end
    prob.add_running_cost("effort", lambda view: 1e-3 * ca.sumsqr(view.u[1:]))
    return clutch, prob.solve({"raise_on_failure": False,
                               "strategy": Relaxation(schedule=SCHEDULE)})


@pytest.mark.parametrize("binary, guess", [("complementarity", np.full(N, 0.5)),
                                           ("complementarity", np.zeros(N)),
                                           ("equality", (np.arange(1, N + 1) >= 5) * 1.0)])
def test_clutch_engages_only_where_the_spring_is_neutral(binary, guess):
    clutch, result = _solve(binary, guess)
    assert result.success, result.program.summary()
    xs, cs = _expected()
    assert xs[5] == pytest.approx(0.0, abs=1e-12)
    np.testing.assert_allclose(clutch_state(clutch, result), cs, atol=1e-6)
    np.testing.assert_allclose(result.q[:, 0], xs, atol=1e-6)
    res = clutch_residuals(clutch, result)
    assert max(res.values()) <= 1e-6, res
    report = result.check()
    assert report.passed and report.resim_max_state_error < 1e-6


def test_bad_clutch_inputs_are_refused():
    prob = ContactImplicitProblem(_slider(), 3, duration=0.03)
    with pytest.raises(ModelError, match="no joint 'knee'"):
        add_clutch(prob, "knee", stiffness=1.0)
    with pytest.raises(ModelError, match="binary must be"):
        add_clutch(prob, "x", stiffness=1.0, binary="sos1")
    tree = KinematicTree("fixed", name="passive-slider")
    tree.add_body("mass", parent="world", mass=1.0, joint=prismatic("x", "x"))
    passive = ContactImplicitProblem(ContactSystem(tree), 3, duration=0.03)
    with pytest.raises(ModelError, match="no transmission"):
        add_clutch(passive, "x", stiffness=1.0)
