"""Experiments: protocols, their read-outs and figures: the basal ganglia selection experiments
(:mod:`.selection`) and the plus-maze replication (:mod:`.plus_maze`). Subpackages load on first
use, so the light declaration modules import without JAX."""

from neurorat._core.lazy import lazy_attributes

__getattr__, __dir__, __all__ = lazy_attributes(__name__, {}, modules=("plus_maze", "selection"))
