"""Reward-gated maximum: keep, per synapse, the largest reward met while the source was active."""

from __future__ import annotations

import jax.numpy as jnp

from neurorat._pytree import pytree_dataclass
from neurorat.circuits.plasticity.rule import LearningRule, check_rate


@pytree_dataclass
class RewardMax(LearningRule):
    """When the modulator ``m`` (the size of a reward, normalised to [0, 1]) is positive, every
    active source unit (output at least ``active_fraction`` of the source's peak) takes the
    weight ``max(w, clip(m, 0, 1) * pre / peak)``: the largest reward seen while the unit was
    active, scaled by its normalised activity. Without reward nothing changes, and repeated
    rewards of the same size do not inflate the weight. This is the place-value association of
    the amygdala in Koene et al. (sec. 2.1: the active place cells become associated with the
    reward, with a strength set by its size); the threshold keeps faint matches out.

    ``m`` has shape ``(1,)`` (every target row learns the same) or ``(target,)``; ``post`` is
    not read.

    Attributes
    ----------
    active_fraction : a source unit learns when its output is at least this fraction of the
        source's peak output (in [0, 1]).
    """

    active_fraction: float = 0.5

    uses_modulator = True

    def __post_init__(self):
        check_rate("RewardMax", "active_fraction", self.active_fraction)

    def update(self, weights, pre, post, modulator, dt, trace):
        """The reward-gated maximum of the weights and the active units' normalised activity."""
        m = jnp.reshape(modulator, (-1, 1))  # one value, or one per target unit (row)
        strength = jnp.clip(m, 0.0, 1.0)
        peak = jnp.maximum(jnp.max(pre), 1e-6)
        active = pre >= self.active_fraction * peak  # the units active here, not faint matches
        candidate = jnp.where(active[None, :], strength * pre[None, :] / peak, 0.0)
        return jnp.where(m > 0, jnp.maximum(weights, candidate), weights), trace
