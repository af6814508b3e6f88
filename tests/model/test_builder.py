"""Property tests of the builder (random valid trees give SPD H) and its named errors."""
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from contactopt import DimensionError, ModelError, load_urdf
from contactopt.model import (ContactSystem, KinematicTree, LoopClosure, PointContact, fixed,
                              prismatic, revolute)


@st.composite
def trees(draw):
    base = draw(st.sampled_from(["fixed", "planar", "3d"]))
    tree = KinematicTree(base)
    names = ["world"] if base == "fixed" else []
    if base != "fixed":
        tree.add_floating_base("base", mass=draw(st.floats(0.5, 10)),
                               inertia=draw(st.floats(0.01, 1)))
        names = ["base"]
    n = draw(st.integers(1, 6))
    for k in range(n):
        parent = draw(st.sampled_from(names))
        kinds = ["revolute", "prismatic"] + (["fixed"] if k or base != "fixed" else [])
        kind = draw(st.sampled_from(kinds))
        axis = draw(st.lists(st.floats(-1, 1), min_size=3, max_size=3).filter(
            lambda a: np.linalg.norm(a) > 0.2))
        xyz = draw(st.lists(st.floats(-0.5, 0.5), min_size=3, max_size=3))
        make = {"revolute": revolute, "prismatic": prismatic}.get(kind)
        joint = make(f"j{k}", axis, xyz=xyz) if make else fixed(f"j{k}", xyz=xyz)
        com = draw(st.lists(st.floats(-0.3, 0.3), min_size=3, max_size=3))
        tree.add_body(f"b{k}", parent=parent, joint=joint, mass=draw(st.floats(0.1, 5)),
                      com=com, inertia=np.diag(draw(st.lists(st.floats(0.01, 0.5),
                                                             min_size=3, max_size=3))))
        names.append(f"b{k}")
    return tree


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(trees(), st.integers(0, 2 ** 31))
def test_random_trees_have_spd_mass_matrix(tree, seed):
    system = ContactSystem(tree, joint_limits=False)
    rng = np.random.default_rng(seed)
    q = rng.uniform(-2, 2, system.nq)
    if system.has_quaternion:
        q[3:7] /= np.linalg.norm(q[3:7])
    H = system.mass_matrix(q)
    np.testing.assert_allclose(H, H.T, atol=1e-12)
    assert np.linalg.eigvalsh(H).min() > 0
    # kinetic energy is ½ vᵀ H v, and the bias at rest is gravity alone: −∂U/∂q direction
    v = rng.normal(size=system.nv)
    assert system.kinetic_energy(q, v) == pytest.approx(0.5 * v @ H @ v, rel=1e-10)


def test_tree_without_freedom_is_refused():
    tree = KinematicTree("fixed", name="statue")
    tree.add_body("a", parent="world", joint=fixed("weld"), mass=1.0)
    with pytest.raises(ModelError, match="model 'statue' has no degrees of freedom"):
        ContactSystem(tree)


def _chain():
    tree = KinematicTree("fixed", name="chain")
    tree.add_body("a", parent="world", joint=revolute("ja", "y"), mass=1.0, com=(0, 0, -0.5),
                  inertia=0.1)
    return tree


@pytest.mark.parametrize("build, message", [
    (lambda: _chain().add_body("b", parent="nowhere", joint=revolute("jb"), mass=1.0),
     "body 'b': parent 'nowhere' does not exist"),
    (lambda: _chain().add_body("b", parent="a", joint=revolute("jb"), mass=-1.0),
     "body 'b': mass must be nonnegative"),
    (lambda: _chain().add_body("a", parent="a", joint=revolute("jb"), mass=1.0),
     "body 'a': a body of this name exists already"),
    (lambda: revolute("jx", "w"), "joint 'jx': axis 'w' is not one of"),
    (lambda: revolute("jx", (0, 0, 0)), "joint 'jx': joint axis must be a nonzero 3-vector"),
    (lambda: KinematicTree("wobbly"), "base 'wobbly' is not one of"),
    (lambda: _chain().add_body("b", parent="a", joint=revolute("jb"), mass=1.0,
                               inertia=np.diag([1, -1, 1])),
     "body 'b': inertia matrix is not positive semidefinite"),
])
def test_builder_errors_name_the_element(build, message):
    with pytest.raises(ModelError, match=message.replace("(", r"\(")):
        build()


