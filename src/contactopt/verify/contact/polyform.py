"""The polynomial form of a ContactSystem (6.2.5), derived from the model the simulator uses.

Two representations, chosen by :class:`FormOptions`:

- ``mode="trig"`` (exact): every coordinate that appears under sin/cos becomes two
  indeterminates s, c with s² + c² = 1; translational coordinates stay. The converter of
  :mod:`contactopt.sos.casadi_convert` walks the same CasADi graphs (H, C, φ, J_N, J_T,
  energy) that the simulator evaluates. H⁻¹ is a constant when H is (the rimless wheel),
  otherwise it is cleared by its determinant: the conditions are multiplied by det H > 0
  and use the adjugate (6.2.5). A raw angle (a joint spring k θ) is not polynomial in
  (s, c): it is refused with the term named, unless ``angle_degree`` allows the series
  θ = s + s³/6 + … (arcsin, valid for |θ| < π/2).
- ``mode="taylor"``: the angles stay indeterminates and every quantity (H⁻¹(−C),
  H⁻¹B, H⁻¹Jᵀ, φ, Jv) is Taylor-expanded to ``degree`` about the equilibrium (the cubic
  dynamics of the balancing robot, 6.4.4). Any smooth operation is allowed.

Coordinates are shifted so the equilibrium ``q0`` is the origin: x̃ = x − x0 and
(s̃, c̃) = (sin, cos)(θ − θ0), so the equilibrium is s̃ = 0, c̃ = 1. Coordinates on which
nothing depends (x of the bean bag and the rimless wheel) may be dropped; their
velocities stay.
"""
from __future__ import annotations

from dataclasses import dataclass, field, replace
import casadi as ca
import numpy as np

from ...errors import ModelError
from ...sos import Poly
from ...sos.casadi_convert import from_casadi
from ...sos.polynomial import variable
from .algebra import adjugate, clean, reduce_trig, truncate
from .taylor import taylor_polys


@dataclass(frozen=True)
class FormOptions:
    """How to make a ContactSystem polynomial (module docstring).

    mode: "trig" or "taylor"; degree: the Taylor degree; angle_degree: series degree for
    raw angles in trig mode (None refuses them); max_degree: refuse quantities of higher
    degree (trig mode); drop: position coordinates to leave out (dynamics invariant in
    them); contacts: names of the contacts to keep (default all); q0: the equilibrium
    (default the model's nominal configuration); inertia (Taylor mode): "taylor" expands
    H⁻¹(−C) as it is, "constant" uses H(q0), the potential's Taylor polynomial and exact
    dampers — a truncated Lagrangian whose energy balance is exact."""

    mode: str = "trig"
    degree: int = 3
    angle_degree: int | None = None
    max_degree: int | None = None
    drop: tuple = ()
    contacts: tuple | None = None
    q0: tuple | None = None
    inertia: str = "taylor"
    cosine: str = "c"

    def __post_init__(self):
        if self.cosine not in ("c", "1-c"):
            raise ModelError(f"FormOptions.cosine must be 'c' (c = cos θ̃) or '1-c' "
                             f"(w = 1 − cos θ̃, zero at the equilibrium), got {self.cosine!r}")
        if self.inertia not in ("taylor", "constant"):
            raise ModelError(f"FormOptions.inertia must be 'taylor' or 'constant', got "
                             f"{self.inertia!r}")
        if self.mode not in ("trig", "taylor"):
            raise ModelError(f"FormOptions.mode must be 'trig' or 'taylor', got {self.mode!r}")
        if self.degree < 1:
            raise ModelError(f"FormOptions.degree must be at least 1, got {self.degree}")


