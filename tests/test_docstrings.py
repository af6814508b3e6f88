"""Every public name of contactopt carries a docstring (issue 10: what users see)."""
import importlib
import inspect
import pkgutil

import contactopt


def _public_objects():
    for info in pkgutil.walk_packages(contactopt.__path__, "contactopt."):
        module = importlib.import_module(info.name)
        yield info.name, "<module>", module
        names = getattr(module, "__all__", None)
        if names is None:
            names = [n for n in vars(module) if not n.startswith("_")]
        for name in names:
            obj = getattr(module, name, None)
            if not (inspect.isclass(obj) or inspect.isfunction(obj)):
                continue
            if getattr(obj, "__module__", "") != module.__name__:
                continue        # re-exported: checked where it is defined
            if info.name.startswith("contactopt.studies.") and name == "run":
                continue        # a study's run is described by its STUDY entry
            yield info.name, name, obj
            if inspect.isclass(obj):
                for attr, member in vars(obj).items():
                    if attr.startswith("_"):
                        continue
                    if isinstance(member, property):
                        member = member.fget
                    elif isinstance(member, (classmethod, staticmethod)):
                        member = member.__func__
                    if inspect.isfunction(member):
                        yield info.name, f"{name}.{attr}", member


def test_every_public_name_has_a_docstring():
    missing = [f"{mod}.{name}" if name != "<module>" else mod
               for mod, name, obj in _public_objects() if not (obj.__doc__ or "").strip()]
    assert not missing, f"{len(missing)} public names lack a docstring:\n" + "\n".join(missing)
