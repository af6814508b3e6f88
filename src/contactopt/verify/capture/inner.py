"""Inner approximations of the N-step viable-capture basins (7.3.1): barrier functions with
a bang-bang policy u_i = sgn S_i(t, x), by the strict-feasibility alternation of
Algorithm 7.1.

For every I ∈ {−1, 1}^m, on D_I = {I_i S_i ≥ 0} and the level set V = 1 (ρ ≡ 1: V and ρ
only matter through V/ρ),

    γ·m(x)ᵀm(x) + [−∂V/∂t − ∂V/∂x (f + g I) − σ_{I,R}(R² − xᵀx) − q_I (1 − V)
                   − σ_{I,T}(T t − t²) − Σ_i σ_{I,i} I_i S_i]  is SOS          (A)/(B)

with the ball constraint of 7.3.1.1; failed states are those outside the ball (and the
model's unsafe sets ζ_j ≥ 0), so the safety conditions V − 1 − σ_ζ ζ_j (− σ(Tt − t²)) SOS
keep {V < 1} away from them. The shared slack γ (the engine's ``slack=``) certifies
strict feasibility when γ < 0. Step (A) fixes V, S and finds q_I, σ_{I,i}; step (B) fixes
those and finds V, S, σ_{I,R}, σ_{I,T}, bisecting the smallest c* with ∫_E V(0, x) ≤ c*
still strictly feasible (E: the ball B_R or a given ellipsoid ``frame``). Until γ < 0
step (B) just minimizes γ. Balancing (N = 0) uses V = xᵀQx, Q ≻ 0, and is initialized
from LQR (Algorithm 7.1, INITIALIZE) with the level chosen by bisection on step (A).

For N ≥ 1, V_N(t, x) and S_N(t, x) are polynomials in (t, x) ("quadratic in both state
and time with quartic cross terms", 7.3.1.3) and the step condition (7.7) enters by the
three S-procedure constraints of Appendix 7.A (see :mod:`.linkage`).

The certificate of a basin is one final program with V and S fixed (all multipliers free):
its result is saved, re-checked, and the basin is *verified* only when the check passes
and its γ < 0. Alternations that stall or fail keep the last strictly feasible state.
"""
from __future__ import annotations

import itertools
import math
import time
import warnings
from dataclasses import dataclass, field, fields, replace

import numpy as np
import scipy.linalg as sla

from ...errors import ModelError
from ...sos import CheckOptions, Poly, SolveOptions, SosProgram, variable
from ...sos.handles import SosKind
from ...sos.alternation import AlternationOptions, StepOutcome, alternate, bisect
from ...sos.monomials import monomial_basis
from ...sos.options import SolveStatus, _FromDict
from .basin import Basin
from .linkage import GoalOptions, StepLinkage
from .model import TIME_VAR, CaptureModel
from .terms import (ball, checked_sos_poly, coefficients_on, ellipsoid_integral, lie, on_basis,
                    time_interval, tv_basis)


