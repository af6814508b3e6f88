"""The model class (7.1.1), the four models of 7.4 and the exact LIPM regions."""
import math

import numpy as np
import pytest

from contactopt.errors import DimensionError, ModelError
from contactopt.robots.capture_models import (HeightInertiaParams, LipmParams,
                                              height_inertia_capture, impact_capture,
                                              lipm_capture, variable_height_capture)
from contactopt.sos import variables
from contactopt.verify.capture import CaptureModel
from contactopt.verify.capture.exact import capture_distances, exact_area, exact_row
from contactopt.verify.capture.slices import Slice, area, reference_rows


@pytest.mark.parametrize("factory,n,m", [(lipm_capture, 2, 1), (variable_height_capture, 4, 2),
                                         (impact_capture, 4, 2), (height_inertia_capture, 6, 3)])
def test_models_have_table_7_1_shapes_and_equilibrium(factory, n, m):
    model = factory()
    assert (model.n, model.m, model.period) == (n, m, 0.3)
    A, B = model.normalized().linearization()
    assert A.shape == (n, n) and B.shape == (n, m)
    x = np.random.default_rng(0).normal(size=(5, n)) * 0.1
    # normalization is a change of coordinates: dynamics agree
    z = x / np.asarray(model.scale)
    u = np.full((5, m), 0.3)
    np.testing.assert_allclose(model.normalized().dynamics(z, u) * np.asarray(model.scale),
                               model.dynamics(x, u), atol=1e-12)


def test_lipm_dynamics_is_7_9():
    p = LipmParams()
    model = lipm_capture(p)
    xdd = model.dynamics(np.array([0.2, 0.1]), np.array([0.5]))[0, 1]
    assert xdd == pytest.approx(p.gravity / p.height * (0.2 + p.r_foot * 0.5))
    np.testing.assert_allclose(model.step(np.array([0.2, 0.1]), 0.5), [[0.2 - 0.35, 0.1]])


def test_variable_height_uses_taylor_expansion_of_inverse_height():
    model = variable_height_capture()
    x = np.array([[0.1, 0.2, 0.0, 0.0]])    # physical states: dz = 0.2 m
    xdd = model.dynamics(x, np.zeros((1, 2)))[0, 2]
    inv = 1 - 0.2 + 0.04                     # 1/z ≈ 1/z̄ − dz/z̄² + dz²/z̄³, z̄ = 1
    assert xdd == pytest.approx(9.81 * inv * 0.1)


def test_impact_reset_satisfies_the_implicit_constraint_7_14():
    model = impact_capture()
    x = np.array([[0.3, 0.1, 0.8, -0.2], [-0.2, -0.1, -0.5, 0.3]])
    xp = model.step(x, np.array([0.6, -0.4]))
    h = xp[:, 2] * xp[:, 0] + xp[:, 3] * (1.0 + xp[:, 1])
    np.testing.assert_allclose(h, 0.0, atol=1e-12)
    np.testing.assert_allclose(xp[:, 0], x[:, 0] - 0.7 * np.array([0.6, -0.4]))


def test_height_inertia_wheel_acceleration_7_17():
    p = HeightInertiaParams()
    model = height_inertia_capture(p)
    acc = model.dynamics(np.zeros((1, 6)), np.array([[0, 0, 1.0]]))[0]
    assert acc[5] == pytest.approx(p.height / p.inertia_ratio * p.ux_max)   # 8 rad/s²
    assert acc[3] == pytest.approx(p.ux_max)
    assert len(model.unsafe) == 2


def test_model_errors_name_the_problem():
    x, xd, s = variables(("x", "xd", "s"))
    with pytest.raises(ModelError, match="affine in the step"):
        CaptureModel("bad", ("x", "xd"), (xd, x), ((0 * x, 1 + 0 * x),), 0.3, (x - s * s, xd))
    with pytest.raises(DimensionError, match="f has 1 entries"):
        CaptureModel("bad", ("x", "xd"), (xd,), ((0 * x, 1 + 0 * x),), 0.3, (x, xd))
    with pytest.raises(ModelError, match="reserved"):
        CaptureModel("bad", ("t", "xd"), (xd, xd), ((0 * xd, 1 + 0 * xd),), 0.3, (xd, xd))


def test_capture_distances_follow_koolen():
    p = LipmParams()
    d = capture_distances(p, 2)
    w = math.sqrt(9.81)
    assert d[0] == 0.05
    assert d[1] == pytest.approx(0.7 * math.exp(-0.3 * w) + 0.05)
    assert d[2] == pytest.approx((0.7 + d[1] - 0.05) * math.exp(-0.3 * w) + 0.05)


@pytest.mark.parametrize("steps", [0, 1, 2])
def test_exact_area_closed_form_matches_row_quadrature(steps):
    p = LipmParams()
    sl = Slice((0, 1), (-1.0, -3.0), (1.0, 3.0), rows=4000)
    assert area(reference_rows(exact_row(p, steps), sl), sl) == pytest.approx(
        exact_area(p, steps), rel=1e-5)
