"""biped-walk: a periodic walking gait of the 5.4.1 underactuated biped (toe/heel feet,
passive ankle springs and dampers, back joint; model ``toe-heel-biped``) by hybrid DIRCON
(5.1.2), with single and double support.

The half gait (single support on a graded mesh, then double support, mirrored every
step, closed through a third impact):

0. single support on the left foot flat, as three modes of the same active set —
   ``liftoff``, ``left_flat`` (the swing) and ``prestrike`` (durations: GRADING) —
   because each DIRCON mode has one uniform step and the passive swing ankle is stiff
   (its damper's time constant I/b ≈ 8 ms): a uniform 10-knot single support (h ≈ 0.066
   s) missed the next knot by 0.36 rad/s in the swing ankle after lift-off and by 0.54
   rad/s in the stance knee before heel strike (measured), the short end modes resolve
   both. The toe sticks, the heel holds only its normal row (``"left_heel/normal"``: toe
   and heel both sticking give four rows of rank three, and the toe-against-heel null
   direction of the collocation corrections γ̄ and forces λ̄, which no friction cone
   bounds, was measured to run off to |γ̄| ~ 1e15); the right foot clears the ground by
   3 cm at the swing's middle knot;
1. ``double`` — after the right heel strikes (an inelastic impact, (5.10)–(5.11), whose
   impulse acts on the new active set; the left heel lifts at that instant): double
   support on the left toe and the right heel;
2. the right toe strikes at the last knot N (:func:`add_toe_strike`): the impact (5.11)
   onto the right foot flat, whose post-impact state is the mirror image M x₀ of the
   first state (the pelvis moved forward by the step), the left toe lifting.

Constraints (5.4.1): the step (the right toe lands STEP ahead of the left toe), a half
period in [T_MIN, T_MAX] (a minimum average speed STEP / T_MAX, linear in the
durations), effort limits |u| ≤ 300 N·m, |v| ≤ 10, pelvis pitch within ±0.3 rad, knees
≥ KNEE_MIN = 0.3 rad (with 0.1 rad a nearly straight stance knee made the re-integration
error of the last single-support interval 10 rad/s), guards (lifted contacts and joint
limits φ ≥ 0 at every knot), friction |λ_T| ≤ μ λ_N on knot forces and impulses (the
polyhedral cone, in the plane exactly the cone of 5.1.1, with linear rows that keep LICQ
where a force vanishes). Cost (5.4.1): ∫ uᵀu dt (Simpson's rule on the spline) +
10⁻⁴ Σ_k ‖v̇_k‖², v̇_k = f̄(x_k, u_k, λ_k) at the knots.

The gait is solved in two stages: the coarse two-mode problem (COARSE_KNOTS: one
uniform single support, then double support) from a stride guess (:func:`stride_guess`:
poses interpolated from a toe-strike pose to its mirror image one step ahead, white-noise
inputs), then the graded four-mode mesh seeded from it (:func:`refine`). Robustness
(5.5), measured separately on the coarse problem: solves from the constant standing pose
with white-noise inputs (σ = 1 N·m) and the stance forces at body weight, each given
SEED_MAX_ITER IPOPT iterations; ``seeds_converged`` of 5 (1 in ``--quick``). Cost of transport
(5.4.1): ∫ Σ_j |u_j q̇_j| dt / (M g d) over the actuated joints (the passive ankles do no
actuator work), on the spline sampled every millisecond.
"""
from __future__ import annotations

import time

import casadi as ca
import numpy as np

from ..control import cost_of_transport
from ..errors import ModelError
from ..pipeline.gait import gait_spec
from ..robots import build_model
from ..trajopt.dircon import DirconProblem, Mode
from ..trajopt.manifold import NORMAL_ONLY, ActiveSet
from ._dircon import check_integration, record_check, record_seed, seed_from_result
from .contract import Study, StudyRun

