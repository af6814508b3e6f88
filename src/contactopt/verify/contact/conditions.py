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

    def with_region(self, region: Sequence[tuple[str, Poly]]) -> "Claim":
        return Claim(self.name, self.target, self.ineqs + tuple(region), self.eqs)


def lambda_names(form: PolynomialForm, i: int) -> tuple:
    rows = len(form.tangent[i])
    name = form.contact_names[i]
    return (f"lam_t_{name}",) if rows == 1 else tuple(f"lam_t{r + 1}_{name}"
                                                       for r in range(rows))


def admissible(form: PolynomialForm, skip: int | None = None) -> tuple:
    """The inequalities φ_j ≥ 0 of A (3.6) (all j, or all j ≠ ``skip`` as in (6.17))."""
    return tuple((f"phi[{n}] >= 0 (3.6)" if skip is None else f"phi[{n}] >= 0 (6.17)", p)
                 for j, (n, p) in enumerate(zip(form.contact_names, form.phi)) if j != skip)


def trig_equalities(form: PolynomialForm) -> tuple:
    return tuple((f"{s}^2 + {c}^2 = 1", h) for (_, s, c), h in zip(form.trig, form.equalities))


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
                 tuple(eqs) + trig_equalities(form))


def lyapunov_claims(form: PolynomialForm, V: Poly, u: Sequence | None = None) -> list[Claim]:
    """dV ≤ 0 on A by Theorem 6.9: (6.2) and (6.11) for every contact."""
    return [flow_claim(form, V, u)] + [contact_claim(form, V, i) for i in range(form.m)]


@dataclass(frozen=True)
class Imposed:
    """A claim in a program: the engine's handle and the multiplier of each labelled set."""

    claim: Claim
    handle: object
    multipliers: dict


def impose(prog: SosProgram, claim: Claim, *, name: str,
           fixed: Sequence[tuple[Poly, Poly]] = (),
           degrees: int | Mapping[str, int] | None = None, boost: int = 0) -> Imposed:
    """Add ``claim`` to ``prog`` by the S-procedure; ``fixed`` holds (multiplier, g) pairs
    whose product is subtracted with the multiplier held fixed (3.4.3); ``degrees`` is one
    multiplier degree for every set or a mapping label → degree (default: balanced to the
    even degree at or above the target's, raised by ``boost``: give it only when an
    even-degree set such as G_O or a ball can carry the top degree)."""
    target = clean(claim.target, 1e-12)
    for sigma, g in fixed:
        target = target - sigma * g
    labels = [label for label, _ in claim.ineqs]
    given = degrees if isinstance(degrees, Mapping) else {}
    unknown = [k for k in given if k not in labels]
    if unknown:
        raise ModelError(f"{claim.name}: multiplier degrees given for unknown sets "
                         f"{unknown}; its sets are {labels}")
    top = target.degree + (target.degree % 2)
    for _, g in claim.ineqs:          # an even-degree set gets at least a constant
        if g.degree % 2 == 0:         # multiplier; an odd one above the top is left out
            top = max(top, g.degree)
    if boost:
        own = claim.target.degree + (claim.target.degree % 2)
        top = max(top, own + 2 * ((boost + 1) // 2))
    ineqs, sig_deg = [], []
    for label, g in claim.ineqs:
        d = given.get(label, degrees if isinstance(degrees, (int, np.integer)) else None)
        d = _balanced(top, g) if d is None else int(d)
        if d is not None:
            ineqs.append((label, g))
            sig_deg.append(d)
    eqs, q_deg = [], []
    for label, h in claim.eqs:
        d = top - max(h.degree, 0)
        if d >= 0:
            eqs.append((label, h))
            q_deg.append(d)
    try:
        handle = prog.add_nonnegative_on(target, ineqs=[g for _, g in ineqs],
                                         eqs=[h for _, h in eqs], multiplier_degree=sig_deg,
                                         eq_multiplier_degree=q_deg, name=name)
    except ModelError as err:
        raise ModelError(f"{claim.name}: {err}") from err
    mult = {label: s for (label, _), s in zip(ineqs, handle.sigma)}
    return Imposed(claim, handle, mult)


def _balanced(top: int, g: Poly) -> int | None:
    """The largest even multiplier degree d with d + deg g ≤ top (None: the set cannot be
    used at this degree; leaving it out keeps the condition sufficient)."""
    d = top - max(g.degree, 0)
    if d < 0:
        return None
    return d - d % 2


__all__ = ["Claim", "Imposed", "admissible", "contact_claim", "flow_claim", "impose",
           "lambda_names", "lyapunov_claims", "lyapunov_rate", "trig_equalities"]