@dataclass(frozen=True)
class PolynomialForm:
    """A ContactSystem as polynomials (module docstring).

    With D = ``denominator`` (det H, or 1), the dynamics are
    v̇ = (drift + actuation·u + Σ_i normal_i λ_N,i + tangent_i λ_T,i) / D, and the position
    indeterminates move as ``rates`` (ṡ = c θ̇, ċ = −s θ̇, ẋ = v_x)."""

    name: str
    mode: str
    pos_vars: tuple
    vel_vars: tuple
    trig: tuple                    # (coordinate, s name, c name)
    q_names: tuple
    kept: tuple                    # index in q of each kept coordinate
    q0: np.ndarray
    rates: tuple
    denominator: Poly
    drift: tuple
    actuation: tuple               # nv tuples of nu polys
    contact_names: tuple
    mu: np.ndarray
    phi: tuple
    normal: tuple                  # per contact: nv polys D H⁻¹ J_N,iᵀ
    tangent: tuple                 # per contact: per tangent row: nv polys D H⁻¹ J_T,iᵀ
    jn_v: tuple                    # per contact: J_N,i v
    jt_v: tuple                    # per contact: tuple of J_T,i v rows
    equalities: tuple
    energy: Poly
    nu: int = 0
    notes: tuple = field(default_factory=tuple)
    cos_shift: bool = False        # the cosine indeterminates are w = 1 − cos θ̃

    def circle_label(self, k: int) -> str:
        """The label of the k-th circle equality (s² + c² = 1, or s² + w² = 2w)."""
        _, s, c = self.trig[k]
        return f"{s}^2 + {c}^2 = 2 {c}" if self.cos_shift else f"{s}^2 + {c}^2 = 1"

    @property
    def vars(self) -> tuple:
        """All indeterminates: positions then velocities."""
        return self.pos_vars + self.vel_vars

    @property
    def m(self) -> int:
        """Number of contacts."""
        return len(self.contact_names)

    def var(self, name: str) -> Poly:
        """Indeterminate ``name`` as a polynomial in all the form's variables."""
        return variable(name, self.vars)

    def coordinates(self) -> list[Poly]:
        """ξ: the shifted state vector of the quadratic forms g_I, g_O (6.25): translational
        coordinates, s and 1 − c for each revolute coordinate, the velocities."""
        trig_c = {c for _, _, c in self.trig}
        out = []
        for v in self.pos_vars:
            p = self.var(v)
            out.append(1.0 - p if v in trig_c and not self.cos_shift else p)
        return out + [self.var(v) for v in self.vel_vars]

    def values(self, q, v) -> np.ndarray:
        """Indeterminate values (N × len(vars)) of states in the model's coordinates."""
        q = np.atleast_2d(np.asarray(q, float))
        v = np.atleast_2d(np.asarray(v, float))
        cols = {}
        trig = {name: (s, c) for name, s, c in self.trig}
        for k in self.kept:
            name, d = self.q_names[k], q[:, k] - self.q0[k]
            if name in trig:
                s, c = trig[name]
                cols[s] = np.sin(d)
                cols[c] = 2.0 * np.sin(0.5 * d) ** 2 if self.cos_shift else np.cos(d)
            else:
                cols[_pos_name(name)] = d
        for k, name in enumerate(self.q_names):
            cols[_vel_name(name)] = v[:, k]
        return np.column_stack([cols[n] for n in self.vars])

    def origin(self) -> np.ndarray:
        """The equilibrium's values of the indeterminates."""
        return self.values(self.q0, np.zeros(len(self.q_names)))[0]


def _pos_name(q_name: str) -> str:
    return q_name


def _vel_name(q_name: str) -> str:
    return f"v_{q_name}"


def polynomial_form(system, options: FormOptions | None = None) -> PolynomialForm:
    """The polynomial form (6.2.5) of ``system`` (see the module docstring)."""
    options = FormOptions() if options is None else options
    if system.nq != system.nv:
        raise ModelError(f"model {system.name!r}: nq = {system.nq} ≠ nv = {system.nv} "
                         "(a quaternion base); the polynomial form needs q̇ = v")
    if system.n_bilateral:
        raise ModelError(f"model {system.name!r} has loop closures; the polynomial form of "
                         "chapter 6 handles unilateral constraints only")
    q0 = np.asarray(system.nominal_q if options.q0 is None else options.q0, float)
    keep = _contact_rows(system, options.contacts)
    unknown = [d for d in options.drop if d not in system.q_names]
    if unknown:
        raise ModelError(f"FormOptions.drop names {unknown}, which are not coordinates of "
                         f"{system.name!r} ({', '.join(system.q_names)})")
    builder = _TrigBuilder if options.mode == "trig" else _TaylorBuilder
    form = builder(system, options, q0, keep).build()
    return shift_cosines(form) if options.cosine == "1-c" and form.trig else form


