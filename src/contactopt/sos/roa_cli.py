"""``contactopt roa SPEC.yaml --out DIR``: a region of attraction for a user's polynomial ODE.

Writes the study-style folder of DESIGN.md: ``metrics.json`` with ``rho`` (the largest
certified sublevel value), ``certificate_valid``, ``solve_time_s``; the result and its
certificate (``roa.json``, ``roa.certificate.json`` and their ``.npz``); a plot of
{V < ρ} over the phase portrait; and ``report.html``. Exit status 0 when every check
passed, 1 when one failed, 2 for a bad spec (the message names the problem).
"""
from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from ..errors import ContactOptError, ModelError
from .roa import RoaOptions, lie_derivative, lyapunov_quadratic, roa_for_v, roa_search_v
from .spec import OdeSpec, load_spec


def register(subparsers) -> None:
    """Add the ``roa`` subcommand to the ``contactopt`` parser."""
    p = subparsers.add_parser("roa", help="region of attraction of a polynomial ODE (YAML spec)")
    p.add_argument("spec", help="YAML file: states, dynamics, lyapunov, multiplier_degree")
    p.add_argument("--out", default="runs/roa", help="output folder (default runs/roa)")
    p.add_argument("--quick", action="store_true", help="fewer alternations and samples")
    p.add_argument("--seed", type=int, default=0)
    p.set_defaults(func=run_command)