@dataclass(frozen=True)
class InnerOptions(_FromDict):
    radius: float = 1.5              # the ball of 7.3.1.1 (failed states outside it)
    x_degree: int = 2                # degree of V in the state
    time_degree: int = 2             # degree of V_N, S_N in t (N ≥ 1)
    switching_degree: int = 2        # degree of S in the state
    multiplier_degree: int = 2       # q_I, σ_{I,·}
    linkage_degree: int = 2          # degree of the three step conditions of Appendix 7.A
    linkage_products: bool = False   # add σ·g₁g₂ to the two-condition sets of Appendix 7.A
    goal_degree: int = 4             # program (R) (impact models): S-procedure degree
    goal_bisection_evals: int | None = None  # program (R)'s bisection on log κ: solves
                                     # (None: GoalOptions.bisection_evals, 6)
    kind: SosKind = SosKind.SOS      # Gram cone of (A)/(B) and the certificate (not of the
                                     # step condition (7.7) nor (R)): SOS, SDSOS or DSOS
    max_iters: int = 6
    rel_tol: float = 1e-2            # ε of Algorithm 7.1
    bisection_rel_tol: float = 1e-2
    bisection_floor: float = 0.2     # c* is searched in [floor·c, c]
    volume_search: str = "bisection"  # step (B)'s search for c*: "bisection", or "direct":
                                     # first min ∫V with γ ≤ −margin (the c₀ the bisection
                                     # converges to), then its probe at c₀(1 + tol/2)
    reuse_solves: bool = False       # solve each step (A) state / step (B) probe once
                                     # (the level search, the alternation's first step (A)
                                     # and a stalled iteration repeat identical programs)
    certify_fixed_first: bool = False  # the certificate first tries q_I, σ_{I,i} fixed as in
                                     # the step (B) that found V (then all multipliers free)
    margin: float = 1e-6             # γ < −margin counts as strictly feasible
    psd_margin: float = 1e-4         # V − ε xᵀx SOS for balancing
    nonnegative_start: bool = True   # V_N(0, x) ≥ 0 (SOS): ∫V then measures {V < 1}
    init_shrink: float = 0.05        # N ≥ 1 starts from (1 + δ)·V_0 held over [0, T]
    homogeneous: bool = False        # N ≥ 1: V_N(t, x) without terms of degree < 2 in x
    unit_time: bool = False          # N ≥ 1: the programs in τ = t/T ∈ [0, 1] (basin in t)
    warm_time_degree: int | None = None  # N ≥ 1: first the funnel of this degree in t, as start
    warm_options: tuple = ()         # (field, value) pairs (or a dict) that the warm-start
                                     # funnel changes, e.g. {"max_iters": 4}
    lqr_q: tuple | None = None
    lqr_r: tuple | None = None
    frame: tuple | None = None       # rows of M: E = {M ζ : ‖ζ‖ ≤ 1}
    checkpoint_dir: str | None = None
    verbose: bool = False
    solve: SolveOptions = SolveOptions(raise_on_failure=False)
    check: CheckOptions = CheckOptions()


    def __post_init__(self):
        if not isinstance(self.kind, SosKind):
            try:
                object.__setattr__(self, "kind", SosKind(self.kind))
            except ValueError:
                raise ModelError(f"InnerOptions.kind must be one of "
                                 f"{[k.value for k in SosKind]}, got {self.kind!r}") from None
        warm = self.warm_options
        pairs = tuple(sorted(warm.items() if isinstance(warm, dict) else warm,
                             key=lambda kv: kv[0]))
        keys = {k for k, _ in pairs}
        bad = sorted(keys - {f.name for f in fields(self)}
                     | keys & {"warm_options", "warm_time_degree", "time_degree"})
        if bad:
            raise ModelError(f"InnerOptions.warm_options: {bad} are not InnerOptions fields "
                             "that the warm-start funnel can change")
        object.__setattr__(self, "warm_options", pairs)
        if self.volume_search not in ("bisection", "direct"):
            raise ModelError("InnerOptions.volume_search must be 'bisection' or 'direct', "
                             f"got {self.volume_search!r}")


@dataclass
class _Setup:
    """What one inner problem needs: the normalized model, variables, bases, linkage."""

    model: CaptureModel
    vars: tuple
    vbasis: np.ndarray
    sbasis: np.ndarray
    linkage: StepLinkage | None
    options: InnerOptions
    memo: dict = field(default_factory=dict)   # options.reuse_solves: solved programs

    @property
    def timed(self) -> bool:
        return self.linkage is not None

    @property
    def signs(self) -> list:
        return list(itertools.product((-1.0, 1.0), repeat=self.model.m))


