"""Time-stepping speed (3.7)–(3.13): steps per second and the real-time factor at
h = 1 ms for the five-link biped walking into the ground and for Spring Flamingo.

Each model starts 5 cm above the ground at its nominal pose, moving forward at
0.5 m/s, and runs for 2 s (2000 steps: flight, touchdown impacts, then stance with
sticking and sliding feet and joint limits), passive and under a PD controller holding
the nominal joint angles (a Python callback each step). Medians over repeats. The
native step (fused CasADi step function + Lemke in C, one foreign call per step) is
measured beside the interpreted path (CasADi VM + Lemke called from Python) and the
pure-NumPy Lemke on the same LCPs.

    python bench/sim.py [--repeats N]
"""
from __future__ import annotations

import argparse
import os
import time

import numpy as np

from _table import report
from contactopt.robots import five_link_biped, spring_flamingo
from contactopt.sim import Lemke, TimeStepper

H = 1e-3
DURATION = 2.0


def _scenario(system):
    q0 = system.nominal_q.copy()
    q0[1] += 0.05
    v0 = np.zeros(system.nv)
    v0[0] = 0.5
    act = [system.v_names.index(n) for n in system.actuator_names]
    qn = system.nominal_q[act]

    def pd(t, q, v):
        return 200.0 * (qn - q[act]) - 10.0 * v[act]

    return q0, v0, pd


def _time_run(stepper, q0, v0, controller, repeats):
    times, result = [], None
    for _ in range(repeats):
        start = time.perf_counter()
        result = stepper.simulate(q0, v0, DURATION, controller=controller)
        times.append(time.perf_counter() - start)
    return float(np.median(times)), float(np.min(times)), result


def _lcp_rows(stepper, result, repeats=3):
    """Median time per LCP solve, native and NumPy Lemke, on LCPs of this run."""
    picks = np.flatnonzero(result.active.any(axis=1))[::50][:20]
    problems = []
    for k in picks:
        M, b, _, _ = stepper.step_function(result.q[k], result.q[k], result.v[k],
                                           result.u[k] if result.u.size else None, H, 1 / H)
        problems.append((M.copy(), b.copy()))
    out = {}
    for backend in ("native", "numpy"):
        solver = Lemke(backend)
        times = []
        for _ in range(repeats):
            start = time.perf_counter()
            for M, b in problems:
                solver.solve(M, b)
            times.append((time.perf_counter() - start) / len(problems))
        out[backend] = float(np.median(times))
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args()
    load = os.getloadavg()[0]
    rows = []
    for name, factory in (("five-link-biped", five_link_biped),
                          ("spring-flamingo", spring_flamingo)):
        system = factory()
        q0, v0, pd = _scenario(system)
        start = time.perf_counter()
        native = TimeStepper(system, h=H)
        build = time.perf_counter() - start
        interpreted = TimeStepper(system, h=H, native=False)
        for label, stepper, reps in (("native", native, args.repeats),
                                     ("interpreted", interpreted, max(1, args.repeats // 3))):
            for control, ctrl in (("passive", None), ("pd", pd)):
                elapsed, best, result = _time_run(stepper, q0, v0, ctrl, reps)
                steps = result.n_steps
                rows.append({"model": name, "path": label, "controller": control,
                             "lcp_size": stepper.layout.n, "steps_per_s": steps / elapsed,
                             "real_time_factor": DURATION / elapsed,
                             "best_real_time_factor": DURATION / best,
                             "mean_pivots": float(result.lcp_iterations.mean()),
                             "fallback_steps": int(result.fallback.sum()),
                             "min_gap_m": float(min(system.phi(q).min() for q in result.q)),
                             "build_s": build if label == "native" else None})
        lcp = _lcp_rows(native, result)
        rows.append({"model": name, "path": "lemke-only", "controller": "-",
                     "lcp_size": native.layout.n,
                     "lemke_native_us": 1e6 * lcp["native"],
                     "lemke_numpy_us": 1e6 * lcp["numpy"]})
    columns = ["model", "path", "controller", "lcp_size", "steps_per_s", "real_time_factor",
               "best_real_time_factor", "mean_pivots", "fallback_steps", "min_gap_m", "build_s", "lemke_native_us",
               "lemke_numpy_us"]
    notes = (f"h = {H:g} s, {DURATION:g} s per run, medians of {args.repeats} runs (native) "
             "and of a third as many (interpreted); build_s includes compiling the step "
             "(cached in $CONTACTOPT_CACHE/jit after the first run). Goal: real-time "
             "factor ≥ 10 for the five-link biped. Load average at the start "
             f"{load:.1f} on {os.cpu_count()} cores: on a shared machine the best run is "
             "the better estimate of the code's speed.")
    path = report("sim", rows, columns, notes)
    print(f"written {path}")


if __name__ == "__main__":
    main()
