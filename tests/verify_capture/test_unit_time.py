"""N-step funnels solved in τ = t/T (``InnerOptions(unit_time=True)``) and warm-started from
a certified funnel (``stepping_inner(start=…)``), on the LIPM (7.9)–(7.10): the stored
V_N(t, x), S_N(t, x) are in seconds, so the funnel conditions of 7.3.1.3 are sampled in
physical time here, independently of the τ-certificate."""
from dataclasses import replace

import numpy as np
import pytest

from contactopt.errors import ModelError
from contactopt.robots.capture_models import lipm_capture
from contactopt.sos import variable
from contactopt.verify.capture.frames import inertia_frame
from contactopt.verify.capture.inner import InnerOptions, balancing_inner, stepping_inner
from contactopt.verify.capture.model import TIME_VAR
from contactopt.verify.capture.outer import OuterOptions, balancing_outer, stepping_outer
from contactopt.verify.capture.terms import lie


@pytest.fixture(scope="module")
def chain():
    model = lipm_capture()
    o0 = balancing_outer(model, OuterOptions(degree=2))
    o1 = stepping_outer(model, o0, OuterOptions(degree=2))
    i0 = balancing_inner(model, InnerOptions(radius=6.0, max_iters=1, frame=inertia_frame(o0)))
    opts = InnerOptions(radius=6.0, max_iters=1, frame=inertia_frame(o1), homogeneous=True,
                        unit_time=True)
    f = stepping_inner(model, i0, i0, opts)
    return model, i0, o1, f, opts


def _decrease_on_level_set(model, f, t, d):
    """V̇ = ∂V/∂t + ∂V/∂x (f + g sgn S) at the points of {V_1(t, ·) = 1} in directions d
    (V = xᵀP(t)x is homogeneous, so the point is d / sqrt(V(t, d)))."""
    m = model.normalized()
    V = f.value
    pts = np.column_stack([d, t])
    z = d / np.sqrt(V.evaluate(pts))[:, None]
    pts = np.column_stack([z, t])
    u = np.sign(np.column_stack([s.evaluate(pts) for s in f.switching]))
    rate = V.diff(TIME_VAR).evaluate(pts) + lie(V, [p.with_vars(V.vars) for p in m.f],
                                                m.states).evaluate(pts)
    for i, col in enumerate(m.g):
        rate = rate + u[:, i] * lie(V, [p.with_vars(V.vars) for p in col], m.states).evaluate(pts)
    inside = np.sum(z * z, axis=1) <= f.radius ** 2
    return rate[inside], z[inside]


def test_unit_time_funnel_is_stored_in_seconds_and_its_conditions_hold_in_t(chain):
    model, i0, _, f, _ = chain
    assert f.verified and f.degrees["unit_time"], f.message
    assert f.start_minimum() == pytest.approx(0.0, abs=1e-9)      # homogeneous: nonempty
    rng = np.random.default_rng(3)
    T = model.period
    t = rng.uniform(0.0, T, 4000)
    d = rng.normal(size=(4000, model.n))
    rate, _ = _decrease_on_level_set(model, f, t, d)
    assert rate.size > 3000 and rate.max() <= 1e-6, rate.max()
    # (7.7) at t = T: every state of {V_1(T, ·) < 1} steps into the 0-step basin
    m = model.normalized()
    zT = _decrease_on_level_set(model, f, np.full(4000, T), d)[1]
    zT = zT * rng.uniform(0.0, 1.0, (zT.shape[0], 1))
    s = np.linspace(-1.0, 1.0, 401)
    V0 = i0.at_start()
    for z in zT[:300]:
        rows = np.column_stack([np.tile(z, (s.size, 1)), s, np.zeros(s.size)])
        after = np.column_stack([r.evaluate(rows) for r in m.reset])
        assert V0.evaluate(after).min() < 1.0
    # the same polynomial read as if t were τ (no conversion back) breaks the decrease
    # condition: the conversion is what makes the stored funnel valid
    wrong = replace(f, value=f.value.subs({TIME_VAR: T * variable(TIME_VAR, f.value.vars)}))
    rate_bad, _ = _decrease_on_level_set(model, wrong, t, d)
    assert rate_bad.max() > 1e-3, rate_bad.max()


def test_warm_start_from_a_certified_funnel_is_strictly_feasible_at_once(chain):
    model, i0, o1, f, opts = chain
    g = stepping_inner(model, i0, i0, replace(opts, time_degree=4), start=f)
    first = g.history[0]
    assert first[1] == "A" and first[3] and first[2] < 1e6, g.history   # γ < 0 on the start
    assert g.verified and g.degrees["V_t"] == 4 and g.degrees["start_V_t"] == 2, g.message
    assert "warm start from a 2 + 2" in g.message
    # warm_time_degree: the same, with the degree-2 funnel solved first by stepping_inner
    h = stepping_inner(model, i0, i0, replace(opts, time_degree=4, warm_time_degree=2))
    assert h.verified and h.degrees["start_V_t"] == 2 and h.history[0][2] < 1e6, h.history
    with pytest.raises(ModelError, match="start must be an inner 1-step funnel"):
        stepping_inner(model, i0, i0, opts, start=o1)