# ---- the program (A), (B) and the certificate share one builder -------------------------
def _program(st: _Setup, *, V=None, S=None, q=None, sig=None, bound: float | None = None,
             name: str, certify: bool = False, sigma_margin: float = 0.0,
             min_volume: bool = False, volume_scale: float = 1.0
             ) -> tuple[SosProgram, dict]:
    """Build the program with the given fixed pieces (None: a decision polynomial).
    ``min_volume`` (V free): minimize ∫_E V(0, ·) subject to γ ≤ −margin instead of
    minimizing γ (the smallest c* that step (B)'s bisection can reach), times
    ``volume_scale``."""
    m, o, vars = st.model, st.options, st.vars
    xs = m.states
    prog = SosProgram(name)
    gamma = prog.new_scalar("gamma")
    free = {}
    if V is None:
        V = prog.new_free_poly(vars, 0, basis=st.vbasis, name="V")
        free["V"] = V
    if S is None:
        S = [prog.new_free_poly(vars, 0, basis=st.sbasis, name=f"S{i}") for i in range(m.m)]
        free["S"] = S
    dg = _Degrees.of(st)
    back = Poly.constant(-float(sigma_margin)) if sigma_margin > 0.0 else None
    R = ball(xs, o.radius, vars)
    Tint = time_interval(m.period, vars) if st.timed else None
    qs, sigs = [], []
    for k, I in enumerate(st.signs):
        rate = lie(V, [fi + sum(Ii * col[j] for Ii, col in zip(I, m.g))
                       for j, fi in enumerate(m.f)], xs)
        expr = -rate
        if st.timed:
            expr = expr - V.diff(TIME_VAR)
        expr = expr - sos_multiplier(prog, st, dg.ball, f"sigR{k}", certify, back) * R
        if st.timed:
            expr = expr - sos_multiplier(prog, st, dg.interval, f"sigT{k}", certify,
                                         back) * Tint
        qk = q[k] if q is not None else prog.new_free_poly(
            vars, 0, basis=_half(st, dg.q, full=True), name=f"q{k}")
        expr = expr - qk * (1.0 - V)
        sk = []
        for i, Ii in enumerate(I):
            if sig is not None:
                si = sig[k][i]
                if certify:      # a fixed multiplier is re-checked SOS as well
                    prog.add_sos(si, name=f"sig{k}_{i}.fixed")
            else:
                si = sos_multiplier(prog, st, dg.switch, f"sig{k}_{i}", certify, back)
            expr = expr - si * (Ii * S[i])
            sk.append(si)
        prog.add_sos(expr, slack=gamma, kind=o.kind, name=f"decrease{k}")
        qs.append(qk)
        sigs.append(sk)
    _safety(prog, st, V, gamma, certify, back)
    if st.timed:
        st.linkage.add(prog, V, gamma, certify=certify)
    if "V" in free:
        if not st.timed:
            eps = o.psd_margin
            squares = sum(Poly.monomial(vars, e) for e in 2 * np.eye(len(xs), dtype=int))
            prog.add_sos(V - eps * squares, kind=o.kind, name="V_positive")
        elif o.nonnegative_start:
            prog.add_sos(V.subs({TIME_VAR: 0.0}).with_vars(xs), kind=o.kind,
                         name="V_start_nonnegative")
        if bound is not None:
            prog.add_inequality(bound - _objective(st, V), name="volume_bound")
    if min_volume:
        prog.add_inequality(-float(o.margin) - gamma, name="strictly_feasible")
        prog.minimize(_objective(st, V) * float(volume_scale))
    else:
        prog.minimize(gamma)
    return prog, {"gamma": gamma, "V": V, "S": S, "q": qs, "sig": sigs}


def _safety(prog, st: _Setup, V, gamma, certify: bool = False, back=None) -> None:
    m, o, vars = st.model, st.options, st.vars
    xs = m.states
    unsafe = [-(ball(xs, o.radius, vars))] + [z.with_vars(vars) for z in m.unsafe]
    dg = _Degrees.of(st)
    for j, zeta in enumerate(unsafe):
        expr = V - 1.0
        expr = expr - sos_multiplier(prog, st, (_even(dg.vz - zeta.degree), dg.vt),
                                     f"sigZ{j}", certify, back) * zeta
        if st.timed:
            expr = expr - sos_multiplier(prog, st, (dg.vz, _even(dg.vt - 2)),
                                         f"sigZT{j}", certify, back) * time_interval(m.period, vars)
        prog.add_sos(expr, slack=gamma, kind=o.kind, name=f"safety{j}")


@dataclass(frozen=True)
class _Degrees:
    """Degrees (in the state, in t) of V and of each multiplier, balanced so that every
    monomial of the Gram bases can carry a positive square (strict feasibility needs it)."""

    vz: int
    vt: int
    q: tuple
    ball: tuple
    interval: tuple
    switch: tuple

    @staticmethod
    def of(st: "_Setup") -> "_Degrees":
        n = st.model.n
        vz = int(st.vbasis[:, :n].sum(axis=1).max())
        vt = int(st.vbasis[:, n:].sum(axis=1).max()) if st.timed else 0
        fz = max([p.degree for p in st.model.f] + [p.degree for col in st.model.g for p in col])
        sz = int(st.sbasis[:, :n].sum(axis=1).max())
        top = max(vz - 1 + fz, vz + st.options.multiplier_degree)
        top += top % 2
        return _Degrees(vz, vt, (top - vz, 0), (_even(top - 2), vt), (top, _even(vt - 2)),
                        (_even(top - sz), 0))


def _half(st: "_Setup", degrees: tuple, full: bool = False) -> np.ndarray:
    """Monomials of state degree ≤ dz and time degree ≤ dt (halved for a Gram basis)."""
    dz, dt = degrees
    if not full:
        dz, dt = dz // 2, dt // 2
    if not st.timed:
        return monomial_basis(st.model.n, dz)
    return tv_basis(st.model.n, dz, dt)


