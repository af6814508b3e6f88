"""One builder for every verification SOS program of 6.3: global (6.22), regional (6.25),
its bisection variant, safety (6.26), the steps of Algorithm 6.1 and the closed loop (6.27).

Each piece is either *fixed* (a number or a numeric polynomial) or a *decision* of the
program; a product of two decisions is bilinear, so :func:`build` asks for the multiplier
of such a product to be given (held fixed, 3.4.3):

- V: a numeric Poly, an int (a decision polynomial of that degree, V(0) = 0), or a
  tuple of polynomials whose span V ranges over (e.g. (E, 1): an energy level set);
- g_O = ξᵀG_Oξ: None (no outer set: G_O = ℝ²ⁿ), a matrix, or ``DECISION``;
- g_I = ξᵀG_Iξ: None, a matrix (then "V ≤ 1 on A ∩ G_I", Algorithm 6.1 line 12), or
  ``DECISION`` (then "g_I ≥ 1 on A \\ Ω_1" and min Trace(G_I), (6.25));
- u: None, numeric Polys, or an int (a decision feedback law of that degree, (6.27)).
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Mapping, Sequence

import numpy as np

from ...errors import ModelError
from ...sos import Poly, SosProgram
from ...sos.monomials import monomial_basis
from ...sos.polynomial import variable
from .conditions import (Claim, Imposed, admissible, impose, lyapunov_claims,
                         trig_equalities)
from .polyform import PolynomialForm

DECISION = "decision"
OUTER = "1 - g_O >= 0 (G_O)"
BOUNDARY = "g_O = 1"
OUTSIDE = "V - 1 >= 0 (outside Omega_1)"
INNER = "1 - g_I >= 0 (G_I)"


@dataclass(frozen=True)
class Pieces:
    """What a program is built from (module docstring); ``fixed`` maps a condition name to
    the multiplier held fixed for its bilinear product."""

    V: object
    G_O: object = None
    G_I: object = None
    u: object = None
    fixed: Mapping = field(default_factory=dict)
    unsafe: tuple = ()               # sets X_u, each a tuple of (label, g ≥ 0)
    positivity: str | None = "region"  # "region", "ball" or None (safety, 6.26)
    epsilon: float = 1e-3
    ball_radius: float = 1.0
    unsafe_margin: float = 1e-3
    degrees: object = None
    boost: int = 0
    v_basis_vars: tuple | None = None
    trace_bound: float | None = None     # G_I a decision: Trace(G_I) ≤ bound, no objective
    trace_weight: object = None          # P: min Trace(P G_I) instead of Trace(G_I)
    symmetry: object = None              # a Reflection (.symmetry): invariant V, G, u
    friction: str = "indeterminate"      # or "vertices" (planar): see contact_claims
    contact_boost: int = 0               # raise the contact conditions' top degree by this
    u_bound: float | None = None         # u a decision: every coefficient within ±u_bound
    boost_up_to: int = 2                 # the largest target degree that gets ``boost``
    relax: tuple | None = None           # (size, SosKind): Gram blocks ≥ size (S)DSOS


@dataclass
class Built:
    prog: SosProgram
    imposed: dict
    V: Poly
    g_O: Poly | None
    g_I: Poly | None
    G_O: object
    G_I: object
    u: tuple | None
    xi: list
    trivial: tuple = ()       # conditions whose polynomial is identically zero
    images: tuple = ()        # (condition, the condition it is the mirror image of)


def quadratic(G, xi: Sequence[Poly], prog: SosProgram | None = None, zero=()):
    """ξᵀ G ξ for a matrix G, or for a PSD decision handle (entries (i, j) in ``zero``
    left out: constrained to 0)."""
    n = len(xi)
    total = Poly.constant(0.0, xi[0].vars)
    zero = set(zero)
    for i in range(n):
        for j in range(n):
            if (i, j) in zero:
                continue
            if prog is not None:
                total = total + (xi[i] * xi[j]) * prog.psd_entry(G, i, j)
            elif G[i, j] != 0.0:
                total = total + (xi[i] * xi[j]) * float(G[i, j])
    return total


def lyapunov_basis(form: PolynomialForm, degree: int, vars: Sequence[str] | None = None,
                   symmetry=None):
    """Monomials of V up to ``degree`` in the state, at most linear in each s (the rest is
    redundant modulo s² + c² = 1), without the constant; R-even only with a reflection."""
    vars = form.vars if vars is None else tuple(vars)
    basis = monomial_basis(len(vars), degree, 1)
    for _, s, _c in form.trig:
        if s in vars:
            basis = basis[basis[:, vars.index(s)] <= 1]
    full = np.zeros((basis.shape[0], len(form.vars)), dtype=np.int64)
    for k, v in enumerate(vars):
        full[:, form.vars.index(v)] = basis[:, k]
    if symmetry is not None:
        full = full[symmetry.parity(form.vars, full) == 0]
    return full


def _origin_value(form: PolynomialForm, p: Poly):
    values = dict(zip(form.vars, form.origin()))
    return p.subs({v: values[v] for v in p.vars if v in values})


def build(form: PolynomialForm, pieces: Pieces, name: str = "verify") -> Built:
    """Assemble the SOS program of a verification from its pieces (V, G_I, G_O, conditions):
    every condition's S-procedure with multipliers of balanced degree."""
    prog = SosProgram(name, relax=pieces.relax)
    xi = form.coordinates()
    imposed: dict[str, Imposed] = {}
    trivial: list[str] = []
    fixed = dict(pieces.fixed)
    if isinstance(pieces.V, tuple):
        # V in the span of given polynomials (e.g. (energy, 1): V = a E + b)
        coefs = prog.new_scalars(len(pieces.V), name="V")
        V = sum((z * p.with_vars(tuple(dict.fromkeys(form.vars + p.vars)))
                 for z, p in zip(coefs, pieces.V)), Poly.constant(0.0, form.vars))
    elif isinstance(pieces.V, (int, np.integer)):
        V = prog.new_free_poly(form.vars, int(pieces.V),
                               basis=lyapunov_basis(form, int(pieces.V), pieces.v_basis_vars,
                                                    pieces.symmetry),
                               name="V")
        if pieces.positivity is not None:
            prog.add_equality(_origin_value(form, V), name="V(0) = 0")
            # V ≥ 0 with V(0) = 0 and the origin interior in v: ∂V/∂v(0) = 0
            for v in form.vel_vars:
                prog.add_equality(_origin_value(form, V.diff(v)), name=f"dV/d{v}(0) = 0")
    else:
        V = pieces.V.with_vars(tuple(dict.fromkeys(form.vars + pieces.V.vars)))
    V_decision = V.lin is not None
    R = pieces.symmetry
    G_O, g_O = _quadratic_piece(prog, pieces.G_O, xi, "G_O", R)
    G_I, g_I = _quadratic_piece(prog, pieces.G_I, xi, "G_I", R)
    u = _feedback(prog, form, pieces.u, R, pieces.u_bound)
    if R is not None:
        _require_invariant(form, R, pieces, V, u)
    outer = [] if g_O is None else [(OUTER, 1.0 - g_O)]
    deg = pieces.degrees

    def add(claim: Claim, *bilinear: tuple[str, Poly]):
        """Impose ``claim``; each (label, g) in ``bilinear`` is a decision set whose
        multiplier is held fixed (``Pieces.fixed[claim.name]``: the multiplier, or a
        mapping label → multiplier when there are several)."""
        if not bilinear and claim.target.lin is None and claim.target.is_zero(0.0):
            trivial.append(claim.name)     # 0 ≥ 0: holds exactly (energy in free flight)
            return
        pairs = []
        for label, g in bilinear:
            given = fixed.get(claim.name)
            sigma = given.get(label) if isinstance(given, Mapping) else given
            if sigma is None:
                raise ModelError(f"{claim.name}: the set '{label}' is a decision "
                                 "and so is its multiplier; give the multiplier in "
                                 "Pieces.fixed (bilinear alternation, 3.4.3)")
            pairs.append((sigma, g))
        imposed[claim.name] = impose(prog, claim, name=f"c{len(imposed)}", fixed=pairs,
                                     degrees=deg, boost=_boost(claim, pairs, pieces),
                                     symmetry=R)

    def add_on_outer(claim: Claim, *bilinear: tuple[str, Poly]):
        if G_O is not None and not isinstance(pieces.G_O, np.ndarray):
            add(claim, (OUTER, 1.0 - g_O), *bilinear)
        else:
            add(claim.with_region(outer), *bilinear)

    images = []
    claims = lyapunov_claims(form, V, u, pieces.friction)
    by_key = {(c.contact, c.slip): c for c in claims if c.contact is not None}
    for claim in claims:
        if R is not None and claim.contact is not None:
            k = claim.contact
            image = (R.contacts[k], int(R.tangent[k] * claim.slip))
            if image < (k, claim.slip):    # the mirror image of an imposed condition
                images.append((claim.name, by_key[image].name))
                continue
        add_on_outer(claim)
    pos_norm = positivity_norm(form)
    if pieces.positivity == "region":
        add_on_outer(Claim("positivity V >= eps psi (6.25)", V - pieces.epsilon * pos_norm,
                           admissible(form), trig_equalities(form)))
    elif pieces.positivity == "ball":
        ball = pieces.ball_radius ** 2 - sum((x * x for x in xi), Poly.constant(0.0))
        add(Claim("positivity V >= eps psi near 0 (6.22)", V - pieces.epsilon * pos_norm,
                  admissible(form) + (("ball", ball),), trig_equalities(form)))
    if g_O is not None:
        name = "V >= 1 on the boundary of G_O (6.25)"
        if isinstance(pieces.G_O, np.ndarray):
            add(Claim(name, V - 1.0, admissible(form),
                      trig_equalities(form) + ((BOUNDARY, g_O - 1.0),)))
        else:
            if name not in fixed:
                raise ModelError(f"{name}: G_O is a decision; give its multiplier in "
                                 "Pieces.fixed")
            claim = Claim(name, V - 1.0 - fixed[name] * (g_O - 1.0), admissible(form),
                          trig_equalities(form))
            imposed[name] = impose(prog, claim, name=f"c{len(imposed)}", degrees=deg,
                                   symmetry=R)
    if g_I is not None:
        if isinstance(pieces.G_I, np.ndarray):
            add(Claim("V <= 1 on G_I (Algorithm 6.1)", 1.0 - V,
                      admissible(form) + ((INNER, 1.0 - g_I),), trig_equalities(form)))
        else:
            # on G_O too (C lies in it): a quadratic g_I can then dominate a quartic V;
            # G_I ⪰ G_O keeps the inner set inside G_O (linear in both matrices)
            name = "g_I >= 1 outside Omega_1 (6.25)"
            if V_decision:
                add_on_outer(Claim(name, g_I - 1.0, admissible(form), trig_equalities(form)),
                             (OUTSIDE, V - 1.0))
            else:
                add_on_outer(Claim(name, g_I - 1.0, admissible(form) + ((OUTSIDE, V - 1.0),),
                                   trig_equalities(form)))
            if G_O is not None:
                _inside_outer(prog, G_I, G_O, len(xi))
            objective = _trace(prog, G_I, len(xi), pieces.trace_weight)
            if pieces.trace_bound is None:
                prog.minimize(objective)
            else:
                prog.add_inequality(pieces.trace_bound - objective,
                                    name="Trace(G_I) bound")
    for k, sets in enumerate(pieces.unsafe):
        add(Claim(f"V > 1 on the unsafe set {k} (6.26)", V - 1.0 - pieces.unsafe_margin,
                  admissible(form) + tuple(sets), trig_equalities(form)))
    return Built(prog, imposed, V, g_O, g_I, G_O, G_I, u, xi, tuple(trivial), tuple(images))


