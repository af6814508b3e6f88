"""Benchmark: contact-implicit trajectory optimization (thesis 4.1–4.2) against a pydrake
peer.

1. The pushed block (m = 1 kg, μ = 0.5, 1 m in 1 s, N = 40): every complementarity
   strategy against its exact optimum J* (tests/trajopt/trajopt_oracles.py).
2. ``finger-spin`` (4.2.1, with gravity) and the ``flamingo-walk`` half gait (4.2.3:
   nominal tracking program, then minimum cost of transport warm-started from it), at
   the studies' quick and default N, costs and constraints, through the studies' own
   functions. Each case runs in a fresh process: cold = model, program, solver and every
   ε stage from the study's guess; warm = the same program solved again from that
   answer. Reported: medians over repeats of wall and CPU time, iterations, peak
   resident memory of the process (``ru_maxrss``), and the split of IPOPT's time between
   function evaluation (CasADi's ``t_wall_nlp_*`` stats) and linear algebra (IPOPT's
   timing statistics, ``PDSystemSolverTotal``).
3. Time against N (10 → 80 steps) for both.
4. The peer, measured in the same run: the same transcription written idiomatically on
   pydrake — ``MathematicalProgram``, a ``MultibodyPlant`` parsed from the URDF our model
   exports (``contactopt.model.urdf_export``) with the actuators our model has, mass
   matrix and bias from the plant, the contacts (the fingertip–ellipse distance by the
   same unrolled Newton iteration, the feet on flat ground, the joint limits) written
   here on the plant's kinematics, dynamics and complementarity rows as Python
   constraints evaluated with AutoDiffXd, linear and bilinear rows symbolic; IPOPT with
   our options, the same variables, bounds and initial guess (read off our program),
   the same ε schedule and the tightened NLP first at ε = 0. Drake's IPOPT interface
   gives no Hessian, so IPOPT runs limited-memory there; warm starts are primal only.
   Checks that it is the same problem: the peer's cost and constraints evaluated at our
   optimum (cost equal, violation ~0), and our residuals and objective recomputed at the
   peer's answer.

pydrake is for this benchmark only (``pip install drake`` into the venv), never a
dependency of contactopt; without it the peer rows say so and are skipped.

    /tmp/venv/bin/python bench/contact_implicit.py [--quick] [--no-peer]
"""
from __future__ import annotations

import argparse
import json
import os
import platform
import re
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from types import SimpleNamespace

import casadi as ca
import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests" / "trajopt"))

from trajopt_oracles import pushed_block_optimum  # noqa: E402

from contactopt.errors import SolveError, SolverUnavailable  # noqa: E402
from contactopt.model import ContactSystem, KinematicTree, PointContact, prismatic  # noqa: E402
from contactopt.model.urdf_export import to_urdf  # noqa: E402
from contactopt.trajopt import (ContactImplicitProblem, ExactPenalty,  # noqa: E402
                                FischerBurmeister, Relaxation)
from contactopt.trajopt import solve as _solve  # noqa: E402
from contactopt.trajopt.solve import IPOPT_DEFAULTS, check_program  # noqa: E402

OUT = ROOT / "bench" / "results" / "contact_implicit.json"
N_BLOCK, MU = 40, 0.5
SCHEDULE = Relaxation().schedule
UNBOUNDED = 1e3           # urdf_export writes unbounded joints with limits ±1e3
# the studies' setups: finger (N, T); flamingo (N, min stride, duration bounds)
FINGER = {"quick": (15, 0.6), "default": (30, 1.0)}
FLAMINGO = {"quick": (10, 0.3, (0.3, 0.8)), "default": (15, 0.4, (0.3, 1.0))}


# ---------------------------------------------------------------------- pushed block
def block():
    tree = KinematicTree("fixed", name="pushed-block")
    tree.add_body("carrier", parent="world", mass=0.0, joint=prismatic("x", "x", gear=1.0))
    tree.add_body("mass", parent="carrier", mass=1.0, inertia=0.0, joint=prismatic("z", "z"))
    return ContactSystem(tree, [PointContact("ground", "mass", (0, 0, 0), mu=MU)],
                         planar=True, name="pushed-block")


def build_block(system):
    prob = ContactImplicitProblem(system, N_BLOCK, duration=1.0)
    prob.set_initial_state([0, 0], [0, 0])
    prob.set_final_state([1, 0], [0, 0])
    prob.add_running_cost("effort", ca.sumsqr(prob.symbol("u")))
    prob.set_initial_guess(q=np.c_[np.linspace(0, 1, N_BLOCK + 1), np.zeros(N_BLOCK + 1)])
    return prob


BLOCK_CASES = [("ipopt", Relaxation(), {}),
               ("ipopt", Relaxation(tighten_first=False), {}),
               ("ipopt", Relaxation(schedule=(1e-2, 1e-4, 1e-6)), {}),
               ("ipopt", ExactPenalty(), {}),
               ("ipopt", FischerBurmeister(), {}),
               ("ipopt", Relaxation(), {"mu_strategy": "monotone"})]
UNO = ("uno", Relaxation(schedule=(1e-2, 1e-4, 1e-6)), {"preset": "filtersqp"})


def block_rows(with_uno: bool) -> list[dict]:
    J_star, _ = pushed_block_optimum(1.0, MU, 9.81, 1.0, 1.0, N_BLOCK)
    system = block()
    rows = []
    for solver, strategy, plugin in BLOCK_CASES + ([UNO] if with_uno else []):
        t0 = time.perf_counter()
        prob = build_block(system)
        t_build = time.perf_counter() - t0
        extra = ",".join(f"{k}={v}" for k, v in plugin.items())
        label = f"{solver}/{strategy.name}" + (f"/{extra}" if extra else "")
        if strategy.name != "exact-penalty":
            label += f" {len(strategy.schedule)} stages"
        if getattr(strategy, "tighten_first", None) is False:
            label += " plain eps=0 first"
        try:
            res = prob.solve({"solver": solver, "strategy": strategy, "plugin_options": plugin,
                              "raise_on_failure": False})
            check = res.check()
            rows.append(dict(case=label, build_s=t_build, solve_s=res.program.solve_time_s,
                             nlp_setup_s=res.program.build_time_s,
                             iterations=res.program.iterations, objective=res.objective,
                             rel_error=abs(res.objective - J_star) / J_star,
                             status=res.status.value,
                             complementarity=check.complementarity_residual,
                             dynamics=check.dynamics_residual))
        except (SolverUnavailable, SolveError, RuntimeError) as err:
            rows.append(dict(case=label, error=str(err).splitlines()[0][:80]))
    print(f"pushed block, N = {N_BLOCK}, exact optimum J* = {J_star:.7f}")
    print(f"{'case':62s} {'setup s':>8s} {'solve s':>8s} {'iter':>5s} {'J':>11s} "
          f"{'rel err':>8s} {'compl':>8s} status")
    for r in rows:
        if "error" in r:
            print(f"{r['case']:62s} unavailable: {r['error']}")
            continue
        print(f"{r['case']:62s} {r['build_s'] + r['nlp_setup_s']:8.3f} {r['solve_s']:8.3f} "
              f"{r['iterations']:5d} {r['objective']:11.6f} {r['rel_error']:8.1e} "
              f"{r['complementarity']:8.1e} {r['status']}", flush=True)
    return rows


