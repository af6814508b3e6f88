"""The InnerOptions that --quick of the capture studies uses (capture_common.QUICK_INNER):
``reuse_solves`` (each program solved once: the same basin with fewer solves),
``volume_search="direct"`` (step (B)'s c* within the bisection's tolerance of
c₀ = min ∫V at γ ≤ −margin, and c₀ below every strictly feasible c* the bisection finds)
and ``certify_fixed_first``. On the LIPM's 0-step basin (small programs, seconds)."""
import numpy as np
import pytest

import contactopt.verify.capture.inner as inner_mod
from contactopt.errors import ModelError
from contactopt.robots.capture_models import lipm_capture
from contactopt.sos.program import SosProgram
from contactopt.verify.capture.inner import InnerOptions, balancing_inner

BASE = dict(radius=6.0, max_iters=2, bisection_rel_tol=0.1)


def _counted(monkeypatch):
    calls = []
    original = SosProgram.solve

    def solve(self, options=None):
        calls.append(self.name)
        return original(self, options)

    monkeypatch.setattr(SosProgram, "solve", solve)
    return calls


def test_reuse_solves_gives_the_same_basin_with_fewer_solves(monkeypatch):
    calls = _counted(monkeypatch)
    plain = balancing_inner(lipm_capture(), InnerOptions(**BASE))
    n_plain = len(calls)
    calls.clear()
    reused = balancing_inner(lipm_capture(), InnerOptions(**BASE, reuse_solves=True))
    assert plain.verified and reused.verified
    # identical numbers: the repeated programs are deterministic
    assert np.array_equal(plain.value.exps, reused.value.exps)
    assert np.array_equal(plain.value.const, reused.value.const)
    assert plain.slack == reused.slack
    # at least the alternation's first step (A) = the level search's last probe
    assert len(calls) < n_plain


def test_direct_volume_search_is_within_the_bisection_tolerance(monkeypatch):
    """One step (B) from the same state and multipliers both ways: c₀ ≤ the bisection's
    c* (c₀ is the infimum of strictly feasible c*), the direct c* ≤ (1 + tol) c₀ and
    strictly feasible."""
    model = lipm_capture()
    found = {}
    original = inner_mod._direct_search

    def spy(st, fixed, cost, feasible):
        payload = original(st, fixed, cost, feasible)
        if "c0" not in found:
            found["c0"] = inner_mod._min_volume(st, fixed, cost)
            found["direct"] = payload
            found["bisection"] = inner_mod.bisect(
                feasible, -cost, -st.options.bisection_floor * cost,
                rel_tol=st.options.bisection_rel_tol, check_lo=False, max_evals=12).payload
        return payload

    monkeypatch.setattr(inner_mod, "_direct_search", spy)
    opts = InnerOptions(**BASE, volume_search="direct", reuse_solves=True)
    basin = balancing_inner(model, opts)
    assert basin.verified
    c0 = found["c0"]
    (_, g_dir, c_dir), (_, g_bis, c_bis) = found["direct"], found["bisection"]
    assert g_dir < -opts.margin and g_bis < -opts.margin
    assert c0 <= c_bis * (1 + 1e-6)
    assert c0 < c_dir <= c0 * (1 + opts.bisection_rel_tol) * (1 + 1e-9)
    assert c_dir <= c_bis * (1 + opts.bisection_rel_tol)


def test_certify_fixed_first_certifies_the_same_barrier():
    free = balancing_inner(lipm_capture(), InnerOptions(**BASE, reuse_solves=True))
    fixed = balancing_inner(lipm_capture(), InnerOptions(**BASE, reuse_solves=True,
                                                         certify_fixed_first=True))
    assert free.verified and fixed.verified and fixed.slack < 0
    assert np.array_equal(free.value.const, fixed.value.const)


def test_bad_volume_search_is_named():
    with pytest.raises(ModelError, match="volume_search"):
        InnerOptions(volume_search="secant")