def _inside_outer(prog, G_I, G_O, n: int):
    """G_I − G_O ⪰ 0, i.e. {g_I < 1} ⊆ {g_O < 1} (G_I a decision, G_O a matrix or one)."""
    D = prog.new_psd_matrix(n, name="G_I - G_O")
    for i in range(n):
        for j in range(i, n):
            gO = prog.psd_entry(G_O, i, j) if not isinstance(G_O, np.ndarray) else \
                float(G_O[i, j])
            prog.add_equality(prog.psd_entry(D, i, j) - prog.psd_entry(G_I, i, j) + gO,
                              name=f"G_I - G_O [{i},{j}]")


def _odd_coordinates(xi, R) -> list[int]:
    return [k for k, x in enumerate(xi) if R.parity(x.vars, x.exps).any()]


def _require_invariant(form, R, pieces: Pieces, V: Poly, u):
    """With a reflection, every fixed piece must be R-invariant (u equivariant), or the
    mirror conditions would not follow from the imposed ones."""
    if V.lin is None and not R.invariant(V):
        raise ModelError("the given V is not invariant under the reflection; drop "
                         "Pieces.symmetry or symmetrize V")
    xi = form.coordinates()
    odd = _odd_coordinates(xi, R)
    for name, G in (("G_O", pieces.G_O), ("G_I", pieces.G_I)):
        if isinstance(G, np.ndarray) or (G is not None and not isinstance(G, str)):
            G = np.asarray(G, float)
            even = [k for k in range(len(xi)) if k not in odd]
            if np.abs(G[np.ix_(odd, even)]).max(initial=0.0) > 1e-12 * max(
                    1.0, float(np.abs(G).max())):
                raise ModelError(f"{name} couples R-odd and R-even coordinates; it is not "
                                 "invariant under the reflection")
    if u is not None and not isinstance(pieces.u, (int, np.integer)):
        for a, ua in enumerate(u):
            if ua.lin is None and not R.equivariant(ua, R.inputs[a]):
                raise ModelError(f"the feedback law u{a} is not equivariant under the "
                                 "reflection")
    if pieces.unsafe:
        raise ModelError("Pieces.symmetry with unsafe sets is not supported")


