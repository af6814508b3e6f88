"""biped3d-tracked: the 3D walking gait and the halt executed, and 5.4.3's push trials.

Pipeline of Figure 5-2 on the quaternion-based biped: the hybrid DIRCON half-gait of
:mod:`biped3d_walk` is chained with its mirror image into ``STEPS`` steps (the left/right
map on q, v and u, the pelvis moved one step each time), sampled every ``DT`` from the
cubic interpolation; the constrained, jump-Riccati LQR (5.12)–(5.18) is designed in
tangent coordinates x̃ = (q ⊖ q₀, v − v₀) (:mod:`contactopt.control.tangent`) with the
thesis's state weights (Q = 200 on positions, 1.5 on velocities) and R = 0.1 rather than
the thesis's 0.01 (its robot, not this one), and the QP controller (5.19) runs in the
time-stepping simulator. The halt (:mod:`biped3d_halt`), started from the gait's
mid-swing state, is executed the same way with the thesis's R = 0.01 (measured --quick:
with R = 1 the pelvis still moved at 0.59 m/s 0.3 s after the planned stop).

LQR weights, measured on the gaits with guards at knots only (saved seed-0 gaits, script
sweep of design_lqr + run_closed_loop only; executed vs nominal cost of transport, "fell"
= pelvis below 0.6 m):

- one step of the quick (8 + 4-knot) gait, Q = 200 / 1.5: R = 0.01, 0.1, 0.3, 1, 3, 10
  gave +23, +3.7, +0.9, −0.3, −0.8, −1.5 %, max tangent position error 0.58, 0.044,
  0.026, 0.021, 0.021, 0.024; with R = 0.01 the gains grow before the touchdown (as on
  the five-link biped, docs/control.md) and the saturated corrections cost the work;
- two steps of the quick gait: R = 0.01, 0.3, 1, 3, 10 gave +750, +9.5, +8.1, +6.6,
  +3.8 %, Q_v = 15 with R = 1 / 0.3 +21 / +64 %, Q_q = 2000 (R = 1) +11 %, Q_v = 0.15
  (R = 1) +8.9 %; in every case the swing foot of the second (mirrored) step touches the
  ground about 70 ms early (unplanned contacts from t = 0.52 s, touchdown planned at
  0.594 s) and the stance knee error then grows to 0.2–0.6 rad;
- four steps of the full (10 + 5-knot) gait: R = 0.01, 0.1, 0.3, 1, 3 all fall in the
  second step or later (lowest pelvis 0.55, 0.76, 0.17, 0.28, 0.37 m).

No setting tracked the second step of those gaits.

Push trials (5.4.3): impulses of 10 N·s in uniformly random 3D directions applied at the
pelvis mid-stance (the middle of the first left stance), one half-period simulated; the
LQR cost-to-go x̃ᵀS x̃ right after the push (one 0.2 ms step, the stance contact's impulse
resolved) and one half-period later (the same phase of the next, mirrored stance), and
the fraction of trials in which it fell — 5.4.3's two instants ("after the disturbance
and after one step") and its measure (the fraction with the cost-to-go reduced).
``--quick`` executes two steps (so a push trial spans the next stance, with the same
controller as the full run), the halt, and 3 pushes; its check asks for 2 of 3, the full
run's for the thesis's 96 % of 300. Each trial's numbers are in the report's
``push_trials`` history; :func:`push_trials` takes ``indices`` to run a subset.

Unplanned contacts (measured on the full gait, the study's first 24 push directions,
R = 0.1): with the QP's default, an unplanned contact enters sticking (its normal and
tangent accelerations held at zero), and a pushed robot whose next swing toe stays on the
ground after the planned lift-off cannot lift it: the toe drags for the whole swing and
the cost-to-go grows to 57–72 (pushes +x, +y; 61.3 % of 300 reduced). With
``unplanned="best"`` the QP also solves the problem with the unplanned contacts released
(no force, normal acceleration ≥ 0) and applies the cheaper: in the full run 81.0 % of
300 reduced (median 3.13 → 1.04; 86 % of the failures pushed forward); 18 of 24 (75 %),
median cost-to-go 3.33 after the push and 1.60 after the step (with force and separation
allowed together, no complementarity: 16 of 24, three blew up where a knee limit pushed
while the knee left it). Every remaining failure of the 24 was a push with a forward
component (x ≥ 0.36): the swing foot lands 30–50 ms early and behind its foothold, and
the time-indexed cost-to-go stays above its value after the push (4–6.5 against
1.1–3.6; 5.5's footfall-timing limit). Tried on the same 24: ``resync_window`` = 60 ms
(clock reset at touchdown) 9 of 24 before, 11 of 24 with "best" (and 11 with the
cost-to-go taken at the controller's reset clock): at a forward push's early touchdown
the pelvis is only ~1 cm ahead while the reset moves the reference ~5 cm ahead, and in
seven of the 24 the robot collapsed (pelvis down to 0.75–0.80 m, cost-to-go 280–390); R = 0.05 15 of 24 (walk +8.1 %), R = 0.01 14 of
24 (+7.5 %; median after the push 0.42, the thesis's scale), Q_v = 5 16 of 24 (walk
+0.03 %).

Swing height (``SWING``): the LQR's uniform position weight hardly sees the gap of the
light swing foot (1 cm of foot height is ~0.01 rad of joint error, a cost of ~0.02), so
after a forward push the foot sinks 8 mm below the plan mid-swing and lands early. The
QP's swing-height term (``QPOptions.swing_weight``) pulls every swing corner that is
more than ``swing_below`` under its nominal height back along
φ̈_des = φ̈₀ + k_p (φ₀ − φ) + k_d (φ̇₀ − φ̇) (it is zero on the nominal, so 5.3's
claim holds there). Measured on the 24 (script, the loop of :func:`push_trials`):
tracked both ways with the nominal gap > 5 mm, w = 0.3, 1, 10: 18, 20, 20 of 24 (the
foot still landed ~23 ms early: the last 30 ms of the swing have a nominal gap < 5 mm);
gap > 0.5 mm: 19 of 24; one-sided (below only) 21 of 24 (walk +3.2 %), one-sided with a
1 mm band 21 of 24 (walk **+0.61 %**), with a 2 mm band 19 of 24 (walk +1.03 %); one-sided
with R = 0.05 19 of 24, with (k_p, k_d) = (100, 20) 20 of 24 (walk +6.6 %). The three
failures left of the 24 are small pushes (cost-to-go 1.1–2.0 after the push) that end the
step at 1.6–2.8: the pelvis pitch and forward velocity drift in the next stance. The full
run with the 1 mm band: **88.0 % of 300 reduced** (median 3.13 → 1.08; 72 % of the 36
failures pushed forward), walk +0.61 %, halt 0.0046 m/s: short of the thesis's 96 %.

Swing placement (``STEP``): in those three failures the pelvis ran 2–3 cm off in x and
0.07–0.16 m/s off through the next stance with the swing foot landed on its planned
foothold (the unpushed loop's cost-to-go stays below 0.005 over the same span, so the
failures are the pushes'). The QP's swing-placement term (``QPOptions.step_weight``,
``step_gain``) pulls the swing corners' horizontal position to the nominal foothold moved
by the capture-point offset Δ = k (v − v₀)_xy √(z₀/g) of the pelvis's velocity error
(zero on the nominal). Measured (script, the loop of :func:`push_trials`, w = 1; A the
study's first 24 directions, B the next 24; walk: four steps' executed cost of transport
against the nominal): without the term A 21, B 23 of 24 (median cost-to-go after the step
1.82, 1.46; walk +0.61 %); k = 0 (the nominal foothold held) A 8 (walk +23 %); k = 0.5
A 16 (walk +20 %); k = 1 A 23, B 23 (medians 0.96, 1.03; walk +1.31 %); **k = 1.5 A 23,
B 23 (medians 0.73, 0.94; walk +0.44 %)**; k = 2 A: 2 failures in the first 23 (one
blown up to 27). Kept k = 1.5. The full run with it: **91.0 % of 300 reduced** (median
3.11 → 0.84; none of the 27 failures pushed forward, x > 0.3), walk +0.44 %, halt
0.0040 m/s: still short of the thesis's 96 %.

Anisotropic, ramped placement (``STEP``'s ``step_gain_lateral``, ``step_ramp``): of the
first 77 trials of that run all 5 failures pushed to the right (the swing side, y < −0.2)
and down (z < −0.2): the ground absorbs the downward part at once, so the cost-to-go
after the push is small (0.8–1.9), and the lateral error then persists through the next
stance. At the trial's end the new swing leg was the largest term (trial 5: left knee
0.11 rad and 0.98 rad/s off, 1.2 of 2.83): the offset pulled it off its nominal 0.25 s
before its touchdown, which lies after the span. Measured (script, :func:`push_trial`'s
loop; H the 16 first of the 41 directions with y < −0.2 and z < −0.2, A the first 48;
walk as above): k = 1.5 everywhere H 5 of 16 (A 46 of 48, walk +0.44 %); lateral gain
2.5, 1.5, 1, 0.75, 0.5, 0: H 4, 5, 10, 11, 10, 2 (walk +0.67 % at 1 and 0.75); backward
gain 1 / 2.5: H 9 / 5 (walk +1.31 %); lateral 1 with the offset ramped in over τ before
each touchdown, τ = 0.25 s: H 13 (walk +22.9 %: the foot held on its nominal early in the
swing, like k = 0), **τ = 0.5 s: H 13, A 47 of 48 (walk +1.14 %)**; with lateral 0.75:
H 13; adding backward gain 1 / 1.25: H 15 / 14, walk +10.3 / +3.44 % (not kept).
The full run with lateral 1, τ = 0.5 s: **95.3 % of 300 reduced** (286; median 3.12 →
0.82; all 14 failures pushed right and down, 11 of them also backward, x < −0.3), walk
+1.14 %, halt 0.0036 m/s: two trials short of the thesis's 96 %. ``--quick`` (two
steps, the same controller in its push trials): +0.41 %, halt 0.0063 m/s, 3 of 3 reduced.
Backward gain 1.25 added (kept): the script on all 300 directions reduced 290, and the full
run (18.5 min alone, peak RSS 4.4 GB) **96.7 % of 300 reduced** (median 3.12 → 0.89; 6 of
the 10 failures backward), walk +3.44 % (max position error 0.135, was 0.076), halt
0.0036 m/s, every check passed.

The halt: the full (6, 8)-knot halt re-integrates 3.9 off its knots (DirconResult.check,
47 ms swing intervals), so its nominal is not a solution of the dynamics and the executed
halt diverged (2.1 m/s). With 12 swing knots (integration error 0.0017, solved alone)
it comes to rest: 0.0098 m/s 0.3 s after the planned stop, and 0.0030 m/s with the plan
held at its rest pose afterwards (``hold_at_rest``: the cost-to-go at the stop is then
that of holding the pose, not the terminal weight Q). The (12, 8) halt's IPOPT did not
fit in 6 GB after the gait's solve in the same process, so ``HALT_KNOTS`` = (10, 6):
integration error 0.0054, 0.0046 m/s at the check, held for ``HOLD`` = 0.5 s.

Sampling: the simulator steps at 0.2 ms and the controller runs at 5 kHz; at 1 ms / 1 kHz
the thesis's gains were unstable in sampled feedback on the light foot and ankle links.

Swing feet between knots: φ ≥ 0 at knots only left the nominal's swing corners (the cubic
interpolation the controller tracks) 1–4 mm below the ground before each touchdown, and
the second step landed ~70 ms early. The gait now has φ ≥ 0 also at every collocation
point (``biped3d_walk.add_guards(midpoints=True)``). Measured with it (script sweep of
design_lqr + run_closed_loop, seed-0 gaits):

- quick gait, two steps, R = 1: +8.15 % → +0.15 %, no unplanned contact;
- quick gait, four steps: R = 0.1, 0.3, 0.5, 1, 3 gave +2.0, +9.1, +536, +449, +509 %
  (from R = 0.5 on the swing feet touch down early and the stance errors blow up);
  R = 0.1 with no unplanned contact;
- full gait, four steps: R = 0.1 **+1.03 %**, no unplanned contact, lowest pelvis
  0.947 m; R = 0.2 +10.5 %; quick gait, one step, R = 0.1: −0.53 %.

The halt is solved with the same guards: from the new gait's mid-swing, with knot guards
only, its pelvis still moved at 0.087 m/s (R = 0.01; 0.096 at R = 0.1) 0.3 s after the
planned stop; with them 0.023 m/s (R = 0.01; 0.135 at R = 0.1).

At R = 1 the swing foot lands 13–18 mm behind its foothold at each touchdown (soft gains
on a light foot) and the errors add up; re-anchoring the plan at each foothold did not
help (docs/control.md).

Checkpoints: the gait and the halt are saved in ``<out>/checkpoints``
(:func:`biped3d_walk.planned_gait`, :func:`biped3d_halt.planned_halt`); with
``--resume`` in a folder holding the checkpoints of biped3d-walk --quick and
biped3d-halt --quick (which plan with the same midpoint guards) both are reloaded, and
the run only designs, executes and pushes.

Status: measured in docs/control.md ("Quaternion bases").
"""
from __future__ import annotations

