"""flamingo-walk: a periodic Spring Flamingo half gait that minimizes the mechanical cost
of transport (thesis 4.2.3).

Pratt's nominal gait [106] is not public, so the nominal here is built in two steps:
a kinematic half step (stance foot flat and fixed, swing foot lifted by the knee, feet
kept flat; :func:`kinematic_half_step`), then the contact-implicit program (4.1)–(4.7)
that tracks it under the half-gait symmetry (4.23) and the minimum stride (4.24): a
dynamically consistent nominal gait with its own cost of transport and mode sequence.
From it the program is solved again with the mechanical cost of transport (4.22) as the
objective (power slacks, :mod:`contactopt.trajopt.costs`), warm started from the nominal;
per-step time steps with the pairing (4.20). The thesis went from 0.18 to 0.04.

Measured here: minimizing (4.22) alone finds gaits of cost ~1e-9 that walk on energy the
backward-Euler contact step creates (normal forces on points moving along curved paths
within a step do positive work; the metric ``contact_work_J`` shows it). The objective
therefore also charges that positive contact work like actuator work (chosen here;
``cost_of_transport`` reports (4.22) alone, ``contact_positive_work_cost`` the rest).

The symmetry uses the torso's height, pitch and velocities rather than the centre of
mass's (with legs swapped the two are equivalent), and the stride is measured at the
torso. Checks are independent of the solver: recomputed residuals, re-simulated inputs,
the symmetry and the stride read off the answer, and the cost of transport recomputed.
"""
from __future__ import annotations

import casadi as ca
import numpy as np

from ..errors import ModelError
from ..robots import spring_flamingo
from ..trajopt import ContactImplicitProblem, Relaxation
from ..trajopt.costs import add_cost_of_transport, cost_of_transport, symmetry_map
from ..trajopt.trajectory import worst_check_metrics
from .contract import Study, StudyRun

SIDES = ("left", "right")
SWAP = {f"left_{j}": f"right_{j}" for j in ("hip", "knee", "ankle")}
# ε schedules (measured at N = 15, flamingo default setup): the tightened ε = 0 NLP of
# these gaits is degenerate (toe and heel rows of a flat foot) and IPOPT may end it at its
# acceptable level, which is kept when every residual is within tolerance (the plain
# fallback cost 412 iterations); the nominal from the kinematic guess starts at ε = 0.1
# (86 + 50 iterations to ε = 1e-2 against 276 starting at 1e-2; same optimum)
NOMINAL_STRATEGY = Relaxation(schedule=(1e-1, 1e-2, 1e-4, 1e-6, 0.0), accept_acceptable=True)
STRATEGY = Relaxation(accept_acceptable=True)


def with_strategy(options, strategy=STRATEGY) -> dict:
    """``options`` with the study's complementarity strategy unless one is given."""
    return {"strategy": strategy, **dict(options or {})}


def leg_angles(dx: float, dz: float, thigh: float, shank: float) -> tuple[float, float]:
    """Hip and knee angles placing the ankle at (dx, dz) from the hip (knee flexed ≤ 0).

    The hip turns about +y (the thigh's −z axis goes to (−sin θ, −cos θ)) and the knee
    about −y, so the ankle is at thigh·(−sin θ, −cos θ) + shank·(−sin(θ − k),
    −cos(θ − k)) from the hip.
    """
    r = np.hypot(dx, dz)
    c = np.clip((r * r - thigh ** 2 - shank ** 2) / (2 * thigh * shank), -1.0, 1.0)
    bend = np.arccos(c)
    direction = np.arctan2(-dx, -dz)
    return direction - np.arctan2(shank * np.sin(bend), thigh + shank * np.cos(bend)), -bend


def kinematic_half_step(system, n_steps: int, stride: float, *, height: float = 0.78,
                        clearance: float = 0.05):
    """Knot poses of a half step: the torso moves ``stride`` at constant height and zero
    pitch; the left ankle stays on the ground at stride/2; the right ankle swings from
    −stride/2 to 3·stride/2 on a sine arc of height ``clearance``; feet flat. The first
    and last poses are mirror images (the symmetry (4.23) holds exactly)."""
    p = system.parameters
    n = system.q_names
    qs = []
    for s in np.linspace(0.0, 1.0, n_steps + 1):
        q = np.zeros(system.nq)
        q[n.index("torso_x")], q[n.index("torso_z")] = stride * s, height
        ankles = {"left": (stride / 2, 0.0),
                  "right": (-stride / 2 + 2 * stride * s, clearance * np.sin(np.pi * s))}
        for side, (ax, az) in ankles.items():
            hip, knee = leg_angles(ax - stride * s, az - height, p.thigh_length,
                                   p.shank_length)
            q[n.index(f"{side}_hip")], q[n.index(f"{side}_knee")] = hip, knee
            q[n.index(f"{side}_ankle")] = knee - hip       # foot pitch hip − knee + ankle = 0
        qs.append(q)
    return np.array(qs)


