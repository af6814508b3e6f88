"""Control design for the balancing robot (6.4.4) and the options it needs."""
import numpy as np
import pytest

from contactopt.studies.balancing_robot_control import KD, KP, energy_shape, robot_form
from contactopt.verify.contact.conditions import lyapunov_rate


@pytest.mark.parametrize("degree", [1, 3])
def test_pd_closed_loop_energy_decreases_exactly(degree):
    # the truncated Lagrangian keeps the energy balance: with u = −K_p θ_t − K_d θ̇_t,
    # d(E + K_p θ_t²/2)/dt = −K_d θ̇_t² identically (the start of Algorithm 6.1)
    form = robot_form(degree)
    t, vt = form.var("torso"), form.var("v_torso")
    V = form.energy + (KP / 2) * t * t
    rate = lyapunov_rate(form, V, (-KP * t - KD * vt,))
    residual = rate + KD * vt * vt
    assert np.abs(residual.const).max(initial=0.0) < 1e-9


def test_energy_shape_follows_the_linear_potential():
    form = robot_form(1)
    G1, G2 = energy_shape(form, 1.0), energy_shape(form, 2.0)
    iz = form.vars.index("hub_z")
    it = form.vars.index("torso")
    assert G1[iz, iz] == pytest.approx(29.43 ** 2, rel=1e-3)      # (m g z / ℓ)² ≤ 1
    assert G2[iz, iz] == pytest.approx(G1[iz, iz] / 4)
    assert G1[it, it] == pytest.approx(-0.5 * 4.905 + KP / 2, rel=1e-3)  # gravity + K_p/2
    assert np.linalg.eigvalsh(G1).min() > 0
    with pytest.raises(ValueError):
        energy_shape(form, -1.0)


def test_u_bound_limits_the_designed_gains():
    from contactopt.robots import PointMassParams, point_mass
    from contactopt.verify.contact import FormOptions, polynomial_form
    from contactopt.verify.contact.control import design_controller
    from contactopt.verify.contact.programs import VerifyOptions

    form = polynomial_form(point_mass(PointMassParams(actuated=("x",), mu=0.5)),
                           FormOptions(drop=("x",)))
    res = design_controller(form, u0=(-1.0 * form.var("v_x"),), degree_V=2, degree_u=1,
                            G_I0=np.diag([400.0, 4.0, 4.0]), G_O0=np.diag([1.0, 0.25, 0.25]),
                            options=VerifyOptions(max_iters=1, u_bound=1.2))
    assert res.verified, res.summary()
    assert np.abs(res.u[0].const).max() <= 1.2 + 1e-6


def test_balancing_robot_quick(run_study):
    code, m, _ = run_study("balancing-robot-control")
    assert m["checks"]["controller_certificate"]
    assert m["sampled_states_inside_that_failed"] == 0 and m["sampled_inside"] > 0
    assert m["region_trace"] < m["initial_region_trace"]
    assert code == 0 and m["success"]


def test_volume_objective_measure_and_bad_input():
    from contactopt.errors import ModelError
    from contactopt.sos import SosProgram
    from contactopt.verify.contact.builder import _trace
    from contactopt.verify.contact.programs import _volume_measure, verify_region, VerifyOptions

    G = np.diag([4.0, 1.0, 0.25])
    assert _volume_measure(G) == pytest.approx(1.0)          # det = 1
    assert _volume_measure(4 * G) == pytest.approx(4.0)
    prog = SosProgram("t")
    h = prog.new_psd_matrix(2, name="G")
    with pytest.raises(ModelError, match="symmetric 2 × 2"):
        _trace(prog, h, 2, np.array([[1.0, 2.0], [0.0, 1.0]]))
    with pytest.raises(ValueError, match="objective"):
        verify_region(robot_form(1), degree=2, G_I0=np.eye(7), G_O0=np.eye(7),
                      V0=robot_form(1).energy, options=VerifyOptions(objective="area"))


@pytest.mark.slow
def test_full_form_initialize_with_sdsos_blocks():
    # the thesis-size INITIALIZE (cubic Taylor, quartic V, PD law): dense, it needed
    # > 10 GiB; with the Gram blocks of ≥ 50 monomials SDSOS (an inner approximation) it
    # is feasible and its certificate passes the independent check (≈ 1.5 min, 0.35 GiB)
    from contactopt.sos import SolveOptions, SosKind
    from contactopt.studies.balancing_robot_control import MIRROR, RELAX
    from contactopt.verify.contact.builder import Pieces
    from contactopt.verify.contact.programs import VerifyOptions, _solve
    from contactopt.verify.contact.symmetry import reflection

    form = robot_form(3)
    opts = VerifyOptions(solve=SolveOptions(raise_on_failure=False, time_limit_s=900))
    u0 = (-KP * form.var("torso") - KD * form.var("v_torso"),)
    pieces = Pieces(V=4, G_O=energy_shape(form, 1.4), G_I=energy_shape(form, 0.5), u=u0,
                    symmetry=reflection(form, MIRROR), friction="vertices", u_bound=30.0,
                    boost=2, boost_up_to=4, relax=RELAX)
    built, res, check, _ = _solve(form, pieces, opts, "INITIALIZE")
    grams = built.prog.grams
    assert max(g.size for g in grams) == 120
    assert all((g.kind is SosKind.SDSOS) == (g.size >= RELAX[0]) for g in grams if g.vars)
    assert res.status.value in ("solved", "inaccurate")
    assert check.verified, check.summary()
    assert check.worst_margin > -1e-6
