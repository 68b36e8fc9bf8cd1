"""Leaky integrate-and-fire (LIF) spiking units with a filtered-rate output."""

from __future__ import annotations

import jax
import jax.numpy as jnp

from neurorat._pytree import pytree_dataclass, static
from neurorat.populations._checks import check_positive, check_size


@pytree_dataclass
class LIFState:
    """State of a LIF population: membrane potential, refractory time left (s), filtered
    rate (spikes/s) and the spikes emitted in the last step (0/1)."""

    v: jax.Array
    refractory: jax.Array
    rate: jax.Array
    spikes: jax.Array


@pytree_dataclass
class LIF:
    """A population of ``n`` leaky integrate-and-fire neurons.

    Membrane: ``tau_m dv/dt = -v + resistance * I`` (dimensionless potential), integrated
    exactly over a step with the input held; a spike is emitted when ``v >= threshold``, then
    ``v`` is held at ``reset`` for ``refractory`` seconds. The output is the spike train filtered
    by an exponential of time constant ``tau_rate`` (spikes/s), times ``rate_gain`` — so with
    ``rate_gain = 1 / max_rate`` a spiking population can stand in for a rate population whose
    output lies in [0, 1].

    For constant input ``I`` above threshold the steady firing rate is
    ``1 / (refractory + tau_m ln((R I - reset) / (R I - threshold)))`` (e.g. Gerstner & Kistler
    2002, *Spiking Neuron Models*, eq. 4.11, with reset potential).
    """

    n: int = static()
    tau_m: float = 0.02
    threshold: float = 1.0
    reset: float = 0.0
    refractory: float = 0.002
    tau_rate: float = 0.05
    resistance: float = 1.0
    rate_gain: float = 1.0
    noise: float = 0.0

    spiking = True

    def __init__(
        self,
        n,
        tau_m=0.02,
        threshold=1.0,
        reset=0.0,
        refractory=0.002,
        tau_rate=0.05,
        resistance=1.0,
        rate_gain=1.0,
        noise=0.0,
    ):
        check_size(n)
        check_positive("tau_m", tau_m)
        check_positive("tau_rate", tau_rate)
        values = dict(
            n=n,
            tau_m=tau_m,
            threshold=threshold,
            reset=reset,
            refractory=refractory,
            tau_rate=tau_rate,
            resistance=resistance,
            rate_gain=rate_gain,
            noise=noise,
        )
        for name, value in values.items():
            object.__setattr__(self, name, value)

    def initial_state(self) -> LIFState:
        """All neurons at the reset potential, not refractory, silent."""
        zeros = jnp.zeros((self.n,), dtype=jnp.float32)
        return LIFState(v=zeros + self.reset, refractory=zeros, rate=zeros, spikes=zeros)

    def update(self, state: LIFState, drive: jax.Array, dt: float, key=None) -> LIFState:
        """Advance by one step of ``dt`` seconds under input current ``drive``."""
        if key is not None:
            drive = drive + self.noise * jax.random.normal(key, (self.n,))
        return integrate_and_fire(self, state, self.resistance * drive, dt)

    def output(self, state: LIFState) -> jax.Array:
        """Filtered spike rate times ``rate_gain``."""
        return self.rate_gain * state.rate

    def steady_rate(self, current) -> jax.Array:
        """Analytic steady firing rate (spikes/s) for a constant input ``current``."""
        target = self.resistance * jnp.asarray(current, dtype=jnp.float32)
        above = target > self.threshold
        safe = jnp.where(above, target, self.threshold + 1.0)
        isi = self.refractory + self.tau_m * jnp.log((safe - self.reset) / (safe - self.threshold))
        return jnp.where(above, 1.0 / isi, 0.0)


def integrate_and_fire(neuron, state: LIFState, target: jax.Array, dt: float) -> LIFState:
    """One exact step of ``tau_m dv/dt = -v + target`` (``target`` = resistance x current, held
    over the step) with threshold, reset, refractory period and the exponentially filtered rate,
    for the membrane parameters of ``neuron`` (a :class:`LIF`, or any object with ``tau_m``,
    ``threshold``, ``reset``, ``refractory`` and ``tau_rate``). Elementwise: the state's arrays
    may have any shape that ``target`` broadcasts to."""
    v = (state.v - target) * jnp.exp(-dt / neuron.tau_m) + target
    refractory = state.refractory - dt
    v = jnp.where(refractory > 0, neuron.reset, v)
    spikes = v >= neuron.threshold
    v = jnp.where(spikes, neuron.reset, v)
    refractory = jnp.where(spikes, neuron.refractory, jnp.maximum(refractory, 0.0))
    decay = jnp.exp(-dt / neuron.tau_rate)
    rate = state.rate * decay + spikes / neuron.tau_rate
    return LIFState(v=v, refractory=refractory, rate=rate, spikes=spikes.astype(jnp.float32))