def gait_problem(system, n_steps: int, stride: float, duration) -> ContactImplicitProblem:
    """The half-gait program: symmetry (4.23), minimum stride (4.24), steps (4.20) each
    within [0.5, 1.5] × the mean step (chosen here: without a floor the pairing (4.20)
    lets the optimizer alternate near-zero and long steps)."""
    h_mean = 0.5 * (duration[0] + duration[1]) / n_steps
    prob = ContactImplicitProblem(system, n_steps, duration=duration, time_steps="per_step",
                                  step_bounds=(0.5 * h_mean, 1.5 * h_mean))
    S = symmetry_map(system, SWAP)
    rows = [i for i, name in enumerate(system.q_names) if name != "torso_x"]
    prob.add_periodicity(q_map=S, v_map=S, q_rows=rows)
    prob.add_min_travel("torso_x", stride)
    return prob


def check_cost_of_transport(ctx, system, initial, best, initial_label: str,
                            actuators=None) -> tuple[float, float]:
    """Recompute (4.22) on the initial and optimized trajectories (over ``actuators``),
    check it against the solver's slack form and that it fell; record both. Returns
    (initial, optimized)."""
    cot0 = cost_of_transport(system, initial, "torso_x", actuators)
    cot = cost_of_transport(system, best, "torso_x", actuators)
    posed = best.program.costs.get("cost_of_transport", np.nan)
    ctx.check("cost of transport (4.22) recomputed equals the slack form",
              abs(cot - posed) <= 1e-6 + 1e-4 * abs(cot),
              f"recomputed {cot:.6f}, slack form {posed:.6f}")
    ctx.check(f"cost of transport reduced from {initial_label}", cot < cot0,
              f"{cot0:.4f} → {cot:.4f}")
    ctx.metric("cost_of_transport", cot)
    ctx.metric("initial_cost_of_transport", cot0)
    return cot0, cot


def nominal_guess(system, prob, q_nom, duration):
    """The initial guess from nominal poses: finite-difference velocities, zero forces,
    mirror-consistent end velocities."""
    N = prob.N
    h = duration / N
    v = np.vstack([np.zeros(system.nq), np.diff(q_nom, axis=0) / h])
    S = symmetry_map(system, SWAP)
    v[0] = S @ v[-1]
    lam = np.zeros((N, system.n_contacts))
    weight = sum(b.mass for b in system.tree.bodies) * system.tree.gravity
    lam[:, 0] = lam[:, 1] = weight / 2           # left toe and heel carry the weight
    prob.set_initial_guess(q=q_nom, v=v, lambda_n=lam, h=np.full(N, h))


def solve_nominal(system, n_steps, stride, duration, options):
    """Stage 1: track the kinematic half step dynamically (the nominal gait)."""
    q_nom = kinematic_half_step(system, n_steps, stride)
    prob = gait_problem(system, n_steps, stride, duration)
    nominal_guess(system, prob, q_nom, 0.5 * (duration[0] + duration[1]))
    Q = ca.DM(q_nom[1:].T)
    p = prob.program
    W = np.r_[0.0, 10.0, 10.0, np.ones(system.nq - 3)]   # torso x is free to lead or lag
    p.add_cost("track", lambda view: ca.sumsqr(ca.DM(np.sqrt(W)) * (view.q
                                                                     - Q[:, view.knot - 1])),
               knots=range(1, n_steps + 1))
    p.add_cost("effort", lambda view: 1e-4 * view.h * ca.sumsqr(view.u),
               knots=range(1, n_steps + 1))
    return prob.solve(with_strategy(options, NOMINAL_STRATEGY)), q_nom


