"""The one transcription core every trajectory method of contactopt builds on.

A :class:`TrajectoryProgram` is a description of a nonlinear program laid out on knots
``0 … n_knots−1`` (STYLE.md principles 2–5):

- *variable blocks*: a named vector per knot over a knot range (``q`` at every knot, ``u``
  from knot 1), or one global vector (a duration, a slack);
- *constraint groups*: named, classified (equality, inequality, complementarity), written
  once in per-knot placeholders (or as a callable of a :class:`KnotView`) and applied over
  explicit knots; every ``add_*`` returns a handle used later for residual reports;
- *costs*: named terms summed over their knots.

Everything is CasADi SX, so the assembled NLP has exact sparse Jacobians and Hessians.
Nothing is solved here: :mod:`contactopt.trajopt.solve` assembles and solves, and the
complementarity groups are turned into NLP constraints by an explicit reformulation pass
(:mod:`contactopt.trajopt.complementarity`).
"""
from __future__ import annotations

from dataclasses import dataclass
from enum import Enum
from typing import Callable, Iterable, Sequence

import casadi as ca
import numpy as np

from ..errors import DimensionError, ModelError

KnotSpec = int | Sequence[int] | range | slice | None


class ConstraintKind(Enum):
    """How a constraint group was classified when it was added (STYLE.md principle 5)."""

    EQUALITY = "equality"
    INEQUALITY = "inequality"
    COMPLEMENTARITY = "complementarity"


@dataclass
class VariableBlock:
    """A named decision vector of ``size`` at each of ``knots`` (None: one global copy)."""

    name: str
    size: int
    knots: tuple[int, ...] | None
    symbols: list          # one SX column per knot (or a single one if global)
    lower: np.ndarray      # (copies × size)
    upper: np.ndarray
    guess: np.ndarray
    fixed: np.ndarray | None = None   # (copies × size) True where fix() pinned the value
    scale: np.ndarray | None = None   # (size,): the solver sees value / scale (None: 1)

    def __post_init__(self):
        if self.fixed is None:
            self.fixed = np.zeros(self.lower.shape, dtype=bool)

    def scales(self) -> np.ndarray:
        """(copies × size) of the block's variable scales (ones when unscaled)."""
        return np.ones((self.copies, self.size)) if self.scale is None else \
            np.tile(self.scale, (self.copies, 1))

    @property
    def copies(self) -> int:
        """Number of stored copies (knots, or 1 for a global block)."""
        return 1 if self.knots is None else len(self.knots)

    def row(self, knot: int | None) -> int:
        """Storage row of a knot."""
        if self.knots is None:
            return 0
        return self.knots.index(knot)

    def has(self, knot: int) -> bool:
        """True when the block lives at the knot."""
        return self.knots is None or knot in self.knots


@dataclass(frozen=True)
class ConstraintHandle:
    """A constraint group: its name, classification, knots and the rows it occupies."""

    name: str
    kind: ConstraintKind
    knots: tuple[int, ...]
    rows_per_knot: int


@dataclass(frozen=True)
class CostHandle:
    name: str
    knots: tuple[int, ...]


@dataclass
class _Group:
    handle: ConstraintHandle
    expr: ca.SX              # stacked over knots (equality/inequality) or G for complementarity
    lower: np.ndarray
    upper: np.ndarray
    other: ca.SX | None = None   # H of a complementarity pair


class KnotView:
    """The decision variables at one knot, for callables: ``view.q``, ``view["u"]``,
    ``view.next("q")``, ``view.prev("v")``; global blocks read the same at every knot."""

    def __init__(self, program: "TrajectoryProgram", knot: int):
        self._program, self.knot = program, knot

    def __getitem__(self, name: str) -> ca.SX:
        return self._program.var(name, self.knot)

    def __getattr__(self, name: str) -> ca.SX:
        if name.startswith("_"):
            raise AttributeError(name)
        return self._program.var(name, self.knot)

    def next(self, name: str) -> ca.SX:
        """The block's variables at the next knot."""
        return self._program.var(name, self.knot + 1)

    def prev(self, name: str) -> ca.SX:
        """The block's variables at the previous knot."""
        return self._program.var(name, self.knot - 1)


Term = ca.SX | Callable[[KnotView], ca.SX]