def _cos_names(form: PolynomialForm) -> dict:
    return {c: f"w_{name}" for name, _, c in form.trig}


def _to_shifted(p: Poly, names: dict, vars: tuple) -> Poly:
    """p with every c replaced by 1 − w, written over ``vars``."""
    p = p.subs({c: 1.0 - variable(w, tuple(dict.fromkeys(p.vars + (w,))))
                for c, w in names.items() if c in p.vars})
    return clean(p.with_vars(vars))


def shift_cosines(form: PolynomialForm) -> PolynomialForm:
    """The same form in w = 1 − cos θ̃ instead of c = cos θ̃ (``FormOptions(cosine="1-c")``):
    every indeterminate is then zero at the equilibrium, so the monomials of V and of the
    Gram bases are small near it instead of nearly collinear (c, c², c³ ≈ 1), which keeps
    the SDPs well conditioned. Same polynomials, an affine change of variables: the circle
    becomes s² + w² = 2w, ẇ = s θ̇, and ξ of g_I, g_O uses w itself."""
    if form.cos_shift or not form.trig:
        return form
    names = _cos_names(form)
    vars = tuple(names.get(v, v) for v in form.vars)
    pos = tuple(names.get(v, v) for v in form.pos_vars)
    conv = lambda p: _to_shifted(p, names, vars)  # noqa: E731
    rates = tuple(-conv(r) if v in names else conv(r) for v, r in zip(form.pos_vars,
                                                                      form.rates))
    return replace(form, pos_vars=pos,
                   trig=tuple((n, s, names[c]) for n, s, c in form.trig), rates=rates,
                   denominator=conv(form.denominator),
                   drift=tuple(conv(p) for p in form.drift),
                   actuation=tuple(tuple(conv(p) for p in row) for row in form.actuation),
                   phi=tuple(conv(p) for p in form.phi),
                   normal=tuple(tuple(conv(p) for p in row) for row in form.normal),
                   tangent=tuple(tuple(tuple(conv(p) for p in r) for r in rows)
                                 for rows in form.tangent),
                   jn_v=tuple(conv(p) for p in form.jn_v),
                   jt_v=tuple(tuple(conv(p) for p in rows) for rows in form.jt_v),
                   equalities=tuple(conv(h) for h in form.equalities),
                   energy=conv(form.energy), cos_shift=True,
                   notes=form.notes + ("cosines shifted: w = 1 - cos",))


def polynomial_of(system, expr_fn, what: str, options: FormOptions | None = None) -> Poly:
    """Another quantity of ``system`` (``expr_fn(q, v)`` → a CasADi scalar, e.g. a nose
    gap or a centre of mass) in the same polynomial form (trig mode): the same
    substitution, shift and variables as :func:`polynomial_form` with ``options``."""
    options = FormOptions() if options is None else options
    q0 = np.asarray(system.nominal_q if options.q0 is None else options.q0, float)
    if options.mode == "taylor":
        ex = _Quantities(system, [])
        kept = [k for k, name in enumerate(system.q_names) if name not in options.drop]
        names = tuple(_pos_name(system.q_names[k]) for k in kept) + tuple(
            _vel_name(n) for n in system.q_names)
        x = ca.vertcat(*[ex.q[k] for k in kept], ex.v)
        x0 = np.concatenate([q0[kept], np.zeros(system.nv)])
        sub = ca.vertcat(*[ex.q[k] if k in kept else q0[k] for k in range(system.nq)])
        expr = ca.substitute(ca.densify(ca.vec(expr_fn(ex.q, ex.v))), ex.q, sub)
        return clean(truncate(taylor_polys(expr, x, x0, options.degree, names, what)[0],
                              options.degree))
    b = _TrigBuilder(system, options, q0, _contact_rows(system, options.contacts))
    ex = b.ex
    b._names(b._detect(ca.vertcat(ca.vec(ex.H), ex.C, ex.phi, ca.vec(ex.Jn), ca.vec(ex.Jt),
                                  ex.energy)))
    expr = ca.densify(ca.vec(expr_fn(ex.q, ex.v)))
    p = clean(b.convert(what, expr)[0])
    if options.cosine == "1-c" and b.trig:
        names = {c: f"w_{name}" for name, _, c in b.trig}
        p = _to_shifted(p, names, tuple(names.get(v, v) for v in b.vars))
    return p


