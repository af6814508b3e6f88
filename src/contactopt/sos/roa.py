"""Region-of-attraction estimates for polynomial ODEs ẋ = f(x) with f(0) = 0 (3.4.1–3.4.3).

For a Lyapunov candidate V, the sublevel set {V < ρ} is certified when

    (xᵀx)^k (V − ρ) − λ(x) V̇(x)  is SOS                                      (*)

for some polynomial λ: then V̇ ≠ 0 on {0 < V < ρ}, and since V̇ < 0 near the origin
(checked from the Hessian of V̇ at 0), V̇ < 0 on the whole punctured set, so every sublevel
set below ρ is invariant and attracted to the origin (3.18)–(3.20). ρ enters (*) linearly
for fixed λ; it is found by bisection (6.3.2) where each probe solves (*) in the
strict-feasibility form of 7.3.1.1 (minimize γ with (*) + γ m(x)ᵀm(x) SOS; feasible iff
γ < 0) and is accepted only when its certificate passes the independent ``check()``.

V comes from the linearization (AᵀP + PA = −I, V = xᵀPx) or from a bilinear alternation
(3.4.3) over V of a given degree: step A bisects ρ with V fixed; step B fixes λ, sets
ρ = 1 and minimizes ∫_{B_R} V (the volume proxy of 7.3.1) subject to (*) and
V − ε(xᵀx + (xᵀx)^{d/2}) SOS, both with a fixed margin −ε·m(x)ᵀm(x) so that the next
step starts from an interior point (7.3.1.1).
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Sequence

import numpy as np
import scipy.linalg as sla

from ..bundle import read_bundle, write_bundle
from ..errors import ModelError
from .alternation import AlternationOptions, StepOutcome, alternate, bisect
from .certificate import CheckItem, CertificateReport, SosResult
from .options import CheckOptions, SolveOptions, SolveStatus, _FromDict
from .polynomial import Poly, as_poly, poly_sum, variable
from .program import SosProgram


@dataclass(frozen=True)
class RoaOptions(_FromDict):
    """Degrees, tolerances and sampling of the region-of-attraction estimate."""

    multiplier_degree: int = 2              # degree of λ in (*)
    rel_tol: float = 1e-3                   # bisection tolerance on ρ (relative)
    rho_max: float = 1e3
    ball_radius: float | None = None        # volume proxy radius for the V search
    epsilon: float = 1e-3                   # margins of the V search (interior points)
    max_alternations: int = 8
    alternation_rel_tol: float = 1e-2
    samples: int = 20000
    seed: int = 0
    solve: SolveOptions = field(default_factory=lambda: SolveOptions(raise_on_failure=False))
    checkpoint_dir: str | None = None
    verbose: bool = False


@dataclass(frozen=True)
class RoaResult:
    """ρ (largest certified level), V, its certificate and the independent checks."""

    vars: tuple
    f: tuple
    V: Poly
    rho: float
    rho_upper: float
    certificate: SosResult | None
    report: CertificateReport | None
    vdot_negative_near_origin: bool
    solve_time_s: float
    solves: int
    history: tuple = ()
    multiplier: Poly | None = None
    k: int = 0

    @property
    def certificate_valid(self) -> bool:
        """True when the certificate re-checks, V̇ < 0 near the origin and ρ > 0."""
        return bool(self.certificate is not None and self.report is not None
                    and self.report.valid and self.vdot_negative_near_origin and self.rho > 0)

    def check(self, options: CheckOptions | None = None) -> CertificateReport:
        """Recheck everything from the stored data: the SOS certificate (exactly), that its
        identity is (*) for this V, f and ρ, and that V̇ < 0 near the origin."""
        options = CheckOptions(require_exact=True) if options is None else options
        if self.certificate is None or self.multiplier is None:
            return CertificateReport((CheckItem("roa", "roa", False,
                                                detail="no level was certified"),),
                                     SolveStatus.INFEASIBLE)
        base = self.certificate.check(options)
        vars = self.vars
        xx = poly_sum([variable(v, vars) ** 2 for v in vars])
        expected = xx ** self.k * (self.V - self.rho) - \
            self.multiplier * lie_derivative(self.V, self.f, vars)
        stored = self.certificate.sos_constraints[0].expr.at(self.certificate.x)
        diff = expected - stored
        gap = float(np.abs(diff.const).max()) if diff.nterms else 0.0
        tol = options.residual_tol * (1.0 + float(np.abs(expected.const).max()))
        items = list(base.items) + [
            CheckItem("identity is (*) for V, f, rho", "roa", gap <= tol, gap,
                      detail="" if gap <= tol else f"stored identity differs by {gap:.3g}"),
            CheckItem("dV/dt < 0 near the origin", "roa",
                      vdot_negative_near_origin(vars, self.f, self.V)),
            CheckItem("rho > 0", "roa", self.rho > 0, detail=f"rho = {self.rho:.6g}")]
        return CertificateReport(tuple(items), base.status)

    def save(self, path) -> Path:
        """JSON (ρ, metadata) + NPZ (V, f, λ) + the certificate beside it."""
        from .serialize import _Writer

        path = Path(path).with_suffix(".json")
        w = _Writer()
        meta = {"format": "contactopt.sos.roa/1", "vars": list(self.vars), "rho": self.rho,
                "rho_upper": self.rho_upper, "solve_time_s": self.solve_time_s,
                "solves": self.solves, "k": self.k, "V": w.poly(self.V),
                "f": [w.poly(fi) for fi in self.f], "multiplier": w.poly(self.multiplier),
                "certificate": None}
        if self.certificate is not None:
            cert = self.certificate.save(path.with_name(path.stem + ".certificate.json"))
            meta["certificate"] = cert.name
        return write_bundle(path, meta, w.arrays)

    @staticmethod
    def load(path) -> "RoaResult":
        """Read a result written by :meth:`save`, re-checking its certificate."""
        from .serialize import _Reader

        path = Path(path).with_suffix(".json")
        meta, arrays = read_bundle(path, what="saved region-of-attraction result",
                                   key="format", expected="contactopt.sos.roa/1")
        try:
            r = _Reader(arrays, 0)
            cert = None if meta["certificate"] is None else \
                SosResult.load(path.with_name(meta["certificate"]))
            vars = tuple(str(v) for v in meta["vars"])
            V, f = r.poly(meta["V"]), tuple(r.poly(m) for m in meta["f"])
            result = RoaResult(vars, f, V, float(meta["rho"]), float(meta["rho_upper"]), cert,
                               None, vdot_negative_near_origin(vars, f, V),
                               float(meta["solve_time_s"]), int(meta["solves"]), (),
                               r.poly(meta["multiplier"]), int(meta["k"]))
        except (OSError, KeyError, TypeError, ValueError) as err:
            raise ModelError(f"cannot load {path}: {err}") from err
        return replace(result, report=result.check())


def lie_derivative(V: Poly, f: Sequence[Poly], vars: Sequence[str]) -> Poly:
    """V̇ = ∇V · f."""
    return poly_sum([Poly.constant(0.0, tuple(vars))] +
                    [V.diff(v) * fi for v, fi in zip(vars, f)])


def linearization(f: Sequence[Poly], vars: Sequence[str]) -> np.ndarray:
    """The Jacobian of f at the origin; raises ModelError when f(0) ≠ 0."""
    zero = np.zeros((1, len(vars)))
    f0 = np.array([fi.with_vars(vars).evaluate(zero)[0] for fi in f])
    if np.any(np.abs(f0) > 1e-12):
        raise ModelError(f"the origin is not an equilibrium: f(0) = {f0.tolist()}; shift the "
                         "state so that the equilibrium is at 0")
    return np.array([[fi.with_vars(vars).diff(v).evaluate(zero)[0] for v in vars] for fi in f])


def lyapunov_quadratic(f: Sequence[Poly], vars: Sequence[str]) -> tuple[Poly, np.ndarray]:
    """V = xᵀPx with AᵀP + PA = −I for the linearization A (raises if A is not Hurwitz)."""
    vars = tuple(vars)
    A = linearization(f, vars)
    eig = np.linalg.eigvals(A)
    if np.any(eig.real >= -1e-9):
        raise ModelError(f"the linearization at the origin is not stable (eigenvalues "
                         f"{np.round(eig, 6).tolist()}); no Lyapunov equation AᵀP + PA = −I "
                         "solution exists: a region of attraction needs a stable origin")
    P = sla.solve_continuous_lyapunov(A.T, -np.eye(len(vars)))
    P = 0.5 * (P + P.T)
    x = [variable(v, vars) for v in vars]
    V = Poly.constant(0.0, vars)
    for i in range(len(vars)):
        for j in range(len(vars)):
            V = V + float(P[i, j]) * x[i] * x[j]
    return V, P


def _k_for(V: Poly, vdot: Poly, lam_degree: int) -> int:
    """The power k of xᵀx that balances the degrees in (*)."""
    top = vdot.degree + lam_degree
    k = max(0, int(np.ceil((top - V.degree) / 2)))
    return k


def _roa_program(vars, V, vdot, rho, lam_degree, *, slack: bool, name: str):
    prog = SosProgram(name)
    xx = sum((variable(v, vars) ** 2 for v in vars), Poly.constant(0.0, vars))
    k = _k_for(V, vdot, lam_degree)
    lam = prog.new_free_poly(vars, lam_degree, name="lambda")
    expr = xx ** k * (V - rho) - lam * vdot
    gamma = None
    if slack:
        gamma = prog.new_scalar("gamma")
        prog.add_inequality(gamma + 1.0, name="gamma>=-1")
        prog.minimize(gamma)
    con = prog.add_sos(expr, slack=gamma, name="roa")
    return prog, lam, gamma, con


def certify_level(vars, f, V, rho: float, options: RoaOptions):
    """Solve (*) at level ρ in slack form; returns (certified, SosResult, λ)."""
    vdot = lie_derivative(V, f, vars)
    prog, lam, gamma, _ = _roa_program(vars, V, vdot, rho, options.multiplier_degree,
                                       slack=True, name=f"roa(rho={rho:.6g})")
    res = prog.solve(options.solve)
    ok = res.status in (SolveStatus.SOLVED, SolveStatus.INACCURATE)
    if ok:
        ok = res.value(gamma) < 0 and res.check(CheckOptions(require_exact=True)).valid
    return ok, res, lam


def sampled_rho_upper(vars, f, V, options: RoaOptions, scale: float) -> float:
    """An upper bound on any certifiable ρ: min V over sampled points with V̇ ≥ 0, x ≠ 0."""
    rng = np.random.default_rng(options.seed)
    vdot = lie_derivative(V, f, vars)
    best = np.inf
    for s in (0.3, 1.0, 3.0, 10.0):
        pts = rng.normal(scale=s * scale, size=(options.samples, len(vars)))
        bad = (vdot.evaluate(pts) >= 0) & (np.linalg.norm(pts, axis=1) > 1e-6)
        if np.any(bad):
            best = min(best, float(V.evaluate(pts[bad]).min()))
    return best


def vdot_negative_near_origin(vars, f, V) -> bool:
    """The Hessian of V̇ at 0 is negative definite (so V̇ < 0 on a punctured neighbourhood)."""
    vdot = lie_derivative(V, f, vars)
    zero = np.zeros((1, len(vars)))
    h = np.array([[vdot.diff(a).diff(b).evaluate(zero)[0] for b in vars] for a in vars])
    return bool(np.linalg.eigvalsh(0.5 * (h + h.T))[-1] < 0)


def roa_for_v(vars, f, V, options: RoaOptions | None = None) -> RoaResult:
    """The largest certified ρ for a fixed V, by bisection over certify_level."""
    options = RoaOptions() if options is None else options
    vars, f, V = tuple(vars), tuple(as_poly(fi).with_vars(vars) for fi in f), V.with_vars(vars)
    t0 = time.perf_counter()
    hi = min(sampled_rho_upper(vars, f, V, options, 1.0), options.rho_max)

    def feasible(rho):
        ok, res, lam = certify_level(vars, f, V, rho, options)
        return ok, (res, lam)

    bis = bisect(feasible, 0.0, hi * (1 + 1e-9), rel_tol=options.rel_tol, check_lo=False,
                 verbose=options.verbose)
    res, lam = bis.payload if bis.payload is not None else (None, None)
    k = _k_for(V, lie_derivative(V, f, vars), options.multiplier_degree)
    result = RoaResult(vars, f, V, float(bis.value) if res is not None else 0.0,
                       float(bis.upper), res, None, vdot_negative_near_origin(vars, f, V),
                       time.perf_counter() - t0, bis.evaluations, bis.history,
                       None if res is None else res.value(lam), k)
    return replace(result, report=result.check())


def roa_search_v(vars, f, degree: int, options: RoaOptions | None = None) -> RoaResult:
    """Alternate over V of ``degree`` and the multiplier λ (3.4.3), starting from the
    quadratic of the linearization; the objective is ∫_{B_R} V/ρ (smaller is larger)."""
    options = RoaOptions() if options is None else options
    if degree % 2 or degree < 2:
        raise ModelError(f"a Lyapunov function has even degree >= 2, got degree {degree}")
    vars, f = tuple(vars), tuple(as_poly(fi).with_vars(vars) for fi in f)
    V0, P = lyapunov_quadratic(f, vars)
    first = roa_for_v(vars, f, V0, options)
    if first.certificate is None or first.rho <= 0:
        return first
    radius = options.ball_radius or float(np.sqrt(first.rho / np.linalg.eigvalsh(P)[0]))
    t0 = time.perf_counter()
    best = {"result": first}

    def step_a(state):
        V = _poly_from_state(state, vars)
        out = roa_for_v(vars, f, V, options)
        if out.certificate is None or out.rho <= 0:
            return StepOutcome(state, np.nan, False, "no level of V could be certified")
        best["result"] = out
        lam = out.multiplier
        obj = V.integrate_ball(radius).scalar_value() / out.rho
        return StepOutcome({**_poly_state(V * (1.0 / out.rho), "V"), **_poly_state(lam, "lam")},
                           obj)

    def step_b(state):
        lam = _poly_from_state(state, vars, "lam")
        prog = SosProgram("roa V step")
        V = prog.new_free_poly(vars, degree, min_degree=2, name="V")
        xx = sum((variable(v, vars) ** 2 for v in vars), Poly.constant(0.0, vars))
        margin = Poly.constant(-options.epsilon)     # keep both certificates interior
        prog.add_sos(V - options.epsilon * (xx + xx ** (degree // 2)), slack=margin,
                     name="V positive")
        vdot = lie_derivative(V, f, vars)
        k = _k_for(V, vdot, lam.degree)
        prog.add_sos(xx ** k * (V - 1.0) - lam * vdot, slack=margin, name="roa")
        prog.minimize(V.integrate_ball(radius))
        res = prog.solve(options.solve)
        if res.status not in (SolveStatus.SOLVED, SolveStatus.INACCURATE):
            return StepOutcome(state, np.nan, False, f"V step {res.status.value}")
        Vn = res.value(V).chop()        # solver round-off must not break symmetries
        return StepOutcome({**state, **_poly_state(Vn, "V")},
                           Vn.integrate_ball(radius).scalar_value())

    init = _poly_state(V0 * (1.0 / first.rho), "V")
    init.update(_poly_state(Poly.constant(0.0, vars), "lam"))
    alt = alternate([("A", step_a), ("B", step_b)], init,
                    AlternationOptions(max_iters=options.max_alternations,
                                       rel_tol=options.alternation_rel_tol,
                                       checkpoint_dir=options.checkpoint_dir,
                                       verbose=options.verbose))
    final = best["result"]
    return replace(final, solve_time_s=time.perf_counter() - t0 + first.solve_time_s,
                   history=tuple(r.__dict__ for r in alt.history))


def _poly_state(p: Poly, key: str) -> dict:
    return {f"{key}.exps": p.exps, f"{key}.const": p.const}


def _poly_from_state(state: dict, vars, key: str = "V") -> Poly:
    return Poly(vars, state[f"{key}.exps"], state[f"{key}.const"])
