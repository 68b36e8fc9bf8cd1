"""Projections: how a source's output becomes part of a target population's input."""

from __future__ import annotations

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np

PATTERNS = ("one_to_one", "all_to_all", "all_but_self", "matrix")


@dataclasses.dataclass(frozen=True)
class Projection:
    """Static description of a named projection ``source -> target``.

    ``pattern`` is how units connect: ``"one_to_one"`` (unit i to unit i), ``"all_to_all"``
    (diffuse: every target unit receives the summed source output), ``"all_but_self"`` (the sum
    over all *other* source units; lateral inhibition) or ``"matrix"`` (an explicit
    ``(target, source)`` weight matrix). ``modulation`` maps circuit parameter names to
    coefficients ``k``: the effective weight is ``weight * prod(1 + k * parameter)`` (dopamine
    on the striatum, for example). The weight values live in the circuit's parameters.
    """

    name: str
    source: str
    target: str
    pattern: str
    modulation: tuple[tuple[str, float], ...] = ()

    def sign(self, weight) -> str:
        """``"excitatory"``, ``"inhibitory"`` or ``"mixed"`` from the weight's sign."""
        w = np.asarray(weight)
        if np.all(w >= 0):
            return "excitatory"
        if np.all(w <= 0):
            return "inhibitory"
        return "mixed"


def project(pattern: str, weight: jax.Array, source_output: jax.Array, target_size: int):
    """Contribution of one projection to its target's input (pure; static ``pattern``)."""
    if pattern == "one_to_one":
        return weight * source_output
    if pattern == "all_to_all":
        return weight * jnp.sum(source_output) * jnp.ones((target_size,), source_output.dtype)
    if pattern == "all_but_self":
        return weight * (jnp.sum(source_output) - source_output)
    if pattern == "matrix":
        return weight @ source_output
    raise ValueError(f"unknown projection pattern {pattern!r}; expected one of {PATTERNS}")
