"""The Lyapunov conditions of chapter 6 as claims "p ≥ 0 on a basic semialgebraic set".

- the admissible set A (3.6): φ_i(q) ≥ 0 for every contact, and s² + c² = 1;
- the continuous condition (6.2) (with a feedback law u(q, v), (6.27)):
  −D(∂V/∂q̃ · q̃̇) − ∂V/∂v · (drift + actuation u) ≥ 0 on A, where D = det H > 0 (or 1);
- for each contact i, the separable impact/contact condition (6.11) with λ_N,i = 1
  (Theorem 6.9): −∂V/∂v · D H⁻¹(J_N,iᵀ + J_T,iᵀ λ_T,i) ≥ 0 on D_i, the set where
  φ_i = 0 (6.12), J_N,i v ≤ 0 (6.13), (J_T,i v) λ_T,i ≤ 0 (6.14), μ² − λ_T,i² ≥ 0 (6.15),
  (μ² − λ_T,i²)(J_T,i v) = 0 (6.16) and φ_j ≥ 0 for j ≠ i (6.17). In 3D, λ_T,i ∈ ℝ² and
  (6.14)–(6.16) become (6.18)–(6.21).

A :class:`Claim` keeps every set polynomial with a label naming its equation, so an
unverified certificate can say which condition failed. :func:`impose` adds a claim to an
:class:`~contactopt.sos.SosProgram` by the S-procedure (3.22)–(3.24), with multiplier
degrees balanced by the SOS engine unless overridden, extra region constraints (G_O)
and multipliers held fixed (the bilinear alternation of 3.4.3).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Mapping, Sequence

import numpy as np

from ...errors import ModelError
from ...sos import Poly, SosProgram
from ...sos.polynomial import variable
from .algebra import clean
from .polyform import PolynomialForm


@dataclass(frozen=True)
class Claim:
    """``target`` ≥ 0 on {g ≥ 0 for (label, g) in ineqs; h = 0 for (label, h) in eqs}."""

    name: str
    target: Poly
    ineqs: tuple = ()
    eqs: tuple = ()
    contact: int | None = None      # the contact of a condition (6.11), else None
    slip: int = 0                   # λ_T = slip·μ at a friction-cone end (0: λ_T free)

    def with_region(self, region: Sequence[tuple[str, Poly]]) -> "Claim":
        """The same claim restricted further by the given (name, g ≥ 0) constraints."""
        return Claim(self.name, self.target, self.ineqs + tuple(region), self.eqs,
                     self.contact, self.slip)


def lambda_names(form: PolynomialForm, i: int) -> tuple:
    """Names of contact i's tangential-force indeterminates (one planar, two in 3D)."""
    rows = len(form.tangent[i])
    name = form.contact_names[i]
    return (f"lam_t_{name}",) if rows == 1 else tuple(f"lam_t{r + 1}_{name}"
                                                       for r in range(rows))


def admissible(form: PolynomialForm, skip: int | None = None) -> tuple:
    """The inequalities φ_j ≥ 0 of A (3.6) (all j, or all j ≠ ``skip`` as in (6.17))."""
    return tuple((f"phi[{n}] >= 0 (3.6)" if skip is None else f"phi[{n}] >= 0 (6.17)", p)
                 for j, (n, p) in enumerate(zip(form.contact_names, form.phi)) if j != skip)


def trig_equalities(form: PolynomialForm) -> tuple:
    """The s² + c² = 1 equalities of the revolute coordinates, labelled."""
    return tuple((form.circle_label(k), h) for k, h in enumerate(form.equalities))


def lyapunov_rate(form: PolynomialForm, V: Poly, u: Sequence | None = None) -> Poly:
    """D · dV/dt on the contact-free dynamics (6.2), or with feedback u (6.27)."""
    V = V.with_vars(tuple(dict.fromkeys(form.vars + V.vars)))
    pos = sum((V.diff(x) * r for x, r in zip(form.pos_vars, form.rates)),
              Poly.constant(0.0, V.vars))
    total = pos * form.denominator if form.denominator.degree > 0 else \
        pos * float(form.denominator.const.sum())
    for j, vname in enumerate(form.vel_vars):
        dv = V.diff(vname)
        accel = form.drift[j]
        if u is not None:
            for a, ua in enumerate(u):
                accel = accel + form.actuation[j][a] * ua
        total = total + dv * accel
    return total


def flow_claim(form: PolynomialForm, V: Poly, u: Sequence | None = None) -> Claim:
    """(6.2) on A (or (6.27) with a feedback law u): −D dV/dt ≥ 0."""
    name = "flow (6.2)" if u is None else "closed-loop flow (6.27)"
    return Claim(name, -lyapunov_rate(form, V, u), admissible(form), trig_equalities(form))


