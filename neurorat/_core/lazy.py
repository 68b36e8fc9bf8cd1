"""Package attributes that load on first use (PEP 562), so that importing a package imports
none of its heavy dependencies (JAX, Brax, matplotlib) until a name that needs them is used."""

from __future__ import annotations

import importlib
from collections.abc import Iterable, Mapping


def lazy_attributes(package: str, names: Mapping[str, str], modules: Iterable[str] = ()):
    """``(__getattr__, __dir__, __all__)`` for ``package``: each of ``names`` (public name ->
    the module that defines it) is imported from its module when first used, and each of
    ``modules`` (submodule names) is imported when first touched as an attribute."""
    names = dict(names)
    modules = tuple(modules)
    public = sorted([*names, *modules])

    def __getattr__(name: str):
        if name in names:
            value = getattr(importlib.import_module(names[name]), name)
        elif name in modules:
            value = importlib.import_module(f"{package}.{name}")
        else:
            raise AttributeError(f"module {package!r} has no attribute {name!r}")
        importlib.import_module(package).__dict__[name] = value
        return value

    def __dir__():
        return public

    return __getattr__, __dir__, public
