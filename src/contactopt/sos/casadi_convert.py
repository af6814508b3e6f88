"""Conversion of CasADi expression graphs to :class:`Poly` (the polynomial form of 6.2.5).

The graph may use +, −, ×, division by constants, integer powers, and sin / cos of
integer combinations of the input symbols. Each trigonometric symbol q is replaced by two
indeterminates s_q, c_q with the constraint s_q² + c_q² − 1 = 0 (the substitution
s = sin q, c = cos q of DESIGN.md), expanded by the angle-addition formulas, so the
chapter-6 models written once in CasADi need no second definition. Any other operation is
refused with a :class:`ModelError` that names it.

MX graphs are expanded to SX first.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Sequence

import numpy as np

from ..errors import DimensionError, ModelError
from .polynomial import Poly, variable


@dataclass(frozen=True)
class ConvertedPolynomials:
    """The polynomials of a CasADi expression, with their indeterminates.

    ``trig`` maps each symbol that appeared under sin/cos to its (sin, cos) indeterminate
    names; ``constraints`` holds the matching s² + c² − 1 (to be used as equalities)."""

    polys: tuple
    vars: tuple
    trig: dict = field(default_factory=dict)
    constraints: tuple = ()


def _ops():
    import casadi as ca

    return {getattr(ca, name): name[3:].lower() for name in dir(ca) if name.startswith("OP_")}


def from_casadi(expr, symbols, names: Sequence[str] | None = None) -> ConvertedPolynomials:
    """Convert the CasADi expression ``expr`` (SX or MX, any shape) in the vector of
    ``symbols`` into polynomials, one per entry in column-major order."""
    import casadi as ca

    sym = ca.vertcat(*symbols) if isinstance(symbols, (list, tuple)) else symbols
    n = sym.numel()
    names = tuple(_default_names(sym) if names is None else names)
    if len(names) != n:
        raise DimensionError(f"names has {len(names)} entries for {n} symbols")
    func = ca.Function("to_poly", [sym], [ca.vec(expr)])
    if isinstance(expr, ca.MX) or isinstance(sym, ca.MX):
        func = func.expand()
    walker = _Walker(names)
    polys = walker.run(func)
    vars = names + tuple(v for q in walker.trig.values() for v in q)
    polys = tuple(p.with_vars(vars) for p in polys)
    cons = tuple((variable(s, vars) ** 2 + variable(c, vars) ** 2 - 1.0)
                 for s, c in walker.trig.values())
    return ConvertedPolynomials(polys, vars, {names[k]: v for k, v in walker.trig.items()}, cons)


def _default_names(sym) -> list[str]:
    import casadi as ca

    if isinstance(sym, ca.SX) and all(sym[i].is_symbolic() for i in range(sym.numel())):
        return [sym[i].name() for i in range(sym.numel())]
    base = sym.name() if sym.is_symbolic() else "x"
    return [f"{base}{i}" for i in range(sym.numel())]


class _Walker:
    """Evaluates a CasADi algorithm on polynomials, instruction by instruction."""

    def __init__(self, names: tuple):
        self.names = names
        self.trig: dict[int, tuple[str, str]] = {}
        self.op_names = _ops()

    def run(self, func) -> list[Poly]:
        import casadi as ca

        work: list = [None] * func.sz_w()
        out = [Poly.constant(0.0)] * func.nnz_out(0)
        binary = {ca.OP_ADD: lambda a, b: a + b, ca.OP_SUB: lambda a, b: a - b,
                  ca.OP_MUL: lambda a, b: a * b}
        for k in range(func.n_instructions()):
            op = func.instruction_id(k)
            i_in, i_out = func.instruction_input(k), func.instruction_output(k)
            if op == ca.OP_INPUT:
                work[i_out[0]] = variable(self.names[i_in[1]])
            elif op == ca.OP_OUTPUT:
                out[i_out[1]] = work[i_in[0]]
            elif op == ca.OP_CONST:
                work[i_out[0]] = Poly.constant(func.instruction_constant(k))
            elif op in binary:
                work[i_out[0]] = binary[op](work[i_in[0]], work[i_in[1]])
            elif op == ca.OP_NEG:
                work[i_out[0]] = -work[i_in[0]]
            elif op == ca.OP_ASSIGN:
                work[i_out[0]] = work[i_in[0]]
            elif op == ca.OP_TWICE:
                work[i_out[0]] = 2.0 * work[i_in[0]]
            elif op == ca.OP_SQ:
                work[i_out[0]] = work[i_in[0]] * work[i_in[0]]
            elif op == ca.OP_DIV:
                work[i_out[0]] = work[i_in[0]] / self._number(work[i_in[1]], "division")
            elif op in (ca.OP_POW, ca.OP_CONSTPOW):
                e = self._number(work[i_in[1]], "power")
                if e != int(e) or e < 0:
                    raise ModelError(f"the CasADi expression raises to the power {e}: only "
                                     "nonnegative integer powers are polynomial")
                work[i_out[0]] = work[i_in[0]] ** int(e)
            elif op in (ca.OP_SIN, ca.OP_COS):
                s, c = self._sincos(work[i_in[0]])
                work[i_out[0]] = s if op == ca.OP_SIN else c
            else:
                raise ModelError(
                    f"the CasADi expression uses the operation {self.op_names.get(op, op)!r}, "
                    "which is not polynomial; only +, -, *, division by constants, integer "
                    "powers and sin/cos of the input symbols can be converted (write it as a "
                    "polynomial, or Taylor-expand it first)")
        return out

    def _number(self, p: Poly, what: str) -> float:
        if p.degree > 0:
            raise ModelError(f"the CasADi expression has a {what} by a non-constant "
                             f"expression ({p.to_string(3)}), which is not polynomial")
        return float(p.const.sum()) if p.nterms else 0.0

    def _sincos(self, arg: Poly) -> tuple[Poly, Poly]:
        """sin and cos of an integer combination Σ k_i q_i of input symbols."""
        if arg.degree > 1 or (arg.nterms and np.any(arg.exps.sum(axis=1) == 0)):
            raise ModelError(f"sin/cos of {arg.to_string(3)} is not polynomial: only sin and "
                             "cos of (integer combinations of) the input symbols convert")
        s, c = Poly.constant(0.0), Poly.constant(1.0)
        for row, coef in zip(arg.exps, arg.const):
            if coef != round(coef):
                raise ModelError(f"sin/cos of {arg.to_string(3)}: the multiple {coef} of a "
                                 "symbol is not an integer, so no polynomial form exists")
            name = arg.vars[int(np.flatnonzero(row)[0])]
            si, ci = self._multiple(self.names.index(name), int(round(coef)))
            s, c = s * ci + c * si, c * ci - s * si
        return s, c

    def _multiple(self, i: int, k: int) -> tuple[Poly, Poly]:
        """sin(k q_i), cos(k q_i) by repeated angle addition."""
        if i not in self.trig:
            self.trig[i] = (f"s_{self.names[i]}", f"c_{self.names[i]}")
        sn, cn = (variable(v) for v in self.trig[i])
        if k < 0:
            sn = -sn
            k = -k
        s, c = Poly.constant(0.0), Poly.constant(1.0)
        for _ in range(k):
            s, c = s * cn + c * sn, c * cn - s * sn
        return s, c
