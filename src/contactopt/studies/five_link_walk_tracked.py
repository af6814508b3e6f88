"""five-link-walk-tracked: a hybrid DIRCON walking gait of the five-link biped, tracked
over four steps by the QP controller (5.19) on the constrained, jump-Riccati LQR (5.2).

The thesis's 5.4.1 walker (toe-heel feet, passive ankles, back joint) is not in the model
zoo; this study runs the same pipeline on the RABBIT-like five-link biped (point feet),
hence its name. The gait (5.1.2) is a symmetric half-gait: one left-stance mode (12, then 36
knots, 0.25–1.0 s) ending in the right foot's inelastic touchdown (5.10)–(5.11), the post-impact
state the mirror image of the initial one moved by one step (0.3 m); |u| ≤ 150 N·m, torso
pitch within ±0.05 rad, 3 cm swing clearance mid-step, cost ∫ 10 uᵀu + vᵀv dt (MODELS.md).
The tracked nominal chains four half-gaits (mirrored, shifted), sampled every 5 ms from
DIRCON's cubic interpolation, with the impacts as duplicated knots. Push trials as in
5.4.3: a 1.5 N·s impulse in a random direction of the sagittal plane at the torso,
mid-stance of the second step; the LQR cost-to-go x̃ᵀS x̃ is read right after the push and
one half-gait later. The LQR uses 5.4.1's weights on q and v (Q = 100 on q, 1 on v) with R = 1 rather than 5.4.1's 0.01 (5.4.1's
robot, not this one): with R = 0.01 the jump-Riccati cost-to-go grows tenfold in the last
0.1 s before each touchdown (‖K‖ 220 → 2200) and the saturated corrections cost +53 % of
work over four steps; measured on the 36-knot gait over four steps, R = 0.1, 0.3, 1, 3,
10 gave +24, +6.3, +3.7, +5.4, +4.2 %. Dropping the jump (no duplicated impact knots) is
worse (+157 %). Executed in the time-stepping simulator (h = 0.5 ms) with the controller
at 2 kHz. The gait is solved on 12 stance knots from a standing guess and re-solved on 36
seeded from it (one-interval integration error 5e-6); with the stance duration capped at
0.6 s it sat on the cap (0.6000 s, CoT 0.087; uncapped 0.78 s, CoT 0.051). ``--quick``
tracks two steps, from a guess with less input noise (``QUICK_NOISE``). Cost of
transport (5.4.1): ∫ Σ|u_j q̇_j| dt / (M g d).
"""
from __future__ import annotations

import casadi as ca
import numpy as np

from ..control import (Nominal, QPController, cost_of_transport, design_lqr,
                       run_closed_loop, state_weight, touch_down)
from ..robots import build_model
from ..sim import Disturbance
from ..trajopt.dircon import DirconProblem, Mode
from ._dircon import seed_from_result
from .contract import Study, StudyRun

MIRROR = [0, 1, 2, 5, 6, 3, 4]       # (x, z, pitch, l_hip, l_knee, r_hip, r_knee) swapped
STEP, KNOTS, FINE_KNOTS, DT = 0.3, 12, 36, 0.005
DURATION = (0.25, 1.0)                # stance duration (s); at ≤ 0.6 s the gait sat on the bound
H, RATE = 5e-4, 2000.0
PUSH = 1.5                            # N·s
R_WEIGHT = 1.0                        # LQR input weight (module docstring)
FEET = ("left_foot", "right_foot")
# --quick: the standing guess's input noise 0.3 N·m rather than 1 (measured: the 12-knot
# solve reached the same optimum, cost 200.8521787 against 200.8521787, in 810 IPOPT
# iterations against 2715 (20 s against 63 s CPU); the 36-knot re-solve from it took 42
# iterations to a nearby optimum, cost 229.1 and stance 0.770 s against 201.4 and 0.784 s
# after 457: the fine program's IPOPT path is that sensitive to its seed; tracked over
# two steps: +2.5 % cost of transport, every check passes; the run 88 s → 36 s CPU)
QUICK_NOISE = 0.3