import gc

import numpy as np

from ..control import (Nominal, QPController, cost_of_transport, design_lqr,
                       run_closed_loop, state_weight)
from ..robots import build_model
from ..robots.biped3d import mirror_maps
from . import biped3d_halt as halt_study
from . import biped3d_walk as walk
from .contract import Study, StudyRun

DT, H, RATE = 0.005, 2e-4, 5000.0
Q_POS, Q_VEL, R_U = 200.0, 1.5, 0.1     # R: module docstring
R_HALT = 0.01                        # the halt: at R = 1 it does not come to rest
PUSH = 10.0                          # N·s
STEPS = 4
QUICK_STEPS = 2                      # the push trials span one step: into the next stance
UNPLANNED = "best"                   # QP: unplanned contacts stuck or released (docstring)
# QP swing-height term (QPOptions.swing_weight): a swing corner below its nominal height
# is pulled back up, so a pushed robot's swing foot does not land early (docstring)
SWING = dict(swing_weight=1.0, swing_gains=(400.0, 40.0), swing_margin=5e-4,
             swing_below=1e-3)
# QP swing-placement term (QPOptions.step_weight): the swing corners' horizontal target
# moved by the capture-point offset Δ = k (v − v₀)_xy √(z₀/g), k = 1.5 forward, 1.25
# backward and 1 across the walking direction, ramped in over the 0.5 s before each
# touchdown (docstring)
STEP = dict(step_weight=1.0, step_gain=1.5, step_gain_back=1.25, step_gain_lateral=1.0,
            step_ramp=0.5)
