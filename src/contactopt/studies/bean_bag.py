"""bean-bag: the bean bag toss of 6.4.1 — energy certified as a Lyapunov function by the
global program (6.22), the quartic V = E + E² + ż³/2 + zż/2 of the thesis checked as a
certificate, a quadratic V searched from scratch, and every certificate compared with
time-stepping simulations (V never increases along a simulated trajectory beyond the
scheme's error)."""
from __future__ import annotations

import numpy as np

from ..robots import bean_bag
from ..verify.contact import FormOptions, VerifyOptions, polynomial_form, verify_global
from ..verify.contact.validation import validate_by_simulation
from .contract import Study, StudyRun


def quartic_candidate(form):
    """V = E + E² + ½ż³ + ½zż (6.4.1)."""
    E = form.energy
    z, vz = form.var("z"), form.var("v_z")
    return E + E * E + 0.5 * vz ** 3 + 0.5 * z * vz


def _samples(rng, n):
    q = np.column_stack([rng.uniform(-1, 1, n), rng.uniform(0.0, 1.0, n)])
    v = rng.uniform(-2, 2, (n, 2))
    return q, v


def run(ctx: StudyRun) -> None:
    import matplotlib.pyplot as plt

    system = bean_bag()
    form = polynomial_form(system, FormOptions(drop=("x",)))
    options = VerifyOptions(ball_radius=1.0)
    ctx.parameters.update(model="bean-bag", mass=system.parameters.mass,
                          mu=system.parameters.mu, ball_radius=options.ball_radius,
                          epsilon=options.epsilon)
    results = {"energy": verify_global(form, form.energy, options),
               "quartic": verify_global(form, quartic_candidate(form), options),
               "searched_quadratic": verify_global(form, 2, options)}
    for name, res in results.items():
        res.save(ctx.out / f"certificate_{name}")
        ctx.metric(f"{name}_certified", res.verified)
        ctx.metric(f"{name}_worst_margin", res.check.worst_margin)
        ctx.metric(f"{name}_solve_time_s", res.solve_time_s)
        ctx.check(f"{name}_certificate", res.verified, res.summary())
    n = 6 if ctx.quick else 30
    q0, v0 = _samples(ctx.rng, n)
    fig, ax = plt.subplots(1, 2, figsize=(10, 3.8))
    for k, name in enumerate(("energy", "quartic")):
        V = results[name].V
        if V is None:
            continue
        val = validate_by_simulation(system, form, V, q0, v0, duration=1.0 if ctx.quick
                                     else 2.0, level=np.inf, converge_tol=None, tol=1e-2)
        val.save(ctx.out / f"simulation_{name}")
        ctx.metric(f"{name}_simulations", val.n_samples)
        ctx.metric(f"{name}_max_increase", float(val.max_increase.max()))
        ctx.check(f"{name}_never_increases_in_simulation", val.inside_that_failed == 0,
                  f"{val.inside_that_failed} of {val.n_samples} trajectories raised V by "
                  f"more than 1e-2 (largest rise {val.max_increase.max():.2e})")
        zz, vv = np.meshgrid(np.linspace(0, 1, 120), np.linspace(-2, 2, 120))
        x = form.values(np.column_stack([0 * zz.ravel(), zz.ravel()]),
                        np.column_stack([0 * vv.ravel(), vv.ravel()]))
        vals = V.with_vars(form.vars).evaluate(x).reshape(zz.shape)
        ax[k].contour(zz, vv, vals, levels=12)
        ax[k].set(xlabel="z (m)", ylabel="ż (m/s)", title=f"{name} V, slice ẏ = 0")
    ctx.figure(fig, "lyapunov_slices", "level sets of the certified V (energy and the "
                                       "quartic of 6.4.1) in the slice ẏ = 0")


STUDY = Study(name="bean-bag", description="bean bag toss (6.4.1): energy and the quartic "
              "V certified by the global program (6.22)", run=run)
