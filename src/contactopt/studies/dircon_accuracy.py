"""dircon-accuracy: Theorem 5.2 measured, and Remark 5.1 shown.

Two closed chains released from rest and left to move passively for 1 s: the planar
pendulum in maximal coordinates (m = 1, l = 1, g = 9.81, from 60° off the downward
vertical) and the four-bar linkage (released 0.6 rad of crank angle from its
hanging equilibrium, input held at zero). For a sequence of
step sizes h, each is transcribed three ways (:class:`~contactopt.trajopt.dircon.
DirconProblem` ``projection=``):

- DIRCON (5.3)–(5.4): φ = ψ = α = 0 at knots, collocation forces λ̄ and corrections γ̄;
- collocation with only the acceleration-level constraint α = 0 (index-1): drifts;
- standard collocation with φ = ψ = 0 added (Remark 5.1): over-constrained.

With the initial state fixed and no inputs, each feasibility problem has (locally) one
solution: a simulation by collocation. The end point is compared with an accurate solution
of the constrained ODE computed independently: for the pendulum its minimal-coordinate
equation θ̈ = −(3g / 2l) sin θ, for the four-bar the index-1 DAE by DOP853 at rtol 1e-13
(its own drift is reported). The slope of log error against log h is the measured order.
"""
from __future__ import annotations

import numpy as np
from scipy.integrate import solve_ivp

from ..robots import FourBarParams, PendulumParams, build_model, four_bar_configuration, \
    pendulum_state
from ..trajopt.dircon import DirconProblem, Mode
from ..trajopt.dircon_check import constrained_acceleration
from ..trajopt.manifold import ActiveSet
from .contract import Study, StudyRun

TIGHT = {"tol": 1e-12, "constr_viol_tol": 1e-12, "acceptable_tol": 1e-12}
DURATION = 1.0


def pendulum_reference(p: PendulumParams, theta0: float, T: float) -> np.ndarray:
    """(q, v) at T from the minimal-coordinate pendulum, mapped to (x, z, θ)."""
    w2 = 1.5 * p.gravity / p.length
    sol = solve_ivp(lambda t, x: [x[1], -w2 * np.sin(x[0])], (0, T), [theta0, 0.0],
                    method="DOP853", rtol=1e-13, atol=1e-14)
    th, om = sol.y[:, -1]
    half = p.length / 2
    q = pendulum_state(p, th)
    v = np.array([-half * np.cos(th) * om, half * np.sin(th) * om, om])
    return np.r_[q, v]


def dae_reference(system, q0, T: float) -> tuple[np.ndarray, float]:
    """(q, v) at T of the index-1 constrained ODE, and its own drift max |φ|."""
    a = ActiveSet(system)
    nq = system.nq
    u = np.zeros(system.nu)

    def f(t, x):
        return np.r_[x[nq:], constrained_acceleration(system, a, x[:nq], x[nq:], u)[0]]

    sol = solve_ivp(f, (0, T), np.r_[q0, np.zeros(system.nv)], method="DOP853",
                    rtol=1e-13, atol=1e-14)
    return sol.y[:, -1], float(np.max(np.abs(system.bilateral_phi(sol.y[:nq, -1]))))


def four_bar_release(p: FourBarParams, offset: float = 0.6) -> np.ndarray:
    """The four-bar released ``offset`` rad of crank angle from its hanging equilibrium
    (found by scanning the potential energy along the loop), so it swings rather than
    spins: a resolved, smooth test motion."""
    system = build_model("four-bar")
    angles = np.linspace(-np.pi, np.pi, 721)
    energy = [system.potential_energy(four_bar_configuration(p, a)) for a in angles]
    return four_bar_configuration(p, angles[int(np.argmin(energy))] + offset)


def simulate(system, q0, n_intervals: int, projection: str):
    """Collocation as a simulator: fixed x0 and zero input, no cost."""
    prob = DirconProblem(system, [Mode("passive", (), n_intervals + 1, DURATION)],
                         projection=projection)
    prob.set_initial_state(q0, np.zeros(system.nv))
    if system.nu:
        prob.bound("u", np.zeros(system.nu), np.zeros(system.nu))
    q, v = predictor(system, q0, n_intervals)
    prob.program.set_guess("q", q)
    prob.program.set_guess("v", v)
    return prob.solve({"raise_on_failure": False, "plugin_options": TIGHT})


