"""Projections: how a source's output becomes part of a target population's input."""

from __future__ import annotations

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np

PATTERNS = ("one_to_one", "all_to_all", "all_but_self", "matrix")
"""How the units of a projection connect (see :class:`Projection`)."""

TRANSFERS = ("linear", "gaussian_match", "stored")
"""How a projection reads its source (see :class:`Projection`)."""


@dataclasses.dataclass(frozen=True)
class Projection:
    """A named projection ``source -> target`` of a circuit description.

    ``pattern`` is how units connect: ``"one_to_one"`` (unit i to unit i), ``"all_to_all"``
    (diffuse: every target unit receives the summed source output), ``"all_but_self"`` (the sum
    over all *other* source units; lateral inhibition) or ``"matrix"`` (an explicit
    ``(target, source)`` weight matrix). ``weight`` holds the values (a read-only array: a
    scalar, one per target unit, or the matrix). ``modulation`` maps circuit parameter names to
    coefficients ``k``: the contribution is multiplied by ``prod(1 + k * parameter)`` (dopamine
    on the striatum, for example).

    ``transfer`` is how the source is read: ``"linear"`` (the weighted sum of the pattern,
    ``W @ pre`` for a matrix) or ``"gaussian_match"`` (each row ``W_i`` of the matrix is a
    stored pattern and target unit ``i`` receives ``exp(-|pre - W_i|^2 / (2 width^2))``; a row of
    zeros is an empty slot and a source output of zeros is no pattern, both matching nothing)
    or ``"stored"`` (the learnt weights are a memory that adds nothing to the target's drive:
    an area reads them, lesion gain applied, e.g. the hippocampus's place-stimulus associations;
    only for a plastic projection).

    ``rule`` makes the projection plastic (a learning rule of
    :mod:`neurorat.circuits.plasticity`): its weight matrix is then the *initial* value of a
    weight that lives in the circuit's state and changes as the rule says, read from
    ``modulator`` (an input or population of the circuit) when the rule needs a third factor.
    """

    name: str
    source: str
    target: str
    pattern: str
    modulation: tuple[tuple[str, float], ...] = ()
    weight: np.ndarray | None = dataclasses.field(default=None, compare=False, repr=False)
    transfer: str = "linear"
    width: float | None = None
    rule: object = dataclasses.field(default=None, compare=False)
    modulator: str | None = None

    @property
    def plastic(self) -> bool:
        """Whether the projection carries a learning rule (its weights are state)."""
        return self.rule is not None

    def sign(self, weight=None) -> str:
        """``"excitatory"``, ``"inhibitory"`` or ``"mixed"`` from the weight's sign (of this
        projection's own weight unless one is given); a Gaussian match always excites."""
        if self.transfer == "gaussian_match":
            return "excitatory"
        w = np.asarray(self.weight if weight is None else weight)
        if np.all(w >= 0):
            return "excitatory"
        if np.all(w <= 0):
            return "inhibitory"
        return "mixed"


def project(pattern: str, weight: jax.Array, source_output: jax.Array, target_size: int):
    """Contribution of one linear projection to its target's input (pure; static
    ``pattern``)."""
    if pattern == "one_to_one":
        return weight * source_output
    if pattern == "all_to_all":
        return weight * jnp.sum(source_output) * jnp.ones((target_size,), source_output.dtype)
    if pattern == "all_but_self":
        return weight * (jnp.sum(source_output) - source_output)
    if pattern == "matrix":
        return weight @ source_output
    raise ValueError(f"unknown projection pattern {pattern!r}; expected one of {PATTERNS}")


def gaussian_match(patterns: jax.Array, source_output: jax.Array, width) -> jax.Array:
    """Match ``exp(-|pre - W_i|^2 / (2 width^2))`` of the source output with each stored row
    ``W_i`` of ``patterns`` ``(target, source)``; zero for empty (all-zero) rows and for an
    all-zero source output."""
    d2 = jnp.sum((patterns - source_output[None, :]) ** 2, axis=-1)
    match = jnp.exp(-d2 / (2.0 * width**2))
    stored = jnp.any(patterns != 0, axis=-1)
    present = jnp.any(source_output != 0)
    return jnp.where(stored & present, match, 0.0)


def full_matrix(pattern: str, weight: np.ndarray, n_target: int, n_source: int) -> np.ndarray:
    """The ``(target, source)`` matrix a linear pattern with ``weight`` (a scalar or one value
    per target unit) stands for."""
    w = np.asarray(weight, np.float32)
    column = w.reshape(-1, 1) if w.ndim else w
    if pattern == "one_to_one":
        return (np.eye(n_target, n_source, dtype=np.float32) * column).astype(np.float32)
    if pattern == "all_to_all":
        return (np.ones((n_target, n_source), np.float32) * column).astype(np.float32)
    if pattern == "all_but_self":
        lateral = 1.0 - np.eye(n_target, n_source, dtype=np.float32)
        return (lateral * column).astype(np.float32)
    if pattern == "matrix":
        return w
    raise ValueError(f"unknown projection pattern {pattern!r}; expected one of {PATTERNS}")