FRICTION = ("indeterminate", "vertices")


def contact_claims(form: PolynomialForm, V: Poly, i: int,
                   friction: str = "indeterminate") -> list[Claim]:
    """The contact condition (6.11)–(6.17) of contact i as claims.

    ``friction="indeterminate"``: one claim with λ_T an indeterminate in the set
    (6.14)–(6.16) (3D: (6.18)–(6.21)), as in Theorem 6.9. ``"vertices"`` (planar
    contacts): (6.11) is affine in λ_T and, for a fixed state, (6.14)–(6.16) allow
    λ_T = −μ when J_T v > 0, λ_T = μ when J_T v < 0 and all of [−μ, μ] when J_T v = 0, so the
    condition holds iff it holds at λ_T = −μ on {J_T v ≥ 0} and at λ_T = μ on {J_T v ≤ 0}:
    two claims without the indeterminate λ_T, of one degree less (an exact
    reformulation; the SDP blocks shrink from degree 3 to degree 2 monomials for a quartic
    V)."""
    if friction not in FRICTION:
        raise ModelError(f"friction must be one of {FRICTION}, got {friction!r}")
    rows = len(form.tangent[i])
    if friction == "indeterminate" or rows == 0:
        return [contact_claim(form, V, i)]
    if rows != 1:
        raise ModelError(f"contact {form.contact_names[i]} is three-dimensional: the "
                         "friction-cone vertices exist for planar contacts only; use "
                         "friction='indeterminate' ((6.18)-(6.21))")
    cname, mu = form.contact_names[i], float(form.mu[i])
    vars = tuple(dict.fromkeys(form.vars + V.vars))
    V = V.with_vars(vars)
    out = []
    for slip, side in ((-1, 1.0), (1, -1.0)):
        target = Poly.constant(0.0, vars)
        for j, vname in enumerate(form.vel_vars):
            direction = form.normal[i][j] + form.tangent[i][0][j] * (slip * mu)
            target = target - V.diff(vname) * direction
        sign = "+" if side > 0 else "-"
        ineqs = [(f"-J_N v >= 0 at {cname} (6.13)", -form.jn_v[i]),
                 (f"{sign}J_T v >= 0 at {cname} (6.14)-(6.16)", side * form.jt_v[i][0])]
        ineqs += admissible(form, skip=i)
        eqs = [(f"phi[{cname}] = 0 (6.12)", form.phi[i])] + list(trig_equalities(form))
        lam = "-mu" if slip < 0 else "+mu"
        out.append(Claim(f"contact {cname} (6.11), lam_T = {lam}", target, tuple(ineqs),
                         tuple(eqs), i, slip))
    return out


def contact_claim(form: PolynomialForm, V: Poly, i: int) -> Claim:
    """The separable contact condition (6.11)–(6.17) of contact i (3D: (6.18)–(6.21))."""
    cname, mu = form.contact_names[i], float(form.mu[i])
    lam = lambda_names(form, i)
    vars = tuple(dict.fromkeys(form.vars + V.vars + lam))
    lv = [variable(n, vars) for n in lam]
    V = V.with_vars(vars)
    target = Poly.constant(0.0, vars)
    for j, vname in enumerate(form.vel_vars):
        direction = form.normal[i][j]
        for r, lr in enumerate(lv):
            direction = direction + form.tangent[i][r][j] * lr
        target = target - V.diff(vname) * direction
    eqs = [(f"phi[{cname}] = 0 (6.12)", form.phi[i])]
    ineqs = [(f"-J_N v >= 0 at {cname} (6.13)", -form.jn_v[i])]
    if lv:
        cone = mu ** 2 - sum((lr ** 2 for lr in lv), Poly.constant(0.0, vars))
        planar = len(lv) == 1
        for r, (lr, jt) in enumerate(zip(lv, form.jt_v[i])):
            ineqs.append((f"-(J_T v) lam_T >= 0 at {cname} ({'6.14' if planar else '6.18'})",
                          -(jt * lr)))
            eqs.append((f"(mu^2 - |lam_T|^2) J_T v = 0 at {cname} "
                        f"({'6.16' if planar else '6.20'})", cone * jt))
        ineqs.append((f"mu^2 - |lam_T|^2 >= 0 at {cname} ({'6.15' if planar else '6.19'})",
                      cone))
        if not planar:
            j1, j2 = form.jt_v[i][0], form.jt_v[i][1]
            eqs.append((f"lam_T x J_T v = 0 at {cname} (6.21)", lv[0] * j2 - lv[1] * j1))
    ineqs += admissible(form, skip=i)
    return Claim(f"contact {cname} (6.11)", target, tuple(ineqs),
                 tuple(eqs) + trig_equalities(form), i)


