"""The native time step: the fused CasADi step function (contact_lcp.py) generated as C,
compiled together with the Lemke kernel and ``_step.c`` into one shared library, so that
a step is one foreign call (evaluate M, b, v_free, A; pivot; form v_{k+1}).

Libraries are cached in ``$CONTACTOPT_CACHE/jit`` under a hash of the function and the C
sources; the compile (a second or two) is paid once per model and machine. Without a C
compiler :func:`build_native_step` returns None and the simulator uses the CasADi VM and
the NumPy Lemke, which compute the same step.
"""
from __future__ import annotations

import ctypes
import hashlib
import os
import shutil
import subprocess
import tempfile
from pathlib import Path

import casadi as ca
import numpy as np

from ..errors import SolverUnavailable
from ..model.compiled import cache_dir, compiler

_HERE = Path(__file__).parent
_SOURCES = (_HERE / "_lemke.c", _HERE / "_step.c")
_MAX_ARG = 64


def _library(f: ca.Function) -> tuple[Path, str] | None:
    try:
        cc = compiler()
    except SolverUnavailable:
        return None
    h = hashlib.sha256(f.serialize().encode() + b"dense-outputs")
    for src in _SOURCES:
        h.update(src.read_bytes())
    name = f"co_step_{h.hexdigest()[:20]}"
    lib = cache_dir() / f"{name}.so"
    if lib.exists():
        return lib, name
    with tempfile.TemporaryDirectory() as tmp:
        # dense outputs: the C driver reads the buffer by offsets, and codegen writes only
        # structural nonzeros (a model whose LCP has structural zeros would be misread)
        renamed = ca.Function(name, f.sx_in(), [ca.densify(o) for o in f.call(f.sx_in())])
        gen = ca.CodeGenerator(f"{name}_fn.c", {"with_header": False})
        gen.add(renamed)
        gen.generate(tmp + os.sep)
        partial = Path(tmp) / lib.name
        cmd = [cc, "-O2", "-shared", "-fPIC", f"-DSTEPFN={name}", "-o", str(partial),
               str(Path(tmp) / f"{name}_fn.c"), *map(str, _SOURCES), "-lm"]
        done = subprocess.run(cmd, capture_output=True, text=True)
        if done.returncode:
            return None
        staging = lib.with_suffix(f".{os.getpid()}.tmp")
        shutil.copy(partial, staging)
        os.replace(staging, lib)   # atomic: no process loads half a library
    return lib, name


class NativeStep:
    """ctypes handle on ``co_step`` with its buffers preallocated (one per simulator)."""

    def __init__(self, lib: Path, name: str, n: int, nc: int, nv: int, n_out: int,
                 m: int, d: int):
        handle = ctypes.CDLL(str(lib))
        sizes = [ctypes.c_longlong() for _ in range(4)]
        getattr(handle, f"{name}_work")(*[ctypes.byref(s) for s in sizes])
        sz_arg, sz_res, sz_iw, sz_w = (s.value for s in sizes)
        if sz_arg > _MAX_ARG or sz_res > _MAX_ARG:
            raise SolverUnavailable("the step function needs more argument slots than the "
                                    "native driver has; use the CasADi path")
        self._fn = handle.co_step
        self._fn.restype = ctypes.c_int
        self.n, self.nc, self.nv, self.m, self.d = n, nc, nv, m, d
        self.buf = np.zeros(n_out)
        self.z, self.w = np.zeros(max(n, 1)), np.zeros(max(n, 1))
        self.vnext = np.zeros(nv)
        self._T = np.zeros(max(n * (2 * n + 2), 1))
        self._basis = np.zeros(max(n, 1), dtype=np.intc)
        self._iters = np.zeros(1, dtype=np.intc)
        self._res = np.zeros(1)
        self._iw = np.zeros(max(sz_iw, 1), dtype=np.int64)
        self._work = np.zeros(max(sz_w, 1))
        self._d = np.ones(max(n, 1))
        p = ctypes.c_void_p
        ci = ctypes.c_int
        self._fn.argtypes = [p, p, ci, ci, ci, ci, ci, p, p, p, p, p, ci, ctypes.c_double,
                             p, p, p, p, p]
        self._run = handle.co_run
        self._run.restype = ctypes.c_int
        self._run.argtypes = [p, ci, ci, ci, ci, ci, p, ci, ci, ci, ci, p, p, p, p, p, ci,
                              ctypes.c_double, ctypes.c_double, p, p, p, p, p, p, p, p]
        self._ptrs = [a.ctypes.data for a in (self.buf,)]
        self._tail = (self._d.ctypes.data, self.z.ctypes.data, self.w.ctypes.data,
                      self._T.ctypes.data, self._basis.ctypes.data)
        self._tail2 = (self._iters.ctypes.data, self._res.ctypes.data, self._iw.ctypes.data,
                       self._work.ctypes.data, self.vnext.ctypes.data)

    def bind(self, x: np.ndarray, nq: int, nu: int, Q: np.ndarray, V: np.ndarray,
             Z: np.ndarray, iters: np.ndarray, max_iter: int, tol: float, accept: float):
        """A function ``run(k0, k1) -> (status, first step not taken)`` taking steps
        k0..k1−1 in native code with the u and p held in x (nq = nv), writing Q, V, Z and
        iters in place. The buffers are checked here, once, not per call."""
        for a, dtype in ((x, np.float64), (Q, np.float64), (V, np.float64), (Z, np.float64),
                         (iters, np.intc)):
            if a.dtype != dtype or not a.flags.c_contiguous:
                raise TypeError("native run buffers must be C-contiguous float64 / intc")
        stopped = ctypes.c_int(0)
        head = (x.ctypes.data, nq, self.nv, nu)
        tail = (self._ptrs[0], self.n, self.nc, self.m, self.d, *self._tail, max_iter, tol,
                accept, self._tail2[2], self._tail2[3], self._tail2[4], Q.ctypes.data,
                V.ctypes.data, Z.ctypes.data, iters.ctypes.data, ctypes.byref(stopped))
        fn = self._run

        def run(k0: int, k1: int) -> tuple[int, int]:
            code = fn(*head, k0, k1, *tail)
            return code, stopped.value

        return run

    def __call__(self, x: np.ndarray, max_iter: int, tol: float) -> tuple[int, int, float]:
        """Run one step on input x; results in ``z``, ``w``, ``vnext``, ``buf``."""
        code = self._fn(x.ctypes.data, self._ptrs[0], self.n, self.nc, self.nv, self.m,
                        self.d, *self._tail, max_iter, tol, *self._tail2)
        return code, int(self._iters[0]), float(self._res[0])


def build_native_step(f: ca.Function, n: int, nc: int, nv: int, m: int,
                      d: int) -> NativeStep | None:
    """A :class:`NativeStep` for the fused step function ``f``, or None (no compiler)."""
    if os.environ.get("CONTACTOPT_NATIVE_LCP", "1") == "0":
        return None
    found = _library(f)
    if found is None:
        return None
    n_out = int(f.size1_out(0))
    return NativeStep(found[0], found[1], n, nc, nv, n_out, m, d)
