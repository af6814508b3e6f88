"""Benchmark of contactopt.verify.contact (thesis chapter 6): time per program and per
bilinear alternation, and peak memory, on this machine.

- ``bean_bag_global``: the global program (6.22) certifying energy of the bean bag;
- ``wheel_initialize`` / ``wheel_step_a`` / ``wheel_step_b``: the three SDPs of the
  regional alternation (6.25) for the rimless wheel on two spokes with quadratic V
  (an alternation is step A + step B; thesis: about 90 s with MOSEK, goal here ≤ 5 s);
- ``wheel4_*``: the same for the quartic V (degree-6 contact certificates), full run only;
- ``wheel_m{m}_global``: the energy certificate of the m-contact wheel family (6.3.5).

The wheel's programs use the study's exact reductions (mirror symmetry, λ_T = ±μ,
w = 1 − cos θ; ``rimless_wheel_lyapunov.wheel_options``). Peak memory is the process's
maximum resident set size after each case (ru_maxrss).

- ``balancing_design``: Algorithm 6.1 for the balancing robot (6.4.4) as in the study
  ``balancing-robot-control``: ``--quick`` its quick form (Taylor degree 1, quadratic V,
  linear u; also the default), with ``--balancing-full`` the thesis's (cubic Taylor
  dynamics, quartic V, cubic u); one iteration (ITERATIONA + ITERATIONB) after
  INITIALIZE (goal ≤ 3 min, ≤ 8 GiB), the full form with the study's SDSOS blocks (RELAX).

Writes bench/results/verify.json (``--quick``: verify_quick.json).

    python bench/verify.py [--quick] [--balancing-full]
"""
from __future__ import annotations

import argparse
import resource
import time

from _table import report

from contactopt.robots import bean_bag
from contactopt.studies.rimless_wheel_lyapunov import (initial_sets, wheel_form,
                                                       wheel_options)
from contactopt.verify.contact import FormOptions, VerifyOptions, polynomial_form, verify_global
from contactopt.verify.contact.builder import DECISION, Pieces, program_size
from contactopt.verify.contact.programs import _fixed_from_state, _multiplier_state, _solve


def _peak_gib() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 2 ** 20


def _row(case, built, res, check, build_s, total_s):
    size = program_size(built.prog)
    return {"case": case, "verified": check.verified, "status": res.status.value,
            "build_s": build_s, "solve_s": res.solve_time_s, "total_s": total_s,
            "psd_blocks": size["psd_blocks"], "block_max": size["psd_block_max"],
            "variables": size["variables"], "peak_gib": _peak_gib()}


