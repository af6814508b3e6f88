"""The native Lemke kernel: ``_lemke.c`` compiled with the system's C compiler at first
use, cached beside the model's JIT libraries (``$CONTACTOPT_CACHE/jit``), loaded with
ctypes. ``load_kernel()`` returns None when no compiler is available or
``CONTACTOPT_NATIVE_LCP=0``; callers then use the NumPy reference implementation, which
runs the same algorithm pivot for pivot.
"""
from __future__ import annotations

import ctypes
import hashlib
import os
import shutil
import subprocess
import tempfile
from functools import lru_cache
from pathlib import Path

from ..model.compiled import cache_dir, compiler
from ..errors import SolverUnavailable

_SOURCE = Path(__file__).with_name("_lemke.c")


@lru_cache(maxsize=1)
def load_kernel():
    """The ctypes function ``co_lemke`` or None (no compiler, or disabled by env)."""
    if os.environ.get("CONTACTOPT_NATIVE_LCP", "1") == "0":
        return None
    try:
        cc = compiler()
    except SolverUnavailable:
        return None
    text = _SOURCE.read_bytes()
    digest = hashlib.sha256(text).hexdigest()[:16]
    lib = cache_dir() / f"co_lemke_{digest}.so"
    if not lib.exists():
        with tempfile.TemporaryDirectory() as tmp:
            partial = Path(tmp) / lib.name
            cmd = [cc, "-O2", "-shared", "-fPIC", "-o", str(partial), str(_SOURCE), "-lm"]
            done = subprocess.run(cmd, capture_output=True, text=True)
            if done.returncode:
                return None
            staging = lib.with_suffix(f".{os.getpid()}.tmp")
            shutil.copy(partial, staging)
            os.replace(staging, lib)   # atomic: no process loads half a library
    handle = ctypes.CDLL(str(lib))
    fn = handle.co_lemke
    p = ctypes.c_void_p
    fn.argtypes = [ctypes.c_int, p, p, p, p, p, p, ctypes.c_int, ctypes.c_double, p, p, p]
    fn.restype = ctypes.c_int
    return fn
