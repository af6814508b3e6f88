"""The perching glider after its feet have struck the wall (6.4.3, MODELS.md).

No public post-contact model exists; this is a model of the described class, with every
value chosen here and kept in :class:`GliderParams`. Two links in the x–z plane: a light
foot link pinned to the wall at the origin (the microspines, a pin joint θ̂1) and the
body joined to it by a torsional spring and damper (θ̂2, relative). The wall is the plane
x = 0 with the glider on the side x < 0; the tail, a point on the body, may strike the
wall and slide along it with Coulomb friction. The thesis's rest state is reproduced:
tail on the wall at θ̂1 = 0.2604, θ̂2 = −0.5207 (the coordinates shifted there in 6.4.3);
the tail length makes the tail touch the wall there and the spring's rest angle makes it
an equilibrium, with a positive tail force.

Failure sets (6.4.3): the nose strikes the wall (its gap −x_nose ≤ 0, :func:`nose_gap`);
the spines are overloaded when the wall must pull the foot off-wall with more than
``spine_limit`` newtons (:func:`pin_force`; the force along +x on the foot, the total
mass times the centre of mass's acceleration minus gravity and the tail force).
"""
from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from ..model import ContactSystem, KinematicTree, PointContact, revolute


@dataclass(frozen=True)
class VerticalWall:
    """The plane x = ``x`` facing −x (a terrain for :class:`PointContact`): φ = x − p_x."""

    x: float = 0.0

    def distance(self, p, planar: bool):
        """Distance of point p from the wall (positive in front of it), the normal and
        tangents."""
        n = np.array([-1.0, 0.0, 0.0])
        T = np.array([[0.0], [0.0], [1.0]]) if planar else np.array([[0, 0], [0, 1.0],
                                                                      [1.0, 0]])
        return self.x - p[0], n, T

    def height_at(self, x: np.ndarray) -> np.ndarray:
        """A wall has no ground height: NaN everywhere (nothing to draw as terrain)."""
        return np.full_like(np.asarray(x, float), np.nan)


@dataclass(frozen=True)
class GliderParams:
    """Every value chosen here (a glider of about 0.4 kg with a 10 cm leg)."""

    foot_length: float = 0.1
    foot_mass: float = 0.02
    foot_inertia: float = 2e-5
    body_mass: float = 0.4
    body_inertia: float = 0.012
    body_com: tuple = (-0.06, 0.0, 0.05)   # body frame: −x points away from the wall
    nose_length: float = 0.3
    stiffness: float = 1.5                  # N·m/rad
    damping: float = 0.05                   # N·m·s/rad
    mu: float = 0.4                         # tail on the wall
    spine_limit: float = 6.0                # N, pull-off force on the foot
    rest_angles: tuple = (0.2604, -0.5207)  # θ̂1, θ̂2 of the tail-on-wall rest state
    gravity: float = 9.81

    @property
    def tail_length(self) -> float:
        """Distance hip → tail along the body axis that puts the tail on the wall at rest."""
        t1, t2 = self.rest_angles
        return self.foot_length * np.cos(t1) / np.sin(-(t1 + t2))


def _tree(p: GliderParams, spring_rest: float) -> KinematicTree:
    tree = KinematicTree("fixed", gravity=p.gravity, name="perching-glider")
    tree.add_body("foot", parent="world", mass=p.foot_mass,
                  com=(-p.foot_length / 2, 0, 0), inertia=p.foot_inertia,
                  joint=revolute("spine_pin", "y"),
                  shapes=(("segment", (0, 0, 0), (-p.foot_length, 0, 0)),))
    tree.add_body("body", parent="foot", mass=p.body_mass, com=p.body_com,
                  inertia=p.body_inertia,
                  joint=revolute("hip", "y", xyz=(-p.foot_length, 0, 0),
                                 stiffness=p.stiffness, damping=p.damping, rest=spring_rest),
                  shapes=(("segment", (0, 0, -p.tail_length), (0, 0, p.nose_length)),))
    return tree


def _system(p: GliderParams, spring_rest: float, with_nose: bool, **options):
    contacts = [PointContact("tail", "body", (0, 0, -p.tail_length), mu=p.mu,
                             terrain=VerticalWall())]
    if with_nose:
        contacts.append(PointContact("nose", "body", (0, 0, p.nose_length), mu=0.0,
                                     terrain=VerticalWall()))
    return ContactSystem(_tree(p, spring_rest), contacts, planar=True,
                         nominal_q=np.array(p.rest_angles), name="perching-glider",
                         parameters=p, **options)


def spring_rest_angle(p: GliderParams) -> tuple[float, float]:
    """(rest angle of the hip spring, tail normal force) that make ``rest_angles`` an
    equilibrium with the tail on the wall and no tangential force."""
    q = np.array(p.rest_angles)
    base = _system(p, 0.0, False)
    gravity = base.bias(q, np.zeros(2)) - np.array([0.0, p.stiffness * q[1]])
    Jn = base.J_n(q)[0]
    lam = gravity[0] / Jn[0]
    rest = q[1] - (Jn[1] * lam - gravity[1]) / p.stiffness
    return float(rest), float(lam)


def perching_glider(p: GliderParams = GliderParams(), *, with_nose: bool = False,
                    **options) -> ContactSystem:
    """The glider of the module docstring. ``with_nose`` adds the nose as a frictionless
    unilateral constraint (for the nose-strike gap only; the safety study treats a nose
    strike as failure, not as a contact)."""
    rest, lam = spring_rest_angle(p)
    if not lam > 0:
        raise ValueError(f"GliderParams give a tail force {lam:.3g} ≤ 0 at rest; move "
                         "body_com away from the wall")
    return _system(p, rest, with_nose, **options)


def nose_gap(system: ContactSystem, q) -> ca.SX | np.ndarray:
    """−x of the nose (≥ 0 while the nose is off the wall); q symbolic or numeric."""
    p = system.parameters
    pos, rot = system.sym.body_poses(q)
    i = system.tree.body_names().index("body")
    nose = pos[:, i] + ca.mtimes(rot[:, 3 * i:3 * i + 3], ca.DM([0, 0, p.nose_length]))
    return -nose[0]


def centre_of_mass_x(system: ContactSystem, q):
    """x of the glider's centre of mass (symbolic in q)."""
    pos, rot = system.sym.body_poses(q)
    total, mass = 0, 0.0
    for i, b in enumerate(system.tree.bodies):
        if b.mass:
            c = pos[:, i] + ca.mtimes(rot[:, 3 * i:3 * i + 3], ca.DM(list(b.com)))
            total = total + b.mass * c[0]
            mass += b.mass
    return total / mass, mass


def pin_force(system: ContactSystem, q, v, vdot, tail_force_x: float = 0.0) -> np.ndarray:
    """The wall's force along +x on the foot: M c̈_x − F_tail,x (gravity is along z)."""
    qs = ca.SX.sym("q", 2)
    cx, mass = centre_of_mass_x(system, qs)
    J = ca.jacobian(cx, qs)
    Hc = ca.jacobian(J, qs)
    f = ca.Function("cddot", [qs], [J, Hc])
    Jn, Hn = (np.asarray(a, float) for a in f(q))
    acc = float(Jn.ravel() @ vdot + v @ Hn @ v)
    return mass * acc - tail_force_x


__all__ = ["GliderParams", "VerticalWall", "centre_of_mass_x", "nose_gap", "perching_glider",
           "pin_force", "spring_rest_angle"]
