"""balancing-robot-control: control design through contact by Algorithm 6.1 (thesis 6.4.4).

The balancing robot of MODELS.md (:func:`contactopt.robots.balancing_robot`: the wheel's
two legs at ±π/8 and an actuated torso), x dropped by symmetry: 7 states. The dynamics
are the consistently truncated Lagrangian of :class:`~..verify.contact.FormOptions`
(``mode="taylor", inertia="constant"``: H(q0), the potential's Taylor polynomial; its
energy balance is exact), of degree 3 as in the thesis (the full run) or degree 1 (the
``--quick`` run: linear dynamics and gaps, quadratic V, linear u, the same pipeline).
Algorithm 6.1 starts from the PD law u0 = −10 θ_t − θ̇_t on the torso angle (MODELS.md,
K = [10, 1]), whose closed-loop energy E + 5 θ_t² satisfies (6.27) exactly, and from
G_I0, G_O0 that locally approximate that energy. Because the potential grows linearly
in the height (and, on A, in |pitch|), the ellipsoids take the height's square scaled by
the level (29.43 z ≤ ℓ becomes (29.43 z/ℓ)² ≤ 1), the pitch the same way through the
gap slope (11.26 |θ| ≤ ℓ), the torso and velocities the energy's Hessian / ℓ. The
controller's coefficients are bounded (``VerifyOptions.u_bound``): a feasibility step
otherwise returns arbitrarily stiff gains. The mirror symmetry (pitch, torso, ẋ and the
angular rates flipped, input sign −1) and λ_T = ±μ are used as in the wheel. In the
full run every Gram block of at least ``RELAX[0]`` monomials (the SOS parts: 120 for the
contact conditions, 65 and 55 for the others) is scaled diagonally dominant (SDSOS,
``VerifyOptions.relax``): an inner approximation, so the certificates are still SOS and
pass the same check, in 2 × 2 cones instead of dense blocks (one INITIALIZE: 0.35 GiB
and 1.5 min instead of > 10 GiB and > 11 min unfinished; docs/verify.md).

Checked independently: every certificate by :func:`~..verify.contact.certify.certify`;
the closed loop by time-stepping simulation of the full (non-Taylor) model from sampled
states in the slice of Figure 6-6b (positions and translational velocities zero,
pitch and torso rates varied) and from random states near the equilibrium.
"""
from __future__ import annotations

import math
import time

import numpy as np

from ..robots import BalancingRobotParams, balancing_robot
from ..sos import SolveOptions, SosKind
from ..verify.contact import FormOptions, VerifyOptions, polynomial_form
from ..verify.contact.builder import quadratic
from ..verify.contact.control import design_controller, feedback
from ..verify.contact.symmetry import reflection
from ..verify.contact.validation import in_region, validate_by_simulation
from .contract import Study, StudyRun

MIRROR = ("hub_pitch", "torso", "v_hub_x", "v_hub_pitch", "v_torso")
KP, KD = 10.0, 1.0
RELAX = (50, SosKind.SDSOS)     # the full run: Gram blocks of ≥ 50 monomials SDSOS


def robot_form(degree: int, p: BalancingRobotParams = BalancingRobotParams()):
    """The polynomial form of the balancing robot: Taylor of ``degree``, constant H."""
    return polynomial_form(balancing_robot(p), FormOptions(mode="taylor", degree=degree,
                                                          inertia="constant",
                                                          drop=("hub_x",)))