# ---------------------------------------------------------------------- IPOPT statistics
_IT = re.compile(r"Number of Iterations\.+:\s+(\d+)")
_TIMING = {"eval_s": r"Total seconds in NLP function evaluations\s+=\s+([\d.]+)",
           "ipopt_wo_eval_s":
               r"Total seconds in IPOPT \(w/o function evaluations\)\s+=\s+([\d.]+)",
           "linear_algebra_s":
               r"PDSystemSolverTotal\.+:\s+[\d.]+ \(sys:\s+[\d.]+ wall:\s+([\d.]+)\)",
           "linear_algebra_cpu_s": r"PDSystemSolverTotal\.+:\s+([\d.]+)"}


def parse_ipopt_log(path: Path) -> dict:
    """Iterations and IPOPT's timing statistics from its output file (one solve)."""
    try:
        return parse_ipopt_text(Path(path).read_text(errors="replace"))
    except OSError:
        return {}


def parse_ipopt_text(text: str) -> dict:
    out = {}
    m = _IT.search(text)
    if m:
        out["iterations"] = int(m.group(1))
    for key, pat in _TIMING.items():
        m = re.search(pat, text)
        if m:
            out[key] = float(m.group(1))
    return out


def _add(acc: dict, part: dict) -> None:
    for k, v in part.items():
        acc[k] = acc.get(k, 0) + v


class StageMeter:
    """Wraps the solver's stage call to sum, over every IPOPT solve, CasADi's function
    evaluation times (``t_wall_nlp_*``) and IPOPT's own timing statistics (IPOPT's
    summary, printed at ``print_level`` 3, is caught from the process's stdout)."""

    def __init__(self):
        self.acc = {}
        self._orig = _solve._run_stage

    def __enter__(self):
        def run(solver, *args):
            with tempfile.TemporaryFile("w+") as tmp:
                sys.stdout.flush()
                saved = os.dup(1)
                os.dup2(tmp.fileno(), 1)
                try:
                    out = self._orig(solver, *args)
                finally:
                    os.dup2(saved, 1)
                    os.close(saved)
                tmp.seek(0)
                text = tmp.read()
            stats = solver.stats()
            part = {"casadi_eval_s": sum(v for k, v in stats.items()
                                          if k.startswith("t_wall_nlp_")),
                    "solves": 1}
            part.update({f"ipopt_{k}": v for k, v in parse_ipopt_text(text).items()})
            _add(self.acc, part)
            return out

        _solve._run_stage = run
        return self

    def __exit__(self, *exc):
        _solve._run_stage = self._orig


OURS = {"raise_on_failure": False,
        "plugin_options": {"print_level": 3, "print_timing_statistics": "yes"}}


def _clock():
    return time.perf_counter(), time.process_time()


def _since(t) -> tuple[float, float]:
    return time.perf_counter() - t[0], time.process_time() - t[1]


# ---------------------------------------------------------------------- our cases
def _summary(res) -> dict:
    return {"objective": float(res.objective), "status": res.status.value,
            "iterations": int(res.program.iterations)}


def ours_finger(N: int, T: float, *, warm: bool = True, check: bool = True) -> dict:
    from contactopt.robots import finger_ellipse
    from contactopt.studies.finger_spin import spin_problem

    out = {}
    with StageMeter() as meter:
        t = _clock()
        system = finger_ellipse()
        prob = spin_problem(system, N, T)
        res = prob.solve(OURS)
        out["cold_s"], out["cold_cpu_s"] = _since(t)
    out.update(_summary(res), split=meter.acc, nlp_setup_s=res.program.build_time_s)
    if check:
        rep = res.check()
        out.update(complementarity=rep.complementarity_residual,
                   dynamics=rep.dynamics_residual, passed=bool(rep.passed))
    if warm:
        with StageMeter() as meter:
            t = _clock()
            again = spin_problem(system, N, T)
            again.set_initial_guess(res)
            res2 = again.solve(OURS)
            out["warm_s"], out["warm_cpu_s"] = _since(t)
        out.update(warm_iterations=res2.program.iterations, warm_objective=res2.objective,
                   warm_status=res2.status.value, warm_split=meter.acc)
    return out


def ours_flamingo(N: int, stride: float, duration, *, warm: bool = True,
                  check: bool = True) -> dict:
    """The study's two programs: the nominal (tracking) gait, then minimum cost of
    transport (4.22) warm-started from it; warm: the latter again from its answer."""
    from contactopt.robots import spring_flamingo
    from contactopt.studies.flamingo_walk import solve_efficient, solve_nominal
    from contactopt.trajopt.costs import cost_of_transport

    out = {}
    with StageMeter() as meter:
        t = _clock()
        system = spring_flamingo()
        nominal, _ = solve_nominal(system, N, stride, duration, OURS)
        out["nominal_s"] = _since(t)[0]
        best = solve_efficient(system, N, stride, duration, nominal, OURS)
        out["cold_s"], out["cold_cpu_s"] = _since(t)
    out.update(_summary(best), split=meter.acc,
               nominal_objective=nominal.objective, nominal_status=nominal.status.value,
               nominal_iterations=nominal.program.iterations,
               iterations=nominal.program.iterations + best.program.iterations,
               efficient_iterations=best.program.iterations,
               cost_of_transport=cost_of_transport(system, best, "torso_x"),
               initial_cost_of_transport=cost_of_transport(system, nominal, "torso_x"))
    if check:
        reps = [r.check() for r in (nominal, best)]
        out.update(complementarity=max(r.complementarity_residual for r in reps),
                   dynamics=max(r.dynamics_residual for r in reps),
                   passed=all(r.passed for r in reps))
    if warm:
        with StageMeter() as meter:
            t = _clock()
            again = solve_efficient(system, N, stride, duration, best, OURS)
            out["warm_s"], out["warm_cpu_s"] = _since(t)
        out.update(warm_iterations=again.program.iterations, warm_objective=again.objective,
                   warm_status=again.status.value, warm_split=meter.acc)
    return out


