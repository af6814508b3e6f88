"""The active constraint manifold of one hybrid mode (thesis 5.1).

In a mode, the *active* constraints hold with equality: loop closures always, and the
unilateral constraints the mode names — a sticking contact contributes its normal row and
its tangent rows, a frictionless contact (μ = 0, or named ``"name/normal"``) or a
joint limit only its normal row. Following
(5.1)–(5.2), the active rows give

- the position constraint φ(q) (a contact's tangent rows measure the contact point's
  position along the terrain tangent; it may be made *relative*: ``φ_T(q) = c`` with the
  offset c a free variable of the mode, e.g. a stance foot's x position),
- the velocity constraint ψ(q, v) = J(q) v,
- the acceleration constraint α = J(q) v̇ + J̇(q, v) v.

J may be rank deficient (double support with flat feet, redundant closures): nothing here
inverts it. Naming a constraint the model lacks is refused with the model's list.
"""
from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from ..errors import ModelError
from ..model.constraints import JointLimit, PointContact


NORMAL_ONLY = "/normal"


@dataclass(frozen=True)
class ConstraintRow:
    """One row of an active set: ``name`` is ``<constraint>:n``, ``:t``/``:t1``/``:t2``
    (tangent) or ``<closure>:<axis>``; ``kind`` is normal, tangent or bilateral."""

    name: str
    source: str
    kind: str
    mu: float


