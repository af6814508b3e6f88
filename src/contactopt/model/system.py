"""ContactSystem: the one model type every algorithm of contactopt takes.

A ContactSystem is an immutable description (a kinematic tree, its unilateral
constraints — terrain contacts, shape contacts, joint limits — and bilateral constraints)
plus the CasADi Functions derived from it. Numeric methods take and return NumPy arrays;
``system.sym`` holds the symbolic Functions for optimization graphs.

Manipulator equations (3.1): ``H(q) v̇ + C(q, v) = B u + J_N(q)ᵀ λ_N + J_T(q)ᵀ λ_T``,
where C holds Coriolis and centrifugal terms, gravity, joint springs and dampers.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import DimensionError, ModelError, check_vector
from .compiled import NativeFunction, VMFunction
from .constraints import Bilateral, JointLimit, Unilateral, friction_basis_2d
from .dynamics import Indexing
from .symbolic import (SymbolicModel, actuation_matrix, build_symbolic, coordinate_names,
                       neutral_configuration)
from .tree import Base, JointType, KinematicTree


@dataclass(frozen=True)
class ContactInfo:
    """Where one unilateral constraint's rows sit: normal row ``index``, tangent rows."""

    name: str
    index: int
    tangent_rows: tuple[int, ...]
    mu: float
    constraint: Unilateral


