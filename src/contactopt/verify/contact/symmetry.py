"""Reflection symmetry of a polynomial form, used to shrink the SOS programs of 6.3
without losing any certificate.

A reflection R flips the signs of some indeterminates (for a planar body symmetric about
the vertical: s = sin θ, ẋ and θ̇) and maps contact i to contact π(i), with the tangent
force reversed (λ_T → τ_i λ_T) and each input u_a → ρ_a u_a. When the form is R-symmetric
(checked term by term by :func:`reflection`) and V is R-invariant:

- the contact condition (6.11)–(6.17) of contact π(i) is the image of that of contact i
  (substitute x → Rx, λ_T → τ λ_T), so one condition per orbit of contacts is imposed;
- every other condition is R-invariant, and its S-procedure can use R-invariant
  multipliers (the multiplier of φ_π(i) the mirror of that of φ_i); its SOS part is then
  invariant and its Gram matrix splits into the R-even and R-odd monomials (the engine's
  sign-symmetry blocks).

Nothing is lost: every step of the alternation is a convex program whose data are
R-invariant, so averaging any feasible point with its mirror image gives an invariant
feasible point with the same objective. Each Gram block roughly halves, the contact
conditions halve in number.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ...errors import ModelError
from ...sos import Poly
from ...sos.handles import NonnegativeOn
from ...sos.monomials import monomial_basis
from ...sos.polynomial import variable
from .polyform import PolynomialForm


@dataclass(frozen=True)
class Reflection:
    """x → Rx: the indeterminates in ``flip`` change sign; contact i ↦ ``contacts[i]``
    with tangent sign ``tangent[i]``; input a ↦ ``inputs[a]`` u_a."""

    flip: tuple
    contacts: tuple
    tangent: tuple
    inputs: tuple = ()

    def apply(self, p: Poly, lam: dict | None = None) -> Poly:
        """p ∘ R; ``lam`` maps λ names to (image name, sign) for contact conditions."""
        mapping = {v: -_var(v, p) for v in self.flip if v in p.vars}
        if lam:
            for name, (image, sign) in lam.items():
                if name in p.vars:
                    mapping[name] = sign * _var(image, p)
        if not mapping:
            return p
        # simultaneous substitution: via temporary names when λ names are swapped
        tmp = {v: f"__r_{v}" for v in mapping}
        out = p.subs({v: _var(tmp[v], p) for v in mapping})
        out = out.subs({tmp[v]: val.with_vars(tuple(dict.fromkeys(val.vars + out.vars)))
                        for v, val in mapping.items()})
        return out.with_vars(tuple(v for v in out.vars if not v.startswith("__r_")))

    def parity(self, vars: tuple, exps: np.ndarray) -> np.ndarray:
        """0 for R-even monomials, 1 for R-odd ones (total degree in ``flip`` mod 2)."""
        cols = [k for k, v in enumerate(vars) if v in self.flip]
        if not cols:
            return np.zeros(exps.shape[0], dtype=np.int64)
        return exps[:, cols].sum(axis=1) % 2

    def invariant(self, p: Poly, tol: float = 1e-9) -> bool:
        """Whether p ∘ R = p (numeric polynomials, relative tolerance ``tol``)."""
        if p.lin is not None:
            d = self.apply(p) - p
            return d.nterms == 0
        d = (self.apply(p) - p)
        scale = max(1.0, float(np.abs(p.const).max()) if p.nterms else 0.0)
        return d.nterms == 0 or float(np.abs(d.const).max()) <= tol * scale

    def equivariant(self, p: Poly, sign: float, tol: float = 1e-9) -> bool:
        """Whether p ∘ R = sign · p (a feedback law of an input with sign ``sign``)."""
        return _close(self.apply(p), sign * p, tol)

    def odd_part(self, p: Poly) -> float:
        """The largest coefficient of p's R-odd part (0 for an invariant polynomial)."""
        if p.nterms == 0:
            return 0.0
        odd = self.parity(p.vars, p.exps) == 1
        return float(np.abs(p.const[odd]).max()) if odd.any() else 0.0


def _var(name: str, like: Poly) -> Poly:
    return variable(name, tuple(dict.fromkeys(like.vars + (name,))))


def _close(a: Poly, b: Poly, tol: float) -> bool:
    d = a - b
    if d.nterms == 0:
        return True
    scale = max(1.0, float(np.abs(a.const).max()) if a.nterms else 0.0)
    return float(np.abs(d.const).max()) <= tol * scale