def predictor(system, q0, n_intervals: int, substeps: int = 4):
    """An initial guess on the knots: explicit RK4 of the index-1 dynamics (a cheap,
    drifting predictor; the collocation solve corrects it)."""
    a, nq = ActiveSet(system), system.nq
    u = np.zeros(system.nu)

    def f(x):
        return np.r_[x[nq:], constrained_acceleration(system, a, x[:nq], x[nq:], u)[0]]

    dt = DURATION / n_intervals / substeps
    x = np.r_[q0, np.zeros(system.nv)]
    out = [x]
    for _ in range(n_intervals):
        for _ in range(substeps):
            k1 = f(x)
            k2 = f(x + 0.5 * dt * k1)
            k3 = f(x + 0.5 * dt * k2)
            x = x + dt / 6 * (k1 + 2 * k2 + 2 * k3 + f(x + dt * k3))
        out.append(x)
    X = np.array(out)
    return X[:, :nq], X[:, nq:]


def fitted_order(h, err) -> float:
    """Least-squares slope of log(err) against log(h)."""
    h, err = np.asarray(h, float), np.asarray(err, float)
    return float(np.polyfit(np.log(h), np.log(err), 1)[0])


def _study_system(ctx, label, system, q0, reference, intervals):
    rows = {"h": [], "dircon_error": [], "accel_error": [], "accel_drift": [],
            "dircon_drift": [], "dircon_spline": [], "integration_error": [],
            "check_final_error": []}
    stats = {"time": 0.0, "iterations": 0, "dynamics": 0.0, "residual": 0.0}
    for n in intervals:
        for projection in ("dircon", "acceleration"):
            r = simulate(system, q0, n, projection)
            stats["time"] += r.program.solve_time_s
            stats["iterations"] += r.program.iterations
            ctx.check(f"{label}_{projection}_{n}_solved", r.success, r.program.summary())
            chk = r.check(tol=1e-8)
            err = float(np.max(np.abs(np.r_[r.q[-1], r.v[-1]] - reference)))
            if projection == "dircon":
                rows["h"].append(DURATION / n)
                rows["dircon_error"].append(err)
                rows["dircon_drift"].append(chk.manifold_violation)
                rows["dircon_spline"].append(chk.spline_violation)
                rows["integration_error"].append(chk.open_loop_error)
                rows["check_final_error"].append(chk.final_error)
                stats["dynamics"] = max(stats["dynamics"], chk.dynamics_residual)
                stats["residual"] = max(stats["residual"], max(chk.residuals.values()))
                last = r
            else:
                rows["accel_error"].append(err)
                rows["accel_drift"].append(chk.manifold_violation)
    return rows, stats, last


def _overconstrained(system, q0, n: int) -> tuple[bool, str]:
    """Remark 5.1: the over-constrained transcription fails, and cannot be satisfied: the
    acceleration-only equations (a subset) have one solution here, and it is off the
    manifold, so no point satisfies them all."""
    r = simulate(system, q0, n, "all")
    acc = simulate(system, q0, n, "acceleration").check().manifold_violation
    n_eq, n_free = _count(system, q0, n)
    infeasible = (not r.success) and acc > 1e-9
    return infeasible, (f"status {r.status.value}: {r.program.message}; {n_eq} equality "
                        f"rows for {n_free} free unknowns; the acceleration-only solution "
                        f"is off the manifold by {acc:.2e}")


def _count(system, q0, n) -> tuple[int, int]:
    """Equality rows and free unknowns of the over-constrained transcription."""
    prob = DirconProblem(system, [Mode("passive", (), n + 1, DURATION)], projection="all")
    prob.set_initial_state(q0, np.zeros(system.nv))
    program = prob.build()
    n_eq = sum(g.expr.numel() for g in program.groups.values()
               if g.handle.kind.value == "equality")
    n_free = sum(int(np.sum(b.lower != b.upper)) for b in program.blocks.values())
    return n_eq, n_free


