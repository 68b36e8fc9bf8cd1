"""Leaky-integrator rate units: ``tau da/dt = u - a``, output ``y = f(a)``."""

from __future__ import annotations

import dataclasses

import jax
import jax.numpy as jnp

from neurorat._pytree import pytree_dataclass, static
from neurorat.populations._checks import check_positive, check_size
from neurorat.populations.output import Ramp

METHODS = ("zoh", "euler")


@pytree_dataclass
class RateState:
    """State of a rate population: the activation ``a`` of each unit."""

    activation: jax.Array


@pytree_dataclass
class LeakyIntegrator:
    """A population of ``n`` leaky-integrator rate units.

    The activation obeys ``tau da/dt = u - a`` for the summed input ``u``. With ``method="zoh"``
    (the default) the input is held over a step and the update is exact,
    ``a <- (a - u) exp(-dt/tau) + u``; ``method="euler"`` uses forward Euler,
    ``a <- a + dt/tau (u - a)``, which is first order in ``dt``.

    Parameters
    ----------
    n : number of units.
    tau : time constant in seconds (scalar or one per unit). 0.04 s is the GPR (2001) value
        (decay rate k = 25 s^-1).
    output : output function of the activation (:class:`Ramp`, :class:`Sigmoid`, ...).
    noise : standard deviation of Gaussian noise added to the input at each step (input units).
    initial : initial activation.
    method : ``"zoh"`` or ``"euler"``.
    """

    n: int = static()
    tau: float = 0.04
    output_function: object = dataclasses.field(default_factory=Ramp)
    noise: float = 0.0
    initial: float = 0.0
    method: str = static(default="zoh")

    spiking = False

    def __init__(
        self, n, tau=0.04, output=None, noise=0.0, initial=0.0, method="zoh", output_function=None
    ):
        check_size(n)
        if method not in METHODS:
            raise ValueError(f"method must be one of {METHODS}, got {method!r}")
        check_positive("tau", tau)
        output = output if output is not None else output_function
        object.__setattr__(self, "n", n)
        object.__setattr__(self, "tau", tau)
        object.__setattr__(self, "output_function", Ramp() if output is None else output)
        object.__setattr__(self, "noise", noise)
        object.__setattr__(self, "initial", initial)
        object.__setattr__(self, "method", method)

    def initial_state(self) -> RateState:
        """The state at the start of a run (activation ``initial`` everywhere)."""
        return RateState(activation=jnp.full((self.n,), self.initial, dtype=jnp.float32))

    def update(self, state: RateState, drive: jax.Array, dt: float, key=None) -> RateState:
        """Advance the activation by one step of ``dt`` seconds under the input ``drive``."""
        if key is not None:
            drive = drive + self.noise * jax.random.normal(key, (self.n,))
        a = state.activation
        if self.method == "zoh":
            a = (a - drive) * jnp.exp(-dt / self.tau) + drive
        else:
            a = a + (dt / self.tau) * (drive - a)
        return RateState(activation=a)

    def output(self, state: RateState) -> jax.Array:
        """The units' output (rate) for a state."""
        return self.output_function(state.activation)
