"""Regional verification (6.25) of the rimless wheel on two spokes and the program sizes
of the contact family (6.3.5)."""
import numpy as np
import pytest

from contactopt.studies.rimless_wheel_lyapunov import energy_level, initial_sets, spoke_wheel
from contactopt.verify.contact import FormOptions, VerifyOptions, polynomial_form
from contactopt.verify.contact.builder import Pieces, build, program_size
from contactopt.verify.contact.programs import _solve
from contactopt.verify.contact.validation import in_region


@pytest.fixture(scope="module")
def wheel():
    system = spoke_wheel(2)
    return system, polynomial_form(system, FormOptions(drop=("hub_x",)))


def test_two_spoke_wheel_rests_at_the_origin(wheel):
    system, form = wheel
    assert form.vars[:3] == ("hub_z", "s_hub_pitch", "c_hub_pitch")
    assert np.allclose(system.phi(system.nominal_q), 0.0, atol=1e-12)


def test_initialize_finds_a_scaled_energy(wheel):
    """INITIALIZE of Algorithm 6.1 (G_I0, G_O0 fixed): a quadratic V, certified, that is a
    multiple of energy whose level V = 1 lies below E* (no other equilibrium inside)."""
    system, form = wheel
    G_I0, G_O0 = initial_sets()
    built, res, check, _ = _solve(form, Pieces(V=2, G_O=G_O0, G_I=G_I0, boost=2),
                                  VerifyOptions(), "initialize")
    assert check.verified, check.summary()
    names = {c.name for c in check.conditions}
    assert {"flow (6.2)", "contact spoke0 (6.11)", "contact spoke1 (6.11)",
            "V >= 1 on the boundary of G_O (6.25)"} <= names
    V = res.value(built.V)
    E = form.energy.with_vars(form.vars)
    x = form.values(np.column_stack([np.zeros(50), np.linspace(0.92, 1.0, 50),
                                     np.linspace(-0.3, 0.3, 50)]), np.ones((50, 3)) * 0.3)
    k = np.polyfit(E.evaluate(x), V.with_vars(form.vars).evaluate(x), 1)
    assert abs(k[1]) < 1e-3 and 1.0 / k[0] < energy_level() + 1e-6
    # the verified set contains the equilibrium and not the single-support equilibrium
    a = system.parameters.half_angle
    q = np.array([[0, system.nominal_q[1], 0.0],
                  [0, system.parameters.spoke_length, a]])
    inside = in_region(form, V, q, np.zeros((2, 3)))
    assert inside.tolist() == [True, False]


def test_separable_program_grows_quadratically_in_contacts():
    sizes = []
    for m in (2, 3, 4, 5):
        form = polynomial_form(spoke_wheel(m), FormOptions(drop=("hub_x",)))
        built = build(form, Pieces(V=form.energy, positivity="ball", ball_radius=0.3))
        sizes.append(program_size(built.prog)["psd_blocks"])
    m = np.array([2, 3, 4, 5.0])
    slope = np.polyfit(np.log(m), np.log(sizes), 1)[0]
    assert sizes == sorted(sizes) and slope < 2.5
    # one flow condition, m contact conditions with m − 1 gap multipliers each (6.17)
    assert sizes[-1] - sizes[-2] > sizes[1] - sizes[0]