PUSH_GOAL, QUICK_PUSH_GOAL = 0.96, 0.5   # the thesis's 96 %; 3 quick trials cannot show it
HALT_KNOTS = (10, 6)                 # full halt: (6, 8) re-integrates 3.9 off (docstring)
HOLD = 0.5                           # s of rest appended to the halt's nominal
REST_SPEED = 0.05                    # m/s: "at rest" 0.3 s after the planned stop


def _samples(result):
    """(t, q, v, u, active) of a DIRCON result sampled every DT, each mode's last knot
    included (a mode switch becomes a duplicated knot of the Nominal)."""
    ts, qs, vs, us, act = [], [], [], [], []
    for piece in result.pieces:
        t0, t1 = result.t[piece.knots[0]], result.t[piece.knots[-1]]
        t = np.r_[np.arange(t0, t1, DT), t1]
        Q, V, U = result.interpolate(np.clip(t, t0, t1 - 1e-12))
        Q[-1], V[-1], U[-1] = (result.q[piece.knots[-1]], result.v[piece.knots[-1]],
                               result.u[piece.knots[-1]])
        Q[0], V[0] = result.q[piece.knots[0]], result.v[piece.knots[0]]
        ts.append(t)
        qs.append(Q)
        vs.append(V)
        us.append(U)
        act += [tuple(piece.active)] * len(t)
    return np.concatenate(ts), np.vstack(qs), np.vstack(vs), np.vstack(us), act


