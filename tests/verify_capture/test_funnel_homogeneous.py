"""The 1-step inner funnel of an extended model (7.3.1.3): with the terms of degree < 2 in
x free, step (B) lowers ∫V by raising V(t, 0) above 1 and the certified funnel is the
empty set; homogeneous in x (``InnerOptions(homogeneous=True)``) it contains the origin
and grows past the 0-step basin on the slice (slow: two alternations on 2 shared cores)."""
import numpy as np
import pytest

from contactopt.errors import ModelError
from contactopt.sos import Poly
from contactopt.verify.capture.basin import Basin

from contactopt.robots.capture_models import variable_height_capture
from contactopt.verify.capture.frames import inertia_frame
from contactopt.verify.capture.inner import InnerOptions, balancing_inner, stepping_inner
from contactopt.verify.capture.outer import OuterOptions, balancing_outer, stepping_outer
from contactopt.verify.capture.pipeline import _sample_rows
from contactopt.verify.capture.policy import BangBangPolicy, simulate
from contactopt.verify.capture.slices import Slice, area, basin_rows

SL = Slice((0, 2), (-1.0, -3.0), (1.0, 3.0), {1: 0.0, 3: 0.0}, rows=200)


def _basin(exps, const, states=("x", "xd")) -> Basin:
    V = Poly(tuple(states) + ("t",), np.asarray(exps, dtype=np.int64), np.asarray(const, float))
    return Basin("inner", 1, "test", tuple(states), (1.0,) * len(states), V, 1.0, 3.0,
                 None, None)


def test_start_minimum_is_the_exact_minimum_of_the_quadratic_funnel_at_t0():
    # 1.5 + x² + xd² + 7 t: min 1.5 at t = 0 (empty set at level 1)
    assert _basin([[0, 0, 0], [2, 0, 0], [0, 2, 0], [0, 0, 1]],
                  [1.5, 1.0, 1.0, 7.0]).start_minimum() == pytest.approx(1.5)
    # (x − 1)² + 2 xd² + x xd: the stationary point of c + bᵀz + zᵀHz/2, H = [[2, 1], [1, 4]]
    H, b, c = np.array([[2.0, 1.0], [1.0, 4.0]]), np.array([-2.0, 0.0]), 1.0
    expected = c - 0.5 * b @ np.linalg.solve(H, b)
    got = _basin([[0, 0, 0], [1, 0, 0], [2, 0, 0], [0, 2, 0], [1, 1, 0]],
                 [1.0, -2.0, 1.0, 2.0, 1.0]).start_minimum()
    assert got == pytest.approx(expected) and got < 1.0
    assert _basin([[2, 0, 0], [0, 2, 0]], [1.0, -1.0]).start_minimum() == -np.inf
    with pytest.raises(ModelError, match="degree 4"):
        _basin([[4, 0, 0]], [1.0]).start_minimum()


@pytest.mark.slow
def test_homogeneous_funnel_is_nonempty_and_adds_slice_area():
    model = variable_height_capture()
    o0 = balancing_outer(model, OuterOptions(degree=2, radius=1.5))
    o1 = stepping_outer(model, o0, OuterOptions(degree=2, radius=1.5,
                                                step_discount=float(np.sqrt(9.81))))
    i0 = balancing_inner(model, InnerOptions(radius=3.0, max_iters=1, frame=inertia_frame(o0)))
    assert i0.verified, i0.message
    base = area(basin_rows([i0], SL), SL)
    funnels = {}
    for hom in (False, True):
        opts = InnerOptions(radius=3.0, max_iters=1, frame=inertia_frame(o1), homogeneous=hom)
        funnels[hom] = stepping_inner(model, i0, i0, opts)
        assert funnels[hom].verified, funnels[hom].message
    # the free form: certified, adds nothing here, and step (B) raised V_1(t, 0) from 0 (the start) toward 1,
    # shrinking the set (measured after 1 iteration: min V_1(0, ·) = 0.86; after 4 in the
    # full runs 1.25-1.46, i.e. empty)
    free_min = funnels[False].start_minimum()
    free_union = area(basin_rows([i0, funnels[False]], SL), SL)
    f = funnels[True]
    union = area(basin_rows([i0, f], SL), SL)
    numbers = f"free min {free_min:.3g}, unions {base:.4g} / {free_union:.4g} / {union:.4g}"
    assert free_min > 0.5, numbers
    assert f.start_minimum() == pytest.approx(0.0, abs=1e-9)
    assert f.degrees["homogeneous"]
    assert union > 1.02 * max(base, free_union), numbers    # measured 0.0890 vs 0.0858
    # states of the funnel outside the 0-step basin are captured with one step
    rng = np.random.default_rng(0)
    x = _sample_rows(basin_rows([f], SL), SL, model.n, rng, 3000)   # uniform in the funnel
    x = x[f.contains(x) & ~i0.contains(x)][:40]
    assert x.shape[0] >= 10
    z = x / np.asarray(model.scale)[None, :]
    pol = BangBangPolicy(model, [i0, f])
    ok = simulate(model, z, pol.as_sim(), pol.first_phase(z), f.radius, 2.0, 2e-3)
    assert ok.all()
