"""Neuron populations: rate-coded leaky integrators, spiking LIF units and pools of LIF neurons
standing in for rate units (:class:`LIFPool`).

Every population has ``n`` units and the same interface: ``initial_state()``,
``update(state, drive, dt, key=None) -> state`` (pure, jit/vmap/scan-able) and
``output(state) -> rates``; ``spiking`` says whether it also emits spikes.
"""

from neurorat.populations.leaky_integrator import LeakyIntegrator, RateState
from neurorat.populations.lif import LIF, LIFState
from neurorat.populations.lif_pool import LIFPool
from neurorat.populations.output import Linear, Ramp, Rectified, Sigmoid

__all__ = [
    "LIF",
    "LIFPool",
    "LIFState",
    "LeakyIntegrator",
    "Linear",
    "Ramp",
    "RateState",
    "Rectified",
    "Sigmoid",
]
