"""sim-impacts: Routh's method on the two cases of Figure 3-1 (3.2.1), and 3.2.2.

A planar rigid body (m = 1 kg, I = 0.1 kg·m²) strikes the ground at a point r from its
centre of mass while sliding backward (J_T v < 0). In contact-velocity coordinates
c = (J_N v, J_T v) = c₋ + W Λ with W_NN = 1/m + r_x²/I, W_TT = 1/m + r_z²/I,
W_NT = −r_x r_z/I, and the path has closed-form kinks:

(a) slip along Λ' = (1, μ) until c_T = 0 at s₁ = −c_T/(W_NT + μ W_TT); the sticking
    impulse k = −W_NT/W_TT lies in the cone, so it sticks until c_N = 0;
(b) the sticking impulse lies outside the cone (|k| > μ): the slip reverses and the path
    follows Λ' = (1, −μ) until c_N = 0.

Both are checked against these hand-derived impulses, the frictionless case against
(3.2)–(3.3), and a two-corner landing shows that sequential and simultaneous resolution
(3.2.2) give different outcome sets.
"""
from __future__ import annotations

import numpy as np

from ..model import ContactSystem, KinematicTree, PointContact
from ..sim.impact import inelastic_impact, routh_impact, simultaneous_impact
from .contract import Study, StudyRun

MASS, INERTIA = 1.0, 0.1
C0 = (-1.0, -0.5)     # (c_N, c_T) before the impact
CASES = {"a": {"r": (0.2, -0.3), "mu": 0.6, "title": "(a) sliding, then sticking"},
         "b": {"r": (0.5, -0.5), "mu": 0.3, "title": "(b) slip reversal"}}


def body(r, mu, inertia=INERTIA) -> ContactSystem:
    """A planar body with one contact point at ``r`` (body frame) for the impact cases."""
    tree = KinematicTree("planar", name="impacting-body")
    tree.add_floating_base("body", mass=MASS, inertia=inertia)
    return ContactSystem(tree, [PointContact("tip", "body", (r[0], 0, r[1]), mu=mu)],
                         name="impacting-body")


def hand_derived(r, mu):
    """(Λ_N, Λ_T, phases) of the piecewise-linear path, from the formulas above."""
    rx, rz = r
    WNN, WNT, WTT = 1 / MASS + rx ** 2 / INERTIA, -rx * rz / INERTIA, 1 / MASS + rz ** 2 / INERTIA
    cN, cT = C0
    s1 = -cT / (WNT + mu * WTT)
    cN1 = cN + s1 * (WNN + mu * WNT)
    k = -WNT / WTT
    if abs(k) <= mu:
        s2 = -cN1 / (WNN + k * WNT)
        return s1 + s2, mu * s1 + k * s2, ("0:slip-", "0:stick")
    s2 = -cN1 / (WNN - mu * WNT)
    return s1 + s2, mu * (s1 - s2), ("0:slip-", "0:slip+")


def _velocity(r):
    cN, cT = C0
    return np.array([cT, cN, 0.0])     # pure translation: c_N = v_z, c_T = v_x


def _plot_case(ax, system, out, mu, title):
    q = np.zeros(3)
    J = np.vstack([system.J_n(q), system.J_t(q)])
    W = J @ np.linalg.inv(system.mass_matrix(q)) @ J.T
    c = out.path.c
    ax.axhline(0, color="k", lw=0.6)
    ax.axvline(0, color="k", lw=0.6)
    scale = 0.35
    for sign, style in ((1, "-"), (-1, "-")):
        ray = W @ np.array([1.0, sign * mu])
        ray = scale * ray / np.linalg.norm(ray)
        ax.annotate("", xy=(c[0, 1] + ray[1], c[0, 0] + ray[0]), xytext=(c[0, 1], c[0, 0]),
                    arrowprops=dict(arrowstyle="->", lw=1.5, ls=style))
    ax.plot(c[:, 1], c[:, 0], "o:", color="C0", label="v(s): contact velocity path")
    ax.plot(*c[0, ::-1], "s", color="C3", label="v₋")
    ax.plot(*c[-1, ::-1], "*", ms=12, color="C2", label="v₊")
    for (cn, ct), phase in zip(c[:-1], out.path.phases):
        ax.annotate(phase.split(":")[1], (ct, cn), textcoords="offset points", xytext=(6, -12),
                    fontsize=8)
    ax.set(xlabel="J_T v", ylabel="J_N v", title=title)
    ax.legend(fontsize=8, loc="lower right")
    ax.set_aspect("equal", adjustable="datalim")


