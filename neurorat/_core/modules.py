"""The one base of the library's parameter and state classes: frozen dataclasses that are JAX
pytrees.

:func:`pytree_dataclass` makes a class a frozen dataclass and registers it with JAX: fields
declared with :func:`static` (or any field whose metadata says ``static``) are metadata of the
pytree (sizes, names: part of the compiled program's key), the others are leaves (changing them
never recompiles, and a batch of them vmaps). A class that checks its values when built
(``__post_init__``: a parameter set, :func:`neurorat.parameters.parameter_set`) is rebuilt by
JAX from its leaves without calling ``__init__``, so tracers, stacked batches and the
placeholders JAX's transformations put in a tree pass unchecked, and only what a user builds is
checked; every other class uses JAX's own dataclass registration
(``jax.tree_util.register_dataclass``), whose flattening runs in C++.

Why not Equinox's ``Module``: its flattening runs in Python, measured 9x slower than
``register_dataclass``'s for a tree of 30 small nodes (415 us against 47 us per flatten on the
2-core development machine, under load), which every call of a small circuit's compiled
runner pays; and its bound methods become pytrees. The two things Equinox would bring here, static
fields and checks that skip JAX's rebuilding, are this module's two options.
"""

from __future__ import annotations

import dataclasses

import jax


def static(default=dataclasses.MISSING, **kwargs):
    """A dataclass field that is static metadata of the pytree (part of the jit cache key)."""
    metadata = dict(kwargs.pop("metadata", {}), static=True)
    if default is dataclasses.MISSING:
        return dataclasses.field(metadata=metadata, **kwargs)
    return dataclasses.field(default=default, metadata=metadata, **kwargs)


def pytree_dataclass(cls=None, *, checked: bool = False):
    """Make ``cls`` a frozen dataclass registered as a JAX pytree (see the module docstring);
    ``checked``: its ``__post_init__`` checks values, so JAX rebuilds it without calling
    ``__init__``."""

    def wrap(cls):
        cls = dataclasses.dataclass(frozen=True)(cls)
        fields = dataclasses.fields(cls)
        data = tuple(f.name for f in fields if not f.metadata.get("static", False))
        meta = tuple(f.name for f in fields if f.metadata.get("static", False))
        if not checked:
            return jax.tree_util.register_dataclass(cls, data_fields=list(data),
                                                    meta_fields=list(meta))  # fmt: skip
        _register_unchecked(cls, data, meta)
        return cls

    return wrap if cls is None else wrap(cls)


def _register_unchecked(cls, data: tuple[str, ...], meta: tuple[str, ...]) -> None:
    """Register ``cls`` with a flatten by its fields and an unflatten that sets them without
    ``__init__`` (leaves may be tracers, sentinels or stacked batches)."""

    def flatten_with_keys(obj):
        children = [(jax.tree_util.GetAttrKey(n), getattr(obj, n)) for n in data]
        return children, tuple(getattr(obj, n) for n in meta)

    def flatten(obj):
        return [getattr(obj, n) for n in data], tuple(getattr(obj, n) for n in meta)

    def unflatten(aux, children):
        obj = object.__new__(cls)
        for name, value in zip(data, children, strict=True):
            object.__setattr__(obj, name, value)
        for name, value in zip(meta, aux, strict=True):
            object.__setattr__(obj, name, value)
        return obj

    jax.tree_util.register_pytree_with_keys(cls, flatten_with_keys, unflatten, flatten)
