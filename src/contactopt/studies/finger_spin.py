"""finger-spin: a two-link finger spins a free ellipse (thesis 4.2.1).

The finger starts at rest, not touching the ellipse, and the contact-implicit program
(4.1)–(4.7) minimizes the quadratic cost (4.21) ``Σ h [Q (v₃ − ω*)² + uᵀ R u]`` on the
ellipse's spin rate and the finger's torques (Q = 1, R = 0.1, ω* = 2π rad/s: chosen
here; the thesis gives no values). It is solved twice: with gravity, and with gravity
removed from an initial guess at rest with u = 0 and no contact force, where the
optimization itself must discover the contact (the thesis's claim against DDP [131]).

Checks (independent of the solver): every residual of (4.2)–(4.6) recomputed from the
model's numeric functions is below 1e-6, the inputs re-simulated by implicit LCP steps
reproduce the states, the guess never touches while the answer does (λ_N > 0 where the
recomputed gap φ vanishes), and the ellipse turns.
"""
from __future__ import annotations

import casadi as ca
import numpy as np

from ..robots import FingerParams, finger_ellipse
from ..trajopt import ContactImplicitProblem, ContactImplicitResult
from ..trajopt.trajectory import worst_check_metrics
from .contract import Study, StudyRun

Q_SPIN, R_EFFORT, OMEGA = 1.0, 0.1, 2 * np.pi


def spin_problem(system, n_steps: int, duration: float) -> ContactImplicitProblem:
    """The (4.21) program from rest at the model's nominal pose, with a zero guess."""
    prob = ContactImplicitProblem(system, n_steps, duration=duration)
    q0 = system.nominal_q
    prob.set_initial_state(q0, np.zeros(system.nv))
    v, u = prob.symbol("v"), prob.symbol("u")
    prob.add_running_cost("spin_and_effort",
                          Q_SPIN * (v[2] - OMEGA) ** 2 + R_EFFORT * ca.sumsqr(u))
    prob.set_initial_guess(q=np.tile(q0, (n_steps + 1, 1)))
    return prob


def contact_onsets(result: ContactImplicitResult) -> int:
    """Free → touching transitions over the steps (touching at the first step counts)."""
    touching = [m[0] != "free" for m in result.modes()]
    return sum(1 for a, b in zip([False] + touching, touching) if b and not a)


def _figure(runs: dict):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(10, 3.6))
    for label, r in runs.items():
        ax1.plot(r.t, r.q[:, 2], marker=".", label=label)
        ax2.step(r.t[1:], r.lambda_n[:, 0], where="pre", label=label)
    ax1.set(xlabel="t [s]", ylabel="ellipse angle [rad]", title="ellipse rotation")
    ax2.set(xlabel="t [s]", ylabel="λ_N [N]", title="contact force")
    ax1.legend(), ax2.legend()
    fig.tight_layout()
    return fig


def run(ctx: StudyRun) -> None:
    n_steps, duration = (15, 0.6) if ctx.quick else (30, 1.0)
    ctx.parameters.update(n_steps=n_steps, duration_s=duration, Q=Q_SPIN, R=R_EFFORT,
                          omega_target=OMEGA)
    runs, reports = {}, {}
    iterations, solve_time = 0, 0.0
    for label, gravity in (("gravity", 9.81), ("no gravity", 0.0)):
        system = finger_ellipse(FingerParams(gravity=gravity))
        prob = spin_problem(system, n_steps, duration)
        guess_gap = min(system.phi(q)[0] for q in prob.program.block("q").guess)
        res = prob.solve({"raise_on_failure": False})
        res.save(ctx.out / f"finger_{label.replace(' ', '_')}")
        report = res.check()
        runs[label], reports[label] = res, report
        iterations += res.program.iterations
        solve_time += res.program.solve_time_s
        gaps = np.array([system.phi(q)[0] for q in res.q[1:]])
        touch = (res.lambda_n[:, 0] > 1e-6) & (np.abs(gaps) < 1e-6)
        ctx.check(f"{label}: solved, residuals ≤ 1e-6 (recomputed)",
                  res.success and report.passed,
                  f"status {res.status.value}; dynamics {report.dynamics_residual:.1e}, "
                  f"complementarity {report.complementarity_residual:.1e}")
        ctx.check(f"{label}: re-simulated inputs reproduce the states",
                  report.resim_max_state_error is not None
                  and report.resim_max_state_error < 1e-3, report.resim_note)
        ctx.check(f"{label}: contact made with force only at zero gap", bool(touch.any()),
                  f"{int(touch.sum())} steps in contact; guess gap ≥ {guess_gap:.3f} m")
        ctx.check(f"{label}: the ellipse turns", res.q[-1, 2] - res.q[0, 2] > 1.0,
                  f"{res.q[-1, 2] - res.q[0, 2]:.3f} rad")
        if gravity == 0.0:
            ctx.check("no gravity: the zero guess has no contact (contact discovered)",
                      guess_gap > 0.01 and not np.any(prob.program.block("lambda_n").guess),
                      f"min gap of the guess {guess_gap:.3f} m, zero forces and inputs")
    g, ng = runs["gravity"], runs["no gravity"]
    ctx.metric("ellipse_rotation_rad", g.q[-1, 2] - g.q[0, 2])
    ctx.metric("ellipse_rotation_no_gravity_rad", ng.q[-1, 2] - ng.q[0, 2])
    ctx.metric("contacts_made", contact_onsets(ng))
    ctx.metric("contacts_made_gravity", contact_onsets(g))
    ctx.metric("objective", g.objective)
    ctx.metric("objective_no_gravity", ng.objective)
    for name, value in worst_check_metrics(reports.values()).items():
        ctx.metric(name, value)
    ctx.metric("iterations", iterations)
    ctx.metric("solve_time_s", solve_time)
    ctx.figure(_figure(runs), "finger_spin",
               "Ellipse angle and contact force, with gravity and without (zero guess).")
    ctx.notes.append("Cost (4.21) with Q = 1, R = 0.1, target spin 2π rad/s (chosen here).")


STUDY = Study(name="finger-spin",
              description="two-link finger spins a free ellipse; contact discovered "
                          "without gravity (4.2.1)",
              run=run)