def run(ctx: StudyRun) -> None:
    import matplotlib.pyplot as plt

    ctx.parameters.update(mass=MASS, inertia=INERTIA, c_minus=C0,
                          cases={k: {"r": v["r"], "mu": v["mu"]} for k, v in CASES.items()})
    fig, axes = plt.subplots(1, 2, figsize=(12, 5))
    for ax, (name, case) in zip(axes, CASES.items()):
        system = body(case["r"], case["mu"])
        out = routh_impact(system, np.zeros(3), _velocity(case["r"]), "tip")
        lam_n, lam_t, phases = hand_derived(case["r"], case["mu"])
        ctx.metric(f"case_{name}_impulse_n", out.impulse_n[0])
        ctx.metric(f"case_{name}_impulse_n_hand", lam_n)
        ctx.metric(f"case_{name}_impulse_t", out.impulse_t[0])
        ctx.metric(f"case_{name}_impulse_t_hand", lam_t)
        ctx.metric(f"case_{name}_phases", " → ".join(out.path.phases))
        err = max(abs(out.impulse_n[0] - lam_n), abs(out.impulse_t[0] - lam_t))
        ctx.check(f"case_{name}_matches_hand_derivation",
                  err <= 1e-12 and out.path.phases == phases,
                  f"impulse error {err:.1e}; phases {out.path.phases} (expected {phases})")
        end = out.path.velocity
        ctx.check(f"case_{name}_terminates_at_zero_normal_velocity", abs(end[0]) <= 1e-12,
                  f"final J_N v = {end[0]:.1e}")
        _plot_case(ax, system, out, case["mu"], case["title"])
    ctx.check("case_a_sticks", abs(ctx.metrics["case_a_impulse_t"]) > 0
              and abs(routh_impact(body(CASES["a"]["r"], CASES["a"]["mu"]), np.zeros(3),
                                   _velocity(CASES["a"]["r"]), 0).path.velocity[1]) <= 1e-12,
              "final J_T v = 0")
    ctx.figure(fig, "routh_paths", "Routh's method in contact-velocity space (Figure 3-1)")

    # frictionless: Routh reduces to (3.2)–(3.3)
    system = body(CASES["a"]["r"], 0.0)
    v = np.array([0.4, -1.0, 0.5])
    a = routh_impact(system, np.zeros(3), v, 0)
    b = inelastic_impact(system, np.zeros(3), v, 0)
    diff = np.abs(a.v_plus - b.v_plus).max()
    ctx.metric("frictionless_difference_from_3_3", diff)
    ctx.check("frictionless_reduces_to_3_2_3_3", diff <= 1e-12, f"max |Δv₊| = {diff:.1e}")

    # simultaneous impacts (3.2.2): a box landing flat on two corners
    tree = KinematicTree("planar", name="box")
    tree.add_floating_base("box", mass=1.0, inertia=0.02)
    box = ContactSystem(tree, [PointContact("left", "box", (-0.1, 0, -0.1), mu=0.0),
                               PointContact("right", "box", (0.1, 0, -0.1), mu=0.0)])
    v = np.array([0.0, -1.0, 0.0])
    seq = simultaneous_impact(box, np.zeros(3), v, [0, 1], mode="sequential")
    sim = simultaneous_impact(box, np.zeros(3), v, [0, 1], mode="simultaneous", samples=8)
    ctx.metric("two_corner_sequential_outcomes", len(seq.outcomes))
    ctx.metric("two_corner_simultaneous_outcomes", len(sim.outcomes))
    ok = all((box.J_n(np.zeros(3)) @ o.v_plus >= -1e-9).all()
             for o in seq.outcomes + sim.outcomes)
    ctx.check("simultaneous_outcomes_consistent", ok and not seq.unique,
              "every outcome leaves both corners with J_N v ≥ 0; sequential order matters")
    fig, ax = plt.subplots(figsize=(6, 4))
    w = [float(o.resolution.split("[")[1].split(",")[0]) for o in sim.outcomes]
    ax.plot(w, [o.v_plus[2] for o in sim.outcomes], "o-", label="simultaneous, weight on left")
    for o in seq.outcomes:
        ax.axhline(o.v_plus[2], ls="--", color="C3", lw=0.8)
    ax.plot([], [], "--", color="C3", label="sequential (either order)")
    ax.set(xlabel="weight of the left corner in Λ'_N", ylabel="ω after impact (rad/s)",
           title="a box landing flat on two corners")
    ax.legend()
    ctx.figure(fig, "simultaneous", "the set of outcomes of a simultaneous impact (3.2.2)")


STUDY = Study(name="sim-impacts",
              description="Routh's method on the cases of Figure 3-1; simultaneous impacts",
              run=run)