def sos_multiplier(prog: SosProgram, st: "_Setup", degrees: tuple, name: str,
                   checked: bool = False, slack: Poly | None = None) -> Poly:
    """An SOS polynomial m(x, t)ᵀ Q m(x, t) whose basis has state degree ≤ dz/2 and time
    degree ≤ dt/2 (the engine's new_sos_poly takes one total degree), tied to its Gram
    matrix by an SOS constraint (re-checked). A constant one is the engine's 1 × 1 Gram
    block in the alternation's steps, a re-checked one in a certificate (``checked``)."""
    half = _half(st, degrees)
    if half.shape[0] == 1 and not checked:
        sigma, _ = prog.new_sos_poly(st.vars, 0, name=name)
        return sigma
    return checked_sos_poly(prog, st.vars, half, name, st.options.kind, slack=slack)


def _even(d) -> int:
    d = max(int(d), 0)
    return d - d % 2


def _objective(st: _Setup, V: Poly) -> Poly:
    V0 = V.subs({TIME_VAR: 0.0}).with_vars(st.model.states) if st.timed else V
    frame = None if st.options.frame is None else np.asarray(st.options.frame, dtype=float)
    return ellipsoid_integral(V0, st.model.states, frame, st.options.radius)


# ---- state <-> polynomials ----------------------------------------------------------------
def _pack(st: _Setup, V: Poly, S: list) -> dict:
    return {"V": coefficients_on(V.with_vars(st.vars), st.vbasis),
            "S": np.stack([coefficients_on(s.with_vars(st.vars), st.sbasis) for s in S])}


def _unpack(st: _Setup, state: dict) -> tuple[Poly, list]:
    V = on_basis(st.vars, st.vbasis, state["V"])
    S = [on_basis(st.vars, st.sbasis, c) for c in np.atleast_2d(state["S"])]
    return V, S


def _solve(prog: SosProgram, st: _Setup):
    """An intermediate solve of the alternation: an inaccurate iterate is acceptable here
    (only the final certificate is trusted, after its check), so its warning is muted."""
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message=".*inaccurate.*", category=RuntimeWarning)
        res = prog.solve(st.options.solve)
    ok = res.status in (SolveStatus.SOLVED, SolveStatus.INACCURATE)
    return res, ok


def _state_key(state: dict) -> tuple:
    return tuple((k, np.asarray(state[k]).shape, np.asarray(state[k], dtype=float).tobytes())
                 for k in ("V", "S"))


def _step_a(st: _Setup, state: dict):
    """Step (A) at ``state`` (solved once per state when ``options.reuse_solves``: the
    programs are deterministic, a repeat would return the same numbers)."""
    if not st.options.reuse_solves:
        return _solve_step_a(st, state)
    key = ("A", _state_key(state))
    if key not in st.memo:
        st.memo[key] = _solve_step_a(st, state)
    return st.memo[key]


def _solve_step_a(st: _Setup, state: dict):
    V, S = _unpack(st, state)
    prog, h = _program(st, V=V, S=S, name="inner.A")
    res, ok = _solve(prog, st)
    if not ok:
        return None, math.inf
    q = [res.value(qk) for qk in h["q"]]
    sig = [[res.value(s) for s in sk] for sk in h["sig"]]
    return (q, sig), float(res.value(h["gamma"]))


def _step_b(st: _Setup, fixed, bound: float | None):
    """Step (B) with the multipliers ``fixed`` (once per (fixed, bound) when
    ``options.reuse_solves``; ``fixed`` then comes from the memo of step (A), whose
    objects stay alive there, so their identity is a key)."""
    if not st.options.reuse_solves:
        return _solve_step_b(st, fixed, bound)
    key = ("B", id(fixed), bound)
    if key not in st.memo:
        st.memo[key] = (_solve_step_b(st, fixed, bound), fixed)
    return st.memo[key][0]


def _min_volume(st: _Setup, fixed, cost: float) -> float:
    """min ∫_E V(0, ·) over step (B)'s program with γ ≤ −margin: every c* below it is not
    strictly feasible with these multipliers (nan when the solve fails). The objective is
    divided by the current ``cost`` (O(1): unscaled, the funnels' ∫V ~ 10⁵ let the solver
    stop at a point 2·10⁻⁶ outside γ ≤ −margin with ∫V 40 % too small). Solved once per
    ``fixed`` when ``options.reuse_solves`` (a stalled iteration repeats it)."""
    key = ("volume", id(fixed), cost)
    if st.options.reuse_solves and key in st.memo:
        return st.memo[key][0]
    q, sig = fixed
    prog, h = _program(st, q=q, sig=sig, name="inner.B.volume", min_volume=True,
                       volume_scale=1.0 / cost)
    res, ok = _solve(prog, st)
    c0 = float(res.value(_objective(st, h["V"]))) if ok else math.nan
    if st.options.reuse_solves:
        st.memo[key] = (c0, fixed)
    return c0


