"""gripper-lift: a planar gripper grasps a ball on the ground and lifts it (thesis 4.2.2).

The model is the zoo's ``gripper-ball`` (five actuated joints, three fingertips, seven
possible contacts; :mod:`contactopt.robots.gripper`). The contact-implicit program
(4.1)–(4.7) is posed as in the thesis: the overall effort is minimized while the ball is
moved to a strictly specified goal; an intermediate state where the hand fully grasps the
ball is a keyframe (the user's grasp, :func:`~contactopt.robots.gripper.grasp_configuration`,
at rest, halfway); the final state of ball and hand is specified (the grasp raised by
``LIFT``, at rest); the initial guess is the three-point linear interpolation initial →
grasp → final with zero inputs and zero contact forces; and force closure on the ball
(:func:`contactopt.trajopt.tasks.add_force_closure`) is required from the grasp on, so the
ball is never raised without it. No mode sequence is given: which contacts touch, and
when, is the optimizer's choice.

Chosen here: the running cost ``Σ h (|u|² + W_V |v|²)`` — the effort plus a small
velocity regularization (W_V = 0.1; measured: without it, or with W_V = 0.02, the hand
rolls its fingers around the ball between grasp and lift while keeping contact, a local
optimum of the effort alone); bounds on the finger hinges (side −0.6…1.0 rad, centre
±0.6 rad) so no finger turns through the palm (program bounds, not joint limits: the
thesis counts seven contacts); a force-closure margin of 0.02 (of a unit squeeze).

Checks (independent of the solver): every residual of (4.2)–(4.6) recomputed from the
model's numeric functions ≤ 1e-6; the inputs re-simulated by implicit LCP steps reproduce
the states; the keyframe and the goal are met; force closure verified at every knot from
the grasp on by a linear program on the model's Jacobians (with the grasp map's rank);
the ball rests on the ground until the grasp; in the air it is carried by the fingers.
"""
from __future__ import annotations

import casadi as ca
import numpy as np

from ..robots import gripper_ball
from ..robots.gripper import FINGERS, grasp_configuration, open_configuration
from ..trajopt import ContactImplicitProblem
from ..trajopt.tasks import add_force_closure, force_closure_margin
from ..trajopt.trajectory import worst_check_metrics
from .contract import Study, StudyRun

LIFT, W_V, MARGIN = 0.10, 0.1, 0.02
BALL = ("ball_x", "ball_z", "ball_pitch")
FINGER_CONTACTS = tuple(f"{f}_ball" for f in FINGERS)
HINGE_BOUNDS = {"left_hinge": (-0.6, 1.0), "center_hinge": (-0.6, 0.6),
                "right_hinge": (-0.6, 1.0)}


def keyframes(system):
    """Initial (open hand 8 cm above the grasp), grasp and final (grasp raised) poses."""
    p = system.parameters
    return (open_configuration(p, height=0.08, opening=0.3), grasp_configuration(p),
            grasp_configuration(p, lift=LIFT))


def three_point_guess(q_init, q_grasp, q_final, n_steps: int, knot: int, h: float):
    """The linear interpolation initial → grasp (knots 0…K) → final (K…N), with the
    velocities of its backward differences."""
    a = np.linspace(0, 1, knot + 1)[:, None]
    b = np.linspace(0, 1, n_steps - knot + 1)[1:, None]
    q = np.vstack([q_init + a * (q_grasp - q_init), q_grasp + b * (q_final - q_grasp)])
    v = np.vstack([np.zeros(q.shape[1]), np.diff(q, axis=0) / h])
    return q, v


def lift_problem(system, n_steps: int, duration: float):
    """The program of the module docstring; returns (problem, grasp knot K)."""
    q_init, q_grasp, q_final = keyframes(system)
    K = n_steps // 2
    prob = ContactImplicitProblem(system, n_steps, duration=duration)
    lower, upper = np.full(system.nq, -np.inf), np.full(system.nq, np.inf)
    for name, (lo, hi) in HINGE_BOUNDS.items():
        i = system.q_names.index(name)
        lower[i], upper[i] = lo, hi
    prob.bound("q", lower, upper)          # before the keyframes, which fix single knots
    zero = np.zeros(system.nv)
    prob.set_initial_state(q_init, zero)
    prob.set_state(K, q_grasp, zero)
    prob.set_final_state(q_final, zero)
    add_force_closure(prob, FINGER_CONTACTS, BALL, knots=range(K, n_steps + 1),
                      margin=MARGIN)
    u, v = prob.symbol("u"), prob.symbol("v")
    prob.add_running_cost("effort", ca.sumsqr(u))
    prob.add_running_cost("velocity", W_V * ca.sumsqr(v))
    q, v_guess = three_point_guess(q_init, q_grasp, q_final, n_steps, K, duration / n_steps)
    prob.set_initial_guess(q=q, v=v_guess)
    return prob, K


def _index(system, name: str) -> int:
    return [c.name for c in system.contacts].index(name)


