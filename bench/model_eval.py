"""Median time per numeric evaluation of (H, C, φ, J) for the five-link biped and Spring
Flamingo: ours (CasADi VM and JIT-compiled, one fused call) beside Pinocchio's C++ (crba,
nonLinearEffects, frame placements and contact Jacobians) on the same URDF.

    python bench/model_eval.py
"""
from __future__ import annotations

import numpy as np

from _table import median_time, report
from contactopt.model.urdf_export import to_urdf
from contactopt.robots import five_link_biped, spring_flamingo


def _pinocchio_eval(system):
    import pinocchio as pin

    model = pin.buildModelFromXML(to_urdf(system.tree))
    frames = []
    for c in system.contacts:
        con = c.constraint
        if not hasattr(con, "terrain"):
            continue
        f = model.frames[model.getFrameId(con.body)]
        frames.append(model.addFrame(pin.Frame(f"c_{con.name}", f.parentJoint,
                                               f.placement * pin.SE3(np.eye(3), con.point),
                                               pin.FrameType.OP_FRAME)))
    data = model.createData()
    q = np.array(system.nominal_q)
    v = np.full(system.nv, 0.1)

    def evaluate():
        pin.crba(model, data, q)
        pin.nonLinearEffects(model, data, q, v)
        pin.computeJointJacobians(model, data, q)
        pin.updateFramePlacements(model, data)
        for fid in frames:
            data.oMf[fid].translation[2]
            pin.getFrameJacobian(model, data, fid, pin.LOCAL_WORLD_ALIGNED)
    return evaluate


def main() -> None:
    rows = []
    for factory in (five_link_biped, spring_flamingo):
        vm = factory()
        jit = factory(jit=True)
        q, v = vm.nominal_q, np.full(vm.nv, 0.1)
        for a, b in zip(vm.contact_terms(q, v), jit.contact_terms(q, v)):
            np.testing.assert_allclose(a, b, atol=1e-10)
        t_vm = median_time(lambda: vm.contact_terms(q, v))
        t_jit = median_time(lambda: jit.contact_terms(q, v))
        jit.contact_terms(q, v)
        raw = jit._numeric["contact_terms"]
        t_raw = median_time(lambda: raw(q, v))
        try:
            t_pin = median_time(_pinocchio_eval(vm))
        except ImportError:
            t_pin = None
        rows.append({"model": vm.name, "nv": vm.nv, "contacts": vm.n_contacts,
                     "ours_vm_us": t_vm * 1e6, "ours_jit_us": t_jit * 1e6,
                     "ours_jit_unchecked_us": t_raw * 1e6,
                     "pinocchio_us": None if t_pin is None else t_pin * 1e6,
                     "jit_over_pinocchio": None if t_pin is None else t_jit / t_pin})
    report("model_eval", rows, ["model", "nv", "contacts", "ours_vm_us", "ours_jit_us",
                                "ours_jit_unchecked_us", "pinocchio_us",
                                "jit_over_pinocchio"],
           notes="median of 7 repeats of 200 calls; ours = one fused call returning H, C, "
                 "phi, J_N, J_T as NumPy arrays (unchecked: without the input-size checks) (phi includes joint limits); Pinocchio = "
                 "crba + nonLinearEffects + computeJointJacobians + frame placements + "
                 "one frame Jacobian per terrain contact")


if __name__ == "__main__":
    main()