# ---------------------------------------------------------------------- the pydrake peer
class DrakeModel:
    """A MultibodyPlant (double and AutoDiffXd) parsed from our model's URDF, with the
    actuators our model has; coordinates are permuted into our order."""

    def __init__(self, system):
        from pydrake.all import MultibodyPlant, Parser

        plant = MultibodyPlant(0.0)
        Parser(plant).AddModelsFromString(to_urdf(system.tree), "urdf")
        for j in range(system.nu):          # the joint each input drives (gear 1 here)
            row = int(np.flatnonzero(system.B[:, j])[0])
            name = system.q_names[row]
            plant.AddJointActuator(f"act_{name}", plant.GetJointByName(name))
        plant.mutable_gravity_field().set_gravity_vector([0.0, 0.0, -system.tree.gravity])
        plant.Finalize()
        self.system = system
        self.nq, self.nv, self.nu = plant.num_positions(), plant.num_velocities(), \
            plant.num_actuators()
        self.pq = np.array([plant.GetJointByName(n).position_start() for n in system.q_names])
        self.pv = np.array([plant.GetJointByName(n).velocity_start() for n in system.q_names])
        self.B = plant.MakeActuationMatrix()[self.pv]
        plant_ad = plant.ToAutoDiffXd()
        self.plants = {False: plant, True: plant_ad}
        self.contexts = {False: plant.CreateDefaultContext(),
                         True: plant_ad.CreateDefaultContext()}
        self.limits = []                    # (joint row, bound, upper) in our order
        for i, n in enumerate(system.q_names):
            joint = plant.GetJointByName(n)
            lo, up = joint.position_lower_limits()[0], joint.position_upper_limits()[0]
            for bound, upper in ((lo, False), (up, True)):
                if abs(bound) < UNBOUNDED:
                    self.limits.append((i, float(bound), upper))

    def context(self, q, v=None):
        ad = q.dtype == object
        plant, ctx = self.plants[ad], self.contexts[ad]
        qd = np.empty(self.nq, dtype=q.dtype)
        qd[self.pq] = q
        plant.SetPositions(ctx, qd)
        if v is not None:
            vd = np.empty(self.nv, dtype=v.dtype)
            vd[self.pv] = v
            plant.SetVelocities(ctx, vd)
        return plant, ctx, ad

    def mass_and_bias(self, q, v):
        """M(q) and C(q, v) = Coriolis − gravity forces, in our order."""
        plant, ctx, _ = self.context(q, v)
        M = plant.CalcMassMatrix(ctx)[np.ix_(self.pv, self.pv)]
        C = (plant.CalcBiasTerm(ctx) - plant.CalcGravityGeneralizedForces(ctx))[self.pv]
        return M, C

    def point_jacobian(self, plant, ctx, frame, p_B):
        from pydrake.all import JacobianWrtVariable

        J = plant.CalcJacobianTranslationalVelocity(ctx, JacobianWrtVariable.kV, frame,
                                                    p_B, plant.world_frame(),
                                                    plant.world_frame())
        return J[:, self.pv]

    def limit_rows(self, q):
        """Joint limits (4.7) as frictionless unilateral rows: φ = ±(q_j − bound)."""
        phi, J = [], np.zeros((len(self.limits), self.nv))
        for r, (i, bound, upper) in enumerate(self.limits):
            s = -1.0 if upper else 1.0
            phi.append(s * (q[i] - bound))
            J[r, i] = s
        return phi, J


def _const(x, ad):
    from pydrake.autodiffutils import AutoDiffXd

    x = np.asarray(x, float)
    return np.vectorize(AutoDiffXd, otypes=[object])(x) if ad else x


def ellipse_closest(px, pz, a, b, steps=8):
    """The closest point of x²/a² + z²/b² = 1 to (px, pz) by Newton's method on the
    parameter t of e(t) = (a cos t, b sin t), in Drake's scalar math (float or AutoDiff):
    returns φ, (ex, ez), (nx, nz)."""
    from pydrake.math import atan2, cos, sin, sqrt

    t = atan2(a * pz, b * px)
    d = a * a - b * b
    for _ in range(steps):
        s, c = sin(t), cos(t)
        f = d * s * c - a * px * s + b * pz * c
        df = d * (c * c - s * s) - a * px * c - b * pz * s
        t = t - f / df
    s, c = sin(t), cos(t)
    ex, ez = a * c, b * s
    nx, nz = b * c, a * s
    norm = sqrt(nx * nx + nz * nz)
    nx, nz = nx / norm, nz / norm
    return (px - ex) * nx + (pz - ez) * nz, (ex, ez), (nx, nz)


class FingerContacts:
    """The fingertip (a capsule end) against the ellipse, written for the plant (4.2.1)."""

    def __init__(self, model: DrakeModel, params):
        self.model, self.p = model, params
        self.mu = [params.mu]

    def __call__(self, q):
        m, p = self.model, self.p
        plant, ctx, ad = m.context(q)
        distal, ell = plant.GetFrameByName("distal"), plant.GetFrameByName("ellipse")
        world = plant.world_frame()
        tip_E = plant.CalcPointsPositions(ctx, distal, _const([[p.link2], [0], [0]], ad),
                                          ell)[:, 0]
        phi, (ex, ez), (nx, nz) = ellipse_closest(tip_E[0], tip_E[2], p.ellipse_a,
                                                  p.ellipse_b)
        R = plant.CalcRelativeTransform(ctx, world, ell).rotation().matrix()
        n = R.dot(np.array([nx, 0 * nx, nz]))
        t = np.array([n[2], 0 * n[2], -n[0]])
        tip_W = plant.CalcPointsPositions(ctx, distal, _const([[p.link2], [0], [0]], ad),
                                          world)[:, 0]
        surf_B = plant.CalcPointsPositions(ctx, world,
                                           (tip_W - p.tip_radius * n).reshape(3, 1), distal)
        foot_E = np.array([[ex], [0 * ex], [ez]])
        J = (m.point_jacobian(plant, ctx, distal, surf_B)
             - m.point_jacobian(plant, ctx, ell, foot_E))
        return (np.array([phi - p.tip_radius]), n.reshape(1, 3).dot(J),
                t.reshape(1, 3).dot(J))