def run(ctx: StudyRun) -> None:
    import matplotlib.pyplot as plt

    intervals = [8, 16] if ctx.quick else [8, 16, 32, 64, 128]
    pp, fp = PendulumParams(), FourBarParams()
    theta0 = np.pi / 3
    pend, fourbar = build_model("pendulum-maximal"), build_model("four-bar")
    q_p = pendulum_state(pp, theta0)
    q_f = four_bar_release(fp)
    ref_p = pendulum_reference(pp, theta0, DURATION)
    ref_f, ref_drift = dae_reference(fourbar, q_f, DURATION)
    ref_p_dae, _ = dae_reference(pend, q_p, DURATION)
    ctx.parameters.update(intervals=intervals, duration_s=DURATION, theta0_deg=60.0,
                          ipopt=TIGHT)
    ctx.check("reference_agreement", np.max(np.abs(ref_p_dae - ref_p)) < 1e-9,
              f"pendulum: index-1 DAE vs minimal coordinates differ by "
              f"{np.max(np.abs(ref_p_dae - ref_p)):.2e}; four-bar reference drift "
              f"{ref_drift:.2e}")
    results = {}
    total = {"time": 0.0, "iterations": 0, "dynamics": 0.0}
    for label, system, q0, ref in (("pendulum", pend, q_p, ref_p),
                                   ("four_bar", fourbar, q_f, ref_f)):
        rows, stats, last = _study_system(ctx, label, system, q0, ref, intervals)
        results[label] = rows
        total["time"] += stats["time"]
        total["iterations"] += stats["iterations"]
        total["dynamics"] = max(total["dynamics"], stats["dynamics"])
        order = fitted_order(rows["h"], rows["dircon_error"])
        ctx.metric(f"{label}_dircon_error_order", order)
        ctx.metric(f"{label}_accel_only_error_order", fitted_order(rows["h"],
                                                                   rows["accel_error"]))
        for key in ("h", "dircon_error", "accel_error", "accel_drift", "dircon_drift",
                    "dircon_spline", "integration_error"):
            ctx.metric(f"{label}_{key}", rows[key])
        ctx.check(f"{label}_residuals_recomputed", stats["residual"] <= 1e-8,
                  f"max recomputed residual {stats['residual']:.2e}")
        agree = np.max(np.abs(np.asarray(rows["check_final_error"])
                              - np.asarray(rows["dircon_error"]))
                       / np.asarray(rows["dircon_error"]))
        ctx.check(f"{label}_check_integrator_agrees", agree < 1e-2,
                  f"check()'s re-integrated end-point error vs the reference's: relative "
                  f"difference {agree:.1e}")
        if label == "pendulum":
            ctx.metric("pendulum_final_xy_finest", [float(last.q[-1][0]),
                                                    float(last.q[-1][1])])
    orders = [ctx.metrics[f"{k}_dircon_error_order"] for k in results]
    ctx.metric("dircon_error_order", min(orders))
    ctx.check("dircon_error_order", min(orders) >= 2.8,
              f"fitted slopes {[round(o, 2) for o in orders]} (≥ 2.8: Theorem 5.2)")
    dircon_drift = max(max(r["dircon_drift"]) for r in results.values())
    accel_drift = max(max(r["accel_drift"]) for r in results.values())
    ctx.metric("dircon_max_drift", dircon_drift)
    ctx.metric("accel_only_max_drift", accel_drift)
    ctx.check("dircon_no_drift", dircon_drift <= 1e-9,
              f"max |φ| at DIRCON knots {dircon_drift:.2e}")
    ctx.check("accel_only_drifts", min(r["accel_drift"][0] for r in results.values()) > 1e-6,
              "coarsest-h drift of acceleration-only collocation: "
              + ", ".join(f"{r['accel_drift'][0]:.1e}" for r in results.values()))
    infeasible, detail = _overconstrained(pend, q_p, intervals[1])
    ctx.metric("overconstrained_infeasible", infeasible)
    ctx.check("overconstrained_infeasible", infeasible, detail)
    ctx.metric("solve_time_s", total["time"])
    ctx.metric("iterations", total["iterations"])
    ctx.metric("dynamics_residual", total["dynamics"])
    _plot(ctx, results, plt)


def _plot(ctx, results, plt) -> None:
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.2))
    for (label, rows), color in zip(results.items(), ("tab:blue", "tab:red")):
        h = np.asarray(rows["h"])
        axes[0].loglog(h, rows["dircon_error"], "o-", color=color, label=f"{label}: DIRCON")
        axes[0].loglog(h, rows["accel_error"], "s--", color=color, mfc="none",
                       label=f"{label}: α only")
        axes[1].loglog(h, rows["accel_drift"], "s--", color=color, mfc="none",
                       label=f"{label}: α only")
        axes[1].loglog(h, np.maximum(rows["dircon_drift"], 1e-17), "o-", color=color,
                       label=f"{label}: DIRCON")
    h = np.asarray(next(iter(results.values()))["h"])
    e0 = next(iter(results.values()))["dircon_error"][0]
    axes[0].loglog(h, e0 * (h / h[0]) ** 3, "k:", label="slope 3")
    axes[0].loglog(h, e0 * (h / h[0]) ** 4, "k-.", lw=0.8, label="slope 4")
    axes[0].set(xlabel="h (s)", ylabel="end-point error ‖x(1) − x_ref(1)‖∞",
                title="integration error")
    axes[1].set(xlabel="h (s)", ylabel="max |φ(q_k)| at knots", title="drift off the manifold")
    for ax in axes:
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=7)
    ctx.figure(fig, "error_vs_h", "End-point error and manifold drift against step size "
               "(Theorem 5.2: DIRCON third order and on the manifold)")


STUDY = Study(name="dircon-accuracy",
              description="DIRCON's third-order accuracy without drift (Thm 5.2, Rmk 5.1)",
              run=run)
