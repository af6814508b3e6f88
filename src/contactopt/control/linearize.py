"""Linearization of the constrained dynamics along a nominal (thesis 5.2, (5.13), (5.18)).

With a set of active constraints — bilateral loop closures, the normal rows of contacts
in contact, the tangent rows of sticking contacts — the manipulator equations (3.1) and
the acceleration-level constraint (5.2) form the index-1 system

    H(q) v̇ + C(q, v) = B u + J_a(q)ᵀ λ,      J_a(q) v̇ + J̇_a v = 0,

whose solution v̇ = f̄(q, v, u) is linearized exactly (CasADi Jacobians and the implicit
function theorem on the KKT matrix) into ẋ̃ = A x̃ + B ũ with x = (q, v). The manifold
constraint of (5.18) is F x̃ = 0 with

    F = [[J_a, 0], [∂(J_a v)/∂q, J_a]],

using ∂(J_a v)/∂q (the exact linearization of ψ = J v) for the thesis's dJ/dt. When J_a is
rank deficient (a flat foot's toe and heel both sticking), a full-rank row basis is
extracted by column-pivoted QR of J_aᵀ (:func:`independent_rows`), as 5.2.1 requires.

Rows are addressed in the stacking ``[J_N; J_T; J_eq]`` of the model; an
:class:`ActiveSet` turns constraint names into those rows. Only models with q̇ = v
(nq = nv: planar and fixed-base models) use x̃ = x − x₀ directly; a quaternion base uses
tangent coordinates x̃ = (q ⊖ q₀, v − v₀) of :mod:`contactopt.control.tangent`, in which
derivatives with respect to q become derivatives with respect to δ through N(q₀).
"""
from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np
import scipy.linalg as sla

from ..errors import DimensionError, ModelError, check_vector
from ..model import ContactSystem

NORMAL_ONLY = "/normal"


@dataclass(frozen=True)
class ActiveSet:
    """Active constraints by name: a contact named plainly sticks (normal and tangent rows),
    ``"name/normal"`` constrains only its normal row (frictionless sliding), a joint limit
    constrains its one row. Loop closures are always active."""

    names: frozenset

    @classmethod
    def of(cls, names) -> "ActiveSet":
        """An ActiveSet from constraint names (a name, an iterable, or an ActiveSet)."""
        if isinstance(names, ActiveSet):
            return names
        if isinstance(names, str):
            names = [names]
        return cls(frozenset(str(n) for n in names))

    def contact_names(self) -> frozenset:
        """The active contacts' names, without the normal-only marker."""
        return frozenset(n[:-len(NORMAL_ONLY)] if n.endswith(NORMAL_ONLY) else n
                         for n in self.names)

    def rows(self, system: ContactSystem) -> np.ndarray:
        """Indices into the stacked rows ``[J_N; J_T; J_eq]`` of the active constraints."""
        by_name = {c.name: c for c in system.contacts}
        m, nt = system.n_contacts, system.n_tangent
        rows = []
        for name in sorted(self.names):
            base = name[:-len(NORMAL_ONLY)] if name.endswith(NORMAL_ONLY) else name
            if base not in by_name:
                raise ModelError(f"active constraint {base!r} is not a unilateral constraint "
                                 f"of model {system.name!r}; known: {sorted(by_name)}")
            c = by_name[base]
            rows.append(c.index)
            if not name.endswith(NORMAL_ONLY) and c.mu > 0:
                rows.extend(m + r for r in c.tangent_rows)
        rows.extend(range(m + nt, m + nt + system.n_bilateral))
        return np.array(sorted(set(rows)), dtype=int)

    def __str__(self) -> str:
        return "{" + ", ".join(sorted(self.names)) + "}"