def _contact_rows(system, names) -> list:
    if names is None:
        return list(system.contacts)
    known = {c.name: c for c in system.contacts}
    missing = [n for n in names if n not in known]
    if missing:
        raise ModelError(f"FormOptions.contacts names {missing}; the contacts of "
                         f"{system.name!r} are {', '.join(known)}")
    return [known[n] for n in names]


class _Quantities:
    """The CasADi expressions of the model at symbols q, v, u (shared by both builders)."""

    def __init__(self, system, contacts):
        self.q = ca.SX.sym("q", system.nq)
        self.v = ca.SX.sym("v", system.nv)
        s = system.sym
        d = ca.densify
        self.H = d(s.mass_matrix(self.q))
        self.C = d(s.bias(self.q, self.v))
        self.phi = d(s.phi(self.q))
        self.Jn = d(s.J_n(self.q))
        self.Jt = d(s.J_t(self.q))
        self.energy = d(s.kinetic_energy(self.q, self.v) + s.potential_energy(self.q))
        self.rows = [(c.name, c.index, tuple(c.tangent_rows), c.mu) for c in contacts]


class _TrigBuilder:
    """Exact form: trigonometric substitution, shift, adjugate (6.2.5)."""

    def __init__(self, system, options, q0, contacts):
        self.system, self.options, self.q0 = system, options, q0
        self.ex = _Quantities(system, contacts)
        n = system.nq
        self.raw = [f"__q{k}" for k in range(n)] + [f"__v{k}" for k in range(n)]

    def convert(self, what: str, expr) -> list[Poly]:
        try:
            conv = from_casadi(expr, ca.vertcat(self.ex.q, self.ex.v), self.raw)
        except ModelError as err:
            raise ModelError(f"model {self.system.name!r}: {what} is not polynomial: {err}; "
                             "use FormOptions(mode='taylor', degree=...)") from err
        return [self.shift(p, what) for p in conv.polys]

    def build(self) -> PolynomialForm:
        s, ex, o = self.system, self.ex, self.options
        # detect the revolute coordinates on all quantities at once
        self._names(self._detect(ca.vertcat(ca.vec(ex.H), ex.C, ex.phi, ca.vec(ex.Jn),
                                           ca.vec(ex.Jt), ex.energy)))
        n = s.nv
        H = np.array(self.convert("the mass matrix H", ca.vec(ex.H)), dtype=object)
        H = H.reshape(n, n, order="F")
        C = self.convert("the bias C", ex.C)
        phi = self.convert("the gap φ", ex.phi)
        Jn = np.array(self.convert("the normal Jacobian J_N", ca.vec(ex.Jn)), dtype=object)
        Jn = Jn.reshape(ex.Jn.shape, order="F")
        nt = ex.Jt.shape[0]
        Jt = np.array(self.convert("the tangent Jacobian J_T", ca.vec(ex.Jt)) if nt else [],
                      dtype=object).reshape(nt, n, order="F")
        energy = self.convert("the energy", ex.energy)[0]
        origin = np.array([[1.0 if v in {c for _, c in self.pairs} else 0.0
                            for v in self.vars]])
        energy = energy - float(energy.evaluate(origin)[0]) if energy.nterms else energy
        if all(h.degree <= 0 for h in H.ravel()):
            Hnum = np.array([[h.const.sum() if h.nterms else 0.0 for h in row] for row in H])
            inv = np.linalg.inv(Hnum)
            minv = np.array([[Poly.constant(x) for x in row] for row in inv], dtype=object)
            det = Poly.constant(1.0)
        else:
            det, minv = adjugate(H, self.pairs)
            scale = float(det.evaluate(origin)[0])        # D(0) = 1: better conditioned
            det = clean(det * (1.0 / scale))
            minv = np.array([[m * (1.0 / scale) for m in row] for row in minv], dtype=object)
        return self.assemble(minv, det, C, phi, Jn, Jt, energy)

    def _detect(self, expr) -> dict:
        try:
            return from_casadi(expr, ca.vertcat(self.ex.q, self.ex.v), self.raw).trig
        except ModelError as err:
            raise ModelError(f"model {self.system.name!r} is not polynomial after the "
                             f"trigonometric substitution: {err}; use "
                             "FormOptions(mode='taylor', degree=...)") from err

    def _names(self, trig_seen: dict):
        s, o = self.system, self.options
        self.trig_idx = sorted(int(k[3:]) for k in trig_seen if k.startswith("__q"))
        self.pos, self.trig, self.kept = [], [], []
        for k, name in enumerate(s.q_names):
            if name in o.drop:
                continue
            self.kept.append(k)
            if k in self.trig_idx:
                self.pos += [f"s_{name}", f"c_{name}"]
                self.trig.append((name, f"s_{name}", f"c_{name}"))
            else:
                self.pos.append(_pos_name(name))
        self.vel = [_vel_name(name) for name in s.q_names]
        self.vars = tuple(self.pos + self.vel)
        self.pairs = [(sn, cn) for _, sn, cn in self.trig]
        self.subs = {}
        for k, name in enumerate(s.q_names):
            self.subs[f"__v{k}"] = variable(_vel_name(name), self.vars)
            if k in self.trig_idx:
                if name in o.drop:
                    raise ModelError(f"coordinate {name!r} appears under sin/cos; it cannot "
                                     "be dropped")
                sv, cv = variable(f"s_{name}", self.vars), variable(f"c_{name}", self.vars)
                a = self.q0[k]
                self.subs[f"s___q{k}"] = sv * np.cos(a) + cv * np.sin(a)
                self.subs[f"c___q{k}"] = cv * np.cos(a) - sv * np.sin(a)
            elif name not in o.drop:
                self.subs[f"__q{k}"] = variable(_pos_name(name), self.vars) + self.q0[k]

    def shift(self, p: Poly, what: str) -> Poly:
        s, o = self.system, self.options
        for k in self.trig_idx:
            if p.degree_in(f"__q{k}") > 0:
                p = self._raw_angle(p, k, what)
        for k, name in enumerate(s.q_names):
            if name in o.drop and p.degree_in(f"__q{k}") > 0:
                raise ModelError(f"model {s.name!r}: {what} depends on {name!r}, which "
                                 "FormOptions.drop leaves out")
        p = p.subs({k: v for k, v in self.subs.items() if k in p.vars})
        p = reduce_trig(p.with_vars(self.vars), self.pairs)
        if o.max_degree is not None and p.degree > o.max_degree:
            raise ModelError(f"model {s.name!r}: {what} has degree {p.degree} in the polynomial "
                             f"form, above FormOptions.max_degree = {o.max_degree}: "
                             f"{_top_terms(p)}")
        return p

    def _raw_angle(self, p: Poly, k: int, what: str) -> Poly:
        """A raw revolute coordinate θ in a quantity: θ = θ0 + arcsin(s̃) (series)."""
        name = self.system.q_names[k]
        d = self.options.angle_degree
        if d is None:
            raise ModelError(
                f"model {self.system.name!r}: {what} contains the angle {name!r} itself "
                f"(degree {p.degree_in(f'__q{k}')}), e.g. a joint spring k·θ, which is not "
                "polynomial in (sin, cos); allow the arcsin series with "
                "FormOptions(angle_degree=1 or 3) or use mode='taylor'")
        sv = variable(f"s_{name}", self.vars)
        series = sv * 1.0
        if d >= 3:
            series = series + (sv ** 3) * (1.0 / 6.0)
        return p.subs({f"__q{k}": series + self.q0[k]})

    def assemble(self, minv, det, C, phi, Jn, Jt, energy) -> PolynomialForm:
        s, ex = self.system, self.ex
        n = s.nv
        red = lambda p: clean(reduce_trig(p, self.pairs))  # noqa: E731
        mat = lambda M, vec: tuple(red(sum((M[i, j] * vec[j] for j in range(n)),  # noqa: E731
                                            Poly.constant(0.0, self.vars)))
                                   for i in range(n))
        drift = mat(minv, [-c for c in C])
        act = tuple(tuple(red(sum((minv[i, j] * float(s.B[j, a]) for j in range(n)),
                                  Poly.constant(0.0, self.vars))) for a in range(s.nu))
                    for i in range(n))
        vel = [variable(v, self.vars) for v in self.vel]
        rates = []
        for k in self.kept:
            name = s.q_names[k]
            if k in self.trig_idx:
                sv, cv = variable(f"s_{name}", self.vars), variable(f"c_{name}", self.vars)
                rates += [cv * vel[k], -sv * vel[k]]
            else:
                rates.append(vel[k])
        names, mus, phis, normal, tangent, jnv, jtv = [], [], [], [], [], [], []
        for cname, i, trows, mu in ex.rows:
            names.append(cname)
            mus.append(mu)
            phis.append(phi[i])
            normal.append(mat(minv, list(Jn[i])))
            tangent.append(tuple(mat(minv, list(Jt[r])) for r in trows))
            jnv.append(red(sum((Jn[i, j] * vel[j] for j in range(n)), Poly.constant(0.0))))
            jtv.append(tuple(red(sum((Jt[r, j] * vel[j] for j in range(n)), Poly.constant(0.0)))
                             for r in trows))
        eqs = tuple(variable(sn, self.vars) ** 2 + variable(cn, self.vars) ** 2 - 1.0
                    for sn, cn in self.pairs)
        return PolynomialForm(s.name, "trig", tuple(self.pos), tuple(self.vel),
                              tuple(self.trig), tuple(s.q_names), tuple(self.kept), self.q0,
                              tuple(rates), det, drift, act, tuple(names), np.array(mus),
                              tuple(red(p) for p in phis), tuple(normal), tuple(tangent),
                              tuple(jnv), tuple(jtv), eqs, red(energy), s.nu)