def reflection(form: PolynomialForm, flip, tol: float = 1e-9) -> Reflection:
    """The reflection flipping the indeterminates ``flip``, with the contact permutation,
    tangent and input signs found from the form; raises ModelError naming the first
    quantity of the form that is not symmetric (so no reduction is ever unsound)."""
    flip = tuple(flip)
    unknown = [v for v in flip if v not in form.vars]
    if unknown:
        raise ModelError(f"reflection: {unknown} are not indeterminates of {form.name} "
                         f"({form.vars})")
    R = Reflection(flip, (), ())
    sign = {v: (-1.0 if v in flip else 1.0) for v in form.vars}

    def need(ok: bool, what: str):
        if not ok:
            raise ModelError(f"{form.name} is not symmetric under flipping {flip}: {what}")

    for v, rate in zip(form.pos_vars, form.rates):
        need(_close(R.apply(rate), sign[v] * rate, tol), f"the rate of {v}")
    need(_close(R.apply(form.denominator), form.denominator, tol), "det H")
    need(_close(R.apply(form.energy), form.energy, tol), "the energy")
    for h in form.equalities:
        need(_close(R.apply(h), h, tol), f"the equality {h}")
    for j, v in enumerate(form.vel_vars):
        need(_close(R.apply(form.drift[j]), sign[v] * form.drift[j], tol), f"the drift of {v}")
    inputs = []
    for a in range(form.nu):
        col = [form.actuation[j][a] for j in range(len(form.vel_vars))]
        rho = None
        for r in (1.0, -1.0):
            if all(_close(R.apply(p), r * sign[v] * p, tol)
                   for p, v in zip(col, form.vel_vars)):
                rho = r
                break
        need(rho is not None, f"the actuation of input {a}")
        inputs.append(rho)
    perm, tau = [], []
    for i in range(form.m):
        image = R.apply(form.phi[i])
        match = [k for k in range(form.m) if _close(image, form.phi[k], tol)]
        need(bool(match), f"the gap of contact {form.contact_names[i]} has no mirror image")
        k = match[0]
        need(form.mu[k] == form.mu[i], f"friction of {form.contact_names[i]}")
        need(_close(R.apply(form.jn_v[i]), form.jn_v[k], tol), f"J_N v of {form.contact_names[i]}")
        need(all(_close(R.apply(form.normal[i][j]), sign[v] * form.normal[k][j], tol)
                 for j, v in enumerate(form.vel_vars)), f"the normal of {form.contact_names[i]}")
        t_sign = 1.0
        if form.tangent[i]:
            t_sign = None
            for t in (1.0, -1.0):
                if all(_close(R.apply(form.jt_v[i][r]), t * form.jt_v[k][r], tol)
                       for r in range(len(form.jt_v[i]))) and all(
                        _close(R.apply(form.tangent[i][r][j]), t * sign[v] * form.tangent[k][r][j],
                               tol)
                        for r in range(len(form.tangent[i])) for j, v in enumerate(form.vel_vars)):
                    t_sign = t
                    break
            need(t_sign is not None, f"the tangent of {form.contact_names[i]}")
        perm.append(k)
        tau.append(t_sign)
    need(sorted(perm) == list(range(form.m)), "the contacts are not permuted")
    return Reflection(flip, tuple(perm), tuple(tau), tuple(inputs))



def _even_part(R: Reflection, p: Poly) -> tuple[Poly, float]:
    """The R-even terms of p and the largest R-odd coefficient dropped, relative to the
    largest coefficient (numeric and decision coefficients alike)."""
    if p.nterms == 0:
        return p, 0.0
    odd = R.parity(p.vars, p.exps) == 1
    if not odd.any():
        return p, 0.0
    size = np.abs(p.const)
    if p.lin is not None:
        size = size + np.asarray(abs(p.lin).max(axis=1).todense()).ravel()
    keep = ~odd
    err = float(size[odd].max() / max(float(size.max()), 1e-300))
    return Poly(p.vars, p.exps[keep], p.const[keep],
                None if p.lin is None else p.lin[np.flatnonzero(keep)]), err


def _invariant_sos(prog, R: Reflection, vars, degree: int, bounds, name: str):
    """An R-invariant SOS multiplier: Gram blocks on the R-even and R-odd monomials."""
    basis = _gram_basis(vars, degree, bounds)
    par = R.parity(vars, basis)
    total, grams = Poly.constant(0.0, vars), []
    for b in (0, 1):
        rows = basis[par == b]
        if rows.shape[0]:
            sigma, gram = prog.new_sos_poly(vars, degree, basis=rows, name=f"{name}.{b}")
            total, grams = total + sigma, grams + [gram]
    return total, tuple(grams)