def chain(system, gait, steps: int) -> Nominal:
    """``steps`` half-gaits, mirrored on odd steps and moved forward one step each."""
    Mq, Mv = mirror_maps(system)
    Mu = Mv[6:, 6:]
    t, q, v, u, act = _samples(gait)
    d = gait.q[-1, 0] - gait.q[0, 0]
    T = gait.duration
    swap = {n: n.replace("left", "@").replace("right", "left").replace("@", "right")
            for a in act for n in a}
    T_all, Q_all, V_all, U_all, A_all = [], [], [], [], []
    for i in range(steps):
        m = i % 2
        qi = q @ Mq.T if m else q.copy()
        qi[:, 0] += i * d
        T_all.append(t + i * T)
        Q_all.append(qi)
        V_all.append(v @ Mv.T if m else v)
        U_all.append(u @ Mu.T if m else u)
        A_all += [tuple(swap[n] for n in a) if m else a for a in act]
    return Nominal.build(np.concatenate(T_all), np.vstack(Q_all), np.vstack(V_all),
                         np.vstack(U_all), A_all, system=system.name)


def nominal_of(system, result) -> Nominal:
    """The tracking nominal (samples and active sets) of a DIRCON result."""
    t, q, v, u, act = _samples(result)
    return Nominal.build(t, q, v, u, act, system=system.name)