def lyapunov_claims(form: PolynomialForm, V: Poly, u: Sequence | None = None,
                    friction: str = "indeterminate") -> list[Claim]:
    """dV ≤ 0 on A by Theorem 6.9: (6.2) and (6.11) for every contact."""
    return [flow_claim(form, V, u)] + [c for i in range(form.m)
                                       for c in contact_claims(form, V, i, friction)]


@dataclass(frozen=True)
class Imposed:
    """A claim in a program: the engine's handle and the multiplier of each labelled set."""

    claim: Claim
    handle: object
    multipliers: dict
    eliminated: tuple = ()       # (equality label, variable, value substituted)
    grams: tuple = ()            # (set label, Gram blocks of its multiplier)
    symmetrized: float = 0.0     # largest R-odd coefficient dropped (relative)


def impose(prog: SosProgram, claim: Claim, *, name: str,
           fixed: Sequence[tuple[Poly, Poly]] = (),
           degrees: int | Mapping[str, int] | None = None, boost: int = 0,
           symmetry=None) -> Imposed:
    """Add ``claim`` to ``prog`` by the S-procedure; ``fixed`` holds (multiplier, g) pairs
    whose product is subtracted with the multiplier held fixed (3.4.3); ``degrees`` is one
    multiplier degree for every set or a mapping label → degree (default: balanced to the
    even degree at or above the target's, raised by ``boost``: give it only when an
    even-degree set such as G_O or a ball can carry the top degree).

    Before the S-procedure, variables fixed by linear equalities are substituted out
    (:func:`eliminate`) and Gram bases are reduced modulo s² + c² = 1
    (:func:`quotient_bounds`), both exact. With a :class:`~.symmetry.Reflection`
    ``symmetry`` under which the claim is invariant, the multipliers are R-invariant or
    mirror pairs (:func:`~.symmetry.impose_symmetric`), so the Gram matrices split."""
    target = clean(claim.target, 1e-12)
    for sigma, g in fixed:
        target = target - sigma * g
    target, claim_ineqs, claim_eqs, eliminated = eliminate(target, claim.ineqs, claim.eqs)
    labels = [label for label, _ in claim.ineqs]
    given = degrees if isinstance(degrees, Mapping) else {}
    unknown = [k for k in given if k not in labels]
    if unknown:
        raise ModelError(f"{claim.name}: multiplier degrees given for unknown sets "
                         f"{unknown}; its sets are {labels}")
    top = target.degree + (target.degree % 2)
    for _, g in claim_ineqs:          # an even-degree set gets at least a constant
        if g.degree % 2 == 0:         # multiplier; an odd one above the top is left out
            top = max(top, g.degree)
    if boost:
        own = claim.target.degree + (claim.target.degree % 2)
        top = max(top, own + 2 * ((boost + 1) // 2))
    ineqs, sig_deg = [], []
    for label, g in claim_ineqs:
        d = given.get(label, degrees if isinstance(degrees, (int, np.integer)) else None)
        d = _balanced(top, g) if d is None else int(d)
        if d is not None:
            ineqs.append((label, g))
            sig_deg.append(d)
    eqs, q_deg = [], []
    for label, h in claim_eqs:
        d = top - max(h.degree, 0)
        if d >= 0:
            eqs.append((label, h))
            q_deg.append(d)
    bounds = quotient_bounds(h for _, h in eqs)
    try:
        if symmetry is not None:
            from .symmetry import impose_symmetric
            done = impose_symmetric(prog, symmetry, name, target, ineqs, sig_deg, eqs,
                                    q_deg, bounds)
            if done is not None:
                handle, mult, grams, err = done
                return Imposed(claim, handle, mult, eliminated, grams, err)
        handle = prog.add_nonnegative_on(target, ineqs=[g for _, g in ineqs],
                                         eqs=[h for _, h in eqs], multiplier_degree=sig_deg,
                                         eq_multiplier_degree=q_deg, name=name,
                                         max_exponent=bounds)
    except ModelError as err:
        raise ModelError(f"{claim.name}: {err}") from err
    mult = {label: s for (label, _), s in zip(ineqs, handle.sigma)}
    grams = tuple((label, (g,)) for (label, _), g in zip(ineqs, handle.sigma_grams))
    return Imposed(claim, handle, mult, eliminated, grams)


def circle_variable(h: Poly) -> str | None:
    """For a circle equality h = a² + b² − 1 (s² + c² = 1) or a² + b² − 2b (s² + w² = 2w,
    w = 1 − c): the variable a (the first one for the former), else None."""
    if h.lin is not None or h.nterms != 3 or h.degree != 2:
        return None
    squares, rest = [], []
    for e, k in zip(h.exps, h.const):
        if e.sum() == 2 and e.max() == 2 and k == 1.0:
            squares.append(int(np.flatnonzero(e)[0]))
        else:
            rest.append((e, k))
    if len(squares) != 2 or len(rest) != 1:
        return None
    e, k = rest[0]
    if e.sum() == 0 and k == -1.0:
        return h.vars[min(squares)]
    if e.sum() == 1 and k == -2.0 and int(np.flatnonzero(e)[0]) in squares:
        return h.vars[[j for j in squares if j != int(np.flatnonzero(e)[0])][0]]
    return None


def quotient_bounds(eqs) -> dict:
    """Gram-basis bounds {s: 1} for every circle equality s² + c² = 1 among ``eqs``:
    lossless, since modulo the ideal every polynomial is congruent to one at most linear in
    s of no higher degree, and the equality's free multiplier absorbs the difference (the
    reduction of 6.2.5 applied to the certificate)."""
    return {a: 1 for a in (circle_variable(h) for h in eqs) if a is not None}


def eliminate(target: Poly, ineqs, eqs):
    """Substitute out the variables fixed by linear equalities: an equality h = a·x + r
    with x in no other term of h (e.g. φ_i = z + r(s, c) = 0, (6.12)) gives x = −r/a,
    substituted into the target and every set; the equality is dropped. Exact: the claim
    on {h = 0} is the substituted claim on the remaining set, with one indeterminate
    fewer for the certificate. Circle equalities and their variables are kept, and so is
    a variable whose value is nonlinear and would raise the target's degree. Returns
    (target, ineqs, eqs, ((label, x, value), ...))."""
    ineqs, eqs, done = list(ineqs), list(eqs), []
    keep = {a for _, h in eqs for a in (circle_variable(h),) if a is not None}
    keep |= {v for _, h in eqs if circle_variable(h) is not None for v in h.vars
             if h.degree_in(v) > 0}
    k = 0
    while k < len(eqs):
        label, h = eqs[k]
        x = None if h.lin is not None or circle_variable(h) is not None else next(
            (v for v in h.vars if v not in keep and _solvable(h, v)), None)
        if x is None:
            k += 1
            continue
        j = h.vars.index(x)
        row = int(np.flatnonzero(h.exps[:, j])[0])
        a = float(h.const[row])
        rest = Poly(h.vars, np.delete(h.exps, row, axis=0), np.delete(h.const, row))
        value = rest * (-1.0 / a)
        def sub(p: Poly, x=x, value=value) -> Poly:
            p = clean(p.subs({x: value}), 1e-12)
            return p.with_vars(tuple(v for v in p.vars if v != x))
        new_target = sub(target)
        if value.degree > 1 and new_target.degree > target.degree:
            # a nonlinear value (a Taylor gap z = −r(θ) of degree 3) multiplies the
            # target's degree: the certificate would grow, not shrink; keep the equality
            keep.add(x)
            continue
        target = new_target
        ineqs = [(lab, sub(g)) for lab, g in ineqs]
        del eqs[k]
        eqs = [(lab, sub(g)) for lab, g in eqs]
        done.append((label, x, value))
        k = 0
    return target, tuple(ineqs), tuple(eqs), tuple(done)


def _solvable(h: Poly, v: str) -> bool:
    """Whether v appears in h only as the linear term a·v with a ≠ 0."""
    j = h.vars.index(v)
    rows = np.flatnonzero(h.exps[:, j])
    return rows.size == 1 and h.exps[rows[0]].sum() == 1 and abs(h.const[rows[0]]) > 1e-12


def _balanced(top: int, g: Poly) -> int | None:
    """The largest even multiplier degree d with d + deg g ≤ top (None: the set cannot be
    used at this degree; leaving it out keeps the condition sufficient)."""
    d = top - max(g.degree, 0)
    if d < 0:
        return None
    return d - d % 2


__all__ = ["Claim", "FRICTION", "Imposed", "admissible", "circle_variable", "contact_claim",
           "contact_claims",
           "eliminate", "flow_claim", "impose", "quotient_bounds",
           "lambda_names", "lyapunov_claims", "lyapunov_rate", "trig_equalities"]
