"""The YAML specification of a polynomial ODE for ``contactopt roa`` and its parser.

    states: [x, y]
    dynamics:            # one polynomial per state; ^ or ** for powers
      x: "-x + y"
      y: "-y - x^3 + x*y"
    lyapunov: lyapunov   # or: {degree: 4}
    multiplier_degree: 2 # optional

Expressions are parsed with Python's ``ast`` into a whitelist of nodes (numbers, state
names, +, −, ×, division by numbers, nonnegative integer powers); nothing is evaluated,
so a hostile file cannot run code. Every error names the state, the symbol or the
operation at fault.
"""
from __future__ import annotations

import ast
import re
from dataclasses import dataclass
from pathlib import Path

import yaml

from ..errors import ModelError
from .polynomial import Poly, variable

_KEYS = {"states", "dynamics", "lyapunov", "multiplier_degree", "name"}
_NAME = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")


@dataclass(frozen=True)
class OdeSpec:
    name: str
    states: tuple
    dynamics: tuple                 # Poly per state
    lyapunov_degree: int | None     # None: quadratic from the Lyapunov equation
    multiplier_degree: int
    source: dict


def parse_polynomial(text: str, states: tuple, where: str = "expression") -> Poly:
    """Parse a polynomial expression string over ``states`` (``^`` means power)."""
    if not isinstance(text, (str, int, float)) or isinstance(text, bool):
        raise ModelError(f"{where}: expected a polynomial expression string, got "
                         f"{type(text).__name__}")
    src = str(text).replace("^", "**")
    try:
        tree = ast.parse(src, mode="eval")
    except SyntaxError as err:
        raise ModelError(f"{where}: cannot parse {text!r} ({err.msg})") from None
    return _Converter(states, where, str(text)).visit(tree.body)


class _Converter(ast.NodeVisitor):
    def __init__(self, states: tuple, where: str, text: str):
        self.states, self.where, self.text = states, where, text

    def fail(self, what: str):
        raise ModelError(f"{self.where}: {what} in {self.text!r}; only numbers, the states "
                         f"{list(self.states)}, +, -, *, division by numbers and nonnegative "
                         "integer powers are allowed")

    def generic_visit(self, node):
        self.fail(f"the construct {type(node).__name__!r} is not polynomial")

    def visit_Constant(self, node):
        if isinstance(node.value, bool) or not isinstance(node.value, (int, float)):
            self.fail(f"the constant {node.value!r} is not a number")
        return Poly.constant(float(node.value), self.states)

    def visit_Name(self, node):
        if node.id not in self.states:
            self.fail(f"unknown symbol {node.id!r}")
        return variable(node.id, self.states)

    def visit_Call(self, node):
        name = getattr(node.func, "id", ast.unparse(node.func))
        self.fail(f"the function {name}() is not polynomial")

    def visit_UnaryOp(self, node):
        val = self.visit(node.operand)
        if isinstance(node.op, ast.USub):
            return -val
        if isinstance(node.op, ast.UAdd):
            return val
        self.fail(f"the operator {type(node.op).__name__!r} is not polynomial")

    def visit_BinOp(self, node):
        left = self.visit(node.left)
        if isinstance(node.op, ast.Pow):
            exp = self.visit(node.right)
            if exp.degree > 0 or (exp.nterms and float(exp.const.sum()) != int(exp.const.sum())) \
                    or (exp.nterms and exp.const.sum() < 0):
                self.fail(f"the power {ast.unparse(node.right)!r} is not a nonnegative integer")
            return left ** int(exp.const.sum() if exp.nterms else 0)
        right = self.visit(node.right)
        if isinstance(node.op, ast.Add):
            return left + right
        if isinstance(node.op, ast.Sub):
            return left - right
        if isinstance(node.op, ast.Mult):
            return left * right
        if isinstance(node.op, ast.Div):
            if right.degree > 0 or right.nterms == 0:
                self.fail(f"division by {ast.unparse(node.right)!r} (not a nonzero number)")
            return left / float(right.const.sum())
        self.fail(f"the operator {type(node.op).__name__!r} is not polynomial")


def load_spec(path) -> OdeSpec:
    """Read and validate a spec file (YAML, ``safe_load``)."""
    path = Path(path)
    try:
        raw = yaml.safe_load(path.read_text())
    except OSError as err:
        raise ModelError(f"cannot read {path}: {err.strerror}") from None
    except yaml.YAMLError as err:
        raise ModelError(f"{path} is not valid YAML: {err}") from None
    return parse_spec(raw, default_name=path.stem)


def parse_spec(raw, default_name: str = "ode") -> OdeSpec:
    """Validate a mapping (from YAML) into an OdeSpec; errors name the offending key."""
    if not isinstance(raw, dict):
        raise ModelError("the spec must be a mapping with keys 'states' and 'dynamics'")
    unknown = sorted(set(map(str, raw)) - _KEYS)
    if unknown:
        raise ModelError(f"unknown spec keys {unknown}; allowed: {sorted(_KEYS)}")
    states = raw.get("states")
    if not isinstance(states, list) or not states:
        raise ModelError("'states' must be a nonempty list of names, e.g. states: [x, y]")
    states = tuple(str(s) for s in states)
    bad = [s for s in states if not _NAME.match(s)]
    if bad or len(set(states)) != len(states):
        raise ModelError(f"state names must be distinct identifiers, got {list(states)}")
    dyn = raw.get("dynamics")
    if not isinstance(dyn, dict):
        raise ModelError("'dynamics' must map each state to its derivative, e.g. x: \"-x + y\"")
    missing = [s for s in states if s not in dyn]
    extra = [str(k) for k in dyn if k not in states]
    if missing or extra:
        raise ModelError(f"'dynamics' must give one derivative per state: missing {missing}, "
                         f"not states {extra}")
    f = tuple(parse_polynomial(dyn[s], states, where=f"dynamics of {s}") for s in states)
    lyap = raw.get("lyapunov", "lyapunov")
    if lyap == "lyapunov":
        degree = None
    elif isinstance(lyap, dict) and set(lyap) == {"degree"} and isinstance(lyap["degree"], int) \
            and not isinstance(lyap["degree"], bool):
        degree = lyap["degree"]
        if degree < 2 or degree % 2:
            raise ModelError(f"lyapunov degree must be an even integer >= 2, got {degree}")
    else:
        raise ModelError(f"'lyapunov' must be 'lyapunov' or {{degree: N}}, got {lyap!r}")
    mult = raw.get("multiplier_degree", 2)
    if not isinstance(mult, int) or isinstance(mult, bool) or mult < 0:
        raise ModelError(f"'multiplier_degree' must be a nonnegative integer, got {mult!r}")
    return OdeSpec(str(raw.get("name", default_name)), states, f, degree, mult, raw)
