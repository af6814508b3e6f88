"""``InnerOptions(warm_options=…)``: the fields that the warm-start funnel of
``warm_time_degree`` changes (the full capture studies solve the 2 + 2 funnel with four
alternation iterations and in seconds, then the 2 + 4 funnel in τ = t/T with one). No
solve: the warm funnel's call is intercepted."""
import pytest

import contactopt.verify.capture.inner as inner_mod
from contactopt.errors import ModelError
from contactopt.robots.capture_models import lipm_capture
from contactopt.verify.capture.inner import InnerOptions


class _Intercepted(Exception):
    pass


def test_warm_options_change_only_the_warm_funnel(monkeypatch):
    model = lipm_capture()
    seen = []
    original = inner_mod.stepping_inner

    def fake(model, previous, balancing, options, start=None):
        seen.append(options)
        raise _Intercepted

    opts = InnerOptions(time_degree=4, warm_time_degree=2, max_iters=1, unit_time=True,
                        bisection_rel_tol=0.1,
                        warm_options={"max_iters": 4, "unit_time": False,
                                      "bisection_rel_tol": 1e-2})
    assert opts.warm_options == (("bisection_rel_tol", 1e-2), ("max_iters", 4),
                                 ("unit_time", False))
    monkeypatch.setattr(inner_mod, "stepping_inner", fake)
    previous = _ZeroStep(model.name)           # only kind, steps and model are read first
    with pytest.raises(_Intercepted):
        original(model, previous, previous, opts)
    (w,) = seen
    assert (w.time_degree, w.max_iters, w.unit_time, w.bisection_rel_tol) == (2, 4, False, 1e-2)
    assert w.warm_time_degree is None and w.warm_options == ()
    assert (opts.max_iters, opts.unit_time, opts.bisection_rel_tol) == (1, True, 0.1)


class _ZeroStep:
    kind, steps = "inner", 0

    def __init__(self, model):
        self.model = model


@pytest.mark.parametrize("bad", [{"max_iter": 3}, {"time_degree": 2}, {"warm_options": ()}])
def test_warm_options_name_a_bad_field(bad):
    with pytest.raises(ModelError, match="warm_options"):
        InnerOptions(warm_time_degree=2, warm_options=bad)