def positivity_norm(form: PolynomialForm) -> Poly:
    """ψ of the class-K bound V ≥ ε ψ (6.22): ‖v‖² + Σ φ_i over the contacts active at the
    equilibrium + the squares of the position coordinates none of those gaps depends on. Gravity makes energy grow linearly in the gaps, so a
    bound quadratic in every coordinate would refuse energy; ψ is positive definite on A
    near the origin when the gaps fix the remaining coordinates (every example here)."""
    total = sum((form.var(v) ** 2 for v in form.vel_vars), Poly.constant(0.0, form.vars))
    x0 = form.origin()[None]
    active = [p for p in form.phi if abs(p.with_vars(form.vars).evaluate(x0)[0]) < 1e-9]
    total = total + sum(active, Poly.constant(0.0, form.vars))
    xi = form.coordinates()
    used = {v for p in active for v in p.vars if p.degree_in(v) > 0}
    trig = {s: c for _, s, c in form.trig}
    for k, v in enumerate(form.pos_vars):
        if v in used or v in trig.values() and any(s in used for s, c in trig.items()
                                                   if c == v):
            continue
        if v in trig and trig[v] in used:
            continue
        total = total + xi[k] * xi[k]
    return total


def _boost(claim: Claim, fixed_pairs, pieces: Pieces) -> int:
    """Raise the multiplier degrees only for the conditions whose target is quadratic or
    less and that hold on a ball or G_O, which can carry the raised top degree: this is
    what lets energy-like V use the gaps' curvature (φ ≈ α|θ| − θ²/2)."""
    labels = {label for label, _ in claim.ineqs + claim.eqs}
    on_region = bool(labels & {OUTER, "ball", INNER, OUTSIDE, BOUNDARY}) or bool(fixed_pairs)
    boost = pieces.boost if on_region and claim.target.degree <= pieces.boost_up_to else 0
    return max(boost, pieces.contact_boost) if claim.contact is not None else boost


