"""H, C and contact Jacobians against Pinocchio (numeric) on the same URDF."""
import numpy as np
import pytest

pin = pytest.importorskip("pinocchio", reason="Pinocchio is the test oracle ([dev] extra)")

from contactopt import load_urdf  # noqa: E402
from contactopt.model import ContactSystem  # noqa: E402
from contactopt.model.urdf_export import to_urdf  # noqa: E402
from contactopt.robots import five_link_biped, spring_flamingo  # noqa: E402

from .trees import arm_tree, quadruped_tree, random_state  # noqa: E402


def _pin_model(system: ContactSystem):
    xml = to_urdf(system.tree)
    if system.has_quaternion:
        model = pin.buildModelFromXML(xml, pin.JointModelFreeFlyer())
    else:
        model = pin.buildModelFromXML(xml)
    model.gravity.linear = np.array([0, 0, -system.tree.gravity])
    return model, xml


def _permutation(system, model):
    """Our q/v indices → Pinocchio's, matched by joint name."""
    q_perm, v_perm = [], []
    offset = 0
    if system.has_quaternion:
        q_perm += list(range(7))
        v_perm += list(range(6))
        offset = 1
    for b, qs, vs in zip(system.tree.bodies, system.index.q_start, system.index.v_start):
        if b.joint.nv != 1:
            continue
        jid = model.getJointId(b.joint.name)
        q_perm.append((qs, model.joints[jid].idx_q))
        v_perm.append((vs, model.joints[jid].idx_v))
    return q_perm, v_perm


def _to_pin(system, model, q, v):
    qp, vp = np.zeros(model.nq), np.zeros(model.nv)
    qmap, vmap = _permutation(system, model)
    for item in qmap:
        ours, theirs = item if isinstance(item, tuple) else (item, item)
        qp[theirs] = q[ours]
    for item in vmap:
        ours, theirs = item if isinstance(item, tuple) else (item, item)
        vp[theirs] = v[ours]
    P = np.zeros((system.nv, model.nv))
    for item in vmap:
        ours, theirs = item if isinstance(item, tuple) else (item, item)
        P[ours, theirs] = 1.0
    return qp, vp, P


def _contact_jacobian_pin(system, model, data, qp, contact):
    fid = model.getFrameId(contact.body)
    frame = model.frames[fid]
    placement = frame.placement * pin.SE3(np.eye(3), contact.point)
    new = model.addFrame(pin.Frame(f"pt_{contact.name}", frame.parentJoint, placement,
                                   pin.FrameType.OP_FRAME))
    data = model.createData()
    pin.computeJointJacobians(model, data, qp)
    pin.updateFramePlacements(model, data)
    return pin.getFrameJacobian(model, data, new, pin.LOCAL_WORLD_ALIGNED)[:3]


def _systems(rng):
    q_tree, q_contacts = quadruped_tree(rng)
    a_tree, a_contacts = arm_tree(rng)
    yield five_link_biped()
    yield spring_flamingo()
    yield ContactSystem(q_tree, q_contacts)
    yield ContactSystem(a_tree, a_contacts)


@pytest.mark.parametrize("source", ["builder", "urdf"])
@pytest.mark.parametrize("which", range(4))
def test_against_pinocchio(which, source):
    """Five-link biped and Spring Flamingo (planar floating), a 3D floating quadruped and a
    branched fixed-base arm, built with the builder or loaded from URDF."""
    rng = np.random.default_rng(which)
    system = list(_systems(rng))[which].with_options(joint_limits=False)
    model, xml = _pin_model(system)
    if source == "urdf":
        system = load_urdf(xml, floating_base="3d" if system.has_quaternion else None,
                           contacts=[c.constraint for c in system.contacts],
                           planar=system.planar, joint_limits=False)
    data = model.createData()
    worst = 0.0
    for _ in range(5):
        q, v = random_state(system, rng)
        qp, vp, P = _to_pin(system, model, q, v)
        M = pin.crba(model, data, qp)
        M = np.triu(M) + np.triu(M, 1).T
        H = system.mass_matrix(q)
        np.testing.assert_allclose(H, P @ M @ P.T, atol=1e-9, rtol=0)
        C_ref = P @ pin.nonLinearEffects(model, data, qp, vp)
        damping = np.array([0.0] * system.nv)
        for b, vs in zip(system.tree.bodies, system.index.v_start):
            if b.joint.nv == 1:
                damping[vs] = b.joint.damping
        np.testing.assert_allclose(system.bias(q, v) - damping * v, C_ref, atol=1e-9, rtol=0)
        Jn, Jt = system.J_n(q), system.J_t(q)
        for c in system.contacts:
            J3 = _contact_jacobian_pin(system, model, data, qp, c.constraint) @ P.T
            np.testing.assert_allclose(Jn[c.index], J3[2], atol=1e-9)
            tangent = [0] if system.planar else [0, 1]
            np.testing.assert_allclose(Jt[list(c.tangent_rows)], J3[tangent], atol=1e-9)
        worst = max(worst, np.abs(H - P @ M @ P.T).max())
    assert worst < 1e-9


def test_urdf_round_trip_matches_builder(rng):
    """load_urdf(to_urdf(tree)) is the same system as the builder's."""
    tree, contacts = quadruped_tree(rng)
    ours = ContactSystem(tree, contacts, joint_limits=False)
    loaded = load_urdf(to_urdf(tree), floating_base="3d", contacts=contacts,
                       joint_limits=False)
    assert (loaded.nq, loaded.nv) == (ours.nq, ours.nv) == (13, 12)
    q, v = random_state(ours, rng)
    perm = [loaded.v_names.index(n) for n in ours.v_names]
    qperm = [loaded.q_names.index(n) for n in ours.q_names]
    ql, vl = np.empty(ours.nq), np.empty(ours.nv)
    ql[qperm], vl[perm] = q, v
    np.testing.assert_allclose(loaded.mass_matrix(ql)[np.ix_(perm, perm)],
                               ours.mass_matrix(q), atol=1e-12)
    np.testing.assert_allclose(loaded.bias(ql, vl)[perm], ours.bias(q, v), atol=1e-12)
    np.testing.assert_allclose(loaded.phi(ql), ours.phi(q), atol=1e-12)