def _balancing(quick: bool) -> list:
    """Algorithm 6.1 on the balancing robot: INITIALIZE and one iteration."""
    import numpy as np

    from contactopt.sos import SolveOptions
    from contactopt.studies.balancing_robot_control import (KD, KP, MIRROR, RELAX,
                                                            energy_shape, robot_form)
    from contactopt.verify.contact.control import design_controller
    from contactopt.verify.contact.symmetry import reflection

    taylor, dV, du = (1, 2, 1) if quick else (3, 4, 3)
    form = robot_form(taylor)
    u0 = (-KP * form.var("torso") - KD * form.var("v_torso"),)
    opts = VerifyOptions(symmetry=reflection(form, MIRROR), friction="vertices", max_iters=1,
                         u_bound=30.0, boost_up_to=2 if quick else 4,
                         relax=None if quick else RELAX, u_room=1e-3 if quick else 0.05,
                         back_off=None if quick else 0.3,
                         solve=SolveOptions(raise_on_failure=False, time_limit_s=3600))
    t0 = time.perf_counter()
    res = design_controller(form, u0=u0, degree_V=dV, degree_u=du,
                            G_I0=energy_shape(form, 0.5), G_O0=energy_shape(form, 1.4),
                            options=opts)
    total = time.perf_counter() - t0
    init = sum(h["time_s"] for h in res.history if h["step"] == "initialize")
    size = res.size or {}
    return [{"case": f"balancing_design_taylor{taylor}", "verified": res.verified,
             "status": ",".join(h["status"] for h in res.history), "build_s": float("nan"),
             "solve_s": init, "total_s": total, "psd_blocks": size.get("psd_blocks"),
             "block_max": size.get("psd_block_max"), "variables": size.get("variables"),
             "peak_gib": _peak_gib(),
             "iteration_s": total - init if res.history[1:] else float("nan"),
             "trace_G_I": float(np.trace(res.G_I)) if res.G_I is not None else None}]


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--quick", action="store_true")
    parser.add_argument("--balancing-full", action="store_true",
                        help="the thesis-size balancing design (cubic dynamics, quartic V)")
    args = parser.parse_args()
    rows = []
    opts = VerifyOptions()
    form = polynomial_form(bean_bag(), FormOptions(drop=("x",)))
    t0 = time.perf_counter()
    res = verify_global(form, form.energy, opts)
    rows.append({"case": "bean_bag_global", "verified": res.verified, "status": "-",
                 "build_s": res.build_time_s, "solve_s": res.solve_time_s,
                 "total_s": time.perf_counter() - t0, **{k: res.size.get(v) for k, v in
                 (("psd_blocks", "psd_blocks"), ("block_max", "psd_block_max"),
                  ("variables", "variables"))}, "peak_gib": _peak_gib()})
    wheel = wheel_form(2)
    wopts = wheel_options(wheel)
    G_I0, G_O0 = initial_sets()
    for degree, prefix, boost in ((2, "wheel", 0), (4, "wheel4", 2)):
        if degree == 4 and args.quick:
            continue
        common = dict(boost=2, symmetry=wopts.symmetry, friction=wopts.friction,
                      contact_boost=boost)
        t0 = time.perf_counter()
        built, res, check, b = _solve(wheel, Pieces(V=degree, G_O=G_O0, G_I=G_I0, **common),
                                      wopts, "init")
        rows.append(_row(f"{prefix}_initialize", built, res, check, b,
                         time.perf_counter() - t0))
        V = res.value(built.V)
        t0 = time.perf_counter()
        built, res, check, b = _solve(wheel, Pieces(V=V, G_O=G_O0, G_I=DECISION, **common),
                                      wopts, "A")
        rows.append(_row(f"{prefix}_step_a", built, res, check, b, time.perf_counter() - t0))
        fixed = _fixed_from_state(_multiplier_state(built, res))
        t0 = time.perf_counter()
        built, res, check, b = _solve(wheel, Pieces(V=degree, G_O=DECISION, G_I=DECISION,
                                                    fixed=fixed, **common), wopts, "B")
        rows.append(_row(f"{prefix}_step_b", built, res, check, b, time.perf_counter() - t0))
    for m in ((2, 3) if args.quick else (2, 3, 4, 5, 6)):
        f = wheel_form(m)
        t0 = time.perf_counter()
        built, res, check, b = _solve(f, Pieces(V=f.energy, positivity="ball",
                                                ball_radius=0.3, boost=2), opts, f"m{m}")
        rows.append(_row(f"wheel_m{m}_global", built, res, check, b,
                         time.perf_counter() - t0))
    rows += _balancing(args.quick or not args.balancing_full)
    alternation = sum(r["total_s"] for r in rows if r["case"] in ("wheel_step_a",
                                                                  "wheel_step_b"))
    quartic = sum(r["total_s"] for r in rows if r["case"] in ("wheel4_step_a",
                                                              "wheel4_step_b"))
    bal = rows[-1]
    notes = (f"rimless-wheel alternation (step A + step B, quadratic V): {alternation:.1f} s "
             "(goal ≤ 5 s; thesis ≈ 90 s with MOSEK)"
             + (f"; quartic V: {quartic:.1f} s" if quartic else "")
             + f"; balancing robot ({bal['case']}): one iteration {bal['iteration_s']:.1f} s "
             f"after INITIALIZE {bal['solve_s']:.1f} s, peak {bal['peak_gib']:.2f} GiB "
             "(goal ≤ 3 min, ≤ 8 GiB; thesis ≈ 45 min)"
             + "; machine shared with other jobs")
    report("verify_quick" if args.quick else "verify", rows, ["case", "verified", "status", "build_s", "solve_s", "total_s",
                            "psd_blocks", "block_max", "variables", "peak_gib",
                            "iteration_s"], notes)


if __name__ == "__main__":
    main()
