"""The contact LCP of one time step (3.7)–(3.13), as one fused CasADi function.

Unknowns are impulses (force × h): ``z = [λ_N (m), λ_D (n_d), γ (n_f)]`` where the
friction directions ``J_D`` are ``±J_T`` for planar contacts (the exact planar cone of
(3.11)–(3.13): λ_T = λ_T+ − λ_T−) and ``Dᵀ J_T`` with d unit directions in 3D (the
polyhedral cone of (4.18)). With ``v_{k+1} = v_free + A z_{N,D}``:

    w_N = φ(q_k)/h + J_N v_{k+1}          ≥ 0 ⊥ λ_N ≥ 0      (3.10), divided by h
    w_D = E γ + J_D v_{k+1}               ≥ 0 ⊥ λ_D ≥ 0      (3.12)–(3.13)
    w_γ = μ λ_N − Eᵀ λ_D                  ≥ 0 ⊥ γ ≥ 0        (3.11)

``v_free = v_k + H⁻¹(h (B u − C) + p)`` is (3.8) without contact (p: a disturbance
impulse). Joint limits are normal rows with no friction rows (μ = 0). Loop closures are
held as equalities ``J_eq v_{k+1} = −φ_eq/h`` (velocity-level stabilization): they are
eliminated, so ``A = P Jᵀ`` with ``P = H⁻¹ − H⁻¹J_eqᵀ S⁻¹ J_eq H⁻¹``, ``S = J_eq H⁻¹ J_eqᵀ``.

The same function with ``phi_weight = 0`` and ``h = 0`` gives the velocity-level
frictional impact LCP (v_free = v₋). H, C, J are evaluated at ``q̄`` (the thesis's
choice of linearization point, e.g. q̄ = q_k or q_k + h v_k) and φ at q_k.
"""
from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from ..errors import ModelError
from ..model import ContactSystem, friction_basis_2d

_REG = 1e-10  # Tikhonov term on S, for redundant loop closures


@dataclass(frozen=True)
class ContactLayout:
    """Where each unknown of the contact LCP sits; fixed for a system and d."""

    m: int                      # normal rows (contacts and joint limits)
    friction: tuple[int, ...]   # indices of contacts with friction rows
    d: int                      # directions per friction contact
    D: np.ndarray               # the directions in tangent coordinates: (1 or 2) × d
    tangent_rows: tuple[tuple[int, ...], ...]  # rows of J_T per friction contact
    n_tangent: int              # rows of J_T in the system (all contacts)

    @property
    def nf(self) -> int:
        """Number of frictional contacts."""
        return len(self.friction)

    @property
    def nd(self) -> int:
        """Number of friction-basis directions in all."""
        return self.nf * self.d

    @property
    def nc(self) -> int:        # impulse unknowns (columns of A)
        """Impulse unknowns: normal plus friction-basis impulses."""
        return self.m + self.nd

    @property
    def n(self) -> int:         # LCP size
        """Size of the LCP (impulses plus one slack γ per frictional contact)."""
        return self.m + self.nd + self.nf


def layout_of(system: ContactSystem, d: int = 4) -> ContactLayout:
    """The LCP's layout for ``system``: which contacts carry friction and the basis D (d
    directions in 3D)."""
    friction = tuple(c.index for c in system.contacts if c.tangent_rows and c.mu > 0)
    if system.planar:
        D, dd = np.array([[1.0, -1.0]]), 2
    else:
        D, dd = friction_basis_2d(d), d
    rows = tuple(system.contacts[i].tangent_rows for i in friction)
    return ContactLayout(m=system.n_contacts, friction=friction, d=dd, D=D,
                         tangent_rows=rows, n_tangent=system.n_tangent)