STEP = 0.4                      # m, stance toe to stance toe
T_MIN, T_MAX = 0.35, 0.8        # s, half period: average speed ≥ 0.5 m/s
CLEARANCE = 0.03                # m, swing foot above the ground mid single support
KNOTS = (6, 28, 6, 6)           # lift-off, swing, pre-strike, double support
QUICK_KNOTS = (4, 12, 4, 5)     # and one white-noise seed
COARSE_KNOTS = (10, 5)          # single and double support: the first, coarse solve
# per graded mesh: the lift-off mode's duration bounds (s), the lift-off / pre-strike
# durations cut from the coarse gait (s) and the pre-strike mode's duration bounds (s).
# The full mesh's lift-off lasts ≥ 3.5 time constants of the swing ankle's damper (8 ms)
# and its pre-strike steps are ≤ 10 ms (with ≤ 16 ms its last interval carried the worst
# one-step error, 0.0103 in the swing ankle's rate; measured); the quick mesh as measured.
GRADING = {KNOTS: ((0.03, 0.08), 0.04, (0.01, 0.05)),
           QUICK_KNOTS: ((0.01, 0.08), 0.03, (0.01, 0.08))}
ACCEL_WEIGHT = 1e-4
SEED_MAX_ITER = 800             # a white-noise seed "converges" within this many iterations
KNEE_MIN = 0.3                  # rad: a nearly straight stance knee is a fast mode
FEET = ("left_toe", "left_heel", "right_toe", "right_heel")


def modes(knots=KNOTS) -> list[Mode]:
    """The half gait's modes. Four knot counts: a short lift-off mode, the swing, a short
    pre-strike mode (all three left foot flat: one single support on a graded mesh, since
    each mode has one uniform step) and the toe/heel double support after heel strike. Two
    knot counts: one single-support mode and the double support (the coarse mesh)."""
    flat = ("left_toe", "left_heel" + NORMAL_ONLY)
    double = Mode("double", ("left_toe", "right_heel"), knots[-1], (0.03, 0.4))
    if len(knots) == 2:
        return [Mode("left_flat", flat, knots[0], (0.2, T_MAX)), double]
    if len(knots) != 4:
        raise ModelError(f"biped-walk: knots must give 2 or 4 modes' knot counts, got "
                         f"{knots!r}")
    liftoff, _, prestrike = _grading(knots)
    return [Mode("liftoff", flat, knots[0], liftoff),
            Mode("left_flat", flat, knots[1], (0.15, T_MAX)),
            Mode("prestrike", flat, knots[2], prestrike), double]


def _grading(knots):
    """(lift-off bounds, cut, pre-strike bounds) of a graded mesh (GRADING; another mesh
    takes the full mesh's)."""
    return GRADING.get(tuple(knots), GRADING[KNOTS])