class FlamingoContacts:
    """Toe and heel of each foot on flat ground (φ = height), then the joint limits."""

    def __init__(self, model: DrakeModel, params):
        self.model, self.p = model, params
        self.mu = [params.mu] * 4

    def __call__(self, q):
        m, p = self.model, self.p
        plant, ctx, ad = m.context(q)
        phis, Jn, Jt = [], [], []
        pts = _const([[p.toe, -p.heel], [0, 0], [0, 0]], ad)
        for side in ("left", "right"):
            foot = plant.GetFrameByName(f"{side}_foot")
            x = plant.CalcPointsPositions(ctx, foot, pts, plant.world_frame())
            J = m.point_jacobian(plant, ctx, foot, pts)
            for c in range(2):
                phis.append(x[2, c])
                Jn.append(J[3 * c + 2])
                Jt.append(J[3 * c])
        lphi, lJ = m.limit_rows(q)
        phi = np.array(phis + lphi)
        return phi, np.vstack([np.array(Jn), _const(lJ, ad)]), np.array(Jt)


class DrakeContactImplicit:
    """The contact-implicit program (4.1)–(4.6) of ``problem`` (a ContactImplicitProblem,
    read only for its variable blocks' sizes, bounds and guess) on a MathematicalProgram,
    with the dynamics, contacts and costs evaluated by the MultibodyPlant."""

    def __init__(self, model: DrakeModel, contacts, problem):
        from pydrake.all import MathematicalProgram

        self.model, self.contacts, self.problem = model, contacts, problem
        self.prog = prog = MathematicalProgram()
        self.N = N = problem.N
        self.vars, self.products, self.pairs, self.kinds = {}, [], [], []
        for b in problem.program.blocks.values():
            if b.size == 0:
                continue
            X = prog.NewContinuousVariables(b.copies, b.size, b.name)
            self.vars[b.name] = X
            prog.AddBoundingBoxConstraint(b.lower.ravel(), b.upper.ravel(), X.ravel())
            prog.SetInitialGuess(X, b.guess)
        self.nf = len(contacts.mu)
        self._dynamics()
        self._complementarity()

    def at(self, name, k):
        b = self.problem.program.block(name)
        return self.vars[name][b.row(k)]

    def friction_J(self, Jt):
        """J_D: +J_T and −J_T of each friction contact (the planar cone (4.18))."""
        return np.vstack([np.vstack([Jt[f], -Jt[f]]) for f in range(self.nf)])

    # ---------------------------------------------------------------- constraints
    def _dynamics(self):
        from pydrake.all import eq

        m, prog, N = self.model, self.prog, self.N
        nq, nv, nu, nc = m.nq, m.nv, m.nu, len(self.contacts(
            self.problem.system.nominal_q)[0])
        nd = 2 * self.nf
        self.nc = nc
        for k in range(1, N + 1):
            h, q0, q1, v1 = self.at("h", k)[0], self.at("q", k - 1), self.at("q", k), \
                self.at("v", k)
            prog.AddConstraint(eq(q1 - q0 - h * v1, 0))

            def momentum(z):
                h, v0, q1, v1 = z[0], z[1:1 + nv], z[1 + nv:1 + nv + nq], \
                    z[1 + nv + nq:1 + 2 * nv + nq]
                i = 1 + 2 * nv + nq
                u, ln, ld = z[i:i + nu], z[i + nu:i + nu + nc], z[i + nu + nc:]
                M, C = m.mass_and_bias(q1, v1)
                phi, Jn, Jt = self.contacts(q1)
                force = m.B.dot(u) + Jn.T.dot(ln) + self.friction_J(Jt).T.dot(ld)
                return M.dot(v1 - v0) + h * (C - force)

            z = np.concatenate([[h], self.at("v", k - 1), q1, v1, self.at("u", k),
                                self.at("lambda_n", k), self.at("lambda_d", k)])
            prog.AddConstraint(momentum, np.zeros(nv), np.zeros(nv), z,
                               description=f"momentum_{k}")
        prog.AddConstraint(lambda q: self.contacts(q)[0], np.zeros(nc), np.full(nc, np.inf),
                           self.at("q", 0), description="nonpenetration_0")
        self.nd = nd

    def _slacks(self, G0, H0, label, kind=None, k=None):
        n = len(G0)
        a = self.prog.NewContinuousVariables(n, f"alpha_{label}")
        b = self.prog.NewContinuousVariables(n, f"beta_{label}")
        self.prog.AddBoundingBoxConstraint(0.0, np.inf, a)
        self.prog.AddBoundingBoxConstraint(0.0, np.inf, b)
        self.prog.SetInitialGuess(a, np.maximum(G0, 0.0))
        self.prog.SetInitialGuess(b, np.maximum(H0, 0.0))
        self.pairs.append((a, b))
        self.kinds.append((kind, k))
        return a, b

    def set_eps(self, eps):
        """α_i β_i ≤ ε for every pair (rebuilt: Drake's quadratic constraints keep their
        bounds)."""
        for c in self.products:
            self.prog.RemoveConstraint(c)
        self.products = [self.prog.AddConstraint(ai * bi, -np.inf, eps)
                         for a, b in self.pairs for ai, bi in zip(a, b)]

    def guess_of(self, X):
        return self.prog.GetInitialGuess(X)

    def _complementarity(self):
        """α = G, β = H, α ∘ β ≤ ε for the normal, cone and sliding pairs (4.14)–(4.16)."""
        prog, nc, nd, nv = self.prog, self.nc, self.nd, self.model.nv
        mu = np.array(self.contacts.mu)
        for k in range(1, self.N + 1):
            q, v = self.at("q", k), self.at("v", k)
            ln, ld, g = self.at("lambda_n", k), self.at("lambda_d", k), self.at("gamma", k)
            qg, vg = self.guess_of(q), self.guess_of(v)
            phi0, _, Jt0 = self.contacts(qg)
            a, b = self._slacks(phi0, self.guess_of(ln), f"normal_{k}", "normal", k)
            prog.AddConstraint(lambda z: z[:nc] - self.contacts(z[nc:])[0], np.zeros(nc),
                               np.zeros(nc), np.concatenate([a, q]))
            prog.AddLinearEqualityConstraint(b - ln, np.zeros(nc))
            # cone: μ λ_N − Σ λ_D ⊥ γ
            cone = mu * ln[:self.nf] - (ld[0::2] + ld[1::2])
            lg, dg, gg = self.guess_of(ln), self.guess_of(ld), self.guess_of(g)
            a, b = self._slacks(mu * lg[:self.nf] - (dg[0::2] + dg[1::2]), gg, f"cone_{k}", "cone", k)
            prog.AddLinearEqualityConstraint(a - cone, np.zeros(self.nf))
            prog.AddLinearEqualityConstraint(b - g, np.zeros(self.nf))
            # sliding: γ + J_D v ⊥ λ_D
            slide0 = np.repeat(gg, 2) + self.friction_J(Jt0).dot(vg)
            a, b = self._slacks(slide0, dg, f"sliding_{k}", "sliding", k)
            nf = self.nf

            def sliding(z):
                a, gam, q, v = z[:nd], z[nd:nd + nf], z[nd + nf:nd + nf + nv], z[nd + nf + nv:]
                Jt = self.contacts(q)[2]
                return a - (np.repeat(gam, 2) + self.friction_J(Jt).dot(v))

            prog.AddConstraint(sliding, np.zeros(nd), np.zeros(nd), np.concatenate([a, g, q, v]))
            prog.AddLinearEqualityConstraint(b - ld, np.zeros(nd))

    # ---------------------------------------------------------------- tasks
    def add_per_step_time(self, lo, hi):
        h = self.vars["h"].ravel()
        self.prog.AddLinearConstraint(np.ones((1, len(h))), [lo], [hi], h)
        N = self.N
        for j in range(1, (N - 3) // 2 + 1):
            self.prog.AddLinearEqualityConstraint(
                h[2 * j - 2] + h[2 * j - 1] - h[2 * j] - h[2 * j + 1], 0.0)

    def add_periodicity(self, S, q_rows):
        q0, qN = self.at("q", 0), self.at("q", self.N)
        gap = qN - S.dot(q0)
        for i in q_rows:
            self.prog.AddLinearEqualityConstraint(gap[i], 0.0)
        v0, vN = self.at("v", 0), self.at("v", self.N)
        for e in vN - S.dot(v0):
            self.prog.AddLinearEqualityConstraint(e, 0.0)

    def add_min_travel(self, i, d):
        self.prog.AddLinearConstraint(self.at("q", self.N)[i] - self.at("q", 0)[i] >= d)

    def add_effort(self, weight):
        """Σ_k weight · h_k |u_k|²."""
        for k in range(1, self.N + 1):
            u = self.at("u", k)
            self.prog.AddCost(weight * self.at("h", k)[0] * u.dot(u))

    def add_cost_of_transport(self, i):
        """(4.22) with power slacks s ≥ ±u ∘ Bᵀv and the positive contact work charged
        alike (as the flamingo study poses it)."""
        from pydrake.all import ge

        m, prog, N = self.model, self.prog, self.N
        mg = sum(b.mass for b in self.problem.system.tree.bodies) * \
            self.problem.system.tree.gravity
        d = self.at("q", N)[i] - self.at("q", 0)[i]
        work, cwork = 0, 0
        nc = self.nc
        for k in range(1, N + 1):
            s, u, v, h = self.at("power_slack", k), self.at("u", k), self.at("v", k), \
                self.at("h", k)[0]
            power = u * m.B.T.dot(v)
            prog.AddConstraint(ge(s - power, 0))
            prog.AddConstraint(ge(s + power, 0))
            w = self.at("contact_work_slack", k)

            def positive(z):
                w, ln, q, v = z[:nc], z[nc:2 * nc], z[2 * nc:2 * nc + m.nq], z[2 * nc + m.nq:]
                return w - ln * self.contacts(q)[1].dot(v)

            prog.AddConstraint(positive, np.zeros(nc), np.full(nc, np.inf),
                               np.concatenate([w, self.at("lambda_n", k), self.at("q", k), v]))
            work = work + h * s.sum()
            cwork = cwork + h * w.sum()
        prog.AddCost(work / (mg * d))
        prog.AddCost(cwork / (mg * d))

    # ---------------------------------------------------------------- solve
    def solve(self, log: Path, warm_from=None, budget_s: float = np.inf):
        """The ε schedule with primal warm starts; at ε = 0 the tightened NLP first (the
        smaller of each α_i, β_i at the ε = 1e-6 answer fixed at 0), the plain one if
        that fails — the order our solver uses. ``budget_s`` bounds the wall time of the
        whole schedule (IPOPT's ``max_wall_time`` per stage). Returns measurements."""
        from pydrake.all import IpoptSolver, SolverOptions

        solver = IpoptSolver()
        prog = self.prog
        x = prog.GetInitialGuess(prog.decision_variables()) if warm_from is None else warm_from
        stages, fixed = [], []
        t0 = time.perf_counter()
        for i, eps in enumerate(SCHEDULE):
            tries = ["tight", "plain"] if eps == 0.0 and i else ["plain"]
            for mode in tries:
                self.set_eps(eps)
                for bb in fixed:
                    prog.RemoveConstraint(bb)
                fixed = []
                x0 = x.copy()
                if mode == "tight":
                    for a, b in self.pairs:
                        ia = [prog.FindDecisionVariableIndex(s) for s in a]
                        ib = [prog.FindDecisionVariableIndex(s) for s in b]
                        for ja, jb, sa, sb in zip(ia, ib, a, b):
                            j, sv = (ja, sa) if x[ja] <= x[jb] else (jb, sb)
                            fixed.append(prog.AddBoundingBoxConstraint(0.0, 0.0, sv))
                            x0[j] = 0.0
                left = budget_s - (time.perf_counter() - t0)
                if left <= 1.0:
                    stages.append({"eps": eps, "mode": mode, "status": "time budget spent"})
                    break
                opts = SolverOptions()
                for key, val in {**IPOPT_DEFAULTS, "print_level": 0, "output_file": str(log),
                                 "file_print_level": 3, "print_timing_statistics": "yes",
                                 **({"max_wall_time": left} if np.isfinite(left) else {})
                                 }.items():
                    opts.SetOption(IpoptSolver.id(), key, val)
                ts = time.perf_counter()
                res = solver.Solve(prog, x0, opts)
                dt = time.perf_counter() - ts
                info = parse_ipopt_log(log)
                stages.append({"eps": eps, "mode": mode, "time_s": dt,
                               "status": str(res.get_solution_result()),
                               "cost": float(res.get_optimal_cost()), **info})
                xr = res.GetSolution(prog.decision_variables())
                if res.is_success() or mode == "plain":
                    x = xr
                    break
            if stages[-1]["status"] == "time budget spent":
                break
        for bb in fixed:
            prog.RemoveConstraint(bb)
        self.x = x
        return {"time_s": time.perf_counter() - t0, "stages": stages,
                "iterations": sum(s.get("iterations", 0) for s in stages),
                "success": stages[-1]["status"].endswith("kSolutionFound")
                and stages[-1]["eps"] == 0.0,
                "drake_cost": stages[-1].get("cost")}

    def values(self, x=None):
        """Our block layout of the answer (for our program's own residual check)."""
        x = self.x if x is None else x
        out = {}
        for b in self.problem.program.blocks.values():
            if b.size == 0:
                out[b.name] = np.zeros((b.copies, 0))
                continue
            X = self.vars[b.name]
            idx = np.array([[self.prog.FindDecisionVariableIndex(s) for s in row] for row in X])
            out[b.name] = x[idx]
        return out

    def x_from_values(self, values):
        """The peer's decision vector at our answer: blocks copied, slacks α = G, β = H."""
        prog = self.prog
        x = np.zeros(prog.num_vars())
        for name, X in self.vars.items():
            for row, xr in zip(X, values[name]):
                for s, val in zip(row, xr):
                    x[prog.FindDecisionVariableIndex(s)] = val
        b = self.problem.program.block
        mu = np.array(self.contacts.mu)
        for (a, bb), (kind, k) in zip(self.pairs, self.kinds):
            pick = (lambda n: values[n][b(n).row(k)])
            q, v, ln, ld, g = (pick(n) for n in ("q", "v", "lambda_n", "lambda_d", "gamma"))
            if kind == "normal":
                G, H = self.contacts(q)[0], ln
            elif kind == "cone":
                G, H = mu * ln[:self.nf] - (ld[0::2] + ld[1::2]), g
            else:
                G, H = np.repeat(g, 2) + self.friction_J(self.contacts(q)[2]).dot(v), ld
            for s, val in zip(np.r_[a, bb], np.r_[G, H]):
                x[prog.FindDecisionVariableIndex(s)] = val
        return x

    def evaluate(self, x):
        """(cost, worst constraint violation) of the peer's program at x, with ε = 0."""
        prog = self.prog
        self.set_eps(0.0)
        cost = sum(float(np.sum(prog.EvalBinding(c, x))) for c in prog.GetAllCosts())
        worst = 0.0
        for c in prog.GetAllConstraints():
            val = np.atleast_1d(prog.EvalBinding(c, x))
            e = c.evaluator()
            worst = max(worst, float(np.max(np.maximum(e.lower_bound() - val,
                                                       val - e.upper_bound()), initial=0.0)))
        return cost, worst


def program_objective(program, values) -> float:
    """Our program's objective (every cost term) at the given block values."""
    x = program.decision_vector()[0]
    flat = np.concatenate([np.asarray(values[b.name], float).ravel()
                           for b in program.blocks.values()])
    return float(sum(float(ca.Function("cost", [x], [e])(flat))
                     for _, e in program.costs.values()))


def _peer_verdict(peer, layout, ours_values, out: dict) -> None:
    """Same problem? The peer's cost and worst violation at our optimum; our residuals
    and our objective recomputed at the peer's answer."""
    vals = peer.values()
    _, res = check_program(layout.program, SimpleNamespace(values=vals))
    out["ours_residual_at_peer_answer"] = max(res.values(), default=0.0)
    out["ours_objective_at_peer_answer"] = program_objective(layout.program, vals)
    if ours_values is not None:
        cost, worst = peer.evaluate(peer.x_from_values(ours_values))
        out["peer_cost_at_our_optimum"] = cost
        out["peer_violation_at_our_optimum"] = worst
        out["our_objective"] = program_objective(layout.program, ours_values)


def drake_finger(N: int, T: float, *, warm: bool = True, budget_s: float = 900.0) -> dict:
    from contactopt.robots import finger_ellipse
    from contactopt.studies.finger_spin import OMEGA, Q_SPIN, R_EFFORT, spin_problem

    system = finger_ellipse()
    layout = spin_problem(system, N, T)       # read for sizes, bounds and guess only
    log = Path(tempfile.mkdtemp()) / "ipopt.txt"
    t = _clock()
    model = DrakeModel(system)
    peer = DrakeContactImplicit(model, FingerContacts(model, system.parameters), layout)
    for k in range(1, N + 1):
        v, u, h = peer.at("v", k), peer.at("u", k), peer.at("h", k)[0]
        peer.prog.AddCost(h * (Q_SPIN * (v[2] - OMEGA) ** 2 + R_EFFORT * u.dot(u)))
    out = {"build_s": _since(t)[0]}
    sol = peer.solve(log, budget_s=budget_s)
    out["cold_s"], out["cold_cpu_s"] = _since(t)
    out.update(_peer_summary(sol))
    x_cold = peer.x
    if warm and sol["success"]:
        t = _clock()
        again = peer.solve(log, warm_from=peer.x, budget_s=budget_s)
        out["warm_s"], out["warm_cpu_s"] = _since(t)
        out.update({f"warm_{k}": v for k, v in _peer_summary(again).items()
                    if k in ("iterations", "success", "drake_cost")})
        peer.x = x_cold
    ours = spin_problem(system, N, T).solve({"raise_on_failure": False})
    _peer_verdict(peer, layout, ours.program.values, out)
    return out


def _peer_summary(sol: dict) -> dict:
    keys = ("eval_s", "ipopt_wo_eval_s", "linear_algebra_s", "linear_algebra_cpu_s")
    split = {k: sum(s.get(k, 0.0) for s in sol["stages"]) for k in keys}
    return {"solve_s": sol["time_s"], "iterations": sol["iterations"],
            "success": sol["success"], "drake_cost": sol["drake_cost"], "split": split,
            "stages": [{k: v for k, v in s.items() if k in ("eps", "mode", "status",
                                                             "iterations", "time_s")}
                       for s in sol["stages"]]}


def _flamingo_layouts(system, N, stride, duration, nominal=None):
    """Our two programs of the flamingo study, built but not solved (their blocks,
    bounds and guesses are what the peer reads); the second needs our nominal answer."""
    from contactopt.studies import flamingo_walk as fw
    from contactopt.trajopt.costs import add_cost_of_transport

    nom = fw.gait_problem(system, N, stride, duration)
    q_nom = fw.kinematic_half_step(system, N, stride)
    fw.nominal_guess(system, nom, q_nom, 0.5 * (duration[0] + duration[1]))
    Q, W = ca.DM(q_nom[1:].T), ca.DM(np.sqrt(track_weights(system)))
    steps = range(1, N + 1)
    nom.program.add_cost("track", lambda view: ca.sumsqr(W * (view.q - Q[:, view.knot - 1])),
                         knots=steps)
    nom.program.add_cost("effort", lambda view: 1e-4 * view.h * ca.sumsqr(view.u), knots=steps)
    if nominal is None:
        return nom, q_nom, None
    eff = fw.gait_problem(system, N, stride, duration)
    eff.set_initial_guess(nominal)
    add_cost_of_transport(eff, "torso_x", contact_work=True)
    eff.program.add_cost("regularization", lambda view: 1e-5 * view.h * ca.sumsqr(view.u),
                         knots=steps)
    eff.program.set_guess("power_slack", np.abs(nominal.u * (system.B.T @ nominal.v[1:].T).T))
    return nom, q_nom, eff


def track_weights(system):
    """The nominal program's tracking weights (flamingo_walk.solve_nominal)."""
    return np.r_[0.0, 10.0, 10.0, np.ones(system.nq - 3)]


def _peer_gait(model, system, layout, stride, duration):
    from contactopt.studies import flamingo_walk as fw
    from contactopt.trajopt.costs import symmetry_map

    peer = DrakeContactImplicit(model, FlamingoContacts(model, system.parameters), layout)
    peer.add_per_step_time(*duration)
    S = symmetry_map(system, fw.SWAP)
    peer.add_periodicity(S, [i for i, n in enumerate(system.q_names) if n != "torso_x"])
    peer.add_min_travel(system.q_names.index("torso_x"), stride)
    return peer


def drake_flamingo(N: int, stride: float, duration, *, warm: bool = True,
                   budget_s: float = 1800.0) -> dict:
    """The peer of both flamingo programs (each with its own time budget). The second
    starts from our nominal answer (the same guess as ours), so the nominal is solved by
    us first, untimed."""
    from contactopt.robots import spring_flamingo
    from contactopt.studies.flamingo_walk import solve_efficient, solve_nominal

    system = spring_flamingo()
    opts = {"raise_on_failure": False}
    ours_nom, _ = solve_nominal(system, N, stride, duration, opts)
    ours_best = solve_efficient(system, N, stride, duration, ours_nom, opts)
    nom, q_nom, eff = _flamingo_layouts(system, N, stride, duration, ours_nom)
    log = Path(tempfile.mkdtemp()) / "ipopt.txt"
    out = {}
    t = _clock()
    model = DrakeModel(system)
    p1 = _peer_gait(model, system, nom, stride, duration)
    for k in range(1, N + 1):
        p1.prog.AddQuadraticErrorCost(np.diag(track_weights(system)), q_nom[k], p1.at("q", k))
    p1.add_effort(1e-4)
    s1 = p1.solve(log, budget_s=budget_s)
    out["nominal_s"] = _since(t)[0]
    t2 = _clock()
    p2 = _peer_gait(model, system, eff, stride, duration)
    p2.add_cost_of_transport(system.q_names.index("torso_x"))
    p2.add_effort(1e-5)
    s2 = p2.solve(log, budget_s=budget_s)
    out["efficient_s"] = _since(t2)[0]
    out["cold_s"], out["cold_cpu_s"] = _since(t)
    out["nominal"] = _peer_summary(s1)
    out["efficient"] = _peer_summary(s2)
    out.update(success=s1["success"] and s2["success"],
               iterations=s1["iterations"] + s2["iterations"])
    x_cold = p2.x
    if warm and s2["success"]:
        t = _clock()
        again = p2.solve(log, warm_from=p2.x, budget_s=budget_s)
        out["warm_s"], out["warm_cpu_s"] = _since(t)
        out.update(warm_iterations=again["iterations"], warm_success=again["success"])
        p2.x = x_cold
    out["nominal"].update(_verdict_dict(p1, nom, ours_nom.program.values))
    out["efficient"].update(_verdict_dict(p2, eff, ours_best.program.values))
    return out


def _verdict_dict(peer, layout, values) -> dict:
    d = {}
    _peer_verdict(peer, layout, values, d)
    return d


# ---------------------------------------------------------------------- processes
CASES = {"ours-finger": ours_finger, "ours-flamingo": ours_flamingo,
         "drake-finger": drake_finger, "drake-flamingo": drake_flamingo}


def child(spec: dict) -> dict:
    """Run one case in this (fresh) process. Peak memory is the process's high-water
    resident set (``VmHWM``; Linux carries ``ru_maxrss`` over from the parent across
    exec, so that would report the parent's peak)."""
    base = _peak_rss_mb()
    out = CASES[spec["case"]](*spec["args"], **spec.get("kwargs", {}))
    out["peak_rss_mb"] = _peak_rss_mb()
    out["rss_after_imports_mb"] = base
    return out


def _peak_rss_mb() -> float:
    try:
        for line in Path("/proc/self/status").read_text().splitlines():
            if line.startswith("VmHWM:"):
                return float(line.split()[1]) / 1024.0
    except OSError:
        pass
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def run_case(case: str, *args, timeout: float = 1800.0, **kwargs) -> dict:
    spec = {"case": case, "args": list(args), "kwargs": kwargs}
    cmd = [sys.executable, str(Path(__file__).resolve()), "--child", json.dumps(spec)]
    t = time.perf_counter()
    try:
        proc = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout)
    except subprocess.TimeoutExpired:
        return {"error": f"killed after {timeout:.0f} s"}
    lines = [ln for ln in proc.stdout.splitlines() if ln.startswith("{")]
    if proc.returncode or not lines:
        return {"error": (proc.stderr.strip().splitlines() or ["no output"])[-1][:300]}
    row = json.loads(lines[-1])
    row["process_s"] = time.perf_counter() - t
    return row


