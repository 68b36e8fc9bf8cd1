"""Output functions: how a unit's activation becomes its output (firing rate).

Each is a small frozen pytree; its parameters are leaves, so a circuit can change a threshold
without recompiling. All map activation arrays elementwise.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp

from neurorat._pytree import pytree_dataclass


@pytree_dataclass
class Ramp:
    """Piecewise-linear output clipped to [0, 1]: ``y = clip(slope * (a - threshold), 0, 1)``.

    This is the output of Gurney, Prescott & Redgrave (2001): zero below the threshold
    ``epsilon``, linear with slope ``m`` above it, saturating at 1 when ``a >= epsilon + 1/m``.
    """

    threshold: float = 0.0
    slope: float = 1.0

    def __call__(self, activation: jax.Array) -> jax.Array:
        return jnp.clip(self.slope * (activation - self.threshold), 0.0, 1.0)


@pytree_dataclass
class Sigmoid:
    """Logistic output in (0, 1): ``y = 1 / (1 + exp(-gain * (a - threshold)))``."""

    gain: float = 1.0
    threshold: float = 0.0

    def __call__(self, activation: jax.Array) -> jax.Array:
        return jax.nn.sigmoid(self.gain * (activation - self.threshold))


@pytree_dataclass
class Rectified:
    """Rectified-linear output: ``y = gain * max(0, a - threshold)`` (unbounded above)."""

    threshold: float = 0.0
    gain: float = 1.0

    def __call__(self, activation: jax.Array) -> jax.Array:
        return self.gain * jnp.maximum(activation - self.threshold, 0.0)


@pytree_dataclass
class Linear:
    """Identity-like output ``y = gain * a`` (no threshold, no bound)."""

    gain: float = 1.0

    def __call__(self, activation: jax.Array) -> jax.Array:
        return self.gain * activation