class ContactSystem:
    """A rigid-body system with contacts and constraints.

    Parameters
    ----------
    tree : KinematicTree
    contacts : unilateral constraints (PointContact, ShapeContact, JointLimit)
    bilateral : loop closures and pins (LoopClosure)
    joint_limits : add a JointLimit for every finite joint bound (4.7)
    planar : motion in the x–z plane (default: true for a planar floating base)
    nominal_q : a configuration to draw and to start from (default: neutral)
    jit : compile the numeric Functions to native code (cached on disk)
    """

    def __init__(self, tree: KinematicTree, contacts=(), bilateral=(), *,
                 joint_limits: bool = True, planar: bool | None = None,
                 nominal_q=None, jit: bool = False, name: str | None = None,
                 parameters=None):
        tree.validate()
        self._options = dict(contacts=tuple(contacts), bilateral=tuple(bilateral),
                             joint_limits=joint_limits, planar=planar, nominal_q=nominal_q,
                             jit=jit, name=name, parameters=parameters)
        self.tree = tree
        self.name = name or tree.name
        self.parameters = parameters
        self.planar = (tree.base is Base.PLANAR) if planar is None else bool(planar)
        if self.planar and tree.base is Base.FLOATING:
            raise ModelError(f"model {self.name!r}: a 3D floating base cannot be planar")
        self.index = Indexing.of(tree)
        unilateral = list(contacts)
        if joint_limits:
            unilateral += _limits_of(tree)
        names = [c.name for c in unilateral] + [c.name for c in bilateral]
        dup = {n for n in names if names.count(n) > 1}
        if dup:
            raise ModelError(f"model {self.name!r}: constraint names used twice: {sorted(dup)}")
        self.unilateral = tuple(unilateral)
        self.bilateral = tuple(bilateral)
        self.sym: SymbolicModel = build_symbolic(tree, self.index, self.unilateral,
                                                 self.bilateral, self.planar)
        self.B, self.actuator_names, self.effort_limits = actuation_matrix(tree, self.index)
        self.q_names, self.v_names = coordinate_names(tree)
        self.contacts = self._contact_info()
        self.nominal_q = (neutral_configuration(tree, self.index) if nominal_q is None
                          else check_vector("nominal_q", nominal_q, self.nq))
        self.jit = jit
        self._numeric: dict = {}  # filled on first use: JIT compiles only what is called

    # ----------------------------------------------------------------- dimensions
    @property
    def nq(self) -> int:
        """Number of configuration coordinates."""
        return self.index.nq

    @property
    def nv(self) -> int:
        """Number of velocity coordinates (nq − 1 per quaternion base)."""
        return self.index.nv

    @property
    def nu(self) -> int:
        """Number of actuators (columns of B)."""
        return self.B.shape[1]

    @property
    def n_contacts(self) -> int:
        """m: the number of unilateral constraints (rows of φ and J_N)."""
        return len(self.unilateral)

    @property
    def n_tangent(self) -> int:
        """Rows of J_T: one per planar frictional contact, two in 3D."""
        return sum(len(c.tangent_rows) for c in self.contacts)

    @property
    def n_bilateral(self) -> int:
        """Rows of the bilateral (loop-closure) constraints."""
        return int(self.sym.bilateral_phi.size1_out(0))

    @property
    def mu(self) -> np.ndarray:
        """Friction coefficient per unilateral constraint (0 for joint limits)."""
        return np.array([c.mu for c in self.contacts])

    @property
    def has_quaternion(self) -> bool:
        """True for a 3D floating base (q holds a unit quaternion, nq = nv + 1)."""
        return self.tree.base is Base.FLOATING

    def _contact_info(self) -> tuple[ContactInfo, ...]:
        info, row = [], 0
        k = 1 if self.planar else 2
        for i, c in enumerate(self.unilateral):
            rows = () if isinstance(c, JointLimit) else tuple(range(row, row + k))
            row += len(rows)
            info.append(ContactInfo(c.name, i, rows, c.mu, c))
        return tuple(info)

    # ----------------------------------------------------------------- numerics
    def _q(self, q):
        return check_vector("q", q, self.nq)

    def _v(self, v):
        return check_vector("v", v, self.nv)

    def _eval(self, name, *args) -> list[np.ndarray]:
        fn = self._numeric.get(name)
        if fn is None:
            wrap = NativeFunction if self.jit else VMFunction
            fn = self._numeric[name] = wrap(getattr(self.sym, name))
        return fn(*args)

    def _vector(self, name, *args) -> np.ndarray:
        return self._eval(name, *args)[0].ravel()

    def _matrix(self, name, *args) -> np.ndarray:
        return self._eval(name, *args)[0]

    def mass_matrix(self, q) -> np.ndarray:
        """H(q), nv × nv, symmetric positive definite."""
        return self._matrix("mass_matrix", self._q(q))

    def bias(self, q, v) -> np.ndarray:
        """C(q, v) of (3.1): Coriolis, centrifugal, gravity, springs and dampers."""
        return self._vector("bias", self._q(q), self._v(v))

    def phi(self, q) -> np.ndarray:
        """Gaps φ(q) of every unilateral constraint (m)."""
        return self._vector("phi", self._q(q))

    def J_n(self, q) -> np.ndarray:
        """Normal Jacobian J_N(q) (m x nv): φ̇ = J_N v."""
        return self._matrix("J_n", self._q(q))

    def J_t(self, q) -> np.ndarray:
        """Tangential Jacobian J_T(q) (n_tangent x nv)."""
        return self._matrix("J_t", self._q(q))

    def Jdot_v(self, q, v) -> tuple[np.ndarray, np.ndarray]:
        """(J̇_N v, J̇_T v)."""
        q, v = self._q(q), self._v(v)
        return self._vector("Jdot_v_n", q, v), self._vector("Jdot_v_t", q, v)

    def friction_basis(self, q, d: int = 4) -> np.ndarray:
        """J_D (m·d × nv): the polyhedral cone's directions D (4.18) mapped to joint space.

        Planar systems need no polyhedral approximation: d is then 2 (±J_T).
        """
        J_t = self.J_t(q)
        rows = []
        for c in self.contacts:
            if not c.tangent_rows:
                continue
            Jc = J_t[list(c.tangent_rows)]
            D = np.array([[1.0], [-1.0]]) if self.planar else friction_basis_2d(d).T
            rows.append(D @ Jc)
        return np.vstack(rows) if rows else np.zeros((0, self.nv))

    def bilateral_phi(self, q) -> np.ndarray:
        """Residual of the bilateral constraints at q (zero when they hold)."""
        return self._vector("bilateral_phi", self._q(q))

    def bilateral_J(self, q) -> np.ndarray:
        """Jacobian of the bilateral constraints with respect to v."""
        return self._matrix("bilateral_J", self._q(q))

    def bilateral_Jdot_v(self, q, v) -> np.ndarray:
        """J̇ v of the bilateral constraints (the acceleration-level bias)."""
        return self._vector("bilateral_Jdot_v", self._q(q), self._v(v))

    def contact_terms(self, q, v):
        """H, C, φ, J_N, J_T in one fused call (the simulator's hot path)."""
        H, C, phi, Jn, Jt = self._eval("contact_terms", self._q(q), self._v(v))
        return H, C.ravel(), phi.ravel(), Jn, Jt

    def qdot(self, q, v) -> np.ndarray:
        """q̇ = N(q) v (identity unless the base is a quaternion)."""
        return self._vector("qdot", self._q(q), self._v(v))

    def integrate(self, q, v, h: float) -> np.ndarray:
        """q advanced by velocity v over h: q + h v, on the unit sphere for a quaternion."""
        q = self._q(q) + h * self.qdot(q, v)
        return self.normalize(q)

    def normalize(self, q) -> np.ndarray:
        """q with every quaternion rescaled to unit norm."""
        q = np.array(q, dtype=float)
        for i, b in enumerate(self.tree.bodies):
            if b.joint.kind is JointType.FREE:
                s = self.index.q_start[i] + 3
                q[s:s + 4] /= np.linalg.norm(q[s:s + 4])
        return q

    def kinetic_energy(self, q, v) -> float:
        """½ vᵀ H(q) v."""
        return float(self._vector("kinetic_energy", self._q(q), self._v(v))[0])

    def potential_energy(self, q) -> float:
        """Gravitational plus spring potential energy at q."""
        return float(self._vector("potential_energy", self._q(q))[0])

    def energy(self, q, v) -> float:
        """Total mechanical energy (kinetic plus potential)."""
        return self.kinetic_energy(q, v) + self.potential_energy(q)

    def body_poses(self, q) -> tuple[np.ndarray, np.ndarray]:
        """World positions (nb × 3) and rotations (nb × 3 × 3) of every body frame."""
        p, R = self._eval("body_poses", self._q(q))
        nb = len(self.tree.bodies)
        return p.T, R.reshape(3, nb, 3).transpose(1, 0, 2)

    def forward_dynamics(self, q, v, u=None, *, with_bilateral: bool = True) -> np.ndarray:
        """v̇ without contact forces; with loop closures held (index-1 form) if any.

        Solves ``[H Jᵀ; J 0] [v̇; −λ] = [Bu − C; −J̇v]`` for the bilateral constraints.
        """
        q, v = self._q(q), self._v(v)
        u = np.zeros(self.nu) if u is None else check_vector("u", u, self.nu)
        H, C = self.mass_matrix(q), self.bias(q, v)
        rhs = self.B @ u - C
        if not (with_bilateral and self.n_bilateral):
            return np.linalg.solve(H, rhs)
        J = self.bilateral_J(q)
        k = J.shape[0]
        K = np.block([[H, J.T], [J, np.zeros((k, k))]])
        sol = np.linalg.lstsq(K, np.concatenate([rhs, -self.bilateral_Jdot_v(q, v)]),
                              rcond=None)[0]
        return sol[:self.nv]

    # ----------------------------------------------------------------- description
    def with_options(self, **changes) -> "ContactSystem":
        """A copy with other constructor options, e.g. ``system.with_options(jit=True)``."""
        return ContactSystem(self.tree, **{**self._options, **changes})

    def describe(self) -> str:
        """A human-readable summary: sizes, bodies, coordinates, actuators and constraints."""
        lines = [f"model {self.name}: nq={self.nq} nv={self.nv} nu={self.nu} "
                 f"base={self.tree.base.value} planar={self.planar}",
                 f"  bodies: {', '.join(b.name for b in self.tree.bodies if b.mass > 0)}",
                 f"  q: {', '.join(self.q_names)}",
                 f"  actuators: {', '.join(self.actuator_names) or '(none)'}"]
        for c in self.contacts:
            kind = type(c.constraint).__name__
            lines.append(f"  unilateral {c.name} ({kind}, mu={c.mu:g})")
        for b in self.bilateral:
            lines.append(f"  bilateral {b.name} ({type(b).__name__}, axes {','.join(b.axes)})")
        if self.parameters is not None:
            lines.append(f"  parameters: {self.parameters}")
        return "\n".join(lines)

    def __repr__(self) -> str:
        return (f"ContactSystem({self.name!r}, nq={self.nq}, nv={self.nv}, nu={self.nu}, "
                f"contacts={self.n_contacts}, bilateral={self.n_bilateral})")

    def check_state(self, q, v) -> None:
        """Raise a DimensionError naming q or v if a state has the wrong size or NaNs."""
        for label, x, n in (("q", q, self.nq), ("v", v, self.nv)):
            arr = check_vector(label, x, n)
            if not np.all(np.isfinite(arr)):
                raise DimensionError(f"{label} contains NaN or infinity: {arr}")


def _limits_of(tree: KinematicTree) -> list[JointLimit]:
    limits = []
    for b in tree.bodies:
        j = b.joint
        if j.nv != 1:
            continue
        if np.isfinite(j.lower):
            limits.append(JointLimit(f"limit:{j.name}:lower", j.name, j.lower, upper=False))
        if np.isfinite(j.upper):
            limits.append(JointLimit(f"limit:{j.name}:upper", j.name, j.upper, upper=True))
    return limits