def controller(system, lqr) -> QPController:
    """The study's QP controller (5.19) on ``lqr``: unplanned contacts ``UNPLANNED``, the
    swing-height term ``SWING`` and the swing-placement term ``STEP``."""
    return QPController(system, lqr, unplanned=UNPLANNED, **SWING, **STEP)


def _execute(system, nominal, r=R_U, **kw):
    lqr = design_lqr(system, nominal, state_weight(system, Q_POS, Q_VEL), r)
    res = run_closed_loop(system, controller(system, lqr), nominal, control_rate=RATE,
                          h=H, **kw)
    return lqr, res


def pelvis_impulse(system, q, direction) -> np.ndarray:
    """The generalized impulse of a world-frame impulse at the pelvis origin: the base's
    linear velocity is in the body frame, so it is Rᵀ P on those rows."""
    _, R = system.body_poses(q)
    out = np.zeros(system.nv)
    out[:3] = R[0].T @ (PUSH * np.asarray(direction, float))
    return out


def hold_at_rest(system, nominal: Nominal, duration: float = HOLD) -> Nominal:
    """The nominal followed by ``duration`` s at its last state (a rest pose: v = 0 and
    v̇ = 0 at the halt's last knot, held by its last input in its last mode), so that the
    LQR's cost-to-go at the planned stop is that of holding the pose, not the terminal
    weight Q of a horizon that ends there."""
    if np.abs(nominal.v[-1]).max() > 1e-6:
        raise ValueError(f"hold_at_rest: the nominal ends moving (|v|∞ = "
                         f"{np.abs(nominal.v[-1]).max():.2e}), not at rest")
    t = nominal.t[-1] + np.arange(DT, duration + 1e-9, DT)
    n = len(t)
    return Nominal.build(np.r_[nominal.t, t],
                         np.vstack([nominal.q, np.tile(nominal.q[-1], (n, 1))]),
                         np.vstack([nominal.v, np.zeros((n, system.nv))]),
                         np.vstack([nominal.u, np.tile(nominal.u[-1], (n, 1))]),
                         [tuple(a.names) for a in nominal.active]
                         + [tuple(nominal.active[-1].names)] * n, system=nominal.system)


def _tail(nominal: Nominal, k: int) -> Nominal:
    """The nominal from sample k on (its clock and start state for a later start)."""
    return Nominal.build(nominal.t[k:], nominal.q[k:], nominal.v[k:], nominal.u[k:],
                         [tuple(a.names) for a in nominal.active[k:]],
                         system=nominal.system)


def push_directions(rng: np.random.Generator, trials: int) -> np.ndarray:
    """``trials`` uniformly random unit directions (trials × 3), drawn in order from
    ``rng`` (trial i's direction does not depend on how many are run after it)."""
    out = rng.normal(size=(trials, 3))
    return out / np.linalg.norm(out, axis=1, keepdims=True)