def impose_symmetric(prog, R: Reflection, name: str, target: Poly, ineqs, sig_deg, eqs,
                     q_deg, bounds):
    """The S-procedure of an R-invariant claim with invariant multipliers: σ invariant for
    an invariant set, σ and σ ∘ R for a pair of mirror sets, q on monomials of h's parity.
    Returns None when the claim is not invariant (the caller uses the plain S-procedure),
    else (handle, multipliers by label, Gram blocks by label, largest odd part dropped)."""
    tol = 1e-9
    vars = tuple(dict.fromkeys(target.vars + tuple(v for _, g in list(ineqs) + list(eqs)
                                                   for v in g.vars)))
    target = target.with_vars(vars)
    sym_target, err = _even_part(R, target)
    if err > tol:
        return None
    images = [R.apply(g.with_vars(vars)) for _, g in ineqs]
    plan, used = [], set()
    for k, ((label, g), d) in enumerate(zip(ineqs, sig_deg)):
        if k in used:
            continue
        g = g.with_vars(vars)
        if _close(images[k], g, tol):
            g_even, e = _even_part(R, g)
            plan.append(("invariant", k, None, g_even, d))
            err = max(err, e)
            used.add(k)
            continue
        match = [j for j in range(len(ineqs)) if j not in used and j != k
                 and sig_deg[j] == d and _close(images[k], ineqs[j][1].with_vars(vars), tol)]
        if not match:
            return None
        used.update((k, match[0]))
        plan.append(("pair", k, match[0], g, d))
    signs = []
    for _, h in eqs:
        h = h.with_vars(vars)
        if _close(R.apply(h), h, tol):
            signs.append(0)
        elif _close(R.apply(h), -1.0 * h, tol):
            signs.append(1)
        else:
            return None
    expr = sym_target
    mult, grams = {}, []
    sigmas = [None] * len(ineqs)
    sets = [None] * len(ineqs)
    for kind, k, j, g, d in plan:
        if kind == "invariant":
            sigma, gk = _invariant_sos(prog, R, vars, d, bounds, f"{name}.sigma{k}")
            expr = expr - sigma * g
            sigmas[k], sets[k] = sigma, g
            grams.append((ineqs[k][0], gk))
        else:
            sigma, gram = prog.new_sos_poly(vars, d, basis=_gram_basis(vars, d, bounds),
                                            name=f"{name}.sigma{k}")
            mirror = R.apply(sigma).with_vars(vars)
            g_image = R.apply(g).with_vars(vars)       # exactly the mirror of g
            err = max(err, _relative(ineqs[j][1].with_vars(vars) - g_image, g))
            expr = expr - sigma * g - mirror * g_image
            sigmas[k], sets[k], sigmas[j], sets[j] = sigma, g, mirror, g_image
            grams += [(ineqs[k][0], (gram,)), (ineqs[j][0], (gram,))]
    qs = []
    for k, ((label, h), d, par) in enumerate(zip(eqs, q_deg, signs)):
        basis = monomial_basis(len(vars), d, 0)
        basis = basis[R.parity(vars, basis) == par]
        q = prog.new_free_poly(vars, d, basis=basis, name=f"{name}.q{k}")
        h_sym = h.with_vars(vars)
        h_sym = _parity_part(R, h_sym, par)
        err = max(err, _relative(h.with_vars(vars) - h_sym, h.with_vars(vars)))
        expr = expr - q * h_sym
        qs.append(q)
    for k, (label, _) in enumerate(ineqs):
        mult[label] = sigmas[k]
    sos = prog.add_sos(expr, name=f"{name}.sos", max_exponent=bounds)
    handle = NonnegativeOn(name, target, tuple(sets), tuple(_parity_part(
        R, h.with_vars(vars), par) for (_, h), par in zip(eqs, signs)), tuple(sigmas),
        tuple(g for _, gs in grams for g in gs), tuple(qs), sos)
    prog.add_claim(handle)
    return handle, mult, tuple(grams), err


def _gram_basis(vars, degree: int, bounds) -> np.ndarray:
    """All monomials of degree ≤ degree/2 within ``bounds`` (the multipliers' basis)."""
    basis = monomial_basis(len(vars), degree // 2, 0)
    for v, k in (bounds or {}).items():
        if v in vars:
            basis = basis[basis[:, vars.index(v)] <= k]
    return basis


def _parity_part(R: Reflection, p: Poly, par: int) -> Poly:
    if p.nterms == 0:
        return p
    keep = np.flatnonzero(R.parity(p.vars, p.exps) == par)
    return Poly(p.vars, p.exps[keep], p.const[keep], None if p.lin is None else p.lin[keep])


def _relative(d: Poly, ref: Poly) -> float:
    if d.nterms == 0:
        return 0.0
    scale = max(float(np.abs(ref.const).max()) if ref.nterms else 0.0, 1e-300)
    return float(np.abs(d.const).max()) / scale


__all__ = ["Reflection", "impose_symmetric", "reflection"]