def _quadratic_piece(prog, G, xi, name, R=None):
    if G is None:
        return None, None
    if isinstance(G, str):
        if G != DECISION:
            raise ModelError(f"{name} must be None, a matrix or DECISION, got {G!r}")
        handle = prog.new_psd_matrix(len(xi), name=name)
        zero = []
        if R is not None:                  # invariant: no R-odd × R-even entries
            odd = _odd_coordinates(xi, R)
            for i in odd:
                for j in range(len(xi)):
                    if j not in odd:
                        prog.add_equality(prog.psd_entry(handle, i, j),
                                          name=f"{name}[{i},{j}] = 0 (reflection)")
                        zero += [(i, j), (j, i)]
        return handle, quadratic(handle, xi, prog, zero)
    G = np.asarray(G, float)
    if G.shape != (len(xi), len(xi)):
        raise ModelError(f"{name} must be {len(xi)} × {len(xi)} (the coordinates ξ), got "
                         f"{G.shape}")
    return G, quadratic(G, xi)


def _trace(prog, handle, n, weight=None):
    """Trace(G_I), or Trace(P G_I) for a symmetric weight P (with P = G⁻¹ of the previous
    G_I: the linearization of log det G_I, i.e. of the ellipsoid's volume)."""
    if weight is None:
        return sum((prog.psd_entry(handle, i, i) for i in range(n)), Poly.constant(0.0))
    P = np.asarray(weight, float)
    if P.shape != (n, n) or not np.allclose(P, P.T):
        raise ModelError(f"trace_weight must be a symmetric {n} × {n} matrix, got {P.shape}")
    return sum((prog.psd_entry(handle, i, j) * float(P[j, i]) for i in range(n)
                for j in range(n) if P[j, i] != 0.0), Poly.constant(0.0))


