"""The numeric path: CasADi Functions evaluated by CasADi's VM or compiled to C.

``compile_function(f)`` generates C for ``f``, compiles it with the system's C compiler
into a shared library cached under ``$CONTACTOPT_CACHE`` (default
``~/.cache/contactopt/jit``) keyed by a hash of the function, and loads it back as a
``casadi.external``. A second run reuses the cached library, so the compile cost (about a
second per function) is paid once per machine.
"""
from __future__ import annotations

import hashlib
import os
import shutil
import subprocess
import tempfile
from pathlib import Path

import casadi as ca

from ..errors import SolverUnavailable


def cache_dir() -> Path:
    root = os.environ.get("CONTACTOPT_CACHE") or Path.home() / ".cache" / "contactopt"
    path = Path(root) / "jit"
    path.mkdir(parents=True, exist_ok=True)
    return path


def compiler() -> str:
    for name in (os.environ.get("CC"), "gcc", "cc", "clang"):
        if name and shutil.which(name):
            return name
    raise SolverUnavailable("JIT compilation needs a C compiler (gcc, cc or clang) on PATH; "
                            "install one or construct the system with jit=False")


def compile_function(f: ca.Function) -> ca.Function:
    """``f`` compiled to native code (cached on disk); same inputs and outputs."""
    digest = hashlib.sha256(f.serialize().encode()).hexdigest()[:20]
    name = f"co_{f.name()}_{digest}"
    lib = cache_dir() / f"{name}.so"
    if not lib.exists():
        with tempfile.TemporaryDirectory() as tmp:
            gen = ca.CodeGenerator(f"{name}.c", {"with_header": False})
            gen.add(_renamed(f.expand() if f.is_a("MXFunction") else f, name))
            gen.generate(tmp + os.sep)
            partial = Path(tmp) / f"{name}.so"
            cmd = [compiler(), "-O2", "-shared", "-fPIC", "-o", str(partial),
                   str(Path(tmp) / f"{name}.c"), "-lm"]
            done = subprocess.run(cmd, capture_output=True, text=True)
            if done.returncode:
                raise SolverUnavailable(f"compiling {f.name()} failed: {done.stderr[-500:]}")
            shutil.move(str(partial), lib)  # atomic within one file system
    return ca.external(name, str(lib))


def _renamed(f: ca.Function, name: str) -> ca.Function:
    """A copy of ``f`` under a new name, so cached libraries never clash."""
    return ca.Function(name, f.sx_in(), f.call(f.sx_in()), f.name_in(), f.name_out())