def _direct_search(st: _Setup, fixed, cost: float, feasible):
    """``volume_search="direct"``: the payload of a strictly feasible c* at most
    ``bisection_rel_tol`` above c₀ = :func:`_min_volume` (the bisection's guarantee: a
    feasible c* within the tolerance of an infeasible one), or None when c₀ is within the
    tolerance of the current ``cost`` (stalled, as the bisection would end). The probes
    are the bisection's own programs (min γ with ∫V ≤ c*). When neither c₀(1 + tol/2) nor
    c₀(1 + tol) is strictly feasible (c₀ inaccurate), the bisection runs between the
    current cost and the last infeasible probe."""
    o = st.options
    c0 = _min_volume(st, fixed, cost)
    floor = o.bisection_floor * cost
    c = floor
    if math.isfinite(c0) and c0 > 0.0:
        for factor in (1.0 + 0.5 * o.bisection_rel_tol, 1.0 + o.bisection_rel_tol):
            c = max(c0 * factor, floor)
            if c >= cost:
                return None
            ok, data = feasible(-c)
            if ok:
                return data
    found = bisect(feasible, -cost, -c, rel_tol=o.bisection_rel_tol, check_lo=False,
                   max_evals=12)
    return found.payload


def _solve_step_b(st: _Setup, fixed, bound: float | None):
    q, sig = fixed
    prog, h = _program(st, q=q, sig=sig, bound=bound, name="inner.B")
    res, ok = _solve(prog, st)
    if not ok:
        return None, math.inf, math.inf
    V, S = res.value(h["V"]), [res.value(s) for s in h["S"]]
    return _pack(st, V, S), float(res.value(h["gamma"])), float(res.value(_objective(st, h["V"])))


def _alternation(st: _Setup, initial: dict) -> tuple:
    """Algorithm 7.1's do-while loop on the engine's checkpointed alternation."""
    o = st.options
    memo: dict = {"best": None}

    def step_a(state):
        fixed, gamma = _step_a(st, state)
        if fixed is None:
            return StepOutcome(state, math.nan, False, "step (A) solver failure")
        memo["fixed"], memo["gamma_a"] = fixed, gamma
        V, _ = _unpack(st, state)
        cost = _cost(st, V)
        if gamma < -o.margin:
            memo["best"], memo["best_fixed"] = dict(state), fixed
        return StepOutcome(state, _merit(gamma, cost, o), True, f"gamma {gamma:.3g}")

    def step_b(state):
        fixed = memo["fixed"]
        V, _ = _unpack(st, state)
        cost = _cost(st, V)
        if memo["gamma_a"] >= -o.margin:          # feasibility phase: minimize γ
            new, gamma, c = _step_b(st, fixed, None)
            if new is None:
                return StepOutcome(state, math.nan, False, "step (B) solver failure")
            return StepOutcome(new, _merit(gamma, c, o), True, f"gamma {gamma:.3g}")

        def feasible(t):
            new, gamma, c = _step_b(st, fixed, -t)
            return (new is not None and gamma < -o.margin), (new, gamma, c)

        if o.volume_search == "direct":
            payload = _direct_search(st, fixed, cost, feasible)
        else:
            payload = bisect(feasible, -cost, -o.bisection_floor * cost,
                             rel_tol=o.bisection_rel_tol, check_lo=False,
                             max_evals=12).payload
        if payload is None:
            return StepOutcome(state, _merit(memo["gamma_a"], cost, o), True,
                               "no smaller c* is strictly feasible (stalled)")
        new, gamma, c = payload
        memo["best"], memo["best_fixed"] = dict(new), fixed
        return StepOutcome(new, _merit(gamma, c, o), True, f"c* {c:.4g}, gamma {gamma:.3g}")

    result = alternate([("A", step_a), ("B", step_b)], initial,
                       AlternationOptions(max_iters=o.max_iters, rel_tol=o.rel_tol,
                                          checkpoint_dir=o.checkpoint_dir,
                                          verbose=o.verbose))
    history = tuple((r.iteration, r.step, r.objective, r.ok, r.message) for r in result.history)
    best = memo["best"]
    reason = result.reason
    if best is None:
        return result.state, "never strictly feasible: " + reason, history, None
    if not result.converged:
        reason = f"stopped ({reason}); the last strictly feasible iterate is kept"
    return best, reason, history, memo.get("best_fixed")


