"""DirconProblem's off-by-default transcription options that remove linearly dependent
rows (LICQ): ``liftoff_continuity`` (no impulse at a transition to a subset of the active
set), ``implied_normal_bounds`` (λ_N ≥ 0 implied by the polyhedral cone) and
``transition_guards`` (guards repeated through ``jump:q``). Each keeps the known answer
of (5.10)–(5.11) and the rank of the active constraint Jacobian is measured, not assumed."""
import casadi as ca
import numpy as np
import pytest

from contactopt.robots import build_model
from contactopt.trajopt.complementarity import Relaxation
from contactopt.trajopt.dircon import DirconProblem, Mode
from contactopt.trajopt.solve import assemble

G = 9.81


def active_rank(prob, result, tol=1e-7):
    """(rank, rows) of the active constraint Jacobian at ``result`` (equalities, active
    inequalities, active bounds of free variables) by SVD — independent of the solver."""
    p = prob.program
    for name, block in p.blocks.items():
        block.guess[:] = result.program.values[name]
    nlp = assemble(p, Relaxation())
    x0 = nlp.x0
    J = ca.Function("J", [nlp.x, nlp.p], [ca.jacobian(nlp.g, nlp.x)])(x0, 0.0).full()
    g = ca.Function("g", [nlp.x, nlp.p], [nlp.g])(x0, 0.0).full().ravel()
    lbg, ubg = np.asarray(nlp.lbg).ravel(), np.asarray(nlp.ubg).ravel()
    lbx, ubx = np.asarray(nlp.lbx).ravel(), np.asarray(nlp.ubx).ravel()
    act = (np.abs(g - lbg) < tol) | (np.abs(g - ubg) < tol)
    free = lbx < ubx
    at = free & ((np.abs(x0 - lbx) < tol) | (np.abs(x0 - ubx) < tol))
    E = np.eye(len(x0))[at]
    A = np.vstack([J[act], E])[:, free]
    return int(np.linalg.matrix_rank(A, tol=1e-9)), A.shape[0]


def slide(**options):
    """The bean bag sliding frictionlessly at 0.5 m/s on the ground through two modes of
    the same active set: the transition is impulse-free (x = 0.5 t, v constant)."""
    system = build_model("bean-bag")
    modes = [Mode("a", ("ground/normal",), 4, 0.3), Mode("b", ("ground/normal",), 4, 0.3)]
    prob = DirconProblem(system, modes, **options)
    prob.set_initial_state([0.0, 0.0], [0.5, 0.0])
    return prob


def test_liftoff_continuity_keeps_the_answer_and_restores_licq():
    ranks = {}
    for flag in (False, True):
        prob = slide(liftoff_continuity=flag)
        r = prob.solve()
        assert r.success and r.check().passed
        assert r.q[:, 0] == pytest.approx(0.5 * r.t, abs=1e-9)
        assert r.v == pytest.approx(np.tile([0.5, 0.0], (len(r.t), 1)), abs=1e-9)
        assert r.impulses[0] == pytest.approx([0.0], abs=1e-9)
        groups = prob.program.groups
        assert prob.continuous(0) is flag
        if flag:   # Λ fixed at 0, v⁺ = v⁻, b's first velocity row left out
            b = prob.program.block("impulse:0")
            assert np.all(b.lower == 0) and np.all(b.upper == 0)
            assert groups["manifold:velocity:b"].expr.numel() == 3
        else:
            assert groups["manifold:velocity:b"].expr.numel() == 4
        ranks[flag] = active_rank(prob, r)
    rank, rows = ranks[False]
    assert rank < rows            # the default: v⁻_z = 0, v⁺_z = 0, v⁺_z − v⁻_z = Λ, Λ = 0
    rank, rows = ranks[True]
    assert rank == rows


def bean_bag_touchdown(**options):
    system = build_model("bean-bag")
    modes = [Mode("flight", (), 6, (0.1, 1.0)), Mode("ground", ("ground",), 3, 0.1)]
    prob = DirconProblem(system, modes, friction="polyhedral", **options)
    prob.set_initial_state([0.0, 1.0], [0.5, 0.0])
    return prob


@pytest.mark.parametrize("options", [{"liftoff_continuity": True},
                                     {"implied_normal_bounds": False},
                                     {"transition_guards": False}])
def test_options_keep_the_touchdown_known_answer(options):
    """A touchdown (a contact added) keeps its impulse: Λ = (m v_x⁻ reversed, m √(2 g z0))
    and the touchdown time √(2 z0 / g) whatever the option (as the default problem)."""
    prob = bean_bag_touchdown(**options)
    r = prob.solve()
    k = r.pieces[0].knots[-1]
    assert r.t[k] == pytest.approx(np.sqrt(2 / G), abs=1e-8)
    rows = [row.name for row in prob.sets[1].rows]
    imp = dict(zip(rows, r.impulses[0]))
    assert imp["ground:n"] == pytest.approx(np.sqrt(2 * G), abs=1e-7)
    assert imp["ground:t"] == pytest.approx(-0.5, abs=1e-7)
    chk = r.check()
    assert chk.passed and chk.integration_error < 1e-8
    assert not prob.continuous(0)
    normal = rows.index("ground:n")
    low = prob.program.block("lambda:1").lower[0, normal]
    assert low == (-np.inf if options.get("implied_normal_bounds") is False else 0.0)
    guards = [n for n in prob.program.groups if n.startswith("guard:flight")]
    if options.get("transition_guards") is False:   # none at flight's last knot
        assert guards == ["guard:flight"]
        assert list(prob.program.groups["guard:flight"].handle.knots) == list(range(1, 5))
    else:
        assert list(prob.program.groups["guard:flight"].handle.knots) == list(range(1, 6))