def push_start(nominal, executed, gait) -> tuple:
    """(t_push, tail of the nominal from there, q0, v0 of the unpushed closed loop there,
    span): the push is applied mid-stance (the middle knot of the gait's first mode) and
    the trial runs one half-period T, or to the nominal's end if that comes first."""
    ks = gait.pieces[0].knots
    t_push = float(gait.t[ks[len(ks) // 2]])
    k_nom = int(np.searchsorted(nominal.t, t_push))
    k_sim = int(np.argmin(np.abs(executed.t - nominal.t[k_nom])))
    span = min(gait.duration, float(nominal.t[-1]) - t_push)
    return (t_push, _tail(nominal, k_nom), executed.sim.q[k_sim], executed.sim.v[k_sim],
            span)


def push_trial(system, lqr, start, direction) -> dict:
    """One trial of 5.4.3 from ``start`` (:func:`push_start`): the 10 N·s pelvis impulse
    along ``direction``, the closed loop run for the span; the LQR cost-to-go x̃ᵀS(t)x̃
    one simulator step after the push (the stance contact's impulse resolved) and at the
    span's end (one step later: the same phase of the next, mirrored stance)."""
    _, tail, q0, v0, span = start
    impulse = pelvis_impulse(system, q0, direction)
    res = run_closed_loop(system, controller(system, lqr), tail, control_rate=RATE,
                          h=H, duration=span, q0=q0,
                          v0=v0 + np.linalg.solve(system.mass_matrix(q0), impulse))
    return dict(after=lqr.cost_to_go(res.t[1], res.sim.q[1], res.sim.v[1]),
                later=lqr.cost_to_go(res.t[-1], res.sim.q[-1], res.sim.v[-1]),
                lowest=float(res.sim.q[:, 2].min()), solve_times=res.qp_solve_times(),
                qp_relaxed=int(res.stats["qp_relaxed"].sum()))


def push_trials(ctx, system, lqr, nominal, executed, gait, trials: int,
                indices=None) -> dict:
    """5.4.3: each trial starts from the unpushed closed loop's state mid-stance, takes a
    10 N·s pelvis impulse in a uniformly random 3D direction and runs one half-period;
    ``indices`` (default: all) runs a subset of the ``trials`` directions."""
    start = push_start(nominal, executed, gait)
    t_push, _, _, _, span = start
    if span < gait.duration:
        raise ValueError(f"push_trials: the nominal ends {span:.3f} s after the push, "
                         f"before one step ({gait.duration:.3f} s): chain two steps or more")
    directions = push_directions(ctx.rng, trials)
    indices = np.arange(trials) if indices is None else np.asarray(indices, int)
    rows, times = [], []
    for i in indices:
        r = push_trial(system, lqr, start, directions[i])
        times.append(r.pop("solve_times"))
        rows.append(dict(trial=int(i), dx=directions[i, 0], dy=directions[i, 1],
                         dz=directions[i, 2], **r))
    after = np.array([r["after"] for r in rows])
    later = np.array([r["later"] for r in rows])
    forward = np.array([r["dx"] for r in rows])
    reduced = later < after
    times = np.concatenate(times)
    ctx.convergence("push_trials", [dict(r, reduced=float(red))
                                    for r, red in zip(rows, reduced)])
    goal = QUICK_PUSH_GOAL if ctx.quick else PUSH_GOAL
    out = {"push_trials": len(rows), "push_time_s": t_push, "push_span_s": span,
           "push_median_cost_to_go_after_push": float(np.median(after)),
           "push_median_cost_to_go_after_step": float(np.median(later)),
           "push_fraction_reduced": float(np.mean(reduced)),
           "push_lowest_pelvis_height_m": float(min(r["lowest"] for r in rows)),
           # where the failures are (forward: x > 0.3; backward: x < −0.3)
           "push_failed_forward_fraction": float(np.mean(forward[~reduced] > 0.3))
           if not reduced.all() else 0.0,
           "push_failed_backward_fraction": float(np.mean(forward[~reduced] < -0.3))
           if not reduced.all() else 0.0,
           "push_qp_relaxed_steps": int(sum(r["qp_relaxed"] for r in rows)),
           "push_qp_solve_time_median_s": float(np.median(times)),
           "push_qp_solve_time_p99_s": float(np.percentile(times, 99))}
    for k, v in out.items():
        ctx.metric(k, v)
    ctx.check("push_cost_to_go_reduced", np.mean(reduced) >= goal,
              f"cost-to-go fell over one step in {int(np.sum(reduced))} of {len(rows)} "
              f"pushes (goal {goal:.0%}; thesis: 96%)")
    return out


def run(ctx: StudyRun) -> None:
    system = build_model("biped3d", jit=True)
    knots = walk.QUICK_KNOTS if ctx.quick else walk.KNOTS
    steps = QUICK_STEPS if ctx.quick else STEPS
    halt_knots = halt_study.QUICK_KNOTS if ctx.quick else HALT_KNOTS
    ctx.parameters.update(gait_knots=list(knots), steps=steps, dt=DT, h=H,
                          control_rate_hz=RATE, Q=f"{Q_POS} (q), {Q_VEL} (v)", R=R_U,
                          midpoint_guards=True,
                          R_halt=R_HALT, halt_knots=list(halt_knots),
                          halt_hold_s=HOLD, unplanned_contacts=UNPLANNED,
                          swing_height={k: list(v) if isinstance(v, tuple) else v
                                        for k, v in SWING.items()},
                          swing_placement=STEP,
                          push_N_s=PUSH)
    # the swing corners stay above ground at the collocation points too (docstring);
    # with --resume the gait and the halt an earlier biped3d run checkpointed in the
    # folder are reloaded (biped3d-walk --quick and biped3d-halt --quick save these)
    gait, gait_wall = walk.planned_gait(system, ctx.seed, knots=knots, midpoint_guards=True,
                                        checkpoints=ctx.checkpoint_dir, resume=ctx.resume)
    ctx.check("gait_solved", gait.success, f"walking gait: {gait.status.value}")
    gait.save(ctx.out / "gait")
    # the halt is planned before any LQR design; a (12, 8)-knot halt's IPOPT did not fit
    # in a 6 GB address space after the gait's solve (std::bad_alloc, measured; alone: yes)
    gc.collect()
    halt, halt_wall = halt_study.planned_halt(
        system, gait, ctx.seed + 100, knots=halt_knots, midpoint_guards=True,
        gait_name=walk.checkpoint_name("gait", ctx.seed, knots, True),
        checkpoints=ctx.checkpoint_dir, resume=ctx.resume)
    # the plans that came from the checkpoints (load_or_solve gives them no time)
    ctx.metric("plans_loaded", [name for name, w in (("gait", gait_wall), ("halt", halt_wall))
                                if w is None])
    ctx.check("halt_solved", halt.success, f"halt: {halt.status.value}")
    halt.save(ctx.out / "halt")
    ctx.metric("halt_plan_integration_error", float(halt.check().integration_error))
    nominal = chain(system, gait, steps)
    lqr, res = _execute(system, nominal)
    st = res.qp_solve_times()
    cot_nom = cost_of_transport(system, nominal.t, nominal.q, nominal.v, nominal.u[:-1])
    cot_exe = cost_of_transport(system, res.t, res.sim.q, res.sim.v, res.sim.u)
    err = np.array([lqr.error(t, q, v) for t, q, v in zip(res.t, res.sim.q, res.sim.v)])
    ctx.metric("nominal_cost_of_transport", cot_nom)
    ctx.metric("executed_cost_of_transport", cot_exe)
    ctx.metric("max_position_error", float(np.abs(err[:, :system.nv]).max()))
    ctx.metric("lowest_pelvis_height_m", float(res.sim.q[:, 2].min()))
    ctx.metric("qp_solve_time_median_s", float(np.median(st)))
    ctx.metric("qp_solve_time_p99_s", float(np.percentile(st, 99)))
    ctx.metric("qp_failures", int(res.stats["qp_failed"].sum()))
    ctx.check("pelvis_stays_up", res.sim.q[:, 2].min() > 0.6,
              f"lowest pelvis height {res.sim.q[:, 2].min():.3f} m")
    ctx.check("cost_of_transport_within_4_percent", abs(cot_exe / cot_nom - 1) <= 0.04,
              f"nominal {cot_nom:.4f}, executed {cot_exe:.4f}")
    # the halt, executed from its own start
    hnom = hold_at_rest(system, nominal_of(system, halt))
    t_stop = float(halt.t[-1])
    _, hres = _execute(system, hnom, R_HALT, duration=t_stop + 0.3)
    speed = float(np.linalg.norm(hres.sim.v[-1, :3]))
    ctx.metric("halt_final_speed_mps", speed)
    ctx.metric("halt_max_final_velocity", float(np.abs(hres.sim.v[-1]).max()))
    ctx.metric("halt_lowest_pelvis_height_m", float(hres.sim.q[:, 2].min()))
    ctx.check("halt_comes_to_rest", speed <= REST_SPEED and hres.sim.q[:, 2].min() > 0.6,
              f"pelvis speed {speed:.3f} m/s 0.3 s after the planned stop (rest: ≤ "
              f"{REST_SPEED} m/s)")
    push_trials(ctx, system, lqr, nominal, res, gait, 3 if ctx.quick else 300)


STUDY = Study(name="biped3d-tracked",
              description="3D biped gait and halt executed by QP + constrained LQR, push "
                          "trials (5.4.3)", run=run)
