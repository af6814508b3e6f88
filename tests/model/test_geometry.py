"""φ against closed-form geometry: terrains, spheres, and the point–ellipse distance."""
import casadi as ca
import numpy as np
import pytest

from contactopt.model import InclinedPlane, PiecewiseFlat, step_terrain
from contactopt.model.geometry import ellipse_closest_point
from contactopt.robots import (FingerParams, PointMassParams, RimlessWheelParams,
                               finger_ellipse, point_mass, rimless_wheel)


def _brute_distance(p, a, b):
    t = np.linspace(0, 2 * np.pi, 200001)
    d = np.hypot(p[0] - a * np.cos(t), p[1] - b * np.sin(t))
    inside = (p[0] / a) ** 2 + (p[1] / b) ** 2 < 1
    return -d.min() if inside else d.min()


@pytest.mark.parametrize("a,b", [(0.3, 0.1), (0.1, 0.3), (1.0, 1.0), (0.5, 0.2)])
def test_ellipse_distance_against_brute_force(a, b):
    px, pz = ca.SX.sym("px"), ca.SX.sym("pz")
    f = ca.Function("d", [px, pz], ellipse_closest_point(px, pz, a, b)[:1])
    rng = np.random.default_rng(0)
    for _ in range(60):
        ang = rng.uniform(0, 2 * np.pi)
        r = rng.uniform(1.02, 3.0)
        p = np.array([a * np.cos(ang), b * np.sin(ang)]) * r
        assert float(f(*p)) == pytest.approx(_brute_distance(p, a, b), abs=1e-7)


def test_circle_distance_is_radial():
    px, pz = ca.SX.sym("px"), ca.SX.sym("pz")
    f = ca.Function("d", [px, pz], ellipse_closest_point(px, pz, 0.5, 0.5)[:1])
    assert float(f(0.3, 0.4)) == pytest.approx(0.0, abs=1e-14)
    assert float(f(3.0, 4.0)) == pytest.approx(4.5, abs=1e-12)


def test_finger_ellipse_phi_matches_geometry():
    p = FingerParams()
    system = finger_ellipse(p)
    rng = np.random.default_rng(2)
    for _ in range(10):
        q = system.nominal_q + rng.uniform(-0.3, 0.3, 3)
        q1, q2, th = q
        # tip: links along local +x, rotations about +y: (cos θ, −sin θ) in (x, z)
        tip = (p.link1 * np.array([np.cos(q1), -np.sin(q1)])
               + p.link2 * np.array([np.cos(q1 + q2), -np.sin(q1 + q2)]))
        rel = tip - np.array(p.pivot)
        c, s = np.cos(th), np.sin(th)
        local = np.array([c * rel[0] - s * rel[1], s * rel[0] + c * rel[1]])
        expected = _brute_distance(local, p.ellipse_a, p.ellipse_b) - p.tip_radius
        assert system.phi(q)[0] == pytest.approx(expected, abs=1e-7)


def test_sphere_contact_and_inclined_plane():
    ball = point_mass(PointMassParams(radius=0.1))
    assert ball.phi([0.3, 0.25])[0] == pytest.approx(0.15)
    wheel = rimless_wheel(RimlessWheelParams(slope=0.08))
    q = wheel.nominal_q
    gaps = wheel.phi(q)
    assert gaps[0] == pytest.approx(0.0, abs=1e-12) and gaps[1] == pytest.approx(0.0, abs=1e-12)
    assert gaps.min() >= -1e-12
    # a point at height z above x on the plane z = −x tan γ is (z + x tan γ) cos γ away
    plane = InclinedPlane(0.08)
    phi, _n, _T = plane.distance(ca.SX([0.5, 0.0, 1.0]), True)
    assert float(ca.evalf(phi)) == pytest.approx((1.0 + 0.5 * np.tan(0.08)) * np.cos(0.08))


def test_piecewise_flat_steps_and_gaps():
    terrain = PiecewiseFlat(((-5.0, 1.0, 0.0), (1.5, 5.0, 0.3)), gap_depth=-2.0)
    for x, h in ((0.0, 0.0), (1.2, -2.0), (2.0, 0.3)):
        phi, _n, _T = terrain.distance(ca.SX([x, 0.0, 1.0]), True)
        assert float(ca.evalf(phi)) == pytest.approx(1.0 - h)
    np.testing.assert_allclose(step_terrain(0.35, 0.3).height_at(np.array([0.0, 0.5])),
                               [0.0, 0.3])
