"""Hebbian learning with passive decay."""

from __future__ import annotations

import jax.numpy as jnp

from neurorat._pytree import pytree_dataclass
from neurorat.circuits.plasticity.rule import LearningRule, check_rate, outer, relaxation


@pytree_dataclass
class Hebbian(LearningRule):
    """``dW/dt = eta * post pre^T - decay * W`` (Hebb 1949, with the passive decay that keeps the
    weights bounded; e.g. Dayan & Abbott 2001, *Theoretical Neuroscience*, sec. 8.2).

    Integrated exactly with ``pre`` and ``post`` held over a step:
    ``W <- W exp(-decay dt) + eta post pre^T (1 - exp(-decay dt)) / decay`` (``+ eta post pre^T
    dt`` without decay). Under constant activity the weights relax to
    ``eta post pre^T / decay`` with time constant ``1 / decay``.

    Attributes
    ----------
    eta : learning rate (weight per unit of ``post * pre`` per second).
    decay : decay rate (1/s), 0 for none.
    """

    eta: float = 1.0
    decay: float = 0.0

    def __post_init__(self):
        check_rate("Hebbian", "eta", self.eta)
        check_rate("Hebbian", "decay", self.decay)

    def update(self, weights, pre, post, modulator, dt, trace):
        """One exact step of ``dW/dt = eta post pre^T - decay W``; no trace."""
        decay = jnp.asarray(self.decay, jnp.float32)
        new = weights * jnp.exp(-decay * dt) + self.eta * outer(post, pre) * relaxation(decay, dt)
        return new, trace