def _merit(gamma: float, cost: float, o: InnerOptions) -> float:
    """The alternation's objective: c* once strictly feasible, else 1e6 + γ."""
    return cost if gamma < -o.margin else 1e6 + gamma


def _cost(st: _Setup, V: Poly) -> float:
    return float(_objective(st, V).scalar_value())


# ---- certificate ---------------------------------------------------------------------------
def _certify(st: _Setup, state: dict, kind_steps: int, source: CaptureModel, t0: float,
             message: str, history: tuple, fixed=None) -> Basin:
    """One program with V and S fixed; every multiplier free — or, when that solve is not
    strictly feasible (numerics), with q_I, σ_{I,i} fixed as in the step (B) that found V
    (that one first when ``options.certify_fixed_first``: a smaller program, the same
    conditions, the fixed σ_{I,i} re-checked SOS)."""
    V, S = _unpack(st, state)
    name = f"{st.model.name}.inner{kind_steps}.certificate"
    # the last attempt backs every multiplier off by 1e-4 (its Gram matrix at least
    # 1e-4·I), so that an "inaccurate" solution a little outside the cone still re-checks
    pinned = [{"q": fixed[0], "sig": fixed[1]}] if fixed is not None else []
    first = pinned + [{}] if st.options.certify_fixed_first else [{}] + pinned
    attempts = first + [{"sigma_margin": 1e-4}]
    for extra in attempts:
        prog, h = _program(st, V=V, S=S, name=name, certify=True, **extra)
        res = prog.solve(st.options.solve)
        gamma = float(res.value(h["gamma"]))
        report = res.check(st.options.check)
        ok = report.valid and gamma < 0
        if ok:
            break
    msg = (f"{message}; certificate {'valid' if ok else 'INVALID'} (gamma {gamma:.3g})")
    if not report.valid:
        msg += ": " + report.summary()
    degrees = {"V_x": st.options.x_degree, "V_t": st.options.time_degree if st.timed else 0,
               "S": st.options.switching_degree, "multipliers": st.options.multiplier_degree,
               **({"step_condition": max(st.options.linkage_degree, 2)} if st.timed else {}),
               **({"homogeneous": True} if st.timed and st.options.homogeneous else {}),
               **({"goal_R": st.options.goal_degree}
                  if st.timed and st.linkage.goal is not None else {}),
               "sos_max": max(c.expr.degree for c in res.sos_constraints),
               **({"kind": st.options.kind.value} if st.options.kind is not SosKind.SOS
                  else {})}
    return Basin("inner", kind_steps, st.model.name, st.model.states, source.scale, V, 1.0,
                 st.options.radius, res, report, tuple(S), degrees,
                 time.perf_counter() - t0, msg, history, gamma)


# ---- balancing -----------------------------------------------------------------------------
def lqr_barrier(model: CaptureModel, options: InnerOptions) -> tuple[np.ndarray, np.ndarray]:
    """P of the LQR cost-to-go xᵀPx and the gain direction (INITIALIZE of Algorithm 7.1)."""
    A, B = model.linearization()
    n, m = B.shape
    Q = np.diag(options.lqr_q) if options.lqr_q is not None else np.eye(n)
    Rm = np.diag(options.lqr_r) if options.lqr_r is not None else np.eye(m)
    P = sla.solve_continuous_are(A, B, Q, Rm)
    return 0.5 * (P + P.T), B


def _quadratic(vars, P) -> Poly:
    n = P.shape[0]
    basis = monomial_basis(n, 2, 2)
    coeffs = [P[np.flatnonzero(e)[0], np.flatnonzero(e)[0]] if e.max() == 2 else
              2 * P[np.flatnonzero(e)[0], np.flatnonzero(e)[1]] for e in basis]
    return on_basis(vars, basis, coeffs)


def _pointwise_switching(st: "_Setup", V: Poly) -> list:
    """S_i = −∂V/∂x g_i(x): the input that decreases V most at each state (the thesis's
    −∂V/∂x g(0) of INITIALIZE, kept state-dependent: with g_i depending on x, e.g. the
    vertical-acceleration input of (7.11), the constant-column switching destabilizes the
    capture direction). Monomials outside the switching basis are dropped."""
    out = []
    table = {tuple(e) for e in st.sbasis}
    for col in st.model.g:
        S = -lie(V, col, st.model.states)
        keep = [k for k, e in enumerate(S.exps) if tuple(e) in table]
        out.append(Poly(S.vars, S.exps[keep], S.const[keep]))
    return out