def median_of(rows, key):
    vals = [r[key] for r in rows if key in r]
    return float(np.median(vals)) if vals else None


def repeated(case, args, repeats, **kw) -> dict:
    rows = [run_case(case, *args, **kw) for _ in range(repeats)]
    good = [r for r in rows if "error" not in r]
    if not good:
        return {"error": rows[0]["error"]}
    out = dict(good[0])
    for key in ("cold_s", "cold_cpu_s", "warm_s", "warm_cpu_s", "nominal_s", "peak_rss_mb"):
        if key in out:
            out[key] = median_of(good, key)
            out[key + "_all"] = [r.get(key) for r in good]
    out["repeats"] = len(good)
    return out


def drake_available() -> str | None:
    try:
        import pydrake.all  # noqa: F401
    except ImportError as err:
        return f"pydrake could not be imported ({err}); the peer is skipped"
    return None


def _fmt_split(split: dict, total: float | None) -> str:
    ev = split.get("casadi_eval_s", split.get("eval_s"))
    la = split.get("ipopt_linear_algebra_s", split.get("linear_algebra_s"))
    if ev is None or not total:
        return ""
    return f"eval {ev:.2f} s, linear algebra {la or 0:.2f} s of {total:.2f} s"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="quick setups only, one repeat")
    ap.add_argument("--no-peer", action="store_true")
    ap.add_argument("--peer-budget", type=float, default=600.0,
                    help="wall-time budget (s) of each peer schedule")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--sizes", default="10,20,40,80")
    ap.add_argument("--with-uno", action="store_true")
    ap.add_argument("--out", default=str(OUT))
    ap.add_argument("--memory", action="store_true",
                    help="only re-measure peak memory of the head-to-head rows in --out")
    ap.add_argument("--child", help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.child:
        print(json.dumps(child(json.loads(args.child)), default=float))
        return 0
    if args.memory:
        return memory_pass(Path(args.out))
    body = {"benchmark": "contact_implicit", "machine": platform.platform(),
            "python": platform.python_version(), "casadi": ca.__version__,
            "cpus": os.cpu_count(), "load_average_start": os.getloadavg(),
            "uptime_start": _uptime(), "ipopt": {k: v for k, v in IPOPT_DEFAULTS.items()}}
    body["block"] = block_rows(args.with_uno)
    setups = ("quick",) if args.quick else ("quick", "default")
    repeats = 1 if args.quick else args.repeats
    h2h = []
    peer_missing = None if not args.no_peer else "--no-peer given"
    peer_missing = peer_missing or drake_available()
    for setup in setups:
        for name, case, params in (("finger-spin", "finger", FINGER[setup]),
                                   ("flamingo-walk", "flamingo", FLAMINGO[setup])):
            row = {"study": name, "setup": setup, "N": params[0]}
            row["ours"] = repeated(f"ours-{case}", params, repeats)
            print(f"{name} {setup} N={params[0]} ours: " + _line(row["ours"]), flush=True)
            if peer_missing:
                row["peer"] = {"skipped": peer_missing}
            elif setup == "quick":
                row["peer"] = run_case(f"drake-{case}", *params, budget_s=args.peer_budget,
                                       timeout=3 * args.peer_budget + 600)
                print(f"{name} {setup} N={params[0]} pydrake: " + _line(row["peer"]),
                      flush=True)
                _ratios(row)
            else:
                row["peer"] = {"skipped": "peer run at the quick setups only (time)"}
            h2h.append(row)
    body["head_to_head"] = h2h
    sizes = [int(s) for s in args.sizes.split(",")] if not args.quick else [10, 20]
    scaling = []
    for name, case in (("finger-spin", "finger"), ("flamingo-walk", "flamingo")):
        d = FINGER["default"][1] if case == "finger" else FLAMINGO["default"][1:]
        for N in sizes:
            params = [N, d] if case == "finger" else [N, *d]
            r = run_case(f"ours-{case}", *params, warm=False, check=False, timeout=1800)
            r.update(study=name, N=N)
            scaling.append(r)
            print(f"scaling {name} N={N}: " + _line(r), flush=True)
    body["scaling"] = scaling
    for name in ("finger-spin", "flamingo-walk"):
        rows = [r for r in scaling if r["study"] == name and "cold_s" in r]
        if len(rows) > 1:
            body[f"{name}_time_growth_exponent"] = float(np.polyfit(
                np.log([r["N"] for r in rows]), np.log([r["cold_s"] for r in rows]), 1)[0])
    body["load_average_end"] = os.getloadavg()
    body["uptime_end"] = _uptime()
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(body, indent=1, default=float) + "\n")
    print("wrote", out)
    return 0