def run_command(args) -> int:
    """``contactopt roa SPEC.yaml``: certify a region of attraction; returns the exit status.
    ``contactopt roa SPEC.yaml``: certify a region of attraction; returns the exit status."""
    try:
        spec = load_spec(args.spec)
        if spec.lyapunov_degree is None:
            lyapunov_quadratic(spec.dynamics, spec.states)   # fail early on a bad origin
    except ModelError as err:
        print(f"error: {args.spec}: {err}", file=sys.stderr)
        return 2
    from ..studies.contract import StudyRun

    run = StudyRun(study=f"roa:{spec.name}", out=Path(args.out), quick=args.quick, seed=args.seed)
    try:
        estimate(spec, run)
    except ModelError as err:
        print(f"error: {args.spec}: {err}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        run.notes.append("interrupted by the user: results are partial")
        run.write(finished=False)
        return 1
    except ContactOptError as err:
        run.notes.append(f"failed: {err}")
        run.check("solved", False, str(err))
    path = run.write()
    for name, passed in run.checks.items():
        print(f"  [{'ok' if passed else 'FAILED'}] {name}")
    rho = run.metrics.get("rho")
    print(f"roa {spec.name}: rho = {rho}, {'success' if run.success else 'FAILED'}; "
          f"results in {path.parent}")
    return 0 if run.success else 1


def estimate(spec: OdeSpec, run) -> None:
    """Estimate the region, record metrics and checks, save the certificate and the plot."""
    options = RoaOptions(multiplier_degree=spec.multiplier_degree, seed=run.seed, verbose=True,
                         max_alternations=3 if run.quick else 8,
                         samples=5000 if run.quick else 20000,
                         checkpoint_dir=str(run.out / "alternation"))
    run.parameters.update({"states": list(spec.states),
                           "dynamics": [f.to_string(6) for f in spec.dynamics],
                           "lyapunov": "lyapunov equation" if spec.lyapunov_degree is None
                           else f"SOS search, degree {spec.lyapunov_degree}",
                           "multiplier_degree": spec.multiplier_degree})
    if spec.lyapunov_degree is None:
        V, _ = lyapunov_quadratic(spec.dynamics, spec.states)
        result = roa_for_v(spec.states, spec.dynamics, V, options)
    else:
        result = roa_search_v(spec.states, spec.dynamics, spec.lyapunov_degree, options)
    run.metric("rho", result.rho)
    run.metric("rho_upper_bound", result.rho_upper)
    run.metric("certificate_valid", result.certificate_valid)
    run.metric("solve_time_s", result.solve_time_s)
    run.metric("solves", result.solves)
    run.parameters["V"] = result.V.to_string(6)
    run.check("certificate", result.certificate_valid,
              result.report.summary() if result.report is not None else "no level certified")
    run.check("vdot_negative_near_origin", result.vdot_negative_near_origin,
              "Hessian of dV/dt at the origin must be negative definite")
    worst, count = sampled_vdot(result, run.rng, 2000 if run.quick else 20000)
    run.metric("sampled_points_in_region", count)
    run.check("sampled_vdot_negative", count > 0 and worst < 0,
              f"max dV/dt over {count} sampled points of {{V < rho}}: {worst:.3g}")
    result.save(run.out / "roa.json")       # + roa.certificate.json/.npz
    fig = plot_region(spec, result)
    run.figure(fig, "region", f"{{V < {result.rho:.4g}}} over the phase portrait")


def _extent(result, rng) -> np.ndarray:
    """Per-state half-widths of a box containing {V < ρ} (found by sampling)."""
    n = len(result.vars)
    scale = 1.0
    for _ in range(40):
        pts = rng.normal(scale=scale, size=(4000, n))
        inside = result.V.evaluate(pts) < result.rho
        if inside.mean() < 0.2:
            break
        scale *= 2.0
    pts = rng.normal(scale=scale, size=(20000, n))
    inside = pts[result.V.evaluate(pts) < result.rho]
    if inside.shape[0] == 0:
        return np.ones(n)
    return np.abs(inside).max(axis=0) * 1.05 + 1e-9


def sampled_vdot(result, rng, samples: int) -> tuple[float, int]:
    """max V̇ over sampled points of the certified set {V < ρ} minus a tiny ball at 0."""
    if result.rho <= 0:
        return np.inf, 0
    half = _extent(result, rng)
    pts = rng.uniform(-half, half, size=(samples, len(result.vars)))
    keep = (result.V.evaluate(pts) < result.rho) & (np.linalg.norm(pts, axis=1) > 1e-3)
    pts = pts[keep]
    if pts.shape[0] == 0:
        return np.inf, 0
    vdot = lie_derivative(result.V, result.f, result.vars).evaluate(pts)
    return float(vdot.max()), int(pts.shape[0])


def plot_region(spec: OdeSpec, result):
    """{V < ρ} over the phase portrait (first two states; others at 0)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 5))
    n = len(spec.states)
    half = _extent(result, np.random.default_rng(0)) * 1.6 if result.rho > 0 else np.ones(n) * 2
    if n == 1:
        xs = np.linspace(-half[0], half[0], 400)
        ax.plot(xs, spec.dynamics[0].evaluate(xs[:, None]), label=f"d{spec.states[0]}/dt")
        inside = result.V.evaluate(xs[:, None]) < result.rho
        ax.fill_between(xs, 0, 1, where=inside, alpha=0.25, transform=ax.get_xaxis_transform(),
                        label="certified region")
        ax.axhline(0, color="k", lw=0.5)
        ax.set_xlabel(spec.states[0])
        ax.legend()
        return fig
    gx = np.linspace(-half[0], half[0], 200)
    gy = np.linspace(-half[1], half[1], 200)
    X, Y = np.meshgrid(gx, gy)
    pts = np.zeros((X.size, n))
    pts[:, 0], pts[:, 1] = X.ravel(), Y.ravel()
    U = spec.dynamics[0].evaluate(pts).reshape(X.shape)
    W = spec.dynamics[1].evaluate(pts).reshape(X.shape)
    ax.streamplot(gx, gy, U, W, color="0.6", density=1.2, linewidth=0.7)
    Vg = result.V.evaluate(pts).reshape(X.shape)
    if result.rho > 0:
        ax.contourf(X, Y, Vg, levels=[-np.inf, result.rho], colors=["tab:blue"], alpha=0.3)
        ax.contour(X, Y, Vg, levels=[result.rho], colors=["tab:blue"])
    ax.plot(0, 0, "k+")
    ax.set_xlabel(spec.states[0])
    ax.set_ylabel(spec.states[1])
    title = f"certified region {{V < {result.rho:.4g}}}"
    ax.set_title(title + (" (slice: other states = 0)" if n > 2 else ""))
    return fig