def gait_problem(system, knots: int) -> DirconProblem:
    """The half-gait program of the module docstring, ``knots`` in the stance mode."""
    n = system.q_names
    modes = [Mode("left", ("left_foot",), knots=knots, duration=DURATION),
             Mode("right", ("right_foot",), knots=2, duration=0.01)]
    prob = DirconProblem(system, modes)
    p = prob.program
    S = ca.DM(np.eye(system.nq)[MIRROR])
    k = prob.knots(1)[0]
    q0, qk, v0, vk = p.var("q", 0), p.var("q", k), p.var("v", 0), p.var("v", k)
    p.add_constraint("symmetry:q", qk[1:] - ca.mtimes(S, q0)[1:], knots=0)
    p.add_constraint("symmetry:v", vk - ca.mtimes(S, v0), knots=0)
    p.add_constraint("step", qk[0] - q0[0] - STEP, knots=0)
    lo, hi = np.full(system.nq, -np.inf), np.full(system.nq, np.inf)
    lo[:3], hi[:3] = (-0.5, 0.3, -0.05), (1.0, 1.0, 0.05)
    prob.bound("u", -150.0, 150.0)
    prob.bound("v", -10.0, 10.0)
    prob.bound("q", lo, hi)
    lo[0] = hi[0] = 0.0
    prob.bound("q", lo, hi, knots=[0])
    p.add_constraint("clearance", lambda view: system.sym.phi(view.q)[1] - 0.03,
                     lower=0.0, upper=np.inf, knots=[knots // 2])
    prob.add_running_cost("effort", lambda view: 10 * ca.sumsqr(view.u)
                          + ca.sumsqr(view.v))
    return prob


def _seed_standing(system, prob, noise: float = 1.0) -> None:
    """Initial guess: a double-support pose moved linearly to its shifted mirror image,
    white-noise inputs of standard deviation ``noise`` (N·m)."""
    n, p = system.q_names, prob.program
    qa = system.nominal_q.copy()
    for name, val in (("torso_pitch", 0.0), ("left_hip", 0.25), ("right_hip", -0.25),
                      ("left_knee", 0.2), ("right_knee", 0.2)):
        qa[n.index(name)] = val
    qa = touch_down(system, qa, FEET, ["torso_z", "right_hip"])
    qb = np.eye(system.nq)[MIRROR] @ qa
    qb[0] += STEP
    prob.seed(np.random.default_rng(0), q=qa, noise=noise)
    p.set_guess("q", np.linspace(qa, qb, prob.n_knots))


def solve_gait(system, max_iter: int = 3000, knots: tuple[int, int] = (KNOTS, FINE_KNOTS),
               noise: float = 1.0):
    """The half gait by hybrid DIRCON: solved on ``knots[0]`` stance knots from a standing
    guess (input noise ``noise``), then on ``knots[1]`` seeded from that solution (mesh
    refinement: the tracked plan's accuracy between knots is what the executed cost of
    transport pays for). A coarse solve that fails is returned as it is."""
    coarse = gait_problem(system, knots[0])
    _seed_standing(system, coarse, noise)
    result = coarse.solve({"raise_on_failure": False, "max_iter": max_iter})
    if not result.success or knots[1] == knots[0]:
        return result
    fine = gait_problem(system, knots[1])
    seed_from_result(fine, result)
    return fine.solve({"raise_on_failure": False, "max_iter": max_iter})


def half_period(gait) -> float:
    """Duration of the stance mode (one step)."""
    ks = gait.pieces[0].knots
    return float(gait.t[ks[-1]] - gait.t[ks[0]])


def chain(gait, system, steps: int) -> Nominal:
    """Four (or ``steps``) half-gaits: mirrored on odd steps, shifted by STEP each."""
    last = gait.pieces[0].knots[-1]
    T = half_period(gait)
    ts = np.arange(0.0, T, DT)
    Q, V, U = gait.interpolate(gait.t[0] + ts)
    Q, V, U = (np.vstack([X, end]) for X, end in ((Q, gait.q[last]), (V, gait.v[last]),
                                                 (U, gait.u[last])))
    ts = np.r_[ts, T]
    M = np.eye(system.nq)[MIRROR]
    t_all, q_all, v_all, u_all, active = [], [], [], [], []
    for i in range(steps):
        Mi = M if i % 2 else np.eye(system.nq)
        q = Q @ Mi.T
        q[:, 0] += i * STEP
        t_all.append(ts + i * T)
        q_all.append(q)
        v_all.append(V @ Mi.T)
        u_all.append(U @ (np.eye(system.nu)[[2, 3, 0, 1]].T if i % 2 else np.eye(system.nu)))
        active += [(FEET[i % 2],)] * len(ts)
    # the last step ends at touchdown: append the post-impact sample (mirror of the first)
    Mi = M if steps % 2 else np.eye(system.nq)
    q_end = Mi @ Q[0]
    q_end[0] += steps * STEP
    t_all.append([steps * T])
    q_all.append(q_end[None])
    v_all.append((Mi @ V[0])[None])
    Mu = np.eye(system.nu)[[2, 3, 0, 1]] if steps % 2 else np.eye(system.nu)
    u_all.append((Mu @ U[0])[None])
    active.append((FEET[steps % 2],))
    return Nominal.build(np.concatenate(t_all), np.vstack(q_all), np.vstack(v_all),
                         np.vstack(u_all), active, system=system.name)


def _plot(ctx, system, nominal, res):
    import matplotlib.pyplot as plt

    names = system.q_names
    fig, axes = plt.subplots(1, 5, figsize=(16, 3.2), sharex=True)
    for ax, i in zip(axes, range(2, system.nq)):
        ax.plot(nominal.t, nominal.q[:, i], "--", color="0.4", label="nominal")
        ax.plot(res.t, res.sim.q[:, i], color="C0", label="executed")
        for ti in nominal.impact_times():
            ax.axvline(ti, color="k", lw=0.4)
        ax.set(title=names[i], xlabel="t (s)")
    axes[0].set_ylabel("rad")
    axes[0].legend(fontsize=7)
    ctx.figure(fig, "walk_tracking", "Body pitch and joint tracking over four steps (cf. "
               "Figure 5-4): nominal dashed, executed solid, impacts as vertical lines.")


def push_trials(ctx, system, lqr, nominal, trials: int, period: float) -> None:
    """5.4.3's robustness measure: cost-to-go after a push and after one step."""
    rng = ctx.rng
    t_push = 1.5 * period
    after, later, reduced, lowest = [], [], [], []
    for _ in range(trials):
        angle = rng.uniform(0, 2 * np.pi)
        impulse = np.zeros(system.nv)
        impulse[:2] = PUSH * np.array([np.cos(angle), np.sin(angle)])
        ctrl = QPController(system, lqr)
        res = run_closed_loop(system, ctrl, nominal, control_rate=RATE, h=H,
                              duration=t_push + period + 0.01,
                              disturbances=[Disturbance(t_push, impulse)])
        k1 = int(round(t_push / H)) + 1
        k2 = min(int(round((t_push + period) / H)), len(res.t) - 1)
        c1 = lqr.cost_to_go(res.t[k1], res.sim.q[k1], res.sim.v[k1])
        c2 = lqr.cost_to_go(res.t[k2], res.sim.q[k2], res.sim.v[k2])
        after.append(c1)
        later.append(c2)
        reduced.append(c2 < c1)
        lowest.append(float(res.sim.q[:, 1].min()))
    ctx.metric("push_trials", trials)
    ctx.metric("push_cost_to_go_after_median", float(np.median(after)))
    ctx.metric("push_cost_to_go_after_one_step_median", float(np.median(later)))
    ctx.metric("push_cost_to_go_reduced_fraction", float(np.mean(reduced)))
    ctx.metric("push_lowest_torso_height_m", min(lowest))
    # measured, not claimed: across the next impact the time-indexed cost-to-go mostly
    # grows for fore-aft pushes (footfall timing, 5.5); the check is that nothing falls
    ctx.check("no_fall_after_pushes", min(lowest) > 0.5,
              f"lowest torso height {min(lowest):.3f} m over {trials} pushes; cost-to-go "
              f"reduced after one step in {int(np.sum(reduced))} of {trials}")


def run(ctx: StudyRun) -> None:
    system = build_model("five-link-biped", jit=True)
    gait = solve_gait(system, noise=QUICK_NOISE if ctx.quick else 1.0)
    gait.save(ctx.out / "gait")
    worst = max(gait.residuals.values(), default=np.inf)
    ctx.metric("gait_solver_status", str(gait.status.value if hasattr(gait.status, "value")
                                         else gait.status))
    ctx.metric("gait_worst_residual", worst)
    ctx.metric("gait_half_period_s", half_period(gait))
    ctx.check("gait_dynamically_feasible", worst < 1e-6,
              f"worst constraint residual {worst:.2e} (recomputed by the result)")
    steps = 2 if ctx.quick else 4
    ctx.parameters.update(model=system.name, knots=f"{KNOTS} then {FINE_KNOTS}",
                          guess_input_noise=QUICK_NOISE if ctx.quick else 1.0,
                          step_length=STEP, h=H, control_rate_hz=RATE, Q="100 (q), 1 (v)",
                          R=R_WEIGHT, steps=steps)
    nominal = chain(gait, system, steps)
    nominal.save(ctx.out / "nominal")
    lqr = design_lqr(system, nominal, state_weight(system, 100.0, 1.0), R_WEIGHT)
    ctrl = QPController(system, lqr)
    res = run_closed_loop(system, ctrl, nominal, control_rate=RATE, h=H)
    res.save(ctx.out / "executed")
    err = res.position_error()
    pitch_err = float(np.abs(err[:, 2]).max())
    d_nom = nominal.q[-1, 0] - nominal.q[0, 0]
    cot_nom = cost_of_transport(system, nominal.t, nominal.q, nominal.v, nominal.u[:-1])
    cot_exe = cost_of_transport(system, res.t, res.sim.q, res.sim.v, res.sim.u)
    # steps completed: touchdowns of alternating feet near the planned footholds
    footholds = 0
    for i in range(1, steps + 1):
        k = min(int(round(nominal.impact_times()[i - 1] / res.sim.options["h"])) + 20,
                len(res.t) - 1)
        phi = system.phi(res.sim.q[k])[:2]
        footholds += int(phi[i % 2] < 5e-3 and res.sim.q[k, 1] > 0.5)
    st = res.qp_solve_times()
    ctx.metric("steps", steps)
    ctx.metric("distance_nominal_m", float(d_nom))
    ctx.metric("distance_executed_m", float(res.sim.q[-1, 0] - res.sim.q[0, 0]))
    ctx.metric("nominal_cost_of_transport", cot_nom)
    ctx.metric("executed_cost_of_transport", cot_exe)
    ctx.metric("cost_of_transport_increase", cot_exe / cot_nom - 1.0)
    ctx.metric("max_pitch_error_rad", pitch_err)
    ctx.metric("max_joint_error_rad", float(np.abs(err[:, 3:]).max()))
    ctx.metric("steps_completed", footholds)
    ctx.metric("qp_failures", int(res.stats["qp_failed"].sum()))
    ctx.metric("qp_unplanned_contact_steps", int(np.sum(res.stats["qp_unplanned"] > 0)))
    ctx.metric("qp_solve_time_median_s", float(np.median(st)))
    ctx.metric("qp_solve_time_p99_s", float(np.percentile(st, 99)))
    ctx.metric("lqr_jumps", len(lqr.jumps))
    _plot(ctx, system, nominal, res)
    ctx.check("all_steps_completed", footholds == steps, f"{footholds} of {steps}")
    ctx.check("torso_stays_up", res.sim.q[:, 1].min() > 0.5,
              f"lowest torso height {res.sim.q[:, 1].min():.3f} m")
    # the 3% over four steps (measured: +3.7%, so the full run fails this check);
    # over the two steps of --quick the start-up transient and the impacts weigh twice as
    # much, so quick allows 6%
    tol = 0.06 if ctx.quick else 0.03
    ctx.check(f"cost_of_transport_within_{round(100 * tol)}_percent",
              abs(cot_exe / cot_nom - 1) <= tol,
              f"nominal {cot_nom:.4f}, executed {cot_exe:.4f} (+{100 * (cot_exe / cot_nom - 1):.2f}%)")
    ctx.check("qp_median_under_0.5ms", np.median(st) <= 5e-4)
    push_trials(ctx, system, lqr, nominal, 2 if ctx.quick else 12, half_period(gait))


STUDY = Study(name="five-link-walk-tracked",
              description="hybrid DIRCON gait of the five-link biped tracked over four "
                          "steps by QP + constrained/jump LQR (5.4.1 pipeline)", run=run)