def _frames_figure(system, res, K):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from ..viz.model_plot import draw_model

    knots = sorted({0, K // 2, K, (K + res.N) // 2 + 1, res.N})
    fig, axes = plt.subplots(1, len(knots), figsize=(3.2 * len(knots), 3.4))
    for ax, k in zip(axes, knots):
        draw_model(system, res.q[k], ax=ax)
        ax.set(xlim=(-0.2, 0.2), ylim=(-0.03, 0.36), title=f"knot {k}, t = {res.t[k]:.2f} s")
    fig.tight_layout()
    return fig


def _forces_figure(system, res, K):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(8, 3.6))
    styles = ("-", "--", ":", "-.")
    for i, c in enumerate(system.contacts):
        if np.any(res.lambda_n[:, i] > 1e-6):
            ax.step(res.t[1:], res.lambda_n[:, i], where="pre", label=c.name,
                    ls=styles[i % len(styles)], lw=1.8)
    ax.axvline(res.t[K], color="k", ls=":", lw=1, label="grasp keyframe")
    ax.set(xlabel="t [s]", ylabel="λ_N [N]", title="normal forces (contacts that carry any)")
    ax.legend(fontsize=8)
    fig.tight_layout()
    return fig


def run(ctx: StudyRun) -> None:
    n_steps, duration = (10, 1.0) if ctx.quick else (24, 1.5)
    system = gripper_ball()
    prob, K = lift_problem(system, n_steps, duration)
    goal = system.parameters.ball_radius + LIFT
    ctx.parameters.update(n_steps=n_steps, duration_s=duration, grasp_knot=K, lift_m=LIFT,
                          velocity_weight=W_V, force_closure_margin=MARGIN)
    guess_forces = float(np.max(np.abs(prob.program.block("lambda_n").guess)))
    res = prob.solve({"raise_on_failure": False})
    res.save(ctx.out / "gripper_lift")
    report = res.check()
    ctx.check("solved, residuals ≤ 1e-6 (recomputed)", res.success and report.passed,
              f"status {res.status.value}; dynamics {report.dynamics_residual:.1e}, "
              f"complementarity {report.complementarity_residual:.1e}")
    ctx.check("re-simulated inputs reproduce the states",
              report.resim_max_state_error is not None and report.resim_max_state_error < 1e-4,
              report.resim_note)
    iz = system.q_names.index("ball_z")
    _, q_grasp, q_final = keyframes(system)
    ctx.check("ball at the goal, hand and ball at rest",
              abs(res.q[-1, iz] - goal) <= 1e-6 and np.max(np.abs(res.v[-1])) <= 1e-6
              and np.max(np.abs(res.q[-1] - q_final)) <= 1e-6,
              f"ball height {res.q[-1, iz]:.6f} m (goal {goal:.3f} m)")
    phi_K = system.phi(res.q[K])
    fingers = [_index(system, c) for c in FINGER_CONTACTS]
    touching = [c for c, i in zip(FINGER_CONTACTS, fingers) if abs(phi_K[i]) <= 1e-6]
    ctx.check("grasp keyframe reached with all three fingertips on the ball",
              np.max(np.abs(res.q[K] - q_grasp)) <= 1e-6 and len(touching) == 3,
              f"at knot {K}: touching {touching}")
    closures = [force_closure_margin(system, res.q[k], FINGER_CONTACTS, BALL)
                for k in range(K, n_steps + 1)]
    worst = min(closures, key=lambda fc: fc.margin)
    ctx.check("force closure from the grasp on (LP on the model's Jacobians)",
              all(fc.holds(MARGIN - 1e-6) for fc in closures),
              f"min margin {worst.margin:.4f} (required {MARGIN}), ranks "
              f"{sorted({fc.rank for fc in closures})}, max gap "
              f"{max(fc.max_gap for fc in closures):.1e}")
    ib = _index(system, "ball_ground")
    ground = np.array([system.phi(q)[ib] for q in res.q])
    airborne = np.flatnonzero(ground > 1e-6)
    ctx.check("ball rests on the ground until force closure (knot K)",
              airborne.size > 0 and airborne[0] > K,
              f"first knot off the ground {airborne[0] if airborne.size else None}, "
              f"grasp at {K}")
    steps_air = [k - 1 for k in airborne if k >= 1]
    carried = res.lambda_n[np.ix_(steps_air, fingers)] > 1e-6 if steps_air else np.zeros((0, 3))
    lift_contacts = int(np.sum(np.any(carried, axis=0)))
    ctx.check("in the air the ball is carried by the fingers",
              bool(steps_air) and np.all(carried.sum(axis=1) >= 2),
              f"finger contacts with force at each airborne step: "
              f"{carried.sum(axis=1).tolist()}")
    ctx.check("initial guess has zero inputs and contact forces",
              guess_forces == 0.0 and not np.any(prob.program.block("u").guess),
              "three-point interpolation of the states only")
    onset = np.flatnonzero(np.any(res.lambda_n[:, fingers] > 1e-6, axis=1))
    ctx.metric("ball_final_height", res.q[-1, iz])
    ctx.metric("goal_height", goal)
    ctx.metric("grasp_contacts", len(touching))
    ctx.metric("lift_contacts", lift_contacts)
    ctx.metric("first_finger_contact_s", res.t[onset[0] + 1] if onset.size else None)
    ctx.metric("force_closure_margin_min", worst.margin)
    ctx.metric("objective", res.objective)
    ctx.metric("effort", res.program.costs.get("effort"))
    for name, value in worst_check_metrics([report]).items():
        ctx.metric(name, value)
    ctx.metric("iterations", res.program.iterations)
    ctx.metric("solve_time_s", res.program.solve_time_s)
    ctx.figure(_frames_figure(system, res, K), "gripper_lift_frames",
               "The motion: open hand, approach, grasp keyframe, lift, goal.")
    ctx.figure(_forces_figure(system, res, K), "gripper_lift_forces",
               "Normal forces of the seven possible contacts against time.")
    ctx.animation(system, res.t, res.q, "gripper_lift", "Grasp and lift (optimized knots).")
    ctx.notes.append(f"Grasp keyframe at knot {K}; force closure required at knots "
                     f"{K}…{n_steps}; cost Σ h(|u|² + {W_V}|v|²) (chosen here).")


STUDY = Study(name="gripper-lift",
              description="planar gripper grasps a ball and lifts it, keyframe grasp and "
                          "force closure (4.2.2)",
              run=run)