def test_contact_on_missing_body_is_named():
    with pytest.raises(ModelError, match="contact 'toe': body 'foot' does not exist"):
        ContactSystem(_chain(), [PointContact("toe", "foot", (0, 0, 0))], planar=True)
    with pytest.raises(ModelError, match="loop closure 'pin': body 'ghost' does not exist"):
        ContactSystem(_chain(), bilateral=[LoopClosure("pin", "ghost", (0, 0, 0))],
                      planar=True)


def test_massless_joint_is_refused():
    tree = _chain()
    tree.add_body("b", parent="a", joint=revolute("jb"), mass=0.0)
    with pytest.raises(ModelError, match="joint 'jb': no mass moves with it"):
        ContactSystem(tree, planar=True)


def test_wrong_state_size_is_named():
    system = ContactSystem(_chain(), planar=True)
    with pytest.raises(DimensionError, match="q must have 1 entries, got 3"):
        system.mass_matrix([0.0, 1.0, 2.0])


URDF_OK = """<robot name="r">
  <link name="base"/>
  <link name="l1"><inertial><mass value="1"/><inertia ixx="0.1" ixy="0" ixz="0" iyy="0.1"
     iyz="0" izz="0.1"/></inertial></link>
  <joint name="j1" type="revolute"><parent link="base"/><child link="l1"/>
     <axis xyz="0 1 0"/><limit lower="-1" upper="1" effort="5" velocity="1"/></joint>
</robot>"""


@pytest.mark.parametrize("xml, message", [
    (URDF_OK.replace('type="revolute"', 'type="spherical"'),
     "joint 'j1': joint type 'spherical' is not supported"),
    (URDF_OK.replace('<mass value="1"/>', ''), "link 'l1': <inertial> has no <mass>"),
    (URDF_OK.replace('<mass value="1"/>', '<mass value="0"/>'),
     "link 'l1': mass must be positive"),
    (URDF_OK.replace('<inertia ixx="0.1" ixy="0" ixz="0" iyy="0.1"\n     iyz="0" izz="0.1"/>',
                     ''), "link 'l1': <inertial> has no <inertia>"),
    (URDF_OK.replace('<parent link="base"/>', '<parent link="l1"/>'),
     "link 'l1' already has parent|cycle"),
    (URDF_OK.replace('<child link="l1"/>', '<child link="l9"/>'),
     "joint 'j1': child link 'l9' does not exist"),
    ("<robot><link", "not well-formed"),
])
def test_urdf_errors_name_the_element(xml, message):
    with pytest.raises(ModelError, match=message):
        load_urdf(xml)


def test_urdf_contact_on_missing_link():
    with pytest.raises(ModelError, match="contact 'c': body 'l7' does not exist"):
        load_urdf(URDF_OK, contacts=[PointContact("c", "l7", (0, 0, 0))], planar=True)


def test_urdf_entities_are_refused():
    bomb = ('<?xml version="1.0"?><!DOCTYPE r [<!ENTITY a "aaaaaaaaaa">'
            '<!ENTITY b "&a;&a;&a;&a;&a;&a;&a;&a;">]><robot name="&b;"></robot>')
    with pytest.raises(ModelError, match="URDF refused"):
        load_urdf(bomb)


def test_urdf_loads_limits_and_actuation():
    system = load_urdf(URDF_OK, planar=True)
    assert (system.nq, system.nu, system.n_contacts) == (1, 1, 2)
    np.testing.assert_allclose(system.phi([0.25]), [1.25, 0.75])
    assert system.effort_limits.tolist() == [5.0]


def test_urdf_contacts_from_plain_dicts():
    system = load_urdf(URDF_OK, contacts=[{"name": "tip", "link": "l1", "point": [0, 0, -1],
                                           "mu": 0.4}], planar=True, joint_limits=False)
    assert system.contacts[0].name == "tip" and system.mu.tolist() == [0.4]
    assert system.phi([0.0])[0] == pytest.approx(-1.0)
    with pytest.raises(ModelError, match="contact 0: keys must be among"):
        load_urdf(URDF_OK, contacts=[{"body": "l1"}], planar=True)