def independent_rows(J: np.ndarray, tol: float = 1e-9) -> np.ndarray:
    """Indices of a maximal set of linearly independent rows of J (pivoted QR of Jᵀ)."""
    if J.shape[0] == 0:
        return np.zeros(0, dtype=int)
    _, R, piv = sla.qr(J.T, mode="economic", pivoting=True)
    d = np.abs(np.diag(R))
    scale = max(d[0] if d.size else 0.0, 1.0)
    rank = int(np.sum(d > tol * scale))
    return np.sort(piv[:rank])


@dataclass(frozen=True)
class Linearization:
    """One sample of the linearized constrained dynamics: ẋ̃ = A x̃ + B ũ, F x̃ = 0.

    ``vdot`` and ``lam`` are the nominal acceleration and the forces on the ``rows`` used
    (a full-rank basis of the active rows)."""

    A: np.ndarray
    B: np.ndarray
    F: np.ndarray
    vdot: np.ndarray
    lam: np.ndarray
    rows: np.ndarray


class ConstrainedDynamics:
    """Exact derivatives of the constrained dynamics of one system (built once, reused)."""

    def __init__(self, system: ContactSystem):
        self.system = system
        n, nu = system.nv, system.nu
        sym = system.sym
        q, v, u, vd = (ca.SX.sym(s, k) for s, k in (("q", system.nq), ("v", n), ("u", nu),
                                                    ("vd", n)))
        J = ca.vertcat(sym.J_n(q), sym.J_t(q), sym.bilateral_J(q))
        self.n_rows = int(J.shape[0])
        lam = ca.SX.sym("lam", self.n_rows)
        Jv = ca.mtimes(J, v)
        dJv_dq = ca.jacobian(Jv, q)
        jdv = ca.mtimes(dJv_dq, sym.qdot(q, v))          # J̇ v
        H, C = sym.mass_matrix(q), sym.bias(q, v)
        Bm = ca.DM(system.B) if nu else ca.DM.zeros(n, 0)
        dyn = ca.mtimes(H, vd) + C - ca.mtimes(Bm, u) - ca.mtimes(J.T, lam)
        acc = ca.mtimes(J, vd) + jdv
        self._terms = ca.Function("terms", [q, v], [H, C, J, jdv, dJv_dq])
        self._derivs = ca.Function(
            "derivs", [q, v, u, vd, lam],
            [ca.jacobian(dyn, q), ca.jacobian(dyn, v), ca.jacobian(acc, q),
             ca.jacobian(acc, v)])
        self._B = np.asarray(system.B, float).reshape(n, nu)
        self._tangent = None
        if system.nq != n:  # quaternion base: derivatives in tangent coordinates
            from .tangent import error_kinematics

            self._tangent = (ca.Function("N", [q], [ca.jacobian(sym.qdot(q, v), v)]),
                             error_kinematics(system))

    def _chart(self, q, v):
        """N(q) (∂q/∂δ at δ = 0) and the error kinematics [A_δ, A_v] at (q, v)."""
        if self._tangent is None:
            n = self.system.nv
            return np.eye(n), np.zeros((n, n)), np.eye(n)
        N, kin = self._tangent
        Ad, Av = kin(q, v)
        return np.asarray(N(q)), np.asarray(Ad), np.asarray(Av)

    def terms(self, q, v):
        """H, C, J (all rows), J̇v (all rows), ∂(Jv)/∂q at (q, v)."""
        return [np.asarray(x) for x in self._terms(q, v)]

    def rows_at(self, q, active: ActiveSet, tol: float = 1e-9) -> np.ndarray:
        """A full-rank basis of the active rows at configuration q."""
        rows = active.rows(self.system)
        if rows.size == 0:
            return rows
        J = np.asarray(self._terms(q, np.zeros(self.system.nv))[2])[rows]
        return rows[independent_rows(J, tol)]

    def solve(self, q, v, u, rows):
        """v̇ and λ (on ``rows``) of the constrained dynamics, and the KKT matrix."""
        s = self.system
        q, v = check_vector("q", q, s.nq), check_vector("v", v, s.nv)
        u = check_vector("u", u, s.nu)
        H, C, J, jdv, _ = self.terms(q, v)
        Ja, k = J[rows], len(rows)
        K = np.block([[H, -Ja.T], [Ja, np.zeros((k, k))]])
        rhs = np.concatenate([self._B @ u - C.ravel(), -jdv.ravel()[rows]])
        try:
            sol = np.linalg.solve(K, rhs)
        except np.linalg.LinAlgError:
            raise DimensionError(f"the active rows {rows.tolist()} of model {s.name!r} are "
                                 "linearly dependent at this q; pass a full-rank basis "
                                 "(ConstrainedDynamics.rows_at)") from None
        return sol[:s.nv], sol[s.nv:], K

    def linearize(self, q, v, u, rows) -> Linearization:
        """A, B of ẋ̃ = A x̃ + B ũ and F of (5.18) at one nominal sample, exactly."""
        s, n = self.system, self.system.nv
        rows = np.asarray(rows, dtype=int)
        vd, lam, K = self.solve(q, v, u, rows)
        lam_all = np.zeros(self.n_rows)
        lam_all[rows] = lam
        Dq, Dv, Aq, Av = (np.asarray(x) for x in self._derivs(q, v, u, vd, lam_all))
        E, Kd, Kv = self._chart(q, v)
        Dq, Aq = Dq @ E, Aq @ E
        # residual r(x, u, v̇, λ) = [H v̇ + C − Bu − J_aᵀλ; J_a v̇ + J̇_a v] = 0
        dr_dx = np.vstack([np.hstack([Dq, Dv]), np.hstack([Aq[rows], Av[rows]])])
        dr_du = np.vstack([-self._B, np.zeros((len(rows), s.nu))])
        sens = -np.linalg.solve(K, np.hstack([dr_dx, dr_du]))
        A = np.zeros((2 * n, 2 * n))
        A[:n, :n], A[:n, n:] = Kd, Kv
        A[n:] = sens[:n, :2 * n]
        B = np.zeros((2 * n, s.nu))
        B[n:] = sens[:n, 2 * n:]
        _, _, J, _, dJv = self.terms(q, v)
        Ja = J[rows]
        F = np.block([[Ja, np.zeros_like(Ja)], [dJv[rows] @ E, Ja]])
        return Linearization(A, B, F, vd, lam, rows)

    def impact_map(self, q, v_minus, rows) -> tuple[np.ndarray, np.ndarray]:
        """Inelastic impact (3.3) onto ``rows``: v₊ and ∂v₊/∂(q, v₋), exactly.

        v₊ = (I − H⁻¹J_aᵀ(J_a H⁻¹ J_aᵀ)⁻¹J_a) v₋: the generalization of (3.3) to several
        rows (and loop closures), J_a a full-rank basis."""
        fn = self._impact_function(tuple(int(r) for r in rows))
        vp, D = fn(q, v_minus)
        D = np.asarray(D)
        if self._tangent is not None:  # ∂/∂q → ∂/∂δ
            nq = self.system.nq
            D = np.hstack([D[:, :nq] @ self._chart(q, v_minus)[0], D[:, nq:]])
        return np.asarray(vp).ravel(), D

    def _impact_function(self, rows: tuple):
        cache = self.__dict__.setdefault("_impact_cache", {})
        if rows not in cache:
            s, n = self.system, self.system.nv
            q, v = ca.SX.sym("q", s.nq), ca.SX.sym("v", n)
            sym = s.sym
            J = ca.vertcat(sym.J_n(q), sym.J_t(q), sym.bilateral_J(q))[list(rows), :]
            H = sym.mass_matrix(q)
            HiJt = ca.solve(H, J.T)
            vp = v - ca.mtimes(HiJt, ca.solve(ca.mtimes(J, HiJt), ca.mtimes(J, v)))
            cache[rows] = ca.Function("impact", [q, v],
                                      [vp, ca.jacobian(vp, ca.vertcat(q, v))])
        return cache[rows]
