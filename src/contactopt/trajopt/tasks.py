"""Manipulation task terms on a ContactImplicitProblem (thesis 4.2.2).

- :func:`fix_coordinates` — a partial keyframe: named coordinates of q and/or v held at
  one knot (e.g. the object at rest where it lies while the hand's pose stays free).
- :func:`add_force_closure` — "require that the trajectory achieve a force closure on
  the ball, before attempting to raise it" (4.2.2). A grasp is force closure when its
  contact forces can resist every wrench on the object. With the grasp map G (the
  contacts' normal and tangent rows restricted to the object's velocity coordinates) of
  full rank, that holds exactly when some internal force, ``G f = 0``, lies strictly
  inside every friction cone (Murray, Li & Sastry, *A Mathematical Introduction to
  Robotic Manipulation*, 1994, ch. 5). The program gets auxiliary forces per knot —
  normal parts ``c_i ≥ m``, cone components ``w_ij ≥ 0`` along the directions D_j of the
  (polyhedral, 4.18) cone with ``μ_i c_i − Σ_j w_ij ≥ m`` — scaled by ``Σ c_i = 1``,
  balanced on the object, and the contacts touching (φ_i = 0). The margin m is the
  distance from the cones' boundary in units of the normalized squeeze.
- :func:`force_closure_margin` — the independent check: the largest such margin by a
  linear program (SciPy's HiGHS) on the model's numeric Jacobians, and the rank of G.
- :func:`add_contact_force_cost` — ``w Σ_k h_k Σ_i λ_N,k,i`` (or its squares) over named
  contacts: "to handle the object gently, minimize the total contact forces" (4.2.2).
"""
from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from ..errors import DimensionError, ModelError, SolveError
from .trajectory import Layout


def _names(system, names, kind: str) -> list[int]:
    known = list(system.v_names if kind == "velocity" else system.q_names)
    bad = [n for n in names if n not in known]
    if bad:
        raise ModelError(f"model {system.name!r} has no {kind} coordinate(s) {bad}; its "
                         f"{kind} coordinates are {', '.join(known)}")
    return [known.index(n) for n in names]


def fix_coordinates(problem, knot: int, q: dict | None = None, v: dict | None = None) -> None:
    """Hold the named coordinates of q (``{name: value}``) and of v at ``knot``: a partial
    keyframe (the other coordinates stay free). The guess takes the values too."""
    p, s = problem.program, problem.system
    for block, values, kind in (("q", q, "configuration"), ("v", v, "velocity")):
        if not values:
            continue
        b = p.block(block)
        (k,) = p.knots(knot, what=f"keyframe on {block}")
        for i, value in zip(_names(s, list(values), kind), values.values()):
            b.lower[b.row(k), i] = b.upper[b.row(k), i] = b.guess[b.row(k), i] = float(value)


def _friction_of(problem, indices) -> list:
    return [f for f in problem.layout.friction if f.index in indices]


def add_force_closure(problem, contacts, coordinates, knots, *, margin: float = 0.01,
                      name: str = "force_closure") -> None:
    """Force closure of ``contacts`` on the object whose velocity coordinates are
    ``coordinates`` (names), at each of ``knots`` (see the module docstring).

    Refused before solving: an unknown contact or coordinate, a margin outside
    (0, 1/len(contacts)), fewer than two contacts.
    """
    s, p = problem.system, problem.program
    idx = [problem.contact_index(c) for c in contacts]
    cols = _names(s, coordinates, "velocity")
    n = len(idx)
    if n < 2:
        raise ModelError(f"{name}: force closure needs at least two contacts, got {contacts}")
    if not 0 < margin < 1.0 / n:
        raise ModelError(f"{name}: margin must lie in (0, 1/{n}) (the squeeze is scaled "
                         f"to Σ c = 1), got {margin}")
    fric = _friction_of(problem, idx)
    ks = p.knots(knots, what=name)
    nd = sum(f.D.shape[0] for f in fric)
    p.add_variables(f"{name}_normal", n, ks, lower=margin, guess=1.0 / n)
    p.add_variables(f"{name}_friction", nd, ks, lower=0.0)

    cache: dict = {}

    def rows(view):
        if view.knot not in cache:
            cache[view.knot] = _closure_rows(problem, view, name, idx, cols, fric)
        return cache[view.knot]

    p.add_constraint(f"{name}:balance", lambda view: rows(view)[0], knots=ks)
    p.add_constraint(f"{name}:scale", lambda view: rows(view)[1], lower=1.0, upper=1.0,
                     knots=ks)
    p.add_constraint(f"{name}:contact", lambda view: rows(view)[2], knots=ks)
    if fric:
        p.add_constraint(f"{name}:cone", lambda view: rows(view)[3], lower=margin,
                         upper=np.inf, knots=ks)


def _closure_rows(problem, view, name, idx, cols, fric):
    """Balance G f on the object, Σ c, the contacts' gaps and the cone slacks at a knot."""
    _, _, phi, J_n, _ = problem.terms(view.knot)
    c, w = view[f"{name}_normal"], view[f"{name}_friction"]
    wrench = ca.mtimes(J_n[idx, :].T, c)
    J_d = problem.friction_jacobian(view.knot)
    cone, start = [], 0
    for f in fric:
        d = f.D.shape[0]
        w_f = w[start:start + d]
        wrench += ca.mtimes(J_d[f.rows[0]:f.rows[1], :].T, w_f)
        cone.append(f.mu * c[idx.index(f.index)] - ca.sum1(w_f))
        start += d
    return ca.vertcat(*[wrench[j] for j in cols]), ca.sum1(c), phi[idx], ca.vertcat(*cone)