def _feedback(prog, form, u, R=None, bound=None):
    if u is None or form.nu == 0:
        return None
    if isinstance(u, (int, np.integer)):
        out = []
        for a in range(form.nu):
            basis = monomial_basis(len(form.vars), int(u), 1)
            if R is not None:              # equivariant: u_a ∘ R = ρ_a u_a
                basis = basis[R.parity(form.vars, basis) == (0 if R.inputs[a] > 0 else 1)]
            ua = prog.new_free_poly(form.vars, int(u), basis=basis, name=f"u{a}")
            if bound is not None:
                # a feasibility step leaves the gains free: an interior point can be
                # arbitrarily stiff (a damping gain of 10³ from a PD law with gain 1)
                for k in range(ua.nterms):
                    c = Poly((), np.zeros((1, 0)), [ua.const[k]], ua.lin[k])
                    prog.add_inequality(float(bound) - c, name=f"u{a} coefficient {k} <= bound")
                    prog.add_inequality(float(bound) + c, name=f"u{a} coefficient {k} >= -bound")
            out.append(ua)
        return tuple(out)
    u = tuple(u)
    if len(u) != form.nu:
        raise ModelError(f"the feedback law has {len(u)} entries for {form.nu} inputs")
    return u


def region_multiplier(imp: Imposed, x) -> Poly:
    """The multiplier of the G_O constraint in an imposed condition, evaluated at x."""
    return imp.multipliers[OUTER].at(x)


def boundary_multiplier(imp: Imposed, x) -> Poly:
    """The multiplier of the level-set boundary in an imposed condition, evaluated at x."""
    return imp.handle.q[-1].at(x)


def outside_multiplier(imp: Imposed, x) -> Poly:
    """The multiplier of the outside-Ω constraint in an imposed condition, evaluated at x."""
    return imp.multipliers[OUTSIDE].at(x)


def program_size(prog: SosProgram) -> dict:
    """The SDP's size: PSD blocks (count, sizes), decision variables, SOS identities."""
    sizes = sorted((g.size for g in prog.grams), reverse=True)
    return {"psd_blocks": int(sum(1 for s in sizes if s > 1)),
            "psd_block_max": int(sizes[0]) if sizes else 0,
            "psd_block_sizes_sum": int(sum(sizes)),
            "scalar_blocks": int(sum(1 for s in sizes if s == 1)),
            "variables": int(prog.ndecision),
            "sos_constraints": len(prog.sos_constraints)}


__all__ = ["Built", "DECISION", "Pieces", "build", "lyapunov_basis", "program_size",
           "quadratic", "region_multiplier", "boundary_multiplier", "outside_multiplier"]