def energy_shape(form, level: float) -> np.ndarray:
    """An ellipsoid {ξᵀGξ < 1} approximating {E + K_p θ_t²/2 < level} near the equilibrium:
    the height's linear potential m g z and the pitch's growth on A (m g l sin α |θ|)
    enter squared and scaled by the level; the torso's stiffness and the kinetic
    energy's Hessian are divided by it (the "modified Hessian" of 6.4.4)."""
    E = form.energy.with_vars(form.vars)
    names = list(form.vars)
    G = np.zeros((len(names), len(names)))
    for e, c in zip(E.exps, E.const):
        idx = [k for k in range(len(names)) for _ in range(int(e[k]))]
        if len(idx) == 1 and names[idx[0]] == "hub_z":
            mg = float(c)
        if len(idx) == 2:
            i, j = idx
            G[i, j] += c if i == j else c / 2
            if i != j:
                G[j, i] += c / 2
    iz, ip, it = (names.index(n) for n in ("hub_z", "hub_pitch", "torso"))
    slope = abs(float(form.phi[0].with_vars(form.vars).diff("hub_pitch").evaluate(
        form.origin()[None])[0]))
    G[it, it] += KP / 2
    G[[iz, ip], :] = 0.0
    G[:, [iz, ip]] = 0.0
    G[it, ip] = G[ip, it] = 0.0
    G = G / level
    G[iz, iz] = (mg / level) ** 2
    G[ip, ip] = 0.5 * (mg * slope / level) ** 2
    if np.linalg.eigvalsh(G).min() <= 0:
        raise ValueError(f"energy_shape: the local energy is not positive at level {level}")
    return G


def _slice_states(form, rates, n_side: int):
    """The slice of Figure 6-6b: positions and ẋ, ż zero; pitch and torso rates on a grid."""
    a, b = np.meshgrid(np.linspace(-rates[0], rates[0], n_side),
                       np.linspace(-rates[1], rates[1], n_side))
    n = a.size
    q0 = np.tile(np.asarray(balancing_robot().nominal_q, float), (n, 1))
    v = np.zeros((n, 4))
    v[:, 2], v[:, 3] = a.ravel(), b.ravel()
    return q0, v


def run(ctx: StudyRun) -> None:
    quick = ctx.quick
    taylor, dV, du = (1, 2, 1) if quick else (3, 4, 3)
    iters = 1 if quick else 3
    system = balancing_robot()
    form = robot_form(taylor)
    R = reflection(form, MIRROR)
    x = {v: form.var(v) for v in form.vars}
    u0 = (-KP * x["torso"] - KD * x["v_torso"],)
    G_O0, G_I0 = energy_shape(form, 1.4), energy_shape(form, 0.5)
    options = VerifyOptions(symmetry=R, friction="vertices", max_iters=iters, rel_tol=1e-2,
                            u_bound=30.0, boost_up_to=2 if quick else 4,
                            relax=None if quick else RELAX,
                            u_room=1e-3 if quick else 0.05, back_off=None if quick else 0.3,
                            solve=SolveOptions(raise_on_failure=False, time_limit_s=1800))
    ctx.parameters.update(taylor_degree=taylor, V_degree=dV, u_degree=du, kp=KP, kd=KD,
                          max_iterations=iters, u_bound=30.0, level_G_O0=1.4, level_G_I0=0.5,
                          sdsos_blocks_from=None if quick else RELAX[0])
    if quick:
        ctx.notes.append("--quick: Taylor degree 1 (linear dynamics and gaps), quadratic V, "
                         "linear u; the full run uses the thesis's cubic dynamics, quartic V "
                         "and cubic u")
    t0 = time.perf_counter()
    res = design_controller(form, u0=u0, degree_V=dV, degree_u=du, G_I0=G_I0, G_O0=G_O0,
                            options=options)
    total = time.perf_counter() - t0
    res.save(ctx.out / "certificate")
    steps = [h for h in res.history if h["step"] != "initialize"]
    n_it = sum(1 for h in res.history if h["step"].startswith("B"))
    init_s = sum(h["time_s"] for h in res.history if h["step"] == "initialize")
    ctx.metric("iterations", n_it)
    ctx.metric("initialize_time_s", init_s)
    ctx.metric("iteration_time_s", (total - init_s) / n_it if n_it else math.nan)
    ctx.metric("design_time_s", total)
    ctx.metric("sdp", res.size)
    ctx.metric("steps", [{k: h[k] for k in ("step", "status", "verified", "time_s")}
                         for h in res.history])
    ctx.check("controller_certificate", res.verified, res.summary())
    if not res.verified:
        ctx.metric("sampled_states_inside_that_failed", math.nan)
        return
    ctx.metric("region_trace", float(np.trace(res.G_I)))
    ctx.metric("initial_region_trace", float(np.trace(G_I0)))
    ctx.metric("controller", [p.to_string() for p in res.u])
    ctx.metric("worst_margin", res.check.worst_margin)
    _validate(ctx, system, form, res)