class _TaylorBuilder:
    """Taylor form of a chosen degree about the equilibrium (6.4.4)."""

    def __init__(self, system, options, q0, contacts):
        self.system, self.options, self.q0 = system, options, q0
        self.ex = _Quantities(system, contacts)

    def build(self) -> PolynomialForm:
        s, ex, o = self.system, self.ex, self.options
        n, d = s.nv, o.degree
        kept = [k for k, name in enumerate(s.q_names) if name not in o.drop]
        pos = tuple(_pos_name(s.q_names[k]) for k in kept)
        vel = tuple(_vel_name(name) for name in s.q_names)
        vars = pos + vel
        x = ca.vertcat(*[ex.q[k] for k in kept], ex.v)
        x0 = np.concatenate([self.q0[kept], np.zeros(n)])
        sub = ca.vertcat(*[ex.q[k] if k in kept else self.q0[k] for k in range(n)])
        Minv = ca.inv(ex.H)
        C = ex.C
        energy_expr = ex.energy
        if o.inertia == "constant":
            # a consistently truncated Lagrangian: H(q0), the potential's Taylor
            # polynomial, exact dampers; energy is then conserved up to damping exactly
            H0 = ca.substitute(ex.H, ex.q, ca.DM(self.q0))
            Minv = ca.inv(H0)
            zero_v = ca.DM.zeros(n)
            damping = ca.substitute(ca.substitute(ca.jacobian(ex.C, ex.v), ex.v, zero_v),
                                    ex.q, ca.DM(self.q0))
            C = ca.substitute(ex.C, ex.v, zero_v) + ca.mtimes(damping, ex.v)
            energy_expr = 0.5 * ca.mtimes([ex.v.T, H0, ex.v]) + self.system.sym.potential_energy(
                ex.q)

        def tay(what, expr, degree):
            expr = ca.substitute(ca.vec(expr), ex.q, sub)
            return [clean(truncate(p, degree))
                    for p in taylor_polys(expr, x, x0, degree, vars, what)]

        for k in range(n):
            if s.q_names[k] in o.drop:
                if _depends_numerically(ca.vertcat(ca.vec(ex.H), ex.C, ex.phi, ca.vec(ex.Jn)),
                                        ex.q, ex.v, k):
                    raise ModelError(f"model {s.name!r} depends on {s.q_names[k]!r}, which "
                                     "FormOptions.drop leaves out")
        drift = tuple(tay("the drift H⁻¹(−C)", ca.mtimes(Minv, -C), d))
        act_flat = tay("the input map H⁻¹B", ca.mtimes(Minv, ca.DM(s.B)), d - 1) \
            if s.nu else []
        act = tuple(tuple(act_flat[i + n * a] for a in range(s.nu)) for i in range(n))
        phi_all = tay("the gap φ", ex.phi, d)
        names, mus, phis, normal, tangent, jnv, jtv = [], [], [], [], [], [], []
        vel_p = [variable(v, vars) for v in vel]
        for cname, i, trows, mu in ex.rows:
            names.append(cname)
            mus.append(mu)
            phis.append(phi_all[i])
            normal.append(tuple(tay(f"H⁻¹J_Nᵀ of {cname!r}", ca.mtimes(Minv, ex.Jn[i, :].T),
                                    d - 1)))
            tangent.append(tuple(tuple(tay(f"H⁻¹J_Tᵀ of {cname!r}",
                                           ca.mtimes(Minv, ex.Jt[r, :].T), d - 1))
                                 for r in trows))
            jnv.append(tay(f"J_N v of {cname!r}", ca.mtimes(ex.Jn[i, :], ex.v), d)[0])
            jtv.append(tuple(tay(f"J_T v of {cname!r}", ca.mtimes(ex.Jt[r, :], ex.v), d)[0]
                             for r in trows))
        energy = tay("the energy", energy_expr, max(2, d + 1))[0]
        energy = energy - energy.coefficient([0] * len(vars))
        rates = tuple(variable(_vel_name(s.q_names[k]), vars) for k in kept)
        return PolynomialForm(s.name, "taylor", pos, vel, (), tuple(s.q_names), tuple(kept),
                              self.q0, rates, Poly.constant(1.0, vars), drift, act,
                              tuple(names), np.array(mus), tuple(phis), tuple(normal),
                              tuple(tangent), tuple(jnv), tuple(jtv), (), energy, s.nu,
                              (f"Taylor expansion of degree {d} about q0",))


def _depends_numerically(expr, q, v, k: int, samples: int = 5) -> bool:
    """Whether ``expr`` changes with q[k] (its derivative at random points)."""
    f = ca.Function("dep", [q, v], [ca.jacobian(expr, q[k])])
    rng = np.random.default_rng(0)
    return any(np.abs(np.asarray(f(rng.normal(size=q.numel()), rng.normal(size=v.numel())))
                      ).max() > 1e-12 for _ in range(samples))


def _top_terms(p: Poly, count: int = 3) -> str:
    deg = p.exps.sum(axis=1)
    rows = np.flatnonzero(deg == deg.max())[:count]
    parts = []
    for r in rows:
        mono = "*".join(v if e == 1 else f"{v}^{e}" for v, e in zip(p.vars, p.exps[r]) if e)
        parts.append(f"{p.const[r]:.3g}*{mono}")
    return "highest terms " + " + ".join(parts)


__all__ = ["FormOptions", "PolynomialForm", "polynomial_form", "polynomial_of",
           "shift_cosines"]
