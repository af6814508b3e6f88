"""Studies: one thesis result each, run end to end by ``contactopt run STUDY``.

A study is a module in this package that defines ``STUDY = Study(...)`` (see
:mod:`contactopt.studies.contract`). Modules are discovered automatically, so adding a
study touches no shared list.
"""
from __future__ import annotations

import importlib
import pkgutil

from .contract import Study, StudyRun

__all__ = ["Study", "StudyRun", "all_studies", "get_study"]

_INFRASTRUCTURE = {"contract"}


def all_studies() -> dict[str, Study]:
    """Every study, keyed by its command-line name, in alphabetical order."""
    found: dict[str, Study] = {}
    for info in pkgutil.iter_modules(__path__):
        if info.name in _INFRASTRUCTURE or info.name.startswith("_"):
            continue
        module = importlib.import_module(f"{__name__}.{info.name}")
        study = getattr(module, "STUDY", None)
        if isinstance(study, Study):
            found[study.name] = study
    return dict(sorted(found.items()))


def get_study(name: str) -> Study:
    """The study named ``name`` (KeyError listing the known studies otherwise)."""
    studies = all_studies()
    if name not in studies:
        raise KeyError(f"unknown study {name!r}; known studies: {', '.join(studies)}")
    return studies[name]
