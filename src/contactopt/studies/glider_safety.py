"""glider-safety: a safe set of the perching glider after contact (6.4.3) by (6.26).

The glider of :mod:`contactopt.robots.glider` (a model of the thesis's class, values
chosen there), shifted to the tail-on-wall rest state. Decision recorded here: the exact
trigonometric form of this model (H⁻¹ cleared by det H, the hip spring's raw angle by an
arcsin series) gives conditions of degree 6 already for V of the degree of energy, whose
SDP (17 600 variables, Gram blocks of 116) Clarabel could not solve in minutes on this
machine; the study therefore uses the cubic Taylor form of 6.2.5 (as the thesis does for
the balancing robot), in which 2(1 − c_i) becomes θ_i². A plain Taylor expansion of
H⁻¹(−C) leaves terms such as θ2³θ̇1 in dV/dt that the damping (on θ2 only) cannot
dominate, so every program was infeasible; the form used here is the consistently
truncated Lagrangian (``FormOptions(inertia="constant")``: H(q0), the potential's Taylor
polynomial, exact dampers), whose energy balance is exact. G_O bounds the states to the
range of the expansion. V of the degree of energy (and V = aE + b) is infeasible for this
model (its kinetic energy is small against the potential, so no quadratic level set
separates G_I from ∂G_O); the quartic V is the certificate. Unsafe sets: the nose reaches
the wall; the pull-off force on the spines exceeds its limit (the contact-free pin force
M c̈_x, Taylor-expanded). G_O = ℝ²ⁿ and G_I(ρ) = {θ1² + θ2² + 0.1‖v‖² < ρ}, ρ maximized
by bisection, for V of the degree of energy and for quartic V. The upper
bound on ρ is where G_I(ρ) first meets an unsafe set (local searches); energy_rho is the ρ certified when V
ranges over a E + b only: G_I(ρ) inside an energy sublevel set that is invariant and
misses both unsafe sets.
"""
from __future__ import annotations

import math

import numpy as np
from scipy.optimize import minimize

from ..robots.glider import GliderParams, centre_of_mass_x, nose_gap, perching_glider
from ..sos import Poly
from ..verify.contact import FormOptions, VerifyOptions, polynomial_form, verify_safety
from ..verify.contact.algebra import truncate
from ..verify.contact.polyform import polynomial_of
from ..verify.contact.validation import validate_by_simulation
from .contract import Study, StudyRun

SHAPE = np.diag([1.0, 1.0, 0.1, 0.1])   # ξ = (θ1, θ2, v1, v2), shifted
OPTIONS = FormOptions(mode="taylor", degree=3, inertia="constant")
G_O = np.diag([3.3, 3.3, 0.005, 0.005])  # |θ_i| ≲ 0.55 rad, |v| ≲ 14 rad/s: the Taylor range


def spine_force_numerator(system, form) -> Poly:
    """D·F_x: D = det H times the contact-free pull-off force M c̈_x on the foot."""
    cx = polynomial_of(system, lambda q, v: centre_of_mass_x(system, q)[0], "the centre "
                       "of mass", OPTIONS)
    mass = centre_of_mass_x(system, np.zeros(2))[1]
    cdot = sum((cx.diff(x) * r for x, r in zip(form.pos_vars, form.rates)),
               Poly.constant(0.0, form.vars))
    D = form.denominator
    acc = sum((cdot.diff(x) * r for x, r in zip(form.pos_vars, form.rates)),
              Poly.constant(0.0, form.vars)) * D
    for j, v in enumerate(form.vel_vars):
        acc = acc + cdot.diff(v) * form.drift[j]
    return acc * mass


def unsafe_sets(system, form, p: GliderParams, degree: int = 2):
    """The two unsafe sets, Taylor-truncated to an even ``degree`` (an odd top degree
    cannot be balanced by an SOS multiplier in the S-procedure)."""
    nose = truncate(polynomial_of(system, lambda q, v: nose_gap(system, q), "the nose gap",
                                  OPTIONS), degree)
    force = truncate(spine_force_numerator(system, form), degree)
    return ((("nose on the wall", -nose),),
            (("spine force over the limit", force - p.spine_limit * form.denominator),)), \
        nose, force


def _shape_value(q, v):
    d = q - np.array(GliderParams().rest_angles)
    return d[..., 0] ** 2 + d[..., 1] ** 2 + 0.1 * np.sum(v ** 2, axis=-1)


