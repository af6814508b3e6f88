"""The four centroidal walking models of thesis 7.4 as polynomial capture models (7.1.1).

Each factory takes one frozen parameter dataclass (Table 7.1, MODELS.md) and returns a
:class:`~contactopt.verify.capture.CaptureModel`. States are measured from the balancing
equilibrium: x is the centre-of-mass position relative to the stance foot, ``dz`` the
height above the nominal z̄, θ the reaction-wheel angle. Inputs are normalized to
[−1, 1] (7.1.1); the step location s ∈ [−1, 1] moves the foot by r_step·s.

- :func:`lipm_capture` — LIPM (7.9)–(7.10).
- :func:`variable_height_capture` — (7.11)–(7.12) with the quadratic Taylor expansion of
  1/z about z̄ and the product u₁u₂ dropped (as in 7.4.2); unsafe |z − z̄| ≥ z_max.
- :func:`impact_capture` — the variable-height model with the massless-leg impact
  (7.13)–(7.14): Λ is implicit in h(x⁻, s, Λ) = 0.
- :func:`height_inertia_capture` — (7.15)–(7.17), Taylor-expanded the same way; unsafe
  |θ| ≥ θ_max as well.

The normalization scales (``scale=``) are chosen here: positions by 1 m, ``dz`` by z_max,
velocities by the LIPM's ω·1 m, θ by θ_max, θ̇ by 2 rad/s.
"""
from __future__ import annotations

import math
from dataclasses import asdict, dataclass

from ..sos import variables
from ..verify.capture.model import IMPULSE_VAR, STEP_VAR, CaptureModel


@dataclass(frozen=True)
class LipmParams:
    """Table 7.1 (g = 9.81 m/s² chosen here, as the issue asks)."""

    gravity: float = 9.81
    height: float = 1.0          # z̄_cm
    r_foot: float = 0.05
    r_step: float = 0.7
    period: float = 0.3          # T

    @property
    def omega(self) -> float:
        """Natural frequency √(g / z₀) of the pendulum."""
        return math.sqrt(self.gravity / self.height)


@dataclass(frozen=True)
class VariableHeightParams(LipmParams):
    uz_max: float = 5.0          # U_z,max
    z_max: float = 0.5


@dataclass(frozen=True)
class HeightInertiaParams(VariableHeightParams):
    inertia_ratio: float = 0.125     # J = I / m (m²)
    ux_max: float = 1.0              # U_x,max
    theta_max: float = math.pi / 2   # 90 deg
    theta_rate_scale: float = 2.0    # normalization of θ̇ (chosen here)


def lipm_capture(p: LipmParams = LipmParams()) -> CaptureModel:
    """LIPM (7.9)–(7.10): ẍ = (g/z̄)(x + r_foot u₁); x⁺ = x⁻ − r_step s."""
    x, xd, s = variables(("x", "xd", STEP_VAR))
    w2 = p.gravity / p.height
    return CaptureModel(
        "lipm", ("x", "xd"), f=(xd, w2 * x), g=((0.0 * x, w2 * p.r_foot + 0.0 * x),),
        period=p.period, reset=(x - p.r_step * s, xd), scale=(1.0, p.omega),
        description="linear inverted pendulum (7.9)-(7.10)", parameters=asdict(p))


def _inverse_height(p: VariableHeightParams, dz):
    """Quadratic Taylor expansion of 1/z about z̄ (7.4.2), z = z̄ + dz."""
    zb = p.height
    return 1.0 / zb - dz / zb ** 2 + dz * dz / zb ** 3


def _height_terms(p: VariableHeightParams, x, dz):
    """ẍ of (7.11) linearized in the inputs: (drift, u₁ column, u₂ column)."""
    inv = _inverse_height(p, dz)
    return (p.gravity * inv * x, p.gravity * p.r_foot * inv, p.uz_max * inv * x)


def variable_height_capture(p: VariableHeightParams = VariableHeightParams()) -> CaptureModel:
    """Variable height (7.11)–(7.12), zero-impact stepping (7.10)."""
    names = ("x", "dz", "xd", "zd")
    x, dz, xd, zd = variables(names)
    s = variables(names + (STEP_VAR,))[-1]
    drift, col1, col2 = _height_terms(p, x, dz)
    zero = 0.0 * x
    return CaptureModel(
        "lipm-variable-height", names, f=(xd, zd, drift, zero),
        g=((zero, zero, col1, zero), (zero, zero, col2, zero + p.uz_max)),
        period=p.period, reset=(x - p.r_step * s, dz, xd, zd),
        unsafe=(dz * dz - p.z_max ** 2,), scale=(1.0, p.z_max, p.omega, 1.0),
        description="variable height (7.11)-(7.12)", parameters=asdict(p))


def impact_capture(p: VariableHeightParams = VariableHeightParams()) -> CaptureModel:
    """Variable height with impacts through a massless leg (7.13)–(7.14)."""
    base = variable_height_capture(p)
    names = base.states + (STEP_VAR, IMPULSE_VAR)
    x, dz, xd, zd, s, lam = variables(names)
    foot = x - p.r_step * s
    height = dz + p.height
    xd_plus, zd_plus = xd + lam * foot, zd + lam * height
    return CaptureModel(
        "lipm-impacts", base.states, f=base.f, g=base.g, period=p.period,
        reset=(foot, dz, xd_plus, zd_plus), impulse=xd_plus * foot + zd_plus * height,
        unsafe=base.unsafe, scale=base.scale,
        description="variable height with massless-leg impacts (7.13)-(7.14)",
        parameters=asdict(p))


def height_inertia_capture(p: HeightInertiaParams = HeightInertiaParams()) -> CaptureModel:
    """Variable height and rotational inertia (7.15)–(7.17), zero-impact stepping."""
    names = ("x", "dz", "th", "xd", "zd", "thd")
    x, dz, th, xd, zd, thd = variables(names)
    s = variables(names + (STEP_VAR,))[-1]
    drift, col1, col2 = _height_terms(p, x, dz)
    zero = 0.0 * x
    wheel = (p.height + dz) * (p.ux_max / p.inertia_ratio)
    return CaptureModel(
        "lipm-height-inertia", names, f=(xd, zd, thd, drift, zero, zero),
        g=((zero, zero, zero, col1, zero, zero),
           (zero, zero, zero, col2, zero + p.uz_max, zero),
           (zero, zero, zero, zero + p.ux_max, zero, wheel)),
        period=p.period, reset=(x - p.r_step * s, dz, th, xd, zd, thd),
        unsafe=(dz * dz - p.z_max ** 2, th * th - p.theta_max ** 2),
        scale=(1.0, p.z_max, p.theta_max, p.omega, 1.0, p.theta_rate_scale),
        description="variable height and rotational inertia (7.15)-(7.17)",
        parameters=asdict(p))