@dataclass(frozen=True)
class ForceClosure:
    """The verdict of :func:`force_closure_margin` at one configuration."""

    margin: float           # the largest internal-force margin (≤ 0: none inside the cones)
    rank: int               # rank of the grasp map G
    n_coordinates: int      # the object's velocity coordinates
    max_gap: float          # max |φ| of the contacts (they must touch)

    def holds(self, margin: float = 0.0, gap_tol: float = 1e-6) -> bool:
        """True when the grasp matrix has full rank, the margin exceeds ``margin`` and every
        contact touches (gap ≤ ``gap_tol``)."""
        return (self.rank == self.n_coordinates and self.margin > margin
                and self.max_gap <= gap_tol)


def force_closure_margin(system, q, contacts, coordinates, *,
                         friction_directions: int = 4) -> ForceClosure:
    """Largest m with an internal force ``G f = 0``, ``Σ c = 1``, ``c_i ≥ m``,
    ``μ_i c_i − Σ_j w_ij ≥ m``, ``w ≥ 0`` at configuration q (an LP on the numeric
    J_N, J_T of the model), the rank of G, and the contacts' gaps."""
    from scipy.optimize import linprog

    names = [c.name for c in system.contacts]
    bad = [c for c in contacts if c not in names]
    if bad:
        raise ModelError(f"model {system.name!r} has no contact(s) {bad}; its contacts are "
                         f"{', '.join(names)}")
    idx = [names.index(c) for c in contacts]
    cols = _names(system, coordinates, "velocity")
    q = np.asarray(q, float)
    if q.shape != (system.nq,):
        raise DimensionError(f"force closure: q must have {system.nq} entries, got {q.shape}")
    layout = Layout.of(system, friction_directions)
    fric = [f for f in layout.friction if f.index in idx]
    J_n, J_t = system.J_n(q), system.J_t(q)
    J_d = layout.friction_jacobian(J_t, system.nv)
    Gn = J_n[idx][:, cols].T
    Gd = np.hstack([J_d[f.rows[0]:f.rows[1]][:, cols].T for f in fric]) if fric else \
        np.zeros((len(cols), 0))
    n, nd = len(idx), Gd.shape[1]
    nx = n + nd + 1                                   # c, w, m
    A_eq = np.vstack([np.c_[Gn, Gd, np.zeros(len(cols))],
                      np.r_[np.ones(n), np.zeros(nd + 1)][None]])
    b_eq = np.r_[np.zeros(len(cols)), 1.0]
    A_ub, start = [], 0
    for i in range(n):                                # m − c_i ≤ 0
        row = np.zeros(nx)
        row[i], row[-1] = -1.0, 1.0
        A_ub.append(row)
    for f in fric:                                    # m − μ c_i + Σ w ≤ 0
        row = np.zeros(nx)
        d = f.D.shape[0]
        row[idx.index(f.index)] = -f.mu
        row[n + start:n + start + d] = 1.0
        row[-1] = 1.0
        A_ub.append(row)
        start += d
    bounds = [(None, None)] * n + [(0, None)] * nd + [(None, 1.0)]
    cost = np.zeros(nx)
    cost[-1] = -1.0
    sol = linprog(cost, A_ub=np.array(A_ub), b_ub=np.zeros(len(A_ub)), A_eq=A_eq,
                  b_eq=b_eq, bounds=bounds, method="highs")
    if sol.status == 2:
        margin = -np.inf                              # no balanced squeeze at all
    elif sol.status != 0:
        raise SolveError(f"force closure LP: {sol.message}", status=sol.status)
    else:
        margin = float(sol.x[-1])
    T_rows = [r for f in fric for r in system.contacts[f.index].tangent_rows]
    G = np.vstack([J_n[idx], J_t[T_rows]])[:, cols].T if T_rows else Gn
    gaps = system.phi(q)[idx]
    return ForceClosure(margin, int(np.linalg.matrix_rank(G, tol=1e-9)), len(cols),
                        float(np.max(np.abs(gaps))))


def add_contact_force_cost(problem, contacts, *, weight: float = 1.0, squared: bool = False,
                           name: str = "contact_force") -> None:
    """``weight Σ_k h_k Σ_i λ_N,k,i`` (``squared``: ``λ_N²``) over the named contacts:
    with λ_N ≥ 0 the plain sum is the total normal force (an L1 norm)."""
    idx = [problem.contact_index(c) for c in contacts]
    if not idx:
        raise ModelError(f"{name}: name at least one contact")

    def term(view):
        lam = view.lambda_n[idx]
        return weight * (ca.sumsqr(lam) if squared else ca.sum1(lam))

    problem.add_running_cost(name, term)


__all__ = ["ForceClosure", "add_contact_force_cost", "add_force_closure",
           "fix_coordinates", "force_closure_margin"]