def solve_efficient(system, n_steps, stride, duration, nominal, options, contact_work=True):
    """Stage 2: minimize the cost of transport (4.22) from the nominal gait."""
    prob = gait_problem(system, n_steps, stride, duration)
    prob.set_initial_guess(nominal)
    add_cost_of_transport(prob, "torso_x", contact_work=contact_work)
    p = prob.program
    p.add_cost("regularization", lambda view: 1e-5 * view.h * ca.sumsqr(view.u),
               knots=range(1, n_steps + 1))
    slack = np.abs(nominal.u * (system.B.T @ nominal.v[1:].T).T)
    p.set_guess("power_slack", slack)
    return prob.solve(with_strategy(options))


def contact_forces(system, traj) -> np.ndarray:
    """Per step k = 1…N, the generalized force of the contact and limit rows at knot k,
    J_Nᵀ λ_N + J_Dᵀ λ_D (N × nv), as the backward-Euler step (4.2) applies it."""
    from ..trajopt.trajectory import Layout

    layout = Layout.of(system)
    return np.array([system.J_n(traj.q[k]).T @ traj.lambda_n[k - 1]
                     + layout.friction_jacobian(system.J_t(traj.q[k]), system.nv).T
                     @ traj.lambda_d[k - 1] for k in range(1, traj.N + 1)]).reshape(
                         traj.N, system.nv)


def discretization_energy(system, traj) -> float:
    """Energy the backward-Euler steps create on their own: Σ_k [E(x_k) − E(x_{k−1})
    − h_k v_kᵀ (B u_k + J_Nᵀ λ_N + J_Dᵀ λ_D) + h_k Σ_j b_j v_k,j²] (J), where the last term
    adds back what the joint dampers b_j of C (3.1) dissipate. Positive values mean the
    integration error, not the actuators, powers part of the gait (chapter 5's
    motivation); negative values, that the steps dissipate energy of their own."""
    damping = np.zeros(system.nv)
    for i, body in enumerate(system.tree.bodies):
        if body.joint.nv == 1:
            damping[system.index.v_start[i]] = body.joint.damping
    force = traj.u @ system.B.T + contact_forces(system, traj)
    total = 0.0
    for k in range(1, traj.N + 1):
        v1 = traj.v[k]
        total += (system.energy(traj.q[k], v1) - system.energy(traj.q[k - 1], traj.v[k - 1])
                  - traj.h[k - 1] * (v1 @ force[k - 1] - damping @ v1 ** 2))
    return float(total)


def vertical_impulse_ratio(system, traj, coordinate: str = "torso_z") -> float:
    """Σ_k h_k (J_Nᵀ λ_N + J_Dᵀ λ_D)_z / (m g Σ_k h_k): the ground's vertical impulse over
    the weight's. On a periodic gait the total vertical momentum returns, so in continuous
    time this is 1; the backward-Euler step (4.2) balances momentum only to first order
    (about Σ (H_k+1 − H_k)(v_k+1 − v_k) is left over), and the departure from 1 is the
    share of the weight that the integration error, not the ground, carries (or, above 1,
    the ground's impulse the error takes away)."""
    from ..trajopt.costs import total_mass

    if coordinate not in system.v_names:
        raise ModelError(f"model {system.name!r} has no velocity coordinate {coordinate!r}; "
                         f"its velocities are {', '.join(system.v_names)}")
    z = system.v_names.index(coordinate)
    impulse = traj.h @ contact_forces(system, traj)[:, z]
    return float(impulse / (total_mass(system) * system.tree.gravity * np.sum(traj.h)))


def contact_work(system, traj) -> float:
    """Σ_k h_k v_kᵀ (J_Nᵀ λ_N + J_Dᵀ λ_D) (J): the work of the contact and limit forces."""
    return float(traj.h @ np.sum(traj.v[1:] * contact_forces(system, traj), axis=1))


def contact_pattern(result, n_feet: int = 4) -> np.ndarray:
    """Touching (λ_N > 1e-6) per step and foot contact (toe, heel of each foot)."""
    return result.lambda_n[:, :n_feet] > 1e-6


def _figure(system, nominal, best):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 3, figsize=(13, 3.6))
    for label, r in (("nominal", nominal), ("min cost of transport", best)):
        axes[0].plot(r.t, [com_height(system, q) for q in r.q], label=label)
    axes[0].set(xlabel="t [s]", ylabel="centre of mass height [m]", title="cf. Figure 4-4b")
    for ax, r, title in ((axes[1], nominal, "nominal modes"), (axes[2], best, "optimized modes")):
        pat = contact_pattern(r)
        for j, name in enumerate(system.contacts[:4]):
            ax.fill_between(r.t[1:], j - 0.4 * pat[:, j], j + 0.4 * pat[:, j], step="pre")
        ax.set_yticks(range(4), [c.name for c in system.contacts[:4]])
        ax.set(xlabel="t [s]", title=title)
    axes[0].legend()
    fig.tight_layout()
    return fig


