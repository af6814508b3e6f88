"""The numeric path: CasADi Functions evaluated by CasADi's VM or as native code.

Both wrappers take NumPy vectors and return a list of dense 2D NumPy arrays.

``NativeFunction`` generates C for a (densified) Function, compiles it with the system's
C compiler into a shared library cached under ``$CONTACTOPT_CACHE`` (default
``~/.cache/contactopt/jit``) keyed by a hash of the function, and calls it through
ctypes with preallocated buffers: no CasADi call overhead, which dominates for robot-sized
models (measured in bench/model_eval.py). The compile cost (about a second per
function) is paid once per machine.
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

_REAL_P = ctypes.POINTER(ctypes.c_double)
_INT = ctypes.c_longlong  # casadi_int in generated code


def cache_dir() -> Path:
    """Folder of compiled JIT libraries: ``$CONTACTOPT_CACHE/jit`` or
    ``~/.cache/contactopt/jit`` (created if missing)."""
    root = os.environ.get("CONTACTOPT_CACHE") or Path.home() / ".cache" / "contactopt"
    path = Path(root) / "jit"
    path.mkdir(parents=True, exist_ok=True)
    return path


def compiler() -> str:
    """The C compiler used for JIT code (``$CC``, gcc, cc or clang); raises SolverUnavailable
    if none is on PATH."""
    for name in (os.environ.get("CC"), "gcc", "cc", "clang"):
        if name and shutil.which(name):
            return name
    raise SolverUnavailable("JIT compilation needs a C compiler (gcc, cc or clang) on PATH; "
                            "install one or construct the system with jit=False")


class VMFunction:
    """A CasADi Function evaluated by CasADi's virtual machine."""

    def __init__(self, f: ca.Function):
        self.function = f

    def __call__(self, *args) -> list[np.ndarray]:
        out = self.function.call(list(args))
        return [o.full() for o in out]


def _densified(f: ca.Function, name: str) -> ca.Function:
    xs = f.sx_in()
    return ca.Function(name, xs, [ca.densify(o) for o in f.call(xs)], f.name_in(),
                       f.name_out())


def compile_shared_library(f: ca.Function, name: str) -> Path:
    """C code of ``f`` compiled to ``cache_dir()/name.so`` (reused when present)."""
    lib = cache_dir() / f"{name}.so"
    if lib.exists():
        return lib
    with tempfile.TemporaryDirectory() as tmp:
        gen = ca.CodeGenerator(f"{name}.c", {"with_header": False})
        gen.add(f)
        gen.generate(tmp + os.sep)
        partial = Path(tmp) / f"{name}.so"
        cmd = [compiler(), "-O2", "-shared", "-fPIC", "-o", str(partial),
               str(Path(tmp) / f"{name}.c"), "-lm"]
        done = subprocess.run(cmd, capture_output=True, text=True)
        if done.returncode:
            raise SolverUnavailable(f"compiling {name} failed: {done.stderr[-500:]}")
        tmp_target = lib.with_suffix(f".{os.getpid()}.tmp")
        shutil.copy(partial, tmp_target)
        os.replace(tmp_target, lib)  # atomic: concurrent processes never see half a file
    return lib


class NativeFunction:
    """A CasADi Function compiled to C and called through ctypes with fixed buffers."""

    def __init__(self, f: ca.Function):
        digest = hashlib.sha256(f.serialize().encode()).hexdigest()[:20]
        name = f"co_dense_{f.name()}_{digest}"
        dense = _densified(f, name)
        self._lib = ctypes.CDLL(str(compile_shared_library(dense, name)))
        self._fn = getattr(self._lib, name)
        self._fn.restype = ctypes.c_int
        sizes = [_INT() for _ in range(4)]
        getattr(self._lib, f"{name}_work")(*[ctypes.byref(s) for s in sizes])
        n_arg, n_res, n_iw, n_w = (s.value for s in sizes)
        self._inputs = [np.zeros(dense.nnz_in(i)) for i in range(dense.n_in())]
        self._outputs = [np.zeros((dense.size1_out(i), dense.size2_out(i)), order="F")
                         for i in range(dense.n_out())]
        self._arg = (_REAL_P * max(n_arg, 1))(*[a.ctypes.data_as(_REAL_P)
                                                 for a in self._inputs])
        self._res = (_REAL_P * max(n_res, 1))(*[o.ctypes.data_as(_REAL_P)
                                                 for o in self._outputs])
        self._iw = (_INT * max(n_iw, 1))()
        self._w = (ctypes.c_double * max(n_w, 1))()
        self.function = f

    def __call__(self, *args) -> list[np.ndarray]:
        for buf, value in zip(self._inputs, args):
            buf[:] = value
        if self._fn(self._arg, self._res, self._iw, self._w, 0):
            raise SolverUnavailable(f"native evaluation of {self.function.name()} failed")
        return [o.copy() for o in self._outputs]