def _validate(ctx, system, form, res):
    g_O = quadratic(res.G_O, form.coordinates())
    ctrl = feedback(form, res.u)
    n_side = 3 if ctx.quick else 7
    rates = (1.5, 3.0)
    q_s, v_s = _slice_states(form, rates, n_side)
    rng = ctx.rng
    m = 3 if ctx.quick else 20
    q_r = np.tile(np.asarray(system.nominal_q, float), (m, 1))
    q_r[:, 3] = rng.uniform(-0.3, 0.3, m)
    v_r = rng.uniform(-0.5, 0.5, (m, 4))
    q0, v0 = np.vstack([q_s, q_r]), np.vstack([v_s, v_r])
    val = validate_by_simulation(system, form, res.V, q0, v0, g_O=g_O, duration=12.0,
                                 tol=2e-2, converge_tol=0.1, controller=ctrl)
    # 12 s: the designed law is strongly damped (the torso's slow mode ≈ K_d/K_p ≈ 3 s)
    val.save(ctx.out / "simulation")
    ctx.metric("sampled_states", val.n_samples)
    ctx.metric("sampled_inside", val.n_inside)
    ctx.metric("sampled_converged", int(val.converged.sum()))
    ctx.metric("sampled_states_inside_that_failed", val.inside_that_failed)
    ctx.metric("verified_fraction_of_sampled_roa", val.verified_fraction)
    ctx.check("simulations_agree", val.inside_that_failed == 0 and val.n_inside > 0,
              f"{val.inside_that_failed} of {val.n_inside} sampled states inside the verified "
              f"region left it or did not converge ({val.n_samples} simulated)")
    _figure(ctx, form, res, g_O, val, rates, n_side)


def _figure(ctx, form, res, g_O, val, rates, n_side):
    import matplotlib.pyplot as plt

    a, b = np.meshgrid(np.linspace(-rates[0], rates[0], 161),
                       np.linspace(-rates[1], rates[1], 161))
    X = np.zeros((a.size, len(form.vars)))
    X[:, form.vars.index("v_hub_pitch")] = a.ravel()
    X[:, form.vars.index("v_torso")] = b.ravel()
    V = res.V.with_vars(form.vars).evaluate(X).reshape(a.shape)
    gO = g_O.with_vars(form.vars).evaluate(X).reshape(a.shape)
    gI = quadratic(res.G_I, form.coordinates()).with_vars(form.vars).evaluate(X)
    fig, ax = plt.subplots(figsize=(6, 4.5))
    ax.contourf(a, b, ((V < 1) & (gO < 1)).astype(float), levels=[0.5, 1.5], colors=["#69c"])
    ax.contour(a, b, gI.reshape(a.shape), levels=[1.0], colors="k")
    ax.contour(a, b, gO, levels=[1.0], colors="m")
    k = n_side * n_side
    conv = val.converged[:k]
    ax.plot(val.v0[:k][conv, 2], val.v0[:k][conv, 3], "r*", ms=6, label="converged")
    ax.plot(val.v0[:k][~conv, 2], val.v0[:k][~conv, 3], "kx", ms=5, label="did not")
    ax.set(xlabel="pitch rate (rad/s)", ylabel="torso rate (rad/s)",
           title="positions and translational velocities zero")
    ax.legend(loc="upper right", fontsize=8)
    ctx.figure(fig, "verified_slice", "Figure 6-6b analogue: verified region (blue), G_I "
               "(black), G_O (magenta), simulated closed-loop samples that converged (red)")


STUDY = Study(name="balancing-robot-control", description="balancing robot (6.4.4): a "
              "polynomial feedback law and Lyapunov function by Algorithm 6.1 from a PD "
              "controller, validated by closed-loop simulation", run=run)
