"""Saving and loading polynomials and SOS results: JSON metadata + NPZ arrays.

Loading never runs code (``np.load(allow_pickle=False)``, plain JSON) and validates
shapes before use, so a result received from someone else gives a clear
:class:`ModelError` when malformed (DESIGN.md, "Files from elsewhere are untrusted").
"""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import scipy.sparse as sp

from ..bundle import read_bundle, write_bundle
from ..errors import ModelError
from .handles import (EqualityConstraint, GramHandle, NonnegativeOn, PsdConstraint,
                      ScalarInequality, SosConstraint, SosKind)
from .options import SolveStatus
from .polynomial import Poly

FORMAT = "contactopt.sos.result/2"
# /1 stored one Gram matrix per SOS constraint under "gram"; /2 stores a list under "grams"
_OLD_FORMATS = {"contactopt.sos.result/1": "saved before SOS constraints held several Gram blocks"}


class _Writer:
    def __init__(self):
        self.arrays: dict[str, np.ndarray] = {}

    def poly(self, p: Poly | None) -> dict | None:
        if p is None:
            return None
        key = f"p{len(self.arrays)}"
        self.arrays[key + ".exps"] = p.exps
        self.arrays[key + ".const"] = p.const
        if p.lin is not None:
            lin = sp.csr_matrix(p.lin)
            self.arrays[key + ".data"] = lin.data
            self.arrays[key + ".indices"] = lin.indices.astype(np.int64)
            self.arrays[key + ".indptr"] = lin.indptr.astype(np.int64)
        return {"key": key, "vars": list(p.vars),
                "ndecision": None if p.lin is None else int(p.lin.shape[1])}

    def gram(self, g: GramHandle) -> dict:
        key = f"g{len(self.arrays)}"
        self.arrays[key + ".basis"] = g.basis
        return {"key": key, "name": g.name, "vars": list(g.vars), "start": g.start,
                "size": g.size, "kind": g.kind.value}


class _Reader:
    def __init__(self, arrays, n: int):
        self.arrays = arrays
        self.n = n

    def _get(self, key: str) -> np.ndarray:
        if key not in self.arrays:
            raise ModelError(f"saved result is missing array {key!r}")
        return self.arrays[key]

    def poly(self, meta: dict | None) -> Poly | None:
        if meta is None:
            return None
        key, vars = meta["key"], tuple(str(v) for v in meta["vars"])
        exps, const = self._get(key + ".exps"), self._get(key + ".const")
        if exps.ndim != 2 or exps.shape != (const.size, len(vars)):
            raise ModelError(f"saved polynomial {key!r} has inconsistent shapes")
        lin = None
        if meta.get("ndecision") is not None:
            nd = int(meta["ndecision"])
            if nd > self.n:
                raise ModelError(f"saved polynomial {key!r} refers to {nd} decision variables "
                                 f"but the result has {self.n}")
            lin = sp.csr_matrix((self._get(key + ".data"), self._get(key + ".indices"),
                                 self._get(key + ".indptr")), shape=(const.size, nd))
        return Poly(vars, exps, const, lin, canonical=True)

    def gram(self, meta: dict) -> GramHandle:
        basis = self._get(meta["key"] + ".basis")
        size, start = int(meta["size"]), int(meta["start"])
        if basis.shape[0] != size or start < 0 or start + size * (size + 1) // 2 > self.n:
            raise ModelError(f"saved Gram matrix {meta.get('name')!r} does not fit the result")
        return GramHandle(str(meta["name"]), tuple(meta["vars"]), basis, start, size,
                          SosKind(meta["kind"]))


def _sos_meta(w: _Writer, c: SosConstraint) -> dict:
    return {"name": c.name, "expr": w.poly(c.expr), "grams": [w.gram(g) for g in c.grams],
            "slack": w.poly(c.slack)}


def _sos_from(r: _Reader, m: dict) -> SosConstraint:
    return SosConstraint(m["name"], r.poly(m["expr"]), tuple(r.gram(g) for g in m["grams"]),
                         r.poly(m["slack"]))