def memory_pass(out: Path, peer_budget: float = 30.0) -> int:
    """Peak resident memory of every head-to-head case again, each in a fresh process
    (ours cold without the warm solve; the peer for ``peer_budget`` s of its schedule,
    enough to build it and run IPOPT), written into an existing results file."""
    body = json.loads(out.read_text())
    for row in body["head_to_head"]:
        case = "finger" if row["study"] == "finger-spin" else "flamingo"
        params = FINGER[row["setup"]] if case == "finger" else FLAMINGO[row["setup"]]
        r = run_case(f"ours-{case}", *params, warm=False, check=False)
        row["ours"]["peak_rss_mb"] = r.get("peak_rss_mb")
        row["ours"]["rss_after_imports_mb"] = r.get("rss_after_imports_mb")
        if "skipped" not in row.get("peer", {"skipped": 1}) and not drake_available():
            r = run_case(f"drake-{case}", *params, warm=False, budget_s=peer_budget)
            row["peer"]["peak_rss_mb"] = r.get("peak_rss_mb")
            row["peer"]["peak_rss_note"] = f"re-measured over the first {peer_budget:g} s"
        print(f"{row['study']} {row['setup']}: ours {row['ours']['peak_rss_mb']:.0f} MB, "
              f"peer {row['peer'].get('peak_rss_mb')}", flush=True)
    body["memory_pass"] = {"uptime": _uptime(), "source": "VmHWM of each fresh process"}
    out.write_text(json.dumps(body, indent=1, default=float) + "\n")
    return 0


