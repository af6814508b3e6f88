"""The 3D contact conditions (6.18)–(6.21) on a point mass with three slides."""
from contactopt.model import ContactSystem, KinematicTree, PointContact, prismatic
from contactopt.verify.contact import (FormOptions, contact_claim, polynomial_form,
                                       verify_global)


def _point_mass_3d():
    tree = KinematicTree("fixed", name="point-mass-3d")
    tree.add_body("cx", parent="world", mass=0.0, joint=prismatic("x", "x"))
    tree.add_body("cy", parent="cx", mass=0.0, joint=prismatic("y", "y"))
    tree.add_body("m", parent="cy", mass=1.0, inertia=0.0, joint=prismatic("z", "z"))
    return ContactSystem(tree, [PointContact("ground", "m", (0, 0, 0), mu=0.5)],
                         planar=False)


def test_three_dimensional_conditions_and_energy():
    form = polynomial_form(_point_mass_3d(), FormOptions(drop=("x", "y")))
    assert len(form.tangent[0]) == 2
    claim = contact_claim(form, form.energy, 0)
    labels = " ".join(label for label, _ in claim.ineqs + claim.eqs)
    for eq in ("6.12", "6.13", "6.18", "6.19", "6.20", "6.21"):
        assert eq in labels
    assert "lam_t1_ground" in claim.target.vars and "lam_t2_ground" in claim.target.vars
    res = verify_global(form, form.energy)
    assert res.verified, res.summary()
