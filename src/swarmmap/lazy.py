"""Package namespaces whose names are imported from their submodules on first use (PEP 562)."""
from __future__ import annotations

import importlib
import sys
import types


class _LazyPackage(types.ModuleType):
    """A package whose exported name may equal a submodule's (``swarmmap.pde.invert`` the module,
    ``invert`` its function): when the import system binds the submodule onto the package, the
    package keeps the function, as the eager ``from .invert import invert`` did."""

    def __setattr__(self, name, value):
        exports = self.__dict__.get("_lazy_exports", {})
        if exports.get(name) == name and isinstance(value, types.ModuleType) and hasattr(value, name):
            value = getattr(value, name)
        super().__setattr__(name, value)


def lazy_exports(package: str, exports: dict[str, str]):
    """(``__getattr__``, ``__dir__``) for ``package``'s ``__init__``: each name of ``exports`` (name
    -> submodule) is imported when first asked for, so that importing one submodule (the CLI reads
    configs at start-up) does not import the rest (numba, scipy's solvers)."""
    module = sys.modules[package]
    module._lazy_exports = dict(exports)
    module.__class__ = _LazyPackage

    def __getattr__(name: str):
        if name in exports:
            return getattr(importlib.import_module(f".{exports[name]}", package), name)
        raise AttributeError(f"module {package!r} has no attribute {name!r}")

    def __dir__():
        return sorted(exports)

    return __getattr__, __dir__