def balancing_inner(model: CaptureModel, options: InnerOptions = InnerOptions()) -> Basin:
    """The 0-step inner approximation and its bang-bang balancing policy (Algorithm 7.1)."""
    t0 = time.perf_counter()
    m = model.normalized()
    xs = m.states
    st = _Setup(m, xs, monomial_basis(m.n, options.x_degree, 2),
                monomial_basis(m.n, options.switching_degree, 1), None, options)
    P, B = lqr_barrier(m, options)
    S0 = _pointwise_switching(st, _quadratic(xs, P))

    def feasible(log_level):
        V = _quadratic(xs, P / math.exp(log_level))
        _, gamma = _step_a(st, _pack(st, V, S0))
        return gamma < -options.margin, V

    top = math.log(float(np.min(np.linalg.eigvalsh(P))) * options.radius ** 2)
    found = None
    for k in range(13):                      # the largest feasible level on a log grid
        ok, V = feasible(top - k)
        if ok:
            found = bisect(feasible, top - k, top - k + 1, rel_tol=0.05, max_evals=4,
                           check_lo=False) if k else None
            if found is None or found.payload is None:
                found = type("Found", (), {"payload": V})
            break
    if found is None or found.payload is None:
        raise ModelError(f"{model.name}: no level of the LQR barrier is strictly feasible for "
                         "(A); try other lqr_q / lqr_r or a larger multiplier_degree")
    state, reason, history, fixed = _alternation(st, _pack(st, found.payload, S0))
    return _certify(st, state, 0, model, t0, reason, history, fixed)


# ---- N steps -------------------------------------------------------------------------------
def stepping_inner(model: CaptureModel, previous: Basin, balancing: Basin,
                   options: InnerOptions = InnerOptions(), start: Basin | None = None) -> Basin:
    """The N-step inner approximation (7.3.1.3) from the (N−1)-step ``previous``,
    initialized with the balancing barrier (scaled by 1 + δ, so that (7.7) holds strictly)
    held constant over [0, T].

    ``options.homogeneous``: V_N(t, x) = xᵀP(t)x (no terms of degree 0 or 1 in x), so
    {V_N(t, ·) < 1} contains the origin at every t and ∫_E V_N(0, ·) = tr(P(0)Σ_E)
    measures its size. With the constant and linear terms free, step (B) can lower ∫V by
    flattening the quadratic part while raising V(t, 0) above 1: the extended models'
    1-step funnels of the fifth and sixth sessions ended with min V_1 = 1.46, 1.25, 1.007
    (variable height, impacts, height + inertia): certified but empty sets.

    ``options.unit_time``: the programs are written in τ = t/T ∈ [0, 1] (the dynamics
    multiplied by T, the interval τ − τ², (7.7) at τ = 1), so that the t^k monomials of
    the bases are O(1) on the step instead of T^k (T⁴ = 0.0081 for T = 0.3 s): the same
    conditions by the chain rule. The certificate is the τ-program's; the basin's V_N and
    S_N are stored in t (V_N(t, x) = V^τ(t/T, x)).

    ``start``: a certified N-step funnel of the same model (in t, e.g. of a lower degree
    in t) tried first, unscaled, as the alternation's initial funnel (a warm start; its
    monomials must lie in this problem's bases). ``options.warm_time_degree`` = d (< the
    degree in t): that funnel is solved first, with the same options at degree d in t
    (changed by ``options.warm_options``, e.g. more iterations than the funnel itself),
    and used as ``start`` when verified (its time counts in ``solve_time_s``)."""
    if previous.kind != "inner" or balancing.kind != "inner":
        raise ModelError("stepping_inner chains inner approximations")
    if start is not None and (start.kind != "inner" or start.steps != previous.steps + 1
                              or start.model != model.name):
        raise ModelError(f"stepping_inner: start must be an inner {previous.steps + 1}-step "
                         f"funnel of {model.name}, got the {start.kind} {start.steps}-step "
                         f"basin of {start.model}")
    t0 = time.perf_counter()
    warm = options.warm_time_degree
    if start is None and warm is not None and warm < options.time_degree:
        first = stepping_inner(model, previous, balancing,
                               replace(options, time_degree=warm, warm_time_degree=None,
                                       **dict(options.warm_options), warm_options=()))
        start = first if first.verified else None
    m = model.normalized()
    if options.unit_time:
        m = _unit_time(m)
    xs = m.states
    vars = xs + (TIME_VAR,)
    goal = GoalOptions(degree=options.goal_degree, solve=options.solve)
    if options.goal_bisection_evals is not None:
        goal = replace(goal, bisection_evals=int(options.goal_bisection_evals))
    linkage = StepLinkage.build(m, previous, options.linkage_degree, options.linkage_products,
                                goal)
    x_min = 2 if options.homogeneous else 0
    st = _Setup(m, vars, tv_basis(m.n, options.x_degree, options.time_degree, x_min),
                tv_basis(m.n, options.switching_degree, options.time_degree), linkage, options)
    state = _initial_funnel(st, [previous, balancing] if previous.steps > 0 else [balancing],
                            start, model.period)
    state, reason, history, fixed = _alternation(st, state)
    if start is not None:
        reason = f"warm start from a {_describe(start)} funnel; {reason}"
    basin = _certify(st, state, previous.steps + 1, model, t0, reason, history, fixed)
    if start is not None:
        basin = replace(basin, degrees={**basin.degrees,
                                        "start_V_t": start.degrees.get("V_t")})
    if not options.unit_time:
        return basin
    to_t = {TIME_VAR: variable(TIME_VAR, vars) * (1.0 / model.period)}
    return replace(basin, value=basin.value.subs(to_t),
                   switching=tuple(s.subs(to_t) for s in basin.switching),
                   degrees={**basin.degrees, "unit_time": True})


