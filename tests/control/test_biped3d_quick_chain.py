"""The three biped3d studies' --quick runs as a chain (thesis 5.4.3), through the CLI.

biped3d-walk --quick solves the gait (φ ≥ 0 at knots and collocation points) and
checkpoints it; biped3d-halt --quick runs with ``--resume`` in a folder holding those
checkpoints, so it reloads the gait and solves only the halt, which it checkpoints in
turn; biped3d-tracked --quick reloads both and only designs, executes and pushes. Each
run is a module fixture (``--dist loadfile`` keeps the module on one worker); every
study still checks its own answers (residuals recomputed, modes re-integrated). A user's
one-command run of any of them (no ``--resume``) solves everything itself.
"""
import json
import shutil

import numpy as np
import pytest

from contactopt.cli import main

# about 300 s in CI (measured, twelfth session): run first (tests/conftest.py)
pytestmark = pytest.mark.long(300)


def _run(out, name, *flags):
    code = main(["run", name, "--quick", *flags])
    return code, json.loads((out / "metrics.json").read_text()), out


@pytest.fixture(scope="module")
def walk_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("biped3d") / "walk"
    return _run(out, "biped3d-walk", "--out", str(out))


def _resumed(earlier, name):
    """Run ``name`` with --resume in a new folder holding ``earlier``'s checkpoints."""
    out = earlier[2].parent / name
    shutil.copytree(earlier[2] / "checkpoints", out / "checkpoints")
    return _run(out, name, "--resume", str(out))


@pytest.fixture(scope="module")
def halt_run(walk_run):
    return _resumed(walk_run, "biped3d-halt")


@pytest.fixture(scope="module")
def tracked_run(halt_run):
    return _resumed(halt_run, "biped3d-tracked")


def test_biped3d_walk_quick(walk_run):
    """The flat-footed 3D gait (rank-6 stance Jacobians of 12 rows) solves from a constant
    pose with white-noise inputs; its residuals are recomputed and re-integrated."""
    status, m, out = walk_run
    assert status == 0 and m["success"], m["checks"]
    assert m["speed_mps"] >= 1.1 - 1e-6
    assert m["seeds_converged"] == 1
    assert m["max_manifold_violation"] < 1e-6 and m["quaternion_norm_error"] < 1e-5
    assert 0.1 < m["cost_of_transport"] < 2.0
    assert (out / "gait.json").exists()


def test_biped3d_halt_quick(halt_run):
    """From the gait's mid-swing (the walk's checkpoint), at rest (v = v̇ = 0) within the
    gait's half-period."""
    status, m, _ = halt_run
    assert status == 0 and m["success"], m["checks"]
    assert m["gait_loaded"]           # the walk's gait, reloaded rather than solved again
    assert m["halt_duration_s"] <= m["gait_half_period_s"] + 1e-9
    assert m["final_speed_mps"] < 1e-6 and m["final_acceleration"] < 1e-6
    assert m["integration_error"] < 0.1


def test_biped3d_tracked_quick(tracked_run):
    """--quick (two steps, the halt, 3 pushes), gait and halt with swing guards at the
    collocation points (reloaded from the walk's and the halt's checkpoints), unplanned
    contacts "best", the one-sided swing-height term and the swing-placement term in the
    QP (the push trials span the next stance, as in the full run): the steps are executed
    within 4 % of the nominal cost of transport (R = 0.1; measured +0.42 %), the halt plan
    re-integrates within 0.1 of its knots (0.019) and, held at its rest pose afterwards,
    comes to rest (R = 0.01; 0.0063 m/s), the cost-to-go falls over the step after a push
    in at least 2 of 3 (measured 3 of 3, median 4.16 → 0.66; it was 0 of 3 with guards at
    knots only and R = 1)."""
    code, metrics, _ = tracked_run
    assert code == 0 and metrics["success"], metrics["checks"]
    assert metrics["plans_loaded"] == ["gait", "halt"]    # reloaded, not solved again
    ratio = metrics["executed_cost_of_transport"] / metrics["nominal_cost_of_transport"]
    assert abs(ratio - 1) <= 0.04
    assert metrics["max_position_error"] < 0.05 and metrics["qp_failures"] == 0
    assert metrics["halt_final_speed_mps"] < 0.05
    assert metrics["halt_plan_integration_error"] < 0.1
    assert metrics["push_fraction_reduced"] >= 0.5
    assert metrics["push_span_s"] > 0.3      # one whole step (0.340 s), not cut at its end
    assert metrics["push_lowest_pelvis_height_m"] > 0.6


def test_midpoint_guards_keep_the_second_step_on_plan(walk_run):
    """The quick gait with φ ≥ 0 also at the collocation points (the walk's checkpoint):
    every swing corner is above ground at every interval's midpoint of the solved plan
    (recomputed here), and two chained steps track within the 4 % of 5.4.3 (measured
    +0.15 %; +8.15 % with knot guards only, the second step landing ~70 ms early)."""
    from contactopt.control import (QPController, cost_of_transport, design_lqr,
                                    run_closed_loop, state_weight)
    from contactopt.robots import build_model
    from contactopt.studies import biped3d_tracked as bt, biped3d_walk as walk
    from contactopt.trajopt.collocation import hermite
    from contactopt.trajopt.dircon_result import DirconResult

    biped = build_model("biped3d")
    name = walk.checkpoint_name("gait", 0, walk.QUICK_KNOTS, True)
    gait = DirconResult.load(walk_run[2] / "checkpoints" / name, biped)
    assert gait.success
    worst = 0.0
    for piece in gait.pieces:
        swing = [c.index for c in biped.contacts if c.name not in piece.active]
        for k in piece.knots[:-1]:
            q0, q1, v0, v1 = gait.q[k], gait.q[k + 1], gait.v[k], gait.v[k + 1]
            qc = hermite(0.5, q0, q1, biped.qdot(q0, v0), biped.qdot(q1, v1), piece.h)[0][0]
            worst = max(worst, -float(np.min(biped.phi(qc)[swing])))
    assert worst < 1e-6, worst
    nominal = bt.chain(biped, gait, 2)
    lqr = design_lqr(biped, nominal, state_weight(biped, bt.Q_POS, bt.Q_VEL), bt.R_U)
    res = run_closed_loop(biped, QPController(biped, lqr), nominal, control_rate=bt.RATE,
                          h=bt.H)
    plan = cost_of_transport(biped, nominal.t, nominal.q, nominal.v, nominal.u[:-1])
    executed = cost_of_transport(biped, res.t, res.sim.q, res.sim.v, res.sim.u)
    assert abs(executed / plan - 1.0) <= 0.04, (plan, executed)
    assert res.sim.q[:, 2].min() > 0.9
    assert int(np.sum(res.stats["qp_unplanned"] > 0)) == 0
