"""Cost of transport (4.22) with power slacks, symmetry maps (4.23), min travel (4.24)."""
from __future__ import annotations

import numpy as np
import pytest

from contactopt.errors import ModelError
from contactopt.trajopt import ContactImplicitProblem
from contactopt.trajopt.costs import add_cost_of_transport, cost_of_transport, symmetry_map
from .trajopt_systems import point_mass


def test_slack_form_equals_the_absolute_work():
    # a block pushed 1 m in 1 s on friction μ = 0.5: the work is at least μ m g d
    system = point_mass(mu=0.5)
    prob = ContactImplicitProblem(system, 20, duration=1.0)
    prob.set_initial_state([0, 0], [0, 0])
    prob.set_final_state(v=[0, 0])
    prob.add_min_travel("x", 1.0)
    add_cost_of_transport(prob, "x", contact_work=True)
    guess = np.zeros((21, 2))
    guess[:, 0] = np.linspace(0, 1, 21)
    prob.set_initial_guess(q=guess)
    res = prob.solve()
    cot = cost_of_transport(system, res, "x")
    assert res.success
    assert cot == pytest.approx(res.program.costs["cost_of_transport"], abs=1e-7)
    # the work is at least the friction's μ m g d, and μ m g d is reachable in the
    # continuous limit (push off, cruise against friction, coast to rest): CoT → μ
    assert 0.5 - 1e-6 <= cot < 0.55
    # on flat ground the normal force of a sliding block does no work
    assert abs(res.program.costs["cost_of_transport:contact_work"]) < 1e-7


def test_symmetry_map_swaps_and_rejects_unknown_names():
    system = point_mass(planar=False, actuated=("x", "y"))
    S = symmetry_map(system, {"x": "y"})
    np.testing.assert_array_equal(S @ np.array([1.0, 2.0, 3.0]), [2.0, 1.0, 3.0])
    with pytest.raises(ModelError, match="no coordinate 'left_hip'"):
        symmetry_map(system, {"left_hip": "right_hip"})