def _ankle(system, q, side):
    names = [b.name for b in system.tree.bodies]
    return system.body_poses(q)[0][names.index(f"{side}_foot")]


def com_height(system, q) -> float:
    """Height of the centre of mass (Figure 4-4b)."""
    p, R = system.body_poses(q)
    bodies = system.tree.bodies
    mass = sum(b.mass for b in bodies)
    return float(sum(b.mass * (p[i] + R[i] @ b.com)[2] for i, b in enumerate(bodies)) / mass)


def run(ctx: StudyRun) -> None:
    n_steps, stride, duration = (10, 0.3, (0.3, 0.8)) if ctx.quick else (15, 0.4, (0.3, 1.0))
    ctx.parameters.update(n_steps=n_steps, min_stride_m=stride, duration_bounds_s=duration)
    system = spring_flamingo()
    options = {"raise_on_failure": False, "progress": not ctx.quick}   # long solves report
    nominal, _ = solve_nominal(system, n_steps, stride, duration, options)
    best = solve_efficient(system, n_steps, stride, duration, nominal, options)
    nominal.save(ctx.out / "flamingo_nominal")
    best.save(ctx.out / "flamingo_min_cot")
    reports = {"nominal": nominal.check(), "min cost of transport": best.check()}
    S = symmetry_map(system, SWAP)
    for label, r in (("nominal", nominal), ("min cost of transport", best)):
        rep = reports[label]
        ctx.check(f"{label}: solved, residuals ≤ 1e-6 (recomputed)", r.success and rep.passed,
                  f"status {r.status.value}; dynamics {rep.dynamics_residual:.1e}, "
                  f"complementarity {rep.complementarity_residual:.1e}")
        ctx.check(f"{label}: re-simulated steps reproduce the states",
                  rep.resim_max_state_error is not None and rep.resim_max_state_error < 1e-4,
                  rep.resim_note)
        gap = np.r_[r.q[-1] - S @ r.q[0], r.v[-1] - S @ r.v[0]]
        gap[0] = 0.0
        ctx.check(f"{label}: half-gait symmetry (4.23) holds", np.max(np.abs(gap)) < 1e-6,
                  f"max gap {np.max(np.abs(gap)):.1e}")
        ctx.check(f"{label}: stride ≥ {stride} m (4.24)",
                  r.q[-1, 0] - r.q[0, 0] >= stride - 1e-6, f"{r.q[-1, 0] - r.q[0, 0]:.4f} m")
    cot0, cot = check_cost_of_transport(ctx, system, nominal, best, "the nominal")
    modes_changed = int(np.sum(contact_pattern(nominal) != contact_pattern(best)))
    ctx.metric("stride_length", best.q[-1, 0] - best.q[0, 0])
    ctx.metric("duration_s", float(np.sum(best.h)))
    ctx.metric("mode_changes_vs_initial", modes_changed)
    ctx.metric("discretization_energy_J", discretization_energy(system, best))
    ctx.metric("initial_discretization_energy_J", discretization_energy(system, nominal))
    ctx.metric("vertical_impulse_ratio", vertical_impulse_ratio(system, best))
    ctx.metric("contact_work_J", contact_work(system, best))
    ctx.metric("contact_positive_work_cost",
               best.program.costs.get("cost_of_transport:contact_work", 0.0))
    ctx.metric("actuator_work_J", cot * sum(b.mass for b in system.tree.bodies)
               * system.tree.gravity * (best.q[-1, 0] - best.q[0, 0]))
    for name, value in worst_check_metrics(reports.values()).items():
        ctx.metric(name, value)
    ctx.metric("iterations", nominal.program.iterations + best.program.iterations)
    ctx.metric("solve_time_s", nominal.program.solve_time_s + best.program.solve_time_s)
    ctx.figure(_figure(system, nominal, best), "flamingo_walk",
               "Height and contact modes of the nominal and the optimized half gait.")
    ctx.notes.append("Nominal gait built here (Pratt's is not public); thesis: 0.18 → 0.04.")


STUDY = Study(name="flamingo-walk",
              description="Spring Flamingo periodic half gait minimizing mechanical cost "
                          "of transport (4.2.3)",
              run=run)
