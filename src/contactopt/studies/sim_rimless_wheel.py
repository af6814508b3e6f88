"""sim-rimless-wheel: the rolling limit cycle of the 8-spoke rimless wheel (6.4.2).

Closed form, derived here for a hub of mass m and rotational inertia I about the hub
(massless spokes of length l, half inter-spoke angle α, slope γ):

- impact (the new spoke sticks, the old one leaves; angular momentum about the new
  contact is conserved): ω⁺ = ρ ω⁻ with ρ = (I + m l² cos 2α) / (I + m l²);
- stance (energy): ω⁻² = ω⁺² + K with K = 4 m g l sin α sin γ / (I + m l²);
- fixed point: ω* = ρ √(K / (1 − ρ²)).

For I = 0 this is McGeer's and Tedrake's ω* = cot(2α) √(4 (g/l) sin α sin γ)
(ρ = cos 2α), the formula quoted in MODELS.md; the zoo's wheel has I = 1 kg·m², so the
general form is the one checked. Step length: 2 l sin α along the slope.

The wheel starts on one spoke just after an impact, off the fixed point, and is
simulated event-driven (Routh's method at each impact) and by time stepping
(h = 1 ms) until it settles. Time stepping spreads each impact over one or two steps
(the contact closes while its gap is still open, at J_N v = −φ/h), so its post-impact
rate is read at the impact configuration by extrapolating the stance phase's (θ, θ̇)
samples back to it.
"""
from __future__ import annotations

import numpy as np

from ..robots import RimlessWheelParams, rimless_wheel
from ..sim import TimeStepper
from ..sim.hybrid import HybridSimulator
from .contract import Study, StudyRun

H_STEP = 1e-3


def closed_form(p: RimlessWheelParams) -> dict:
    """ρ, K and the post-impact rate ω* of the rolling fixed point (module docstring)."""
    a, g, m, inertia, l = p.half_angle, p.slope, p.mass, p.inertia, p.spoke_length
    J = inertia + m * l ** 2
    rho = (inertia + m * l ** 2 * np.cos(2 * a)) / J
    K = 4 * m * p.gravity * l * np.sin(a) * np.sin(g) / J
    point_mass = np.sqrt(4 * p.gravity / l * np.sin(a) * np.sin(g)) / np.tan(2 * a)
    return {"rho": rho, "K": K, "omega": rho * np.sqrt(K / (1 - rho ** 2)),
            "omega_point_mass": point_mass, "step_length": 2 * l * np.sin(a)}


def post_impact_state(system, p: RimlessWheelParams, omega: float):
    """On spoke 0 at the impact angle θ = γ − α, rolling at θ̇ = ω about its tip."""
    q = system.nominal_q.copy()
    Jn, Jt = system.J_n(q), system.J_t(q)
    v = np.linalg.solve(np.vstack([Jn[0], Jt[0], [0, 0, 1.0]]), [0.0, 0.0, omega])
    return q, v


def hybrid_rates(system, q0, v0, duration):
    """Pre-impact angular rates of successive impacts from the event-driven simulation."""
    r = HybridSimulator(system, output_dt=5e-3).simulate(q0, v0, duration)
    times = [e["t"] for e in r.events if e["kind"] == "impact"]
    rates, x = [], []
    for te in times:
        k = np.flatnonzero(r.t == te)[-1]
        rates.append(r.v[k, 2])
        x.append(r.q[k, :2])
    return r, np.array(rates), np.array(x)


def timestepping_rates(system, p, q0, v0, duration, h=H_STEP):
    """Pre-impact angular rates of successive impacts from the time-stepping simulation."""
    r = TimeStepper(system, h=h).simulate(q0, v0, duration)
    new = r.active[1:] & ~r.active[:-1]
    starts = np.flatnonzero(new.any(axis=1)) + 1
    theta0 = p.slope - p.half_angle
    rates = []
    for k in starts:
        if k + 10 >= len(r.t):
            break
        th, om = r.q[k + 2:k + 10, 2], r.v[k + 2:k + 10, 2]
        th_imp = theta0 + 2 * p.half_angle * np.round((th[0] - theta0) / (2 * p.half_angle))
        rates.append(np.polyval(np.polyfit(th - th_imp, om, 2), 0.0))
    return r, np.array(rates)


