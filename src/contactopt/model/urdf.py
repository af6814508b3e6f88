"""URDF plus a contact specification → ContactSystem.

The XML is parsed with defusedxml (no external entities, no entity expansion bombs), and
every element is validated before use: an unknown joint type, a missing inertia, a cycle,
two roots, a contact on a link that does not exist or a non-positive mass raises a
ModelError naming the element.

With a fixed base the root link is the world. With ``floating_base="planar"`` the root
link slides in x and z and pitches about y (nq = nv); with ``"3d"`` it is a free body
whose orientation is a quaternion (nq = nv + 1; see :mod:`contactopt.model.tree`).
Every non-fixed joint is actuated unless ``actuated`` names a subset.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
from defusedxml import ElementTree

from ..errors import ModelError
from .spatial import rpy_matrix
from .constraints import PointContact
from .system import ContactSystem
from .tree import WORLD, KinematicTree, fixed, prismatic, revolute

MAX_URDF_BYTES = 20_000_000


def _floats(text, n, where):
    try:
        vals = [float(t) for t in (text or "").split()]
    except ValueError:
        raise ModelError(f"{where}: expected {n} numbers, got {text!r}") from None
    if len(vals) != n or not np.all(np.isfinite(vals)):
        raise ModelError(f"{where}: expected {n} finite numbers, got {text!r}")
    return np.array(vals)


def _origin(el, where):
    o = el.find("origin")
    if o is None:
        return np.zeros(3), np.eye(3)
    xyz = _floats(o.get("xyz", "0 0 0"), 3, f"{where} origin xyz")
    rpy = _floats(o.get("rpy", "0 0 0"), 3, f"{where} origin rpy")
    return xyz, rpy_matrix(rpy)


def _inertial(link):
    name = link.get("name")
    inertial = link.find("inertial")
    if inertial is None:
        return 0.0, np.zeros(3), np.zeros((3, 3))
    where = f"link {name!r}"
    mass_el, inertia_el = inertial.find("mass"), inertial.find("inertia")
    if mass_el is None:
        raise ModelError(f"{where}: <inertial> has no <mass>")
    if inertia_el is None:
        raise ModelError(f"{where}: <inertial> has no <inertia>")
    try:
        mass = float(mass_el.get("value"))
    except (TypeError, ValueError):
        raise ModelError(f"{where}: mass value {mass_el.get('value')!r} is not a number") from None
    if not mass > 0:
        raise ModelError(f"{where}: mass must be positive, got {mass}")
    keys = ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")
    try:
        ixx, ixy, ixz, iyy, iyz, izz = (float(inertia_el.get(k)) for k in keys)
    except (TypeError, ValueError):
        raise ModelError(f"{where}: <inertia> needs numeric {', '.join(keys)}") from None
    I = np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])
    com, R = _origin(inertial, f"{where} inertial")
    return mass, com, R @ I @ R.T


def _read(path_or_xml) -> str:
    text = str(path_or_xml)
    if not text.lstrip().startswith("<"):
        path = Path(text)
        if not path.is_file():
            raise ModelError(f"URDF file {text!r} does not exist")
        if path.stat().st_size > MAX_URDF_BYTES:
            raise ModelError(f"URDF file {text!r} is larger than {MAX_URDF_BYTES} bytes")
        text = path.read_text()
    return text


def load_urdf(path_or_xml, floating_base=None, contacts=(), *, bilateral=(),
              actuated=None, joint_limits: bool = True, planar: bool | None = None,
              gravity: float = 9.81, jit: bool = False) -> ContactSystem:
    """Build a ContactSystem from a URDF file (or XML string) and a contact list."""
    try:
        root = ElementTree.fromstring(_read(path_or_xml))
    except ElementTree.ParseError as err:
        raise ModelError(f"URDF is not well-formed XML: {err}") from None
    except Exception as err:  # defusedxml's refusals (entities, DTDs)
        raise ModelError(f"URDF refused: {type(err).__name__}: {err}") from None
    if root.tag != "robot":
        raise ModelError(f"URDF root element must be <robot>, got <{root.tag}>")
    links = {}
    for link in root.findall("link"):
        name = link.get("name")
        if not name:
            raise ModelError("a <link> has no name")
        if name in links:
            raise ModelError(f"link {name!r} is defined twice")
        links[name] = link
    joints, parent_of = {}, {}
    for joint in root.findall("joint"):
        jname = joint.get("name")
        where = f"joint {jname!r}"
        p_el, c_el = joint.find("parent"), joint.find("child")
        if p_el is None or c_el is None:
            raise ModelError(f"{where}: needs <parent> and <child>")
        parent, child = p_el.get("link"), c_el.get("link")
        for role, ln in (("parent", parent), ("child", child)):
            if ln not in links:
                raise ModelError(f"{where}: {role} link {ln!r} does not exist")
        if child in parent_of:
            raise ModelError(f"{where}: link {child!r} already has parent "
                             f"{parent_of[child]!r} (a link may have one parent)")
        parent_of[child] = parent
        joints[child] = joint
    roots = [n for n in links if n not in parent_of]
    if len(roots) != 1:
        raise ModelError("the URDF joints form a cycle (no root link)" if not roots else
                         f"the URDF has several root links: {roots}")
    root_link = roots[0]
    base = {None: "fixed", "planar": "planar", "3d": "3d"}.get(floating_base)
    if base is None:
        raise ModelError(f"floating_base must be None, 'planar' or '3d', got {floating_base!r}")
    tree = KinematicTree(base, gravity=gravity, name=root.get("name", "robot"))
    if base != "fixed":
        m, com, I = _inertial(links[root_link])
        if m <= 0:
            raise ModelError(f"link {root_link!r}: a floating base needs an <inertial>")
        tree.add_floating_base(root_link, mass=m, com=com, inertia=I)
    # parents before children
    order, frontier = [], [root_link]
    while frontier:
        cur = frontier.pop(0)
        kids = [c for c, p in parent_of.items() if p == cur]
        order += kids
        frontier += kids
    unreached = sorted(set(links) - {root_link} - set(order))
    if unreached:
        raise ModelError(f"links {unreached} are not connected to the root link "
                         f"{root_link!r}: their joints form a cycle")
    for child in order:
        _add_joint(tree, joints[child], links[child], parent_of[child], root_link, base,
                   actuated)
    contacts = [_contact(c, k) for k, c in enumerate(contacts)]
    return ContactSystem(tree, contacts, bilateral, joint_limits=joint_limits, planar=planar,
                         jit=jit, name=tree.name)


_CONTACT_KEYS = {"name", "link", "point", "mu", "radius"}


def _contact(spec, k: int):
    """A contact object, or a dict ``{name, link, point, mu, radius}`` (e.g. from YAML)."""
    if not isinstance(spec, dict):
        return spec
    unknown = set(spec) - _CONTACT_KEYS
    if unknown or "link" not in spec:
        raise ModelError(f"contact {k}: keys must be among {sorted(_CONTACT_KEYS)} with "
                         f"'link' given; got {sorted(spec)}")
    return PointContact(str(spec.get("name", f"contact{k}")), str(spec["link"]),
                        spec.get("point", (0.0, 0.0, 0.0)), mu=float(spec.get("mu", 1.0)),
                        radius=float(spec.get("radius", 0.0)))


def _add_joint(tree, joint, link, parent, root_link, base, actuated):
    jname = joint.get("name")
    where = f"joint {jname!r}"
    kind = joint.get("type")
    xyz, R = _origin(joint, where)
    axis_el = joint.find("axis")
    axis = _floats(axis_el.get("xyz"), 3, f"{where} axis") if axis_el is not None else \
        np.array([1.0, 0.0, 0.0])
    limit, dyn = joint.find("limit"), joint.find("dynamics")
    kw = {}
    if kind in ("revolute", "prismatic") and limit is not None:
        kw["lower"] = float(limit.get("lower", "-inf"))
        kw["upper"] = float(limit.get("upper", "inf"))
    if kind in ("revolute", "continuous", "prismatic"):
        if limit is not None and limit.get("effort") is not None:
            kw["effort"] = float(limit.get("effort"))
        if dyn is not None:
            kw["damping"] = float(dyn.get("damping", "0"))
        is_actuated = actuated is None or jname in actuated
        kw["gear"] = 1.0 if is_actuated else 0.0
    if kind in ("revolute", "continuous"):
        j = revolute(jname, axis, xyz=xyz, rotation=R, **kw)
    elif kind == "prismatic":
        j = prismatic(jname, axis, xyz=xyz, rotation=R, **kw)
    elif kind == "fixed":
        j = fixed(jname, xyz=xyz, rotation=R)
    else:
        raise ModelError(f"{where}: joint type {kind!r} is not supported (revolute, "
                         "continuous, prismatic, fixed; use floating_base= for a free base)")
    m, com, I = _inertial(link)
    tree_parent = WORLD if (parent == root_link and base == "fixed") else parent
    tree.add_body(link.get("name"), parent=tree_parent, joint=j, mass=m, com=com, inertia=I)