def _ratios(row: dict) -> None:
    o, p = row["ours"], row["peer"]
    if "cold_s" in o and "cold_s" in p:
        row["cold_ratio"] = p["cold_s"] / o["cold_s"]
        row["cold_cpu_ratio"] = p["cold_cpu_s"] / o["cold_cpu_s"]
        row["peer_finished"] = bool(p.get("success"))
    if "warm_s" in o and "warm_s" in p:
        row["warm_ratio"] = p["warm_s"] / o["warm_s"]


def _line(r: dict) -> str:
    if "error" in r or "skipped" in r:
        return r.get("error") or r.get("skipped")
    s = (f"cold {r.get('cold_s', float('nan')):.2f} s (cpu {r.get('cold_cpu_s', 0):.2f})"
         f", warm {r.get('warm_s', float('nan')):.2f} s, {r.get('iterations')} it, "
         f"peak {r.get('peak_rss_mb', 0):.0f} MB")
    if "objective" in r:
        s += f", J {r['objective']:.9g} {r.get('status')}"
    if "split" in r:
        s += "; " + _fmt_split(r["split"], r.get("cold_s"))
    return s


def _uptime() -> str:
    try:
        return subprocess.run(["uptime"], capture_output=True, text=True).stdout.strip()
    except OSError:
        return ""


if __name__ == "__main__":
    sys.exit(main())
