"""Package namespaces whose names are imported from their submodules on first use (PEP 562)."""
from __future__ import annotations

import importlib


def lazy_exports(package: str, exports: dict[str, str]):
    """(``__getattr__``, ``__dir__``) for ``package``'s ``__init__``: each name of ``exports`` (name
    -> submodule) is imported when first asked for, so that importing one submodule (the CLI reads
    configs at start-up) does not import the rest (numba, scipy's solvers)."""

    def __getattr__(name: str):
        if name in exports:
            return getattr(importlib.import_module(f".{exports[name]}", package), name)
        raise AttributeError(f"module {package!r} has no attribute {name!r}")

    def __dir__():
        return sorted(exports)

    return __getattr__, __dir__
