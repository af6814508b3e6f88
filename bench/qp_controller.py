"""QP solve time per control step of the QP controller (5.19) on the five-link biped.

The scenario: the biped standing in double support (constrained LQR, Q = 100 / 1, R =
0.01 as in 5.4.1) is pushed backward with 4 N·s at the torso and recovers, closed loop in
the time-stepping simulator at 500 Hz. The states the controller saw are replayed, in
order, through a fresh controller on each solver: the same QPs, warm-started step to step.
Times are of the solver call alone ("solve") and of the whole control step ("step":
model terms, QP assembly and solve). A 3D biped model does not exist yet.

    python bench/qp_controller.py
"""
from __future__ import annotations

import time

import numpy as np

from _table import report
from contactopt.control import QPController, design_lqr, run_closed_loop, state_weight
from contactopt.control import static_nominal, touch_down
from contactopt.control.qp_solvers import DaqpBackend, QPSolution
from contactopt.robots import build_model
from contactopt.sim import Disturbance


def double_support(system):
    """Hips ±0.25, knees 0.3, torso upright; height and right hip close both gaps."""
    q, n = system.nominal_q.copy(), system.q_names
    for name, value in (("torso_pitch", 0.0), ("left_hip", -0.25), ("right_hip", 0.25),
                        ("left_knee", 0.3), ("right_knee", 0.3)):
        q[n.index(name)] = value
    return touch_down(system, q, ["left_foot", "right_foot"], ["torso_z", "right_hip"])


class DaqpColdBackend(DaqpBackend):
    """daqp.solve from scratch every step: no workspace, no warm start (for reference)."""

    name = "daqp-cold"

    def solve(self, H, f, A, b, lb, ub) -> QPSolution:
        n, me = len(f), len(b)
        sense = np.r_[np.zeros(n, np.int32), np.full(me, 5, np.int32)]
        bu = np.r_[np.minimum(ub, 1e30), b]
        bl = np.r_[np.maximum(lb, -1e30), b]
        start = time.perf_counter()
        x, _, flag, info = self._daqp.solve(H, f, A.reshape(me, n), bu, bl, sense)
        return QPSolution(np.asarray(x), flag == 1, str(flag), int(info["iterations"]),
                          time.perf_counter() - start)


def main() -> None:
    system = build_model("five-link-biped", jit=True)
    q = double_support(system)
    nominal = static_nominal(system, q, ["left_foot", "right_foot"], duration=3.0,
                             samples=151)
    lqr = design_lqr(system, nominal, state_weight(system, 100.0, 1.0), 0.01)
    push = np.zeros(system.nv)
    push[0] = -4.0
    ctrl = QPController(system, lqr)
    res = run_closed_loop(system, ctrl, nominal, duration=2.5, control_rate=500,
                          disturbances=[Disturbance(0.5, push)])
    k = np.round(np.asarray(ctrl.stats.t) / res.sim.options["h"]).astype(int)
    states = [(res.sim.t[i], res.sim.q[i], res.sim.v[i]) for i in k]
    rows, reference = [], None
    for solver in ("daqp", "osqp", "daqp-cold"):
        c = QPController(system, lqr, solver="daqp" if solver == "daqp-cold" else solver)
        if solver == "daqp-cold":
            c.backend = DaqpColdBackend()
        us = np.array([c(t, qq, vv) for t, qq, vv in states])
        if reference is None:
            reference = us
        solve, step = np.asarray(c.stats.solve_time), np.asarray(c.stats.total_time)
        rows.append({"model": system.name, "solver": solver, "steps": len(us),
                     "vars": system.nu + 4, "eq_rows": 4,
                     "solve_median_ms": 1e3 * np.median(solve),
                     "solve_p99_ms": 1e3 * np.percentile(solve, 99),
                     "step_median_ms": 1e3 * np.median(step),
                     "step_p99_ms": 1e3 * np.percentile(step, 99),
                     "iterations_median": float(np.median(c.stats.iterations)),
                     "failures": int(np.sum(c.stats.failed)),
                     "max_u_diff_vs_daqp": float(np.abs(us - reference).max())})
    err = np.abs(res.position_error())
    report("qp_controller", rows,
           ["model", "solver", "steps", "solve_median_ms", "solve_p99_ms", "step_median_ms",
            "step_p99_ms", "iterations_median", "failures", "max_u_diff_vs_daqp"],
           notes=f"five-link biped standing, -4 N·s push at 0.5 s, 2.5 s at 500 Hz; "
                 f"closed-loop max |q error| {err.max():.3g}, final {err[-1].max():.2g}; "
                 "goal: daqp median solve <= 0.5 ms. No 3D biped model exists yet.")


if __name__ == "__main__":
    main()
