"""A reward-modulated (three-factor) rule with an eligibility trace."""

from __future__ import annotations

import jax.numpy as jnp

from neurorat._pytree import pytree_dataclass
from neurorat.circuits.plasticity.rule import LearningRule, check_rate, outer


@pytree_dataclass
class ThreeFactor(LearningRule):
    """``de/dt = -e / tau_e + post pre^T``, ``dW/dt = eta * m(t) * e``: coincident pre- and
    postsynaptic activity tags the synapse (the eligibility trace ``e``), and a modulatory
    signal ``m`` (reward, dopamine) turns the tag into a weight change (Izhikevich 2007,
    *Cereb. Cortex* 17; Fremaux & Gerstner 2016, *Front. Neural Circuits* 9).

    ``m`` is the output of the projection's ``modulator`` (one value, or one per target unit).
    Both equations are integrated exactly with ``pre``, ``post`` and ``m`` held over a step:
    with ``P = post pre^T`` and ``k = exp(-dt / tau_e)``, ``e <- tau_e P + (e - tau_e P) k`` and
    ``W <- W + eta m [tau_e P dt + (e - tau_e P) tau_e (1 - k)]`` (the integral of ``e`` over
    the step). From ``e = 0`` under constant activity, ``e(t) = tau_e P (1 - exp(-t / tau_e))``
    and ``W(t) = W(0) + eta m tau_e P (t - tau_e (1 - exp(-t / tau_e)))``.

    Attributes
    ----------
    eta : learning rate (weight per unit of ``m * e`` per second).
    tau_e : time constant of the eligibility trace (s).
    """

    eta: float = 1.0
    tau_e: float = 1.0

    uses_modulator = True

    def __post_init__(self):
        check_rate("ThreeFactor", "eta", self.eta)
        check_rate("ThreeFactor", "tau_e", self.tau_e, positive=True)

    def initial_trace(self, weights):
        """No eligibility at t = 0."""
        return jnp.zeros_like(weights)

    def update(self, weights, pre, post, modulator, dt, trace):
        """One exact step of the trace and of the weights."""
        tau = jnp.asarray(self.tau_e, jnp.float32)
        settled = tau * outer(post, pre)
        k = jnp.exp(-dt / tau)
        integral = settled * dt + (trace - settled) * tau * (1.0 - k)
        m = jnp.reshape(modulator, (-1, 1))  # one value, or one per target unit (row)
        new = weights + self.eta * m * integral
        return new, settled + (trace - settled) * k
