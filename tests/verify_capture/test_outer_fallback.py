"""Backed-off outer programs and the fallback of the chain when an outer certificate fails
its re-check (an unverified outer basin is never used; the re-solve must verify itself)."""
import pytest

from contactopt.errors import ModelError
from contactopt.robots.capture_models import LipmParams, impact_capture, lipm_capture
from contactopt.sos import CheckOptions
from contactopt.verify.capture.basin import Basin
from contactopt.verify.capture.exact import exact_area
from contactopt.verify.capture.outer import OuterOptions, balancing_outer, stepping_outer
from contactopt.verify.capture.pipeline import BACKED_OFF_MARGIN, _outer_basin, outer_fallbacks
from contactopt.verify.capture.slices import Slice, area, basin_rows

P = LipmParams()
SL = Slice((0, 1), (-1.0, -3.0), (1.0, 3.0), rows=200)
EXACT = CheckOptions(require_exact=True)     # Gram matrices must stay PSD after projection


def test_fallback_order_is_backed_off_then_lower_degrees():
    tries = outer_fallbacks(OuterOptions(degree=6, time_degree=4))
    eps = BACKED_OFF_MARGIN
    assert [(o.degree, o.margin, o.time_degree) for o in tries] == [
        (6, eps, 4), (4, 0.0, 4), (4, eps, 4), (2, 0.0, 2), (2, eps, 2)]
    backed = outer_fallbacks(OuterOptions(degree=4, margin=1e-4))
    assert [(o.degree, o.margin) for o in backed] == [(4, 0.0), (2, 0.0), (2, 1e-4)]
    with pytest.raises(ModelError, match="margin"):
        OuterOptions(margin=-1e-6)


def test_unbacked_O1_fails_an_exact_check_and_the_backed_off_resolve_passes_it(tmp_path):
    m = lipm_capture(P)
    plain = balancing_outer(m, OuterOptions(degree=4, check=EXACT))
    # the interior-point solution sits on the cone's boundary: not exact after projection
    assert not plain.verified
    logged = []
    ob = _outer_basin(m, 0, [], OuterOptions(degree=4, check=EXACT), tmp_path, logged.append)
    assert ob.verified and ob.degrees["margin"] == BACKED_OFF_MARGIN
    assert "fallback used" in ob.message and len(logged) == 1
    # the reported basin is the one on disk, re-checked on load; the failed one is kept
    assert Basin.load(tmp_path / "outer0", EXACT).verified
    assert not Basin.load(tmp_path / "outer0_failed0", EXACT).verified
    # still an outer basin (β = ω: exact when unbacked); ε = 1e-5 loosens it by 0.53 %
    # (0.2 % while the multipliers σ_i were not backed off: they were not re-checked either)
    a, exact = area(basin_rows([ob], SL), SL), exact_area(P, 0)
    assert exact * (1 - 2e-3) <= a <= exact * 1.007


def test_fallback_that_never_verifies_returns_the_last_attempt_unverified(tmp_path):
    m = lipm_capture(P)
    impossible = CheckOptions(residual_tol=1e-30, psd_tol=1e-30, require_exact=True,
                              samples=10)
    ob = _outer_basin(m, 0, [], OuterOptions(degree=4, check=impossible), tmp_path,
                      lambda s: None)
    assert not ob.verified and "fallback also failed" in ob.message
    assert ob.degrees["V"] == 2      # every fallback was tried, down to degree 2


def test_backing_off_can_make_O2_infeasible_hence_unbacked_lower_degrees_first():
    """Measured on the impact model (7.13)–(7.14) at degree 2 with the impulse kept in the
    linkage (``eliminate=False``): (O2) unbacked is certified, backed off by 1e-5 it is
    not (infeasible), which is why outer_fallbacks tries every lower degree unbacked
    before backing it off. (Both certify only a trivial V: test_outer_resolution.)"""
    m = impact_capture()
    o0 = balancing_outer(m, OuterOptions(degree=2, margin=BACKED_OFF_MARGIN))
    assert o0.verified, o0.message
    plain = stepping_outer(m, o0, OuterOptions(degree=2, eliminate=False))
    backed = stepping_outer(m, o0, OuterOptions(degree=2, margin=BACKED_OFF_MARGIN,
                                                eliminate=False))
    assert plain.verified, plain.message
    assert not backed.verified