class TrajectoryProgram:
    """A knot-structured NLP description. See the module docstring."""

    def __init__(self, n_knots: int, name: str = "trajectory"):
        if int(n_knots) < 1:
            raise DimensionError(f"a trajectory needs at least one knot, got {n_knots}")
        self.n_knots, self.name = int(n_knots), name
        self.blocks: dict[str, VariableBlock] = {}
        self.groups: dict[str, _Group] = {}
        self.costs: dict[str, tuple[CostHandle, ca.SX]] = {}
        self._placeholders: dict[tuple[str, int], ca.SX] = {}

    # ------------------------------------------------------------------ variables
    def knots(self, spec: KnotSpec = None, *, what: str = "") -> tuple[int, ...]:
        """Normalize a knot spec (int, negative int, range, slice, list, None = all)."""
        n = self.n_knots
        if spec is None:
            out = list(range(n))
        elif isinstance(spec, slice):
            out = list(range(n))[spec]
        elif isinstance(spec, (int, np.integer)):
            out = [int(spec)]
        else:
            out = [int(k) for k in spec]
        norm = []
        for k in out:
            kk = k + n if k < 0 else k
            if not 0 <= kk < n:
                raise DimensionError(f"{what or 'knot'}: knot {k} is outside 0…{n - 1}")
            norm.append(kk)
        return tuple(norm)

    def add_variables(self, name: str, size: int, knots: KnotSpec | str = None, *,
                      lower=-np.inf, upper=np.inf, guess=0.0, scale=None) -> VariableBlock:
        """A decision vector per knot (``knots="global"`` for a single copy). ``scale``
        (scalar or per entry, > 0): the solver's variable is value / scale, so that
        variables of very different magnitudes (forces in N, angles in rad) take
        comparable steps; bounds, guesses, :meth:`var` and results stay in the
        block's own units."""
        if name in self.blocks:
            raise ModelError(f"variable block {name!r} exists already")
        glob = isinstance(knots, str)
        if glob and knots != "global":
            raise ModelError(f"variables {name!r}: knots must be a knot spec or 'global'")
        ks = None if glob else self.knots(knots, what=f"variables {name!r}")
        copies = 1 if ks is None else len(ks)
        syms = [ca.SX.sym(f"{name}_{'g' if ks is None else k}", size)
                for k in (ks or [None])]
        shape = (copies, size)
        if scale is not None:
            scale = np.broadcast_to(np.asarray(scale, float), (int(size),)).copy()
            if not np.all(np.isfinite(scale) & (scale > 0)):
                raise ModelError(f"variables {name!r}: scale must be finite and > 0, got "
                                 f"{scale}")
            if np.all(scale == 1.0):
                scale = None
        block = VariableBlock(name, int(size), ks, syms,
                              *(np.broadcast_to(a, shape).astype(float)
                                for a in (lower, upper, guess)), scale=scale)
        self.blocks[name] = block
        return block

    def block(self, name: str) -> VariableBlock:
        """A variable block by name (ModelError listing the blocks if absent)."""
        if name not in self.blocks:
            raise ModelError(f"no variable block {name!r}; the program has "
                             f"{', '.join(self.blocks) or '(none)'}")
        return self.blocks[name]

    def var(self, name: str, knot: int | None = None) -> ca.SX:
        """The symbols of block ``name`` at ``knot`` (global blocks ignore the knot)."""
        b = self.block(name)
        if b.knots is None:
            sym = b.symbols[0]
        elif knot is None:
            raise DimensionError(f"variables {name!r} live on knots: say which knot")
        else:
            k = knot + self.n_knots if knot < 0 else knot
            if k not in b.knots:
                raise DimensionError(f"variables {name!r} do not exist at knot {knot}; they "
                                     f"live on knots {b.knots[0]}…{b.knots[-1]}")
            sym = b.symbols[b.knots.index(k)]
        return sym if b.scale is None else sym * ca.DM(b.scale)

    def symbol(self, name: str, offset: int = 0) -> ca.SX:
        """A placeholder for block ``name`` at the current knot (+ ``offset``)."""
        key = (name, int(offset))
        if key not in self._placeholders:
            size = self.block(name).size
            self._placeholders[key] = ca.SX.sym(f"{name}@{offset:+d}", size)
        return self._placeholders[key]

    def _rows(self, name: str, knots: KnotSpec, values, what: str) -> tuple[VariableBlock, list]:
        b = self.block(name)
        ks = [None] if b.knots is None else self.knots(b.knots if knots is None else knots,
                                                       what=what)
        rows = []
        for k in ks:
            if not b.has(k):
                raise DimensionError(f"{what}: block {name!r} has no knot {k}")
            rows.append(b.row(k))
        arr = np.asarray(values, dtype=float)
        try:
            np.broadcast_to(arr, (len(rows), b.size))
        except ValueError:
            raise DimensionError(f"{what}: block {name!r} needs {b.size} values per knot "
                                 f"over {len(rows)} knots, got shape {arr.shape}") from None
        return b, rows

    def set_bounds(self, name: str, lower=None, upper=None, knots: KnotSpec = None) -> None:
        """Simple bounds on a block (``None`` leaves a side as it is).

        Entries pinned by :meth:`fix` keep their value whatever the order of calls: bounds
        that contain it leave it fixed, bounds that exclude it are refused.
        """
        self._set_bounds(name, lower, upper, knots, pin=False)

    def fix(self, name: str, value, knots: KnotSpec) -> None:
        """Initial, final or keyframe values: lower = upper = value at the given knots
        (a later :meth:`fix` of the same entry replaces it)."""
        self._set_bounds(name, value, value, knots, pin=True)
        self.set_guess(name, value, knots)

    def _set_bounds(self, name, lower, upper, knots, *, pin: bool) -> None:
        for side, values in (("lower", lower), ("upper", upper)):
            if values is None:
                continue
            b, rows = self._rows(name, knots, values, f"bounds on {name!r}")
            new = np.broadcast_to(np.asarray(values, float), (len(rows), b.size))
            current = getattr(b, side)[rows]
            if not pin:
                pinned = b.fixed[rows]
                value = b.lower[rows]
                outside = pinned & ((value < new) if side == "lower" else (value > new))
                if outside.any():
                    r, c = map(int, np.argwhere(outside)[0])
                    knot = None if b.knots is None else b.knots[rows[r]]
                    raise ModelError(
                        f"bounds on {name!r}: entry {c} at knot {knot} is fixed to "
                        f"{value[r, c]:g}, outside the new {side} bound {new[r, c]:g}")
                new = np.where(pinned, current, new)
            getattr(b, side)[rows] = new
            if pin:
                b.fixed[rows] = True

    def set_guess(self, name: str, values, knots: KnotSpec = None) -> None:
        """Initial guess for a block at the given knots."""
        b, rows = self._rows(name, knots, values, f"initial guess for {name!r}")
        b.guess[rows] = np.broadcast_to(np.asarray(values, float), (len(rows), b.size))

    # ------------------------------------------------------------------ terms
    def _evaluate(self, term: Term, knots: tuple[int, ...], what: str) -> list[ca.SX]:
        if callable(term) and not isinstance(term, (ca.SX, ca.MX, ca.DM)):
            out = []
            for k in knots:
                try:
                    out.append(ca.SX(term(KnotView(self, k))))
                except DimensionError as err:
                    raise DimensionError(f"{what}, knot {k}: {err}") from None
            return out
        expr = ca.SX(term)
        used = [(key, s) for key, s in self._placeholders.items() if ca.depends_on(expr, s)]
        out = []
        for k in knots:
            if not used:
                out.append(expr)
                continue
            try:
                actual = [self.var(name, k + off) for (name, off), _ in used]
            except DimensionError as err:
                raise DimensionError(f"{what}, knot {k}: {err}") from None
            out.append(ca.substitute([expr], [s for _, s in used], actual)[0])
        return out

    def _new_group(self, name: str) -> None:
        if name in self.groups:
            raise ModelError(f"a constraint group named {name!r} exists already")

    def add_constraint(self, name: str, term: Term, *, lower=0.0, upper=0.0,
                       knots: KnotSpec = None) -> ConstraintHandle:
        """``lower ≤ term ≤ upper`` at every knot of ``knots`` (equality when equal)."""
        self._new_group(name)
        ks = self.knots(knots, what=f"constraint {name!r}")
        exprs = self._evaluate(term, ks, f"constraint {name!r}")
        rows = exprs[0].numel() if exprs else 0
        for e in exprs:
            if e.numel() != rows:
                raise DimensionError(f"constraint {name!r}: rows differ between knots")
        lo = np.broadcast_to(np.asarray(lower, float), (len(ks), rows)).ravel()
        up = np.broadcast_to(np.asarray(upper, float), (len(ks), rows)).ravel()
        if np.any(lo > up):
            raise ModelError(f"constraint {name!r}: a lower bound exceeds its upper bound")
        kind = (ConstraintKind.EQUALITY if np.array_equal(lo, up)
                else ConstraintKind.INEQUALITY)
        handle = ConstraintHandle(name, kind, ks, rows)
        self.groups[name] = _Group(handle, ca.vertcat(*[ca.vec(e) for e in exprs]), lo, up)
        return handle

    def add_complementarity(self, name: str, G: Term, H: Term, *,
                            knots: KnotSpec = None) -> ConstraintHandle:
        """``0 ≤ G ⊥ H ≥ 0`` elementwise at every knot of ``knots`` (4.8)–(4.10)."""
        self._new_group(name)
        ks = self.knots(knots, what=f"complementarity {name!r}")
        g = [ca.vec(e) for e in self._evaluate(G, ks, f"complementarity {name!r} (G)")]
        h = [ca.vec(e) for e in self._evaluate(H, ks, f"complementarity {name!r} (H)")]
        rows = g[0].numel() if g else 0
        if any(a.numel() != rows or b.numel() != rows for a, b in zip(g, h)):
            raise DimensionError(f"complementarity {name!r}: G and H must have equal sizes")
        handle = ConstraintHandle(name, ConstraintKind.COMPLEMENTARITY, ks, rows)
        n = rows * len(ks)
        self.groups[name] = _Group(handle, ca.vertcat(*g), np.zeros(n), np.full(n, np.inf),
                                   other=ca.vertcat(*h))
        return handle

    def add_cost(self, name: str, term: Term, *, knots: KnotSpec = None) -> CostHandle:
        """A scalar cost term summed over ``knots`` (a global term: ``knots=0``)."""
        if name in self.costs:
            raise ModelError(f"a cost named {name!r} exists already")
        ks = self.knots(knots, what=f"cost {name!r}")
        exprs = self._evaluate(term, ks, f"cost {name!r}")
        for e in exprs:
            if e.numel() != 1:
                raise DimensionError(f"cost {name!r} must be scalar, got shape {e.shape}")
        handle = CostHandle(name, ks)
        self.costs[name] = (handle, ca.sum1(ca.vertcat(*exprs)) if exprs else ca.SX(0))
        return handle

    def add_periodicity(self, name: str, block: str, *, symmetry=None, rows: Iterable[int]
                        | None = None, first: int = 0, last: int = -1) -> ConstraintHandle:
        """``block[last] = S · block[first]`` on the selected rows (a symmetry map S:
        the half-gait periodicity of (4.23); identity S for plain periodicity)."""
        b = self.block(block)
        S = np.eye(b.size) if symmetry is None else np.asarray(symmetry, float)
        if S.shape != (b.size, b.size):
            raise DimensionError(f"periodicity {name!r}: symmetry map must be "
                                 f"{b.size}×{b.size}, got {S.shape}")
        sel = list(range(b.size)) if rows is None else list(rows)
        x0, x1 = self.var(block, first), self.var(block, last)
        gap = x1 - ca.mtimes(ca.DM(S), x0)
        return self.add_constraint(name, ca.vertcat(*[gap[i] for i in sel]), knots=0)

    # ------------------------------------------------------------------ layout
    def decision_vector(self) -> tuple[ca.SX, np.ndarray, np.ndarray, np.ndarray]:
        """x, lower, upper and guess, block by block, knot by knot."""
        xs, lo, up, x0 = [], [], [], []
        for b in self.blocks.values():
            xs += b.symbols
            d = b.scales()
            lo.append((b.lower / d).ravel())
            up.append((b.upper / d).ravel())
            x0.append((b.guess / d).ravel())
        cat = (lambda a: np.concatenate(a) if a else np.zeros(0))
        return ca.vertcat(*xs), cat(lo), cat(up), cat(x0)

    def scales(self) -> np.ndarray:
        """The flat vector of variable scales, in decision-vector order: the solver's
        x is the values divided by it (:meth:`decision_vector`)."""
        d = [b.scales().ravel() for b in self.blocks.values()]
        return np.concatenate(d) if d else np.zeros(0)

    def unpack(self, x) -> dict[str, np.ndarray]:
        """Split a flat decision vector (the solver's, scaled) into ``{block: (copies ×
        size)}`` in the blocks' own units."""
        x = np.asarray(x, float).ravel()
        out, i = {}, 0
        for b in self.blocks.values():
            n = b.copies * b.size
            out[b.name] = x[i:i + n].reshape(b.copies, b.size) * b.scales()
            i += n
        return out

    def pack(self, values: dict[str, np.ndarray]) -> None:
        """Set the guess of every named block from ``values`` (the inverse of unpack)."""
        for name, arr in values.items():
            if name in self.blocks:
                b = self.blocks[name]
                arr = np.asarray(arr, float)
                if arr.shape != (b.copies, b.size):
                    raise DimensionError(f"warm start: block {name!r} needs shape "
                                         f"{(b.copies, b.size)}, got {arr.shape}")
                b.guess[:] = arr

    def describe(self) -> str:
        """A readable listing of variable blocks, constraint groups and costs with their sizes.
        A readable listing of variable blocks, constraint groups and costs with their sizes."""
        lines = [f"program {self.name}: {self.n_knots} knots"]
        for b in self.blocks.values():
            where = "global" if b.knots is None else f"knots {b.knots[0]}…{b.knots[-1]}"
            lines.append(f"  variables {b.name}: {b.size} × {where}")
        for g in self.groups.values():
            h = g.handle
            lines.append(f"  {h.kind.value} {h.name}: {h.rows_per_knot} rows × {len(h.knots)}")
        for name in self.costs:
            lines.append(f"  cost {name}")
        return "\n".join(lines)
