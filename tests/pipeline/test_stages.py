"""The pipeline's own pieces: mode cleaning and the shared integration-error measure."""
import numpy as np
import pytest
from scipy.integrate import solve_ivp

from contactopt.pipeline.accuracy import IntervalMode, interval_errors
from contactopt.pipeline.gait import gait_spec
from contactopt.pipeline.modes import clean_modes
from contactopt.robots import build_model


def test_clean_modes_merges_runs_and_blips():
    L, R, LR = ("left_foot",), ("right_foot",), ("left_foot", "right_foot")
    seq = [R, R, LR, R, LR, LR, LR, L, L, (), L]
    segs = clean_modes(seq, np.full(len(seq), 0.1), min_steps=2)
    assert [s.feet for s in segs] == [R, LR, L]
    # the one-step LR at step 2 joins the R before it, then the R at step 3 continues it
    assert [(s.start, s.stop) for s in segs] == [(0, 4), (4, 7), (7, 11)]
    assert segs[1].duration == pytest.approx(0.3)
    # a one-step first run is merged forward
    assert [s.feet for s in clean_modes([L, R, R, R], np.ones(4))] == [R]


def test_mirror_map_of_the_biped():
    system = build_model("five-link-biped")
    spec = gait_spec(system)
    M = spec.mirror_matrix()
    names = system.q_names
    q = np.arange(system.nq, dtype=float)
    mirrored = M @ q
    assert mirrored[names.index("left_hip")] == q[names.index("right_hip")]
    assert mirrored[names.index("torso_x")] == q[names.index("torso_x")]
    np.testing.assert_array_equal(M @ M, np.eye(system.nq))
    assert spec.feet == ("left_foot", "right_foot")


def test_interval_error_is_zero_on_a_true_motion_and_sees_a_perturbation():
    system = build_model("acrobot")
    t = np.linspace(0.0, 1.0, 11)
    x0 = np.r_[0.5, -0.3, 0.0, 1.0]
    u = np.array([0.7])

    def f(_t, x):
        return np.r_[x[2:], system.forward_dynamics(x[:2], x[2:], u)]

    sol = solve_ivp(f, (0, 1), x0, t_eval=t, method="DOP853", rtol=1e-12, atol=1e-12)
    q, v = sol.y[:2].T.copy(), sol.y[2:].T.copy()
    modes = [IntervalMode()] * 10
    errors = interval_errors(system, t, q, v, lambda k, tt: u, modes)
    assert np.nanmax(errors) < 1e-8
    q[6, 0] += 1e-3
    errors = interval_errors(system, t, q, v, lambda k, tt: u, modes)
    assert errors[5] == pytest.approx(1e-3, rel=1e-4) and errors[6] > 1e-4


def test_refinement_step_bound_sets_knots_and_bounds_h():
    from contactopt.pipeline.modes import ModeSegment
    from contactopt.pipeline.refine import RefineSettings, dircon_modes

    system = build_model("five-link-biped")
    segs = [ModeSegment(("right_foot",), 0, 2, 0.30), ModeSegment(("left_foot",), 2, 3, 0.05)]
    coarse = dircon_modes(system, segs, RefineSettings())
    assert [m.knots for m in coarse] == [5, 3]
    assert coarse[0].bounds() == pytest.approx((0.15, 0.60))
    fine = dircon_modes(system, segs, RefineSettings(max_step=0.02,
                                                     duration_range=(0.8, 1.25)))
    assert fine[1].bounds() == pytest.approx((0.04, 0.0625))
    # 0.30 s needs 15 steps of at most 0.02 s; the short mode keeps its 2 per step
    assert [m.knots for m in fine] == [16, 4]
    for seg, mode in zip(segs, fine):
        assert seg.duration / (mode.knots - 1) <= 0.02 + 1e-12


def test_flat_foot_modes_hold_rows_of_full_rank():
    from contactopt.pipeline.refine import held_rows
    from contactopt.trajopt.manifold import ActiveSet

    system = build_model("spring-flamingo")
    q = system.nominal_q          # both feet flat on the ground
    feet = ("left_toe", "left_heel", "right_toe", "right_heel")
    held = held_rows(system, feet)
    assert held == ("left_toe", "left_heel/normal", "right_toe", "right_heel/normal")
    J_all = ActiveSet(system, feet).jacobian_num(q)
    J = ActiveSet(system, held).jacobian_num(q)
    # both sticking: 8 rows of rank 6; held: the 6 rows of a basis of the same space
    assert J_all.shape[0] == 8 and np.linalg.matrix_rank(J_all) == 6
    assert J.shape[0] == 6 and np.linalg.matrix_rank(J) == 6
    assert np.linalg.matrix_rank(np.vstack([J_all, J])) == 6
    assert held_rows(system, ("left_toe", "right_heel")) == ("left_toe", "right_heel")


class _ClockAhead:
    """Zero input; its clock runs ``lead`` ahead from ``t_reset`` on (as after an early
    touchdown's phase reset), recorded like QPController's statistics."""

    def __init__(self, nu, lead=0.05, t_reset=0.1):
        self.nu, self.lead, self.t_reset, self.t, self.clock = nu, lead, t_reset, [], []
        self.stats = self

    def arrays(self):
        return {"qp_t": np.array(self.t), "qp_clock": np.array(self.clock)}

    def __call__(self, t, q, v):
        self.t.append(t)
        self.clock.append(t + (self.lead if t >= self.t_reset - 1e-12 else 0.0))
        return np.zeros(self.nu)


def test_run_stops_where_the_controllers_clock_reaches_the_plan_end():
    from contactopt.control import Nominal, run_closed_loop
    from contactopt.pipeline.execute import (plan_end_time, real_time_of,
                                             truncate_closed_loop)
    s = build_model("cart-pole")
    t = np.linspace(0.0, 0.3, 31)
    q0 = np.array([0.0, 0.3])
    nominal = Nominal.build(t, np.tile(q0, (31, 1)), np.zeros((31, 2)), np.zeros((31, 1)),
                            system=s.name)
    run = dict(control_rate=1000.0, h=1e-3, q0=q0)
    full = run_closed_loop(s, _ClockAhead(s.nu), nominal, **run)
    stop = plan_end_time(full, nominal)
    assert stop == pytest.approx(0.25, abs=1e-9)          # 0.3 − the 50 ms lead
    assert real_time_of(full, 0.2) == pytest.approx(0.15, abs=1e-9)
    assert real_time_of(full, 0.05) == pytest.approx(0.05, abs=1e-9)
    cut = truncate_closed_loop(full, stop)
    # what stopping the simulation there gives (the stepper is causal)
    short = run_closed_loop(s, _ClockAhead(s.nu), nominal, duration=stop, **run)
    assert cut.t[-1] == pytest.approx(stop) and len(cut.t) == len(short.t)
    np.testing.assert_array_equal(cut.sim.q, short.sim.q)
    np.testing.assert_array_equal(cut.sim.u, short.sim.u)
    np.testing.assert_array_equal(cut.stats["qp_t"], short.stats["qp_t"])
    assert len(cut.sim.u) == len(cut.t) - 1
    # a clock that never runs ahead never stops the run
    steady = run_closed_loop(s, _ClockAhead(s.nu, lead=0.0), nominal, **run)
    assert plan_end_time(steady, nominal) is None