class ActiveSet:
    """The active rows of ``system`` for the unilateral constraints named in ``active``.

    Symbolic functions (CasADi, for transcription) ``position(q)``, ``jacobian(q)``,
    ``jdot_v(q, v)`` and their NumPy counterparts ``*_num`` (for independent checks).
    """

    def __init__(self, system, active=(), *, where: str = "mode"):
        self.system = system
        names = {c.name: c for c in system.contacts}
        # "name/normal": the contact holds only its normal row (frictionless), e.g. a flat
        # foot's heel beside its sticking toe, so that J keeps full row rank
        given = tuple(active)
        self.frictionless = frozenset(a[:-len(NORMAL_ONLY)] for a in given
                                      if a.endswith(NORMAL_ONLY))
        active = tuple(a[:-len(NORMAL_ONLY)] if a.endswith(NORMAL_ONLY) else a
                       for a in given)
        missing = [a for a in active if a not in names]
        if missing:
            known = ", ".join(names) or "(none)"
            raise ModelError(f"{where}: model {system.name!r} has no unilateral constraint "
                             f"{', '.join(repr(m) for m in missing)}; its unilateral "
                             f"constraints are {known} (loop closures are always active)")
        if len(set(active)) != len(tuple(active)):
            raise ModelError(f"{where}: a constraint is named twice in {tuple(active)}")
        self.active = tuple(active)
        rows, n_idx, t_idx = [], [], []
        for name in self.active:
            c = names[name]
            rows.append(ConstraintRow(f"{name}:n", name, "normal", c.mu))
            n_idx.append(c.index)
            if c.mu > 0 and c.tangent_rows and name not in self.frictionless:
                tags = ("t",) if len(c.tangent_rows) == 1 else ("t1", "t2")
                for tag, r in zip(tags, c.tangent_rows):
                    rows.append(ConstraintRow(f"{name}:{tag}", name, "tangent", c.mu))
                    t_idx.append(r)
        self.rows = tuple(self._bilateral_rows()) + tuple(rows)
        self._build(n_idx, t_idx)

    def _bilateral_rows(self):
        for b in self.system.bilateral:
            for axis in b.axes:
                yield ConstraintRow(f"{b.name}:{axis}", b.name, "bilateral", 0.0)

    @property
    def size(self) -> int:
        """Number of active constraint rows."""
        return len(self.rows)

    def index(self, row_name: str) -> int:
        """Position of a named row among the active rows."""
        for i, r in enumerate(self.rows):
            if r.name == row_name:
                return i
        raise ModelError(f"no active row {row_name!r}; the rows are "
                         f"{', '.join(r.name for r in self.rows) or '(none)'}")

    def unilateral_contacts(self) -> list[tuple[str, int, list[int], float]]:
        """(contact, normal row, tangent rows, μ) of each active unilateral constraint."""
        out = []
        for name in self.active:
            i = self.index(f"{name}:n")
            t = [j for j, r in enumerate(self.rows) if r.source == name and r.kind == "tangent"]
            out.append((name, i, t, self.rows[i].mu))
        return out

    # ------------------------------------------------------------------ building
    def _tangent_position(self, contact, q):
        """Tᵀ p(q): the contact point's coordinate(s) along the terrain tangent(s)."""
        c = contact.constraint
        k = len(contact.tangent_rows)
        if not isinstance(c, PointContact):
            raise ModelError(f"contact {contact.name!r}: DIRCON can hold only point contacts "
                             f"sticking (the tangent position of a "
                             f"{type(c).__name__} has no closed form)")
        p, R = self.system.sym.body_poses(q)
        i = self.system.tree.body_names().index(c.body)
        center = p[:, i] + ca.mtimes(R[:, 3 * i:3 * i + 3], ca.DM(c.point))
        _, n, T = c.terrain.distance(center, self.system.planar)
        surface = center - c.radius * ca.DM(n)
        return ca.mtimes(ca.DM(np.asarray(T)).T, surface)[:k]

    def _build(self, n_idx, t_idx) -> None:
        s = self.system
        q, v = ca.SX.sym("q", s.nq), ca.SX.sym("v", s.nv)
        pos, jac, jdv = [], [], []
        if s.n_bilateral:
            pos.append(s.sym.bilateral_phi(q))
            jac.append(s.sym.bilateral_J(q))
            jdv.append(s.sym.bilateral_Jdot_v(q, v))
        phi, Jn, Jt = s.sym.phi(q), s.sym.J_n(q), s.sym.J_t(q)
        jn, jt = s.sym.Jdot_v_n(q, v), s.sym.Jdot_v_t(q, v)
        contacts = {c.name: c for c in s.contacts}
        for name in self.active:
            c = contacts[name]
            pos.append(phi[c.index])
            jac.append(Jn[c.index, :])
            jdv.append(jn[c.index])
            if c.mu > 0 and c.tangent_rows and name not in self.frictionless:
                pos.append(self._tangent_position(c, q))
                jac.append(Jt[list(c.tangent_rows), :])
                jdv.append(jt[list(c.tangent_rows)])
        P = ca.vertcat(*pos) if pos else ca.SX(0, 1)
        Jm = ca.vertcat(*jac) if jac else ca.SX(0, s.nv)
        A = ca.vertcat(*jdv) if jdv else ca.SX(0, 1)
        self.position = ca.Function("active_position", [q], [P])
        self.jacobian = ca.Function("active_J", [q], [Jm])
        self.jdot_v = ca.Function("active_Jdot_v", [q, v], [A])

    # ------------------------------------------------------------------ numerics
    def position_num(self, q) -> np.ndarray:
        """Numeric φ of the active rows at q."""
        return np.asarray(self.position(q)).ravel()

    def jacobian_num(self, q) -> np.ndarray:
        """Numeric Jacobian of the active rows at q (rows × nv)."""
        return np.asarray(self.jacobian(q)).reshape(self.size, self.system.nv)

    def jdot_v_num(self, q, v) -> np.ndarray:
        """Numeric J̇v of the active rows."""
        return np.asarray(self.jdot_v(q, v)).ravel()

    def inactive_unilateral(self) -> list[int]:
        """Rows of the model's φ that are not active: guards keep them φ ≥ 0."""
        return [c.index for c in self.system.contacts if c.name not in self.active]

    def is_joint_limit(self, name: str) -> bool:
        """True when the named constraint is a joint limit."""
        c = {c.name: c for c in self.system.contacts}[name]
        return isinstance(c.constraint, JointLimit)