def result_to_files(result, path: Path) -> Path:
    """Write ``path`` (.json) and its ``.npz`` sibling; returns the JSON path."""
    path = path.with_suffix(".json")
    w = _Writer()
    w.arrays["x"] = result.x
    w.arrays["duals"] = result.duals
    dual_monomials = {}
    for k, (name, monos) in enumerate(result.dual_monomials.items()):
        w.arrays[f"dm{k}"] = monos
        dual_monomials[name] = f"dm{k}"
    meta = {
        "format": FORMAT, "program": result.program, "status": result.status.value,
        "solver": result.solver, "solver_status": result.solver_status,
        "objective": result.objective, "build_time_s": result.build_time_s,
        "solve_time_s": result.solve_time_s, "iterations": result.iterations,
        "sos": [_sos_meta(w, c) for c in result.sos_constraints],
        "equalities": [{"name": e.name, "expr": w.poly(e.expr)} for e in result.equalities],
        "inequalities": [{"name": e.name, "expr": w.poly(e.expr)} for e in result.inequalities],
        "psd": [{"name": p.name, "gram": w.gram(p.gram)} for p in result.psd_constraints],
        "multipliers": [w.gram(g) for g in result.multipliers],
        "dual_rows": {k: list(v) for k, v in result.dual_rows.items()},
        "dual_monomials": dual_monomials,
        "claims": [{"name": c.name, "target": w.poly(c.target),
                    "ineqs": [w.poly(g) for g in c.ineqs], "eqs": [w.poly(h) for h in c.eqs],
                    "sos": None if c.sos is None else _sos_meta(w, c.sos)} for c in result.claims],
    }
    return write_bundle(path, meta, w.arrays)


def result_from_files(path: Path):
    """Load a result written by :func:`result_to_files`."""
    from .certificate import SosResult

    path = path.with_suffix(".json")
    try:
        meta = json.loads(path.read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as err:
        raise ModelError(f"cannot read SOS result {path}: {err}") from err
    if isinstance(meta, dict) and meta.get("format") in _OLD_FORMATS:
        raise ModelError(f"{path} uses the old format {meta['format']!r} "
                         f"({_OLD_FORMATS[meta['format']]}); solve again to save it as {FORMAT!r}")
    meta, arrays = read_bundle(path, what="saved SOS result", key="format", expected=FORMAT)
    x = arrays.get("x")
    if x is None or x.ndim != 1:
        raise ModelError(f"{path}: decision vector missing or malformed")
    r = _Reader(arrays, x.size)
    try:
        claims = tuple(NonnegativeOn(c["name"], r.poly(c["target"]),
                                     tuple(r.poly(g) for g in c["ineqs"]),
                                     tuple(r.poly(h) for h in c["eqs"]),
                                     sos=None if c["sos"] is None else _sos_from(r, c["sos"]))
                       for c in meta["claims"])
        return SosResult(
            str(meta["program"]), SolveStatus(meta["status"]), str(meta["solver"]),
            str(meta["solver_status"]), float(meta["objective"]), x,
            float(meta["build_time_s"]), float(meta["solve_time_s"]), int(meta["iterations"]),
            tuple(_sos_from(r, m) for m in meta["sos"]),
            tuple(EqualityConstraint(e["name"], r.poly(e["expr"])) for e in meta["equalities"]),
            tuple(ScalarInequality(e["name"], r.poly(e["expr"])) for e in meta["inequalities"]),
            tuple(PsdConstraint(p["name"], r.gram(p["gram"])) for p in meta["psd"]),
            claims, arrays.get("duals", np.zeros(0)),
            {str(k): (int(a), int(b)) for k, (a, b) in meta.get("dual_rows", {}).items()},
            {str(k): r._get(v) for k, v in meta.get("dual_monomials", {}).items()},
            tuple(r.gram(g) for g in meta.get("multipliers", ())))
    except (KeyError, TypeError, ValueError) as err:
        raise ModelError(f"{path}: malformed SOS result ({err})") from err
