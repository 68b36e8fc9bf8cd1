"""Gated imprint: write the presynaptic pattern into the row of the most active gate unit."""

from __future__ import annotations

import jax.numpy as jnp

from neurorat._pytree import pytree_dataclass
from neurorat.circuits.plasticity.rule import LearningRule, check_rate


@pytree_dataclass
class Imprint(LearningRule):
    """One-shot association of a pattern with the most active unit of a gate population.

    The modulator ``m`` (one value per target row, e.g. the place cells' output) gates the
    write: when ``pre`` is a pattern (not all zeros) and the most active unit ``i = argmax m``
    is above ``threshold``, row ``i`` of the weights becomes ``pre`` (a later pattern at the
    same unit overwrites the earlier one); otherwise nothing changes. This is the
    place-stimulus association of Koene et al. (sec. 2.1): the landmark code of the stimulus
    the rat stands at is stored with the place cell that is most active there, so that the
    stimulus can be recognised as belonging to that place when it is seen from afar. ``post``
    is not read; the rule has no trace.

    Attributes
    ----------
    threshold : the most active gate unit must be above this for anything to be stored.
    """

    threshold: float = 0.4

    uses_modulator = True

    def __post_init__(self):
        check_rate("Imprint", "threshold", self.threshold)

    def update(self, weights, pre, post, modulator, dt, trace):
        """Write ``pre`` into the row of the most active gate unit when the gate is open."""
        gate = jnp.broadcast_to(jnp.reshape(modulator, (-1,)), (weights.shape[0],))
        row = jnp.argmax(gate)
        store = jnp.any(pre != 0) & (gate[row] > self.threshold)
        # a select, not ``weights.at[row].set``: no scatter, so the loop can run as one kernel
        is_row = jnp.arange(weights.shape[0]) == row
        written = jnp.where(is_row[:, None], pre.astype(weights.dtype)[None, :], weights)
        return jnp.where(store, written, weights), trace
