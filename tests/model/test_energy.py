"""Passive motion of every model conserves energy (dampers off): drift ≤ 1e-6 with RK4 at
h = 1e-3 over 2 s; and the drift measure does detect a non-conservative model."""
import numpy as np
import pytest

from contactopt.model.validation import (mass_matrix_symmetric_pd, passive_energy_drift,
                                         without_dampers)
from contactopt.robots import all_models, build_model


@pytest.mark.parametrize("name", sorted(all_models()))
def test_energy_conserved(name):
    system = without_dampers(build_model(name))
    rng = np.random.default_rng(0)
    v0 = rng.uniform(-1, 1, system.nv)
    result = passive_energy_drift(system, system.nominal_q, v0, duration=2.0, h=1e-3)
    assert result.relative_drift <= 1e-6, result
    assert result.max_kinetic_energy > 1e-3
    assert result.final_constraint_violation < 1e-6
    assert mass_matrix_symmetric_pd(system, system.nominal_q)


def test_drift_measure_sees_damping():
    system = build_model("acrobot")  # damping 0.1 N·m·s/rad on both joints
    result = passive_energy_drift(system, system.nominal_q + 1.0, np.ones(2), duration=1.0,
                                  h=1e-3)
    assert result.relative_drift > 1e-3