def _describe(b: Basin) -> str:
    return f"{b.degrees.get('V_x')} + {b.degrees.get('V_t')} (x + t) certified"


def _unit_time(m: CaptureModel) -> CaptureModel:
    """The model in τ = t/T: dx/dτ = T (f + g u), period 1 (resets and unsafe sets kept)."""
    T = float(m.period)
    return replace(m, f=tuple(p * T for p in m.f),
                   g=tuple(tuple(p * T for p in col) for col in m.g), period=1.0)


def _initial_funnel(st: _Setup, candidates: list, start: Basin | None = None,
                    period: float = 1.0) -> dict:
    """The first strictly feasible of: ``start`` (a certified funnel, unscaled), the
    previous funnel V_{N−1}(t, x), the balancing barrier held over [0, T] (each scaled by
    1 + δ so that (7.7) can hold strictly); else the one with the smallest γ of step (A).
    ``period``: T in seconds (the funnels' t is in seconds, the program's in τ = t/T
    under ``unit_time``)."""
    best, best_gamma = None, math.inf
    if start is not None:
        state = _pack(st, _over(start.value, st, period),
                      [_over(s, st, period) for s in start.switching])
        _, gamma = _step_a(st, state)
        if gamma < -st.options.margin:
            return state
        best, best_gamma = state, gamma
    # with program (R)'s goal κ times thinner than the zero-impact one (impact models),
    # the previous basin shrunk by about κ is tried as well (just above κ (7.7) is tight and
    # step (A) can fail numerically; much above, the smaller set is not invariant)
    goal = st.linkage.goal if st.linkage is not None else None
    shrinks = [1.0] + ([goal.kappa * f for f in (1.1, 1.3, 1.6, 2.0)]
                       if goal is not None and goal.kappa > 1.0 else [])
    for basin, shrink in itertools.product(candidates, shrinks):
        V = _over(basin.value, st, period) * ((1.0 + st.options.init_shrink) * shrink)
        S = [_over(s, st, period) for s in basin.switching]
        try:
            state = _pack(st, V, S)
        except ValueError:
            continue
        _, gamma = _step_a(st, state)
        if gamma < best_gamma:
            best, best_gamma = state, gamma
        if gamma < -st.options.margin:
            break
    if best is None:
        raise ModelError("no initial funnel fits the N-step bases; raise time_degree")
    return best


def _over(p: Poly, st: _Setup, period: float = 1.0) -> Poly:
    """``p`` (over the states, or states and t in seconds) written over (states, t), t in
    the program's time (τ = t/T under ``unit_time``, T = ``period``)."""
    if TIME_VAR not in p.vars:
        p = p.with_vars(st.model.states)
    elif st.options.unit_time:
        p = p.subs({TIME_VAR: variable(TIME_VAR, p.vars) * float(period)})
    return p.with_vars(st.vars)
