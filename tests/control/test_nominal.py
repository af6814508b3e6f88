"""Nominal trajectories: mode schedule normalization, interpolation, files, errors."""
import numpy as np
import pytest

from contactopt.control import ActiveSet, Nominal, TrackingLQR, design_lqr
from contactopt.errors import DimensionError, ModelError
from contactopt.robots import build_model


def test_build_inserts_a_duplicate_knot_where_the_mode_changes():
    t = np.linspace(0, 1, 11)
    q = np.c_[t, np.zeros(11)]
    active = [()] * 5 + [("ground",)] * 6
    nom = Nominal.build(t, q, np.ones((11, 2)), np.zeros((11, 1)), active)
    assert nom.n_samples == 12
    segs = nom.segments()
    assert [(s.start, s.stop) for s in segs] == [(0, 6), (6, 12)]
    assert segs[0].active == ActiveSet.of(()) and segs[1].active == ActiveSet.of(["ground"])
    assert np.allclose(nom.transition_times(), [0.5]) and nom.impact_times().size == 0
    q0, v0, u0 = nom.sample(0.25)
    assert np.allclose(q0, [0.25, 0.0])
    assert nom.active_at(0.5) == ActiveSet.of(["ground"])        # right-continuous
    assert nom.active_at(0.49) == ActiveSet.of(())


def test_nominal_files_round_trip_and_refuse_bad_input(tmp_path):
    t = np.linspace(0, 1, 5)
    nom = Nominal.build(t, np.zeros((5, 2)), np.zeros((5, 2)), np.zeros((5, 1)), ["ground"])
    back = Nominal.load(nom.save(tmp_path / "nom"))
    assert np.array_equal(back.q, nom.q) and back.active == nom.active
    with pytest.raises(DimensionError, match="rows"):
        Nominal.build(t, np.zeros((4, 2)), np.zeros((5, 2)), np.zeros((5, 1)))
    with pytest.raises(DimensionError, match="impact time"):
        Nominal.build(t, np.zeros((5, 2)), np.zeros((5, 2)), np.zeros((5, 1)),
                      impact_times=[0.3])
    (tmp_path / "bad.json").write_text('{"kind": "other"}')
    with pytest.raises(ModelError, match="not a saved Nominal"):
        Nominal.load(tmp_path / "bad")


def test_unknown_active_constraint_is_named():
    system = build_model("point-mass")
    with pytest.raises(ModelError, match="'foot'"):
        ActiveSet.of(["foot"]).rows(system)


def test_tracking_lqr_round_trip(tmp_path):
    system = build_model("cart-pole")
    t = np.linspace(0, 1, 21)
    nom = Nominal.build(t, np.tile([0, np.pi], (21, 1)), np.zeros((21, 2)), np.zeros((21, 1)))
    lqr = design_lqr(system, nom, 1.0, 0.1)
    back = TrackingLQR.load(lqr.save(tmp_path / "lqr"))
    assert np.array_equal(back.S, lqr.S) and np.array_equal(back.K, lqr.K)
    x = np.array([0.1, np.pi + 0.05])
    assert back.policy(0.3, x, np.zeros(2)) == pytest.approx(lqr.policy(0.3, x, np.zeros(2)))


def test_nominal_from_a_simulation_has_its_contact_modes():
    from contactopt.sim import simulate
    system = build_model("point-mass")
    res = simulate(system, [0.0, 0.2], [0.5, 0.0], 0.5, h=1e-3)
    nom = Nominal.from_simulation(res)
    segs = nom.segments()
    assert [s.active for s in segs] == [ActiveSet.of(()), ActiveSet.of(["ground"])]
    assert nom.n_samples == len(res.t) + 1
    lqr = design_lqr(system, nom, 1.0, 1.0)             # designs through the mode change
    assert np.all(np.isfinite(lqr.S))