def rho_upper_bound(form, nose, force, p, rng, starts=40):
    """min over the unsafe sets ∩ A of θ1² + θ2² + 0.1‖v‖² (local searches
    from random starts: an estimate from above of where G_I(ρ) meets them)."""
    f_nose = nose.with_vars(form.vars)
    f_force = force.with_vars(form.vars)
    D = form.denominator.with_vars(form.vars)
    tail = form.phi[0].with_vars(form.vars)
    q0 = np.array(p.rest_angles)

    def x_of(z):
        return form.values(q0 + z[:2], z[2:])

    cons = {"nose": lambda z: -f_nose.evaluate(x_of(z))[0],
            "spine": lambda z: (f_force.evaluate(x_of(z))[0]
                                - p.spine_limit * D.evaluate(x_of(z))[0])}
    best = {}
    for name, g in cons.items():
        vals = []
        for _ in range(starts):
            z0 = np.concatenate([rng.uniform(-1.2, 1.2, 2), rng.uniform(-4, 4, 2)])
            r = minimize(lambda z: float(_shape_value(q0 + z[:2], z[2:])), z0, method="SLSQP",
                         constraints=[{"type": "ineq", "fun": g},
                                      {"type": "ineq",
                                       "fun": lambda z: tail.evaluate(x_of(z))[0]}])
            if r.success and g(r.x) >= -1e-7 and tail.evaluate(x_of(r.x))[0] >= -1e-7:
                vals.append(r.fun)
        best[name] = min(vals) if vals else math.inf
    return min(best.values()), best


def run(ctx: StudyRun) -> None:
    p = GliderParams()
    system = perching_glider(p)
    form = polynomial_form(system, OPTIONS)
    unsafe, nose, force = unsafe_sets(system, form, p)
    rng = ctx.rng
    upper, parts = rho_upper_bound(form, nose, force, p, rng, 10 if ctx.quick else 40)
    ctx.metric("rho_upper_bound", upper)
    ctx.metric("rho_upper_bound_nose", parts["nose"])
    ctx.metric("rho_upper_bound_spine", parts["spine"])
    energy = verify_safety(form, degree=(form.energy, Poly.constant(1.0, form.vars)),
                           shape=SHAPE, unsafe=unsafe, lo=0.005, hi=max(upper, 0.05),
                           G_O=G_O, rel_tol=0.1 if ctx.quick else 0.02)
    energy.save(ctx.out / "certificate_energy")
    ctx.metric("energy_rho", energy.rho)
    ctx.metric("energy_verified", energy.verified)
    ctx.notes.append(f"energy level sets (V = aE + b): {energy.summary()}")
    ctx.parameters.update(**{k: getattr(p, k) for k in p.__dataclass_fields__},
                          tail_length=p.tail_length, shape="2(1-c1) + 2(1-c2) + 0.1|v|^2")
    results = {}
    for degree in (2, 4):
        # --quick, quartic V (five SDPs of 13–22 s CPU each before): lo is solved only when
        # no larger ρ passes (check_lo=False: the same answer); hi is not solved, as it
        # cannot pass: hi ≥ the upper bound, so the closure of G_I(hi) holds the local
        # search's point of an unsafe set in A, where V ≤ 1 and V ≥ 1 + margin would both
        # have to hold; and the bisection stops at a bracket within a factor 2 (rel_tol
        # 0.5). Measured: two SDPs, ρ = 0.0384 certified, 0.0717 refused (rel_tol 0.25
        # went on to 0.0550 with one more). The quadratic V fails at lo: lo first.
        quick_quartic = ctx.quick and degree == 4
        res = verify_safety(form, degree=degree, shape=SHAPE, unsafe=unsafe, lo=0.005,
                            hi=max(upper, 0.05), G_O=G_O, options=VerifyOptions(),
                            rel_tol=(0.5 if degree == 4 else 0.25) if ctx.quick else 0.02,
                            check_lo=not quick_quartic,
                            check_hi=not (quick_quartic and math.isfinite(upper)))
        name = "quadratic" if degree == 2 else "quartic"
        results[name] = res
        res.save(ctx.out / f"certificate_{name}")
        ctx.metric(f"{name}_rho", res.rho)
        ctx.metric(f"{name}_verified", res.verified)
        ctx.metric(f"{name}_solve_time_s", res.solve_time_s)
        ctx.notes.append(f"{name}: {res.summary()}")
    best = results["quartic"]
    ctx.check("quartic_certificate", best.verified, best.summary())
    ctx.check("quartic_rho_below_upper_bound",
              math.isfinite(best.rho) and best.rho <= upper * (1 + 1e-6),
              f"ρ = {best.rho:.4g} ≤ upper bound {upper:.4g} (nan: nothing verified)")
    ctx.metric("rho", best.rho)
    if best.verified:
        _validate(ctx, system, form, best, nose, p)
    _figure(ctx, form, results, nose, force, p)


