"""Saved results as a bundle: ``NAME.json`` (metadata) beside ``NAME.npz`` (arrays).

Every saved result of contactopt (simulations, trajectories, nominal plans, SOS results,
certificates, capture basins) is written and read here, so the rules for files from
elsewhere (DESIGN.md) hold in one place: JSON for metadata, NumPy archives read with
``allow_pickle=False`` (never code), a tag in the metadata saying what the bundle holds,
and every failure turned into a :class:`~contactopt.errors.ModelError` naming the file.
"""
from __future__ import annotations

import json
from enum import Enum
from pathlib import Path

import numpy as np

from .errors import DimensionError, ModelError

__all__ = ["bundle_base", "read_bundle", "write_bundle"]


def bundle_base(path) -> Path:
    """``path`` without a ``.json`` or ``.npz`` suffix: the bundle's common stem (which may
    itself hold dots, as in ``roa.certificate``)."""
    base = Path(path)
    return base.with_suffix("") if base.suffix in (".json", ".npz") else base


def _member(base: Path, ext: str) -> Path:
    return base.with_name(base.name + ext)


def write_bundle(path, meta: dict, arrays: dict, *, compress: bool = True,
                 indent: int | None = 1, lenient: bool = False) -> Path:
    """Write ``path.json`` and ``path.npz``; returns the JSON path.

    NumPy scalars and arrays and enums in ``meta`` are written as plain JSON values; any
    other object is an error, or with ``lenient`` (free-form option records) its ``str``.
    """
    base = bundle_base(path)
    base.parent.mkdir(parents=True, exist_ok=True)
    save = np.savez_compressed if compress else np.savez
    save(_member(base, ".npz"), **{k: np.asarray(v) for k, v in arrays.items()})
    out = _member(base, ".json")
    default = _plain_or_str if lenient else plain_json
    out.write_text(json.dumps(meta, indent=indent, default=default) + "\n")
    return out


def read_bundle(path, *, what: str = "saved result", key: str | None = None,
                expected=None, required=(), shapes: dict | None = None) -> tuple[dict, dict]:
    """Read a bundle written by :func:`write_bundle`: ``(meta, arrays)``.

    ``what`` names the kind of file in error messages. With ``key``, ``meta[key]`` must equal
    ``expected`` (a format or kind tag). ``required`` lists arrays that must be present;
    ``shapes`` maps array names to the shapes they must have.
    """
    base = bundle_base(path)
    if not _member(base, ".json").is_file():
        raise ModelError(f"{what} {base}: {_member(base, '.json').name} not found")
    try:
        meta = json.loads(_member(base, ".json").read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as err:
        raise ModelError(f"cannot read {what} {base}.json: {err}") from None
    if not isinstance(meta, dict):
        raise ModelError(f"{base}.json is not a {what}: its top level is not an object")
    if key is not None and meta.get(key) != expected:
        raise ModelError(f"{base}.json is not a {what} ({key} {meta.get(key)!r}, "
                         f"expected {expected!r})")
    if not _member(base, ".npz").is_file():
        raise ModelError(f"{what} {base}: {_member(base, '.npz').name} not found")
    try:
        with np.load(_member(base, ".npz"), allow_pickle=False) as data:
            arrays = {k: np.array(data[k]) for k in data.files}
    except (OSError, ValueError, EOFError) as err:   # corrupt, or holds Python objects
        raise ModelError(f"cannot read the arrays of {what} {base}.npz: {err}") from None
    missing = [k for k in required if k not in arrays]
    if missing:
        raise ModelError(f"{base}.npz lacks arrays {missing}")
    for name, shape in (shapes or {}).items():
        if name in arrays and tuple(arrays[name].shape) != tuple(shape):
            raise DimensionError(f"{base}.npz: array {name} has shape {arrays[name].shape}, "
                                 f"expected {tuple(shape)}")
    return meta, arrays


def plain_json(value):
    """``json.dumps`` default: NumPy values and enums as plain JSON."""
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, Enum):
        return value.value
    raise TypeError(f"cannot write {type(value).__name__} to JSON")


def _plain_or_str(value):
    try:
        return plain_json(value)
    except TypeError:
        return str(value)