def build_gait(system, *, knots=KNOTS, knee_min: float = None) -> DirconProblem:
    """The periodic half-gait problem of the module docstring (not yet seeded)."""
    # planar: the polyhedral cone |λ_T| ≤ μ λ_N is the friction cone exactly, and its linear
    # rows keep LICQ where a force vanishes (the quadratic cone's gradient is zero there)
    prob = DirconProblem(system, modes(knots), friction="polyhedral",
                         name="toe-heel biped walk")
    p, names = prob.program, system.q_names
    prob.set_total_duration(T_MIN, T_MAX)
    p.set_bounds("offset:0", 0.0, 0.0)                        # left toe at x = 0
    lo, hi = np.full(system.nq, -np.inf), np.full(system.nq, np.inf)
    i = {n: names.index(n) for n in names}
    lo[i["pelvis_z"]], lo[i["pelvis_pitch"]], hi[i["pelvis_pitch"]] = 0.5, -0.3, 0.3
    lo[i["left_knee"]] = lo[i["right_knee"]] = KNEE_MIN if knee_min is None else knee_min
    prob.bound("q", lo, hi)
    prob.bound("v", -10.0, 10.0)
    swing_knots = prob.knots("left_flat")
    mid = swing_knots[len(swing_knots) // 2]
    swing = [system.contacts[[c.name for c in system.contacts].index(f)].index
             for f in ("right_toe", "right_heel")]
    p.add_constraint("clearance", lambda view: system.sym.phi(view.q)[swing] - CLEARANCE,
                     lower=0.0, upper=np.inf, knots=[mid])
    add_toe_strike(prob)
    prob.add_running_cost("effort", lambda view: ca.sumsqr(view.u))
    p.add_cost("acceleration", lambda view: ACCEL_WEIGHT * ca.sumsqr(view.vdot))
    return prob


def toe_strike_set(system) -> ActiveSet:
    """The rows the right toe's impact acts on: the right foot flat (toe sticking, heel
    normal only), the mirror image of mode 0's set."""
    return ActiveSet(system, ("right_toe", "right_heel" + NORMAL_ONLY), where="toe strike")


def add_toe_strike(prob: DirconProblem) -> None:
    """The periodic closure through the right toe's impact (5.10)–(5.11) at the last knot
    N: q₀ = M q_N (x free), H(q_N)(M v₀ − v_N) = J_s(q_N)ᵀ Λ with Λ in the friction cone,
    the right toe STEP ahead of the left one. With q₀ on mode 0's manifold this puts the
    right foot flat on the ground at N (touchdown) and the post-impact velocity on its
    manifold; the left toe lifts (φ ≥ 0 is a guard of mode 0 at the mirrored knots)."""
    s, p = prob.system, prob.program
    a = toe_strike_set(s)
    p.add_variables("impulse:toe_strike", a.size, "global",
                    lower=[0.0 if r.kind == "normal" else -np.inf for r in a.rows])
    M = ca.DM(gait_spec(s).mirror_matrix())
    N = prob.n_knots - 1
    q0, v0, qN, vN = p.var("q", 0), p.var("v", 0), p.var("q", N), p.var("v", N)
    imp = p.var("impulse:toe_strike")
    # x is free (the walk moves); z is left out too: mode 0's flat-foot rows at knot 0
    # and mode 1's right-heel row at N already fix it, and imposing it as well would make
    # the equality Jacobian rank deficient (IPOPT then stalls in restoration; measured)
    rows = [k for k, n in enumerate(s.q_names) if n not in ("pelvis_x", "pelvis_z")]
    p.add_constraint("toe_strike:q", (q0 - ca.mtimes(M, qN))[rows], knots=0)
    p.add_constraint("toe_strike:v", ca.mtimes(s.sym.mass_matrix(qN), ca.mtimes(M, v0) - vN)
                     - ca.mtimes(a.jacobian(qN).T, imp), knots=0)
    n, t = a.index("right_toe:n"), a.index("right_toe:t")
    mu = a.rows[t].mu
    p.add_constraint("toe_strike:friction", ca.vertcat(mu * imp[n] - imp[t],
                                                       mu * imp[n] + imp[t]),
                     lower=0.0, upper=np.inf, knots=0)             # (5.1.1), planar
    p.add_constraint("step", a.position(qN)[a.index("right_toe:t")] - prob.offset(0)[0],
                     lower=STEP, upper=STEP, knots=0)


def toe_strike_residuals(system, result) -> dict:
    """The closure's residuals recomputed with the model's numeric functions (NumPy):
    configuration, impact momentum balance, friction cone, step, and the post-impact
    state on the right-flat manifold (position and velocity)."""
    a = toe_strike_set(system)
    M = gait_spec(system).mirror_matrix()
    lam = result.program.values["impulse:toe_strike"].ravel()
    q0, v0, qN, vN = result.q[0], result.v[0], result.q[-1], result.v[-1]
    rows = [k for k, n in enumerate(system.q_names) if n != "pelvis_x"]
    t = a.index("right_toe:t")
    normal = [k for k, r in enumerate(a.rows) if r.kind == "normal"]
    pos = a.position_num(qN)
    pos[t] -= result.pieces[0].offset[0] + STEP
    mu = a.rows[t].mu
    return {"toe_strike:q": float(np.abs((q0 - M @ qN)[rows]).max()),
            "toe_strike:v": float(np.abs(system.mass_matrix(qN) @ (M @ v0 - vN)
                                         - a.jacobian_num(qN).T @ lam).max()),
            "toe_strike:friction": float(max(0.0, abs(lam[t]) - mu * lam[a.index(
                "right_toe:n")], -min(lam[normal]))),
            "toe_strike:touchdown": float(np.abs(pos).max()),
            "toe_strike:post_velocity": float(np.abs(a.jacobian_num(qN) @ (M @ v0)).max())}


def seed_gait(prob: DirconProblem, rng, noise: float = 1.0) -> None:
    """Constant standing pose, white-noise inputs, body weight on the stance contacts."""
    s = prob.system
    prob.seed(rng, noise=noise, durations=[0.45, 0.1] if len(prob.modes) == 2
              else [0.03, 0.4, 0.03, 0.1])
    weight = s.parameters.gravity * s.parameters.total_mass
    for j, m in enumerate(prob.modes):
        g = np.zeros(prob.program.block(f"lambda:{j}").size)
        for f in prob.sets[j].active:
            g[prob.sets[j].index(f"{f}:n")] = weight / len(m.active)
        for block in (f"lambda:{j}", f"lambda_c:{j}"):
            prob.program.set_guess(block, g)


def stride_guess(system) -> np.ndarray:
    """n_knots × nq poses from the toe-strike pose (left foot flat at x = 0, the right toe
    on the ground behind) linearly to its mirror image one step ahead: a kinematic guess
    (``guided=True``), not the 5.5 seed."""
    from ..control import touch_down

    n = system.q_names
    q = system.nominal_q.copy()
    for name, val in (("left_hip", -0.25), ("left_knee", 0.2), ("right_hip", 0.3),
                      ("right_knee", 0.5), ("right_ankle", 0.2)):
        q[n.index(name)] = val
    q[n.index("left_ankle")] = -(q[n.index("left_hip")] + q[n.index("left_knee")])
    q = touch_down(system, q, ("left_toe", "left_heel", "right_toe"),
                   ("pelvis_z", "left_ankle", "right_hip"))
    ia = ActiveSet(system, ("left_toe",))
    q[n.index("pelvis_x")] -= ia.position_num(q)[1]
    qb = gait_spec(system).mirror_matrix() @ q
    qb[n.index("pelvis_x")] += STEP
    return q, qb


def solve_gait(system, rng, *, knots=KNOTS, options=None, guided: bool = False):
    """Build and solve the half gait from a noisy (or, with ``guided``, a stride) guess.
    With four modes and ``guided``, the coarse two-mode gait COARSE_KNOTS is solved first
    and the graded mesh is seeded from it (:func:`refine`). Returns (result, wall s)."""
    t0 = time.perf_counter()
    if guided and len(knots) == 4:
        coarse, _ = solve_gait(system, rng, knots=COARSE_KNOTS, options=options,
                               guided=True)
        if not coarse.success:
            return coarse, time.perf_counter() - t0
        prob = build_gait(system, knots=knots)
        seed_gait(prob, rng)
        refine(prob, coarse)
    else:
        prob = build_gait(system, knots=knots)
        seed_gait(prob, rng)
        if guided:
            qa, qb = stride_guess(system)
            w = np.linspace(0.0, 1.0, prob.n_knots)[:, None]
            prob.program.set_guess("q", (1 - w) * qa + w * qb)
    result = prob.solve({"raise_on_failure": False, "max_iter": 3000, **(options or {})})
    return result, time.perf_counter() - t0


def refine(prob: DirconProblem, coarse) -> None:
    """Seed the four-mode gait from a solved two-mode one: its single support cut into
    lift-off (its first GRADING cut), swing and pre-strike (its last cut), its double
    support as it was, the toe-strike impulse as it was."""
    T = coarse.t[coarse.pieces[0].knots[-1]] - coarse.t[0]
    f = _grading([m.knots for m in prob.modes])[1] / T
    seed_from_result(prob, coarse, [(0, 0.0, f), (0, f, 1 - f), (0, 1 - f, 1.0), (1, 0, 1)])
    prob.program.set_guess("impulse:toe_strike",
                           coarse.program.values["impulse:toe_strike"].ravel())


def sample_half_gait(result, dt: float):
    """(t, q, v, u, active) of the half gait on each mode's spline every ``dt``, each
    mode's last knot kept exactly (the heel strike follows at the same time; the last
    sample is the state just before the toe strike). Between two modes with the same
    active set (lift-off → swing → pre-strike, one single support on a graded mesh) the
    duplicated knot is dropped: nothing changes there (the jump's impulse is zero)."""
    from ..pipeline.execute import _half_gait_samples

    t, q, v, u, feet = _half_gait_samples(result, dt)
    keep = [k for k in range(len(t)) if not (k + 1 < len(t) and t[k + 1] == t[k]
                                              and feet[k + 1] == feet[k])]
    return t[keep], q[keep], v[keep], u[keep], [feet[k] for k in keep]


def step_length(system, result) -> float:
    """Forward distance between the stance toe and the next stance toe."""
    a = toe_strike_set(system)
    return float(a.position_num(result.q[-1])[a.index("right_toe:t")]
                 - result.pieces[0].offset[0])


def nominal_cost_of_transport(system, result, dt: float = 1e-3) -> float:
    """Cost of transport (4.22) of the planned half gait, sampled at ``dt``."""
    t, q, v, u, _ = sample_half_gait(result, dt)
    return cost_of_transport(system, t, q, v, u[:-1])


def run(ctx: StudyRun) -> None:
    import matplotlib.pyplot as plt

    system = build_model("toe-heel-biped")
    n_seeds = 1 if ctx.quick else 5
    knots = QUICK_KNOTS if ctx.quick else KNOTS
    ctx.parameters.update(knots_per_mode=list(knots), step_length=STEP,
                          half_period=[T_MIN, T_MAX], clearance=CLEARANCE, seeds=n_seeds,
                          knee_min=KNEE_MIN, cost=f"∫ uᵀu dt + {ACCEL_WEIGHT:g} Σ‖v̇_k‖²",
                          friction="polyhedral |λ_T| ≤ μλ_N (exact in the plane)",
                          ankle="10 N·m/rad, 2 N·m·s/rad")
    # the gait: from the stride guess (poses from the toe-strike pose to its mirror image)
    best, wall = solve_gait(system, np.random.default_rng(ctx.seed), knots=knots,
                            guided=True)
    ctx.metric("gait_status", best.status.value)
    # robustness (5.5): constant standing pose, white-noise inputs
    converged = 0
    for seed in range(n_seeds):
        r, w = solve_gait(system, np.random.default_rng(ctx.seed + 1 + seed),
                          knots=COARSE_KNOTS, options={"max_iter": SEED_MAX_ITER})
        converged += int(r.success)
        record_seed(ctx, seed, r)
        ctx.metric(f"seed_{seed}_solve_wall_time_s", w)
    ctx.metric("seeds_converged", converged)
    ctx.metric("seeds_tried", n_seeds)
    ctx.check("gait_converged", best.success, f"IPOPT status {best.status.value}")
    if not best.success:
        best.save(ctx.out / "failed_last_iterate")
    chk = best.check()
    cot = nominal_cost_of_transport(system, best)
    half = float(best.t[best.pieces[-1].knots[-1]] - best.t[0])
    ctx.metric("cost", best.objective)
    ctx.metric("cost_of_transport", cot)
    ctx.metric("cost_of_transport_thesis", 0.139)
    ctx.metric("half_period_s", half)
    ctx.metric("double_support_s", float(best.t[best.pieces[-1].knots[-1]]
                                         - best.t[best.pieces[-1].knots[0]]))
    ctx.metric("speed_mps", STEP / half)
    ctx.metric("step_length", step_length(system, best))
    record_check(ctx, best, chk)
    ctx.metric("solve_wall_time_s", wall)
    closure = toe_strike_residuals(system, best)
    ctx.metric("toe_strike_residuals", closure)
    ctx.check("toe_strike_recomputed", max(closure.values()) < 1e-6,
              f"periodic closure through the toe strike, recomputed: max residual "
              f"{max(closure.values()):.2e}")
    ctx.check("step_length", abs(ctx.metrics["step_length"] - STEP) < 1e-6,
              f"stance toe moved {ctx.metrics['step_length']:.6f} m")
    tol = 1e-2 if knots == KNOTS else 5e-2
    check_integration(ctx, chk, tol)
    best.save(ctx.out / "gait")
    _plot(ctx, best, plt)


def _plot(ctx, result, plt) -> None:
    t = np.linspace(result.t[0], result.t[-1], 400)
    Q, _, U = result.interpolate(t)
    fig, axes = plt.subplots(1, 2, figsize=(11, 4))
    for i, n in enumerate(result.q_names[2:], start=2):
        axes[0].plot(t, Q[:, i], label=n)
    axes[0].set(xlabel="t (s)", ylabel="angle (rad)", title="pitch and joints (cubic spline)")
    for i, n in enumerate(result.system.actuator_names):
        axes[1].plot(t, U[:, i], label=n)
    axes[1].set(xlabel="t (s)", ylabel="torque (N·m)", title="inputs (first-order hold)")
    for ax in axes:
        for p in result.pieces[1:]:
            ax.axvline(result.t[p.knots[0]], color="k", lw=0.5, ls=":")
        ax.legend(fontsize=7)
    ctx.figure(fig, "gait", "the periodic half gait; dotted lines: heel strike, toe strike")


STUDY = Study(name="biped-walk",
              description="periodic toe/heel gait of the 5.4.1 passive-ankle biped by "
                          "hybrid DIRCON, single and double support", run=run)