def run(ctx: StudyRun) -> None:
    import matplotlib.pyplot as plt

    p = RimlessWheelParams(slope=0.08)
    system = rimless_wheel(p)
    cf = closed_form(p)
    w_star = cf["omega"]
    omega0 = w_star + (0.02 if ctx.quick else -0.27)
    T_hyb, T_ts = (25.0, 12.0) if ctx.quick else (50.0, 40.0)
    ctx.parameters.update(params=str(p), omega0=omega0, h=H_STEP, hybrid_duration_s=T_hyb,
                          timestepping_duration_s=T_ts)
    q0, v0 = post_impact_state(system, p, omega0)

    hy, rates, hub = hybrid_rates(system, q0, v0, T_hyb)
    hy.save(ctx.out / "wheel_hybrid")
    ctx.metric("limit_cycle_post_impact_rate", rates[-1])
    ctx.metric("limit_cycle_post_impact_rate_closed_form", w_star)
    ctx.metric("closed_form_point_mass_hub", cf["omega_point_mass"])
    ctx.metric("hybrid_impacts", len(rates))
    err = abs(rates[-1] - w_star)
    ctx.check("hybrid_rate_within_1e-6", err <= 1e-6,
              f"|{rates[-1]:.9f} − {w_star:.9f}| = {err:.1e} ≤ 1e-6 after {len(rates)} impacts")
    ctx.check("hybrid_settled", abs(rates[-1] - rates[-2]) <= 1e-6,
              f"last two post-impact rates differ by {abs(rates[-1] - rates[-2]):.1e}")
    ratio = rates[1:] / np.sqrt(rates[:-1] ** 2 + cf["K"])   # ω⁺ₖ₊₁ / ω⁻ₖ₊₁ per impact
    ctx.metric("impact_ratio", float(np.median(ratio)))
    ctx.metric("impact_ratio_closed_form", cf["rho"])
    ctx.check("impact_ratio_matches_rho", np.abs(ratio - cf["rho"]).max() <= 1e-7,
              f"max |ω⁺/ω⁻ − ρ| = {np.abs(ratio - cf['rho']).max():.1e}")
    along = np.array([np.cos(p.slope), -np.sin(p.slope)])
    steps = np.diff(hub @ along)
    ctx.metric("step_length", float(np.median(steps)))
    ctx.metric("step_length_closed_form", cf["step_length"])
    ctx.check("step_length_matches", np.abs(steps - cf["step_length"]).max() <= 1e-7,
              f"max deviation {np.abs(steps - cf['step_length']).max():.1e} m")
    E = hy.energy(system)
    ctx.check("hybrid_energy_never_increases", np.diff(E).max() <= 1e-8,
              f"max energy change between knots {np.diff(E).max():.1e} J")

    ts, ts_rates = timestepping_rates(system, p, q0, v0, T_ts)
    ts.save(ctx.out / "wheel_timestepping")
    settled = float(np.mean(ts_rates[-10:]))    # impact times are quantized by h: average
    ctx.metric("timestepping_post_impact_rate", settled)
    ctx.metric("timestepping_post_impact_rate_closed_form", w_star)
    spread = float(np.std(ts_rates[-10:]) / settled)
    ctx.metric("timestepping_rate_spread", spread)
    ctx.check("timestepping_settled", spread <= 3e-3,
              f"relative spread of the last 10 post-impact rates {spread:.1e} (impact times "
              "are quantized by h)")
    rel = abs(settled - w_star) / w_star
    ctx.metric("timestepping_relative_error", rel)
    ctx.check("timestepping_rate_within_1pct", rel <= 0.01,
              f"relative error {rel:.2%} at h = {H_STEP:g} (mean of the last 10 impacts)")
    Et = ts.energy(system)
    ctx.check("timestepping_energy_never_increases", np.diff(Et).max() <= 1e-9,
              f"max step energy change {np.diff(Et).max():.1e} J")

    fig, axes = plt.subplots(1, 2, figsize=(12, 4))
    ax = axes[0]
    ax.semilogy(np.abs(rates - w_star), "o-", label="hybrid (Routh impacts)")
    ax.semilogy(np.abs(ts_rates - w_star), "s-", ms=3, label=f"time stepping, h = {H_STEP:g}")
    ax.set(xlabel="impact", ylabel="|ω⁺ − ω*| (rad/s)",
           title=f"post-impact rate → ω* = {w_star:.6f} rad/s")
    ax.legend()
    ax = axes[1]
    wrap = lambda th: (th - (p.slope - p.half_angle)) % (2 * p.half_angle)  # noqa: E731
    tail = hy.t > hy.t[-1] - 4.0
    ax.plot(wrap(hy.q[:, 2]), hy.v[:, 2], ".", ms=1, color="0.7", label="hybrid transient")
    ax.plot(wrap(hy.q[tail, 2]), hy.v[tail, 2], ".", ms=2, label="hybrid limit cycle")
    tt = ts.t > ts.t[-1] - 4.0
    ax.plot(wrap(ts.q[tt, 2]), ts.v[tt, 2], ".", ms=1, label="time stepping")
    ax.set(xlabel="θ − (γ − α) mod 2α (rad)", ylabel="θ̇ (rad/s)", title="phase portrait")
    ax.legend()
    ctx.figure(fig, "rimless_wheel", "convergence to the rolling limit cycle")


STUDY = Study(name="sim-rimless-wheel",
              description="rimless wheel limit cycle, hybrid and time stepping vs closed form",
              run=run)
