"""contact-scaling: the size of the separable SOS program (Theorem 6.9) against the number
m of potential contacts (6.3.5), on a rimless-wheel family with m = 2 … 8 spokes that may
touch the ground.

For each m the global program (6.22) certifies energy (V fixed, every multiplier a
decision): one flow condition (6.2), m contact conditions (6.11) each with m − 1
multipliers for φ_j ≥ 0 (6.17), and the positivity condition. We report the number and
sizes of the PSD blocks, the decision variables, the build and solve times, whether the
certificate passed the check, and beside them the 2^m contact modes (4^m with sticking
and both sliding directions) a hybrid enumeration would need. The thesis predicts
O(m²) PSD blocks; the fitted exponent of blocks against m is reported.
"""
from __future__ import annotations

import math
import time

import numpy as np

from ..verify.contact import VerifyOptions, verify_global
from .contract import Study, StudyRun
from .rimless_wheel_lyapunov import wheel_form


def run(ctx: StudyRun) -> None:
    import matplotlib.pyplot as plt

    ms = list(range(2, 5)) if ctx.quick else list(range(2, 9))
    options = VerifyOptions(ball_radius=0.3)
    ctx.parameters.update(m=ms, program="global (6.22), V = energy",
                          ball_radius=options.ball_radius)
    rows = []
    for m in ms:
        t0 = time.perf_counter()
        form = wheel_form(m)            # w = 1 − cos θ: better conditioned than cos θ
        form_s = time.perf_counter() - t0
        res = verify_global(form, form.energy, options)
        size = res.size
        rows.append((m, size["psd_blocks"], size["psd_block_max"], size["variables"],
                     res.build_time_s, res.solve_time_s, res.verified))
        for key in ("psd_blocks", "psd_block_max", "psd_block_sizes_sum", "variables"):
            ctx.metric(f"m{m}_{key}", size[key])
        ctx.metric(f"m{m}_form_time_s", form_s)
        ctx.metric(f"m{m}_build_time_s", res.build_time_s)
        ctx.metric(f"m{m}_solve_time_s", res.solve_time_s)
        ctx.metric(f"m{m}_hybrid_modes", 2 ** m)
        ctx.metric(f"m{m}_hybrid_modes_with_friction", 4 ** m)
        ctx.check(f"m{m}_energy_certified", res.verified, res.summary())
    arr = np.array([r[:6] for r in rows], float)
    m, blocks, variables = arr[:, 0], arr[:, 1], arr[:, 3]
    slope_blocks = float(np.polyfit(np.log(m), np.log(blocks), 1)[0])
    slope_vars = float(np.polyfit(np.log(m), np.log(variables), 1)[0])
    ctx.metric("psd_blocks_exponent", slope_blocks)
    ctx.metric("variables_exponent", slope_vars)
    ctx.check("psd_blocks_grow_polynomially", slope_blocks <= 2.5,
              f"blocks ~ m^{slope_blocks:.2f} (thesis: O(m²)); variables ~ m^{slope_vars:.2f}")
    fig, ax = plt.subplots(1, 3, figsize=(14, 3.8))
    ax[0].plot(m, blocks, "o-", label="PSD blocks (separable)")
    ax[0].plot(m, blocks[0] * (m / m[0]) ** 2, "k:", label="∝ m²")
    ax[0].plot(m, 2.0 ** m, "s--", label="hybrid modes 2^m")
    ax[0].plot(m, 4.0 ** m, "^--", label="modes with friction 4^m")
    ax[0].set(yscale="log", xlabel="potential contacts m", title="program size")
    ax[0].legend(fontsize=8)
    ax[1].plot(m, variables, "o-")
    ax[1].set(xlabel="m", ylabel="decision variables", title=f"variables ~ m^{slope_vars:.2f}")
    ax[2].plot(m, arr[:, 5], "o-", label="solve")
    ax[2].plot(m, arr[:, 4], "s-", label="build")
    ax[2].set(xlabel="m", ylabel="s", title="time (Clarabel)")
    ax[2].legend()
    ctx.figure(fig, "contact_scaling", "SDP size and time against the number of potential "
               "contacts, beside the mode count of a hybrid enumeration")
    ctx.notes.append("m: " + ", ".join(f"{int(r[0])}: {int(r[1])} blocks (max {int(r[2])}), "
                                       f"{int(r[3])} variables, {r[5]:.2f} s"
                                       for r in rows))
    if not all(r[6] for r in rows):
        ctx.notes.append("some certificates failed; see the checks")
    ctx.metric("m_values", ms)
    ctx.metric("largest_m_solve_time_s", rows[-1][5] if rows else math.nan)


STUDY = Study(name="contact-scaling", description="SDP size against the number of "
              "potential contacts (6.3.5), separable formulation vs hybrid modes", run=run)
