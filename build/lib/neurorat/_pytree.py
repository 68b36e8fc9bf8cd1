"""Helpers for declaring frozen dataclasses that are JAX pytrees.

Array-valued fields are pytree leaves (changing them never recompiles); fields declared with
:func:`static` are metadata (sizes, names) that become part of the compiled program's key.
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


def pytree_dataclass(cls):
    """Make ``cls`` a frozen dataclass registered as a JAX pytree."""
    cls = dataclasses.dataclass(frozen=True)(cls)
    return jax.tree_util.register_dataclass(cls)