def build_step_function(system: ContactSystem, layout: ContactLayout) -> ca.Function:
    """The fused SX function ``x ↦ [M (row-major), b, v_free, A (row-major)]``.

    ``x = [q̄, q_k, v_k, u, h, phi_weight, p]``.
    """
    nq, nv, nu = system.nq, system.nv, system.nu
    s = system.sym
    qb, qk, v = ca.SX.sym("qbar", nq), ca.SX.sym("q", nq), ca.SX.sym("v", nv)
    u, h, wphi, p = (ca.SX.sym("u", nu), ca.SX.sym("h"), ca.SX.sym("phi_weight"),
                     ca.SX.sym("p", nv))
    H, C = s.mass_matrix(qb), s.bias(qb, v)
    Jn, Jt = s.J_n(qb), s.J_t(qb)
    phi = s.phi(qk)
    rows = [Jn]
    for rws in layout.tangent_rows:
        Jc = ca.vertcat(*[Jt[r, :] for r in rws])
        rows.append(ca.mtimes(ca.DM(layout.D.T), Jc))
    Jc = ca.vertcat(*rows) if layout.nc else ca.SX(0, nv)
    rhs = h * (ca.mtimes(ca.DM(system.B), u) - C) + p if nu else h * (-C) + p
    sol = ca.solve(H, ca.horzcat(rhs, Jc.T))
    vfree, A = v + sol[:, 0], sol[:, 1:]
    if system.n_bilateral:
        Jb, phib = s.bilateral_J(qb), s.bilateral_phi(qk)
        HiJb = ca.solve(H, Jb.T)
        S = ca.mtimes(Jb, HiJb) + _REG * ca.DM.eye(Jb.shape[0])
        corr = ca.solve(S, ca.horzcat(-wphi * phib - ca.mtimes(Jb, vfree), ca.mtimes(Jb, A)))
        vfree = vfree + ca.mtimes(HiJb, corr[:, 0])
        A = A - ca.mtimes(HiJb, corr[:, 1:])
    W = ca.mtimes(Jc, A)
    m, nd, nf, n = layout.m, layout.nd, layout.nf, layout.n
    M = ca.SX.zeros(n, n)
    M[:m + nd, :m + nd] = W
    b = ca.SX.zeros(n)
    b[:m + nd] = ca.mtimes(Jc, vfree)
    b[:m] += wphi * phi
    for k, i in enumerate(layout.friction):
        r = m + k * layout.d
        M[r:r + layout.d, m + nd + k] = 1.0                 # E
        M[m + nd + k, r:r + layout.d] = -1.0                # −Eᵀ
        M[m + nd + k, i] = system.contacts[i].mu            # μ
    x = ca.vertcat(qb, qk, v, u, h, wphi, p)
    out = ca.vertcat(ca.reshape(M.T, -1, 1), b, vfree, ca.reshape(A.T, -1, 1))
    return ca.Function(f"step_{_safe(system.name)}", [x], [out], ["x"], ["out"])


def _safe(name: str) -> str:
    return "".join(ch if ch.isalnum() else "_" for ch in name)


class StepFunction:
    """Numeric wrapper: evaluate the fused function and split its output (no copies).

    ``self.function`` is the SX function, evaluated here by CasADi's VM; the compiled
    path is :mod:`contactopt.sim.native`.
    """

    def __init__(self, system: ContactSystem, d: int = 4):
        if d < 3 and not system.planar:
            raise ModelError(f"a 3D friction cone needs d ≥ 3 directions, got {d}")
        self.system = system
        self.layout = layout_of(system, d)
        self.function = build_step_function(system, self.layout)
        L, nv = self.layout, system.nv
        self._x = np.zeros(2 * system.nq + nv + system.nu + 2 + nv)
        n, nc = L.n, L.nc
        self._cuts = np.cumsum([n * n, n, nv, nv * nc])
        self._slices = self._input_slices()
        self._nu = system.nu

    def _input_slices(self):
        s = self.system
        sizes = [s.nq, s.nq, s.nv, s.nu, 1, 1, s.nv]
        edges = np.concatenate([[0], np.cumsum(sizes)])
        return [slice(int(a), int(b)) for a, b in zip(edges[:-1], edges[1:])]

    @property
    def x(self) -> np.ndarray:
        """The input buffer that :meth:`pack` fills (native runs read it in place)."""
        return self._x

    def input_slice(self, name: str) -> slice:
        """Where ``name`` (q_bar, q, v, u, h, phi_weight, p) sits in the input vector."""
        return self._slices[("q_bar", "q", "v", "u", "h", "phi_weight", "p").index(name)]

    def pack(self, q_bar, q, v, u, h: float, phi_weight: float, p=None) -> np.ndarray:
        """The input vector x (a reused buffer)."""
        x, sl = self._x, self._slices
        x[sl[0]], x[sl[1]], x[sl[2]] = q_bar, q, v
        if self._nu:
            x[sl[3]] = u
        x[sl[4]], x[sl[5]] = h, phi_weight
        x[sl[6]] = 0.0 if p is None else p
        return x

    def __call__(self, q_bar, q, v, u, h: float, phi_weight: float, p=None):
        """(M, b, v_free, A) as NumPy arrays."""
        x = self.pack(q_bar, q, v, u, h, phi_weight, p)
        return self.split(np.asarray(self.function(x)).ravel())

    def split(self, out: np.ndarray):
        """(M, b, v_free, A) views into one flat output."""
        L, nv = self.layout, self.system.nv
        c = self._cuts
        M = out[:c[0]].reshape(L.n, L.n)
        return M, out[c[0]:c[1]], out[c[1]:c[2]], out[c[2]:c[3]].reshape(nv, L.nc)
