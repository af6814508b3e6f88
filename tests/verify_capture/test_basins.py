"""Outer (O1)/(O2) and inner (Algorithm 7.1) basins of the LIPM: certificates, exactness,
save/load with re-check, and the synthesized bang-bang policy in simulation."""
import json

import numpy as np
import pytest

from contactopt.robots.capture_models import LipmParams, lipm_capture
from contactopt.verify.capture.basin import Basin
from contactopt.verify.capture.exact import exact_area, exact_row
from contactopt.verify.capture.frames import inertia_frame
from contactopt.verify.capture.inner import InnerOptions, balancing_inner
from contactopt.verify.capture.outer import OuterOptions, balancing_outer, stepping_outer
from contactopt.verify.capture.policy import BangBangPolicy, policy_family, simulate
from contactopt.verify.capture.slices import Slice, area, basin_rows, boundary_gap, reference_rows

P = LipmParams()
SL = Slice((0, 1), (-1.0, -3.0), (1.0, 3.0), rows=200)


@pytest.fixture(scope="module")
def outers():
    model = lipm_capture(P)
    o0 = balancing_outer(model, OuterOptions(degree=4))
    o1 = stepping_outer(model, o0, OuterOptions(degree=6))
    return o0, o1


@pytest.fixture(scope="module")
def inner0(outers):
    opts = InnerOptions(radius=6.0, max_iters=3, frame=inertia_frame(outers[0]))
    return balancing_inner(lipm_capture(P), opts)


def test_outer_balancing_and_one_step_are_certified_and_tight(outers):
    for N, ob in enumerate(outers):
        assert ob.verified, ob.message
        a = area(basin_rows(list(outers[:N + 1]), SL), SL)
        exact = exact_area(P, N)
        assert exact * (1 - 2e-3) <= a <= exact * 1.02
        assert boundary_gap(basin_rows(list(outers[:N + 1]), SL),
                            reference_rows(exact_row(P, N), SL)) < 0.01


def test_printed_O1_without_discount_is_degenerate():
    """(O1) as printed forces V constant (see outer.py): its 'basin' is the whole ball."""
    ob = balancing_outer(lipm_capture(P), OuterOptions(degree=4, discount=0.0))
    z = np.random.default_rng(0).uniform(-1, 1, size=(200, 2))
    v = ob.at_start().evaluate(z)
    assert np.ptp(v) < 1e-3 * (1 + np.abs(v).max()) or not ob.verified


def test_inner_balancing_is_certified_inside_exact_and_near_it(inner0):
    assert inner0.verified, inner0.message
    assert inner0.slack < 0
    a = area(basin_rows([inner0], SL), SL)
    exact = exact_area(P, 0)
    assert 0.9 * exact <= a <= exact * (1 + 1e-3)


def test_bang_bang_policy_captures_every_state_of_the_inner_basin(inner0):
    model = lipm_capture(P)
    rng = np.random.default_rng(3)
    x = np.column_stack([rng.uniform(-1, 1, 4000), rng.uniform(-3, 3, 4000)])
    inside = inner0.contains(x)
    assert inside.sum() > 20
    z = x[inside] / np.asarray(model.scale)
    pol = BangBangPolicy(model, [inner0])
    ok = simulate(model, z, pol.as_sim(), pol.first_phase(z), inner0.radius, horizon=2.0)
    assert ok.all()


def test_no_policy_captures_states_outside_the_outer_basin(outers):
    model = lipm_capture(P)
    rng = np.random.default_rng(4)
    x = np.column_stack([rng.uniform(-1, 1, 150), rng.uniform(-3, 3, 150)])
    outside = ~outers[0].contains(x)
    z = x[outside] / np.asarray(model.scale)
    for pol in policy_family(model):
        ok = simulate(model, z, pol, np.zeros(z.shape[0], dtype=int), outers[0].radius,
                      horizon=4.0, dt=4e-3)
        assert not ok.any(), pol.name
    # and the capture-point policy does capture states inside the exact region
    inside = np.abs(x[:, 0] + x[:, 1] / P.omega) < 0.8 * P.r_foot
    z_in = x[inside] / np.asarray(model.scale)
    lqr = [p for p in policy_family(model) if p.name == "lqr, no step"][0]
    assert simulate(model, z_in, lqr, np.zeros(z_in.shape[0], dtype=int), 1.5).all()


def test_saved_basin_is_rechecked_on_load_and_tampering_is_caught(outers, inner0, tmp_path):
    for b in (outers[0], inner0):
        path = b.save(tmp_path / f"{b.kind}")
        loaded = Basin.load(path)
        assert loaded.verified
        np.testing.assert_allclose(loaded.at_start().evaluate(np.array([[0.1, -0.05]])),
                                   b.at_start().evaluate(np.array([[0.1, -0.05]])))
    # corrupt the decision vector of the inner certificate: the re-check must fail
    cert = tmp_path / "inner.cert.npz"
    data = dict(np.load(cert, allow_pickle=False))
    data["x"] = data["x"] * 1.5
    np.savez(cert, **data)
    assert not Basin.load(tmp_path / "inner.json").verified


def test_load_rejects_foreign_files(tmp_path):
    from contactopt.errors import ModelError

    (tmp_path / "b.json").write_text(json.dumps({"format": "other"}))
    with pytest.raises(ModelError, match="not a saved capture basin"):
        Basin.load(tmp_path / "b.json")