def _validate(ctx, system, form, res, nose, p):
    rng = ctx.rng
    n = 6 if ctx.quick else 40
    q0 = np.array(p.rest_angles)
    qs, vs = [], []
    while len(qs) < n:
        z = np.concatenate([rng.uniform(-0.6, 0.6, 2), rng.uniform(-2, 2, 2)])
        if _shape_value(q0 + z[:2], z[2:]) < res.rho and system.phi(q0 + z[:2])[0] >= 0:
            qs.append(q0 + z[:2])
            vs.append(z[2:])
    f_nose = nose.with_vars(form.vars)

    def unsafe(Q, Vv):
        return f_nose.evaluate(form.values(Q, Vv)) <= 0

    val = validate_by_simulation(system, form, res.V, np.array(qs), np.array(vs),
                                 duration=1.0 if ctx.quick else 3.0, converge_tol=None,
                                 tol=2e-2, unsafe=unsafe)
    val.save(ctx.out / "simulation")
    ctx.metric("sampled_in_G_I", val.n_inside)
    ctx.metric("sampled_states_inside_that_failed", val.inside_that_failed)
    ctx.check("simulations_stay_safe", val.inside_that_failed == 0,
              f"{val.inside_that_failed} of {val.n_inside} states in G_I(ρ) reached V ≥ 1 "
              "or the nose struck the wall")


def _figure(ctx, form, results, nose, force, p):
    import matplotlib.pyplot as plt

    q0 = np.array(p.rest_angles)
    t1, t2 = np.meshgrid(np.linspace(-1.2, 1.2, 200), np.linspace(-1.2, 1.2, 200))
    Q = q0 + np.column_stack([t1.ravel(), t2.ravel()])
    x = form.values(Q, np.zeros_like(Q))
    bad_adm = form.phi[0].with_vars(form.vars).evaluate(x) < 0
    unsafe = (nose.with_vars(form.vars).evaluate(x) <= 0) | (
        force.with_vars(form.vars).evaluate(x)
        - p.spine_limit * form.denominator.with_vars(form.vars).evaluate(x) >= 0)
    fig, axes = plt.subplots(1, len(results), figsize=(6 * len(results), 4.5), squeeze=False)
    for ax, (name, res) in zip(axes[0], results.items()):
        ax.contourf(t1, t2, unsafe.reshape(t1.shape), levels=[0.5, 1.5], colors=["#bbb"])
        ax.contourf(t1, t2, bad_adm.reshape(t1.shape), levels=[0.5, 1.5], colors=["#e88"])
        if res.V is not None:
            V = res.V.with_vars(form.vars).evaluate(x).reshape(t1.shape)
            ok = (V < 1) & ~bad_adm.reshape(t1.shape)
            ax.contourf(t1, t2, ok.astype(float), levels=[0.5, 1.5], colors=["#69c"])
            ax.contour(t1, t2, V, levels=[1.0], colors="b", linestyles="--")
            g = _shape_value(Q, np.zeros_like(Q)).reshape(t1.shape)
            ax.contour(t1, t2, g, levels=[res.rho], colors="k")
        ax.set(xlabel="θ1 (rad, shifted)", ylabel="θ2 (rad, shifted)",
               title=f"{name} V: ρ = {res.rho:.3g}, velocities zero")
    ctx.figure(fig, "safe_set_slice", "Figure 6-4b analogue: unsafe set (gray), inadmissible "
               "(red), verified invariant set V < 1 (blue), G_I(ρ) (black)")


STUDY = Study(name="glider-safety", description="perching glider after contact (6.4.3): "
              "safe set against nose strike and spine overload by (6.26)", run=run)
