"""Pools of heterogeneous LIF neurons standing in for rate units: one pool per unit (channel).

A rate unit's output ``y = f(x)`` of its summed input ``x`` becomes the *decoded* rate of a pool
of spiking neurons, the approach of the Neural Engineering Framework (Eliasmith & Anderson 2003,
*Neural Engineering*, MIT Press, ch. 2 and 7) that Nengo's ``networks.BasalGanglia`` uses for the
same GPR (2001) model:

- every neuron ``i`` of the pool of unit ``c`` receives the current ``J_i = gain_i x_c + bias_i``
  (its *tuning*: it starts firing at the intercept ``x = (1 - bias_i) / gain_i`` and reaches its
  maximum rate at the top of the represented range);
- the neurons are leaky integrate-and-fire units (:func:`~neurorat.populations.lif.
  integrate_and_fire`, the membrane of :class:`~neurorat.populations.LIF`), their spike trains
  filtered with ``tau_rate`` into rates ``r_i`` (spikes/s);
- the pool's output is ``y_c = sum_i d_i r_i``: the decoders ``d`` are the regularised least
  squares fit of ``f`` from the neurons' steady-state rates (Eliasmith & Anderson 2003, eq.
  7.6; Nengo's ``LstsqL2`` with ``reg`` relative to the largest rate). Equal decoders
  ``d_i = 1 / (n r_max)`` would make ``y`` the mean rate over a maximum rate ``r_max``; fitted
  ones make the pool's static output converge to ``f`` itself as the pool grows.

The output is a channel-level value, so the circuit around a pool is the rate circuit's: its
projections, lesions, recordings and drawings are unchanged, and the neuron-to-neuron weight
matrix of a projection ``w`` from pool ``s`` to pool ``t`` is ``gain_t (w x d_s)``
(:meth:`LIFPool.input_matrix`, :meth:`LIFPool.decoder_matrix`).
"""

from __future__ import annotations

import numbers

import jax
import jax.numpy as jnp
import numpy as np

from neurorat._pytree import pytree_dataclass, static
from neurorat.populations._checks import check_positive, check_size
from neurorat.populations.lif import LIFState, integrate_and_fire
from neurorat.populations.output import Ramp

TAU_M = 0.02
"""Membrane time constant (s): Nengo's LIF default ``tau_rc`` (Bekolay et al. 2014, *Front.
Neuroinform.* 7:48)."""

REFRACTORY = 0.002
"""Absolute refractory period (s): Nengo's LIF default ``tau_ref`` (Bekolay et al. 2014)."""

MAX_RATES = (100.0, 200.0)
"""Range of the neurons' rates (spikes/s) at the top of the represented range, drawn uniformly:
half Nengo's default ``Uniform(200, 400)`` so that an inter-spike interval is at least 50 steps
of the spiking time step 0.1 ms (spike times on the grid bias rates by under 1 %)."""

INTERCEPT_SPAN = 1.5
"""Intercepts are drawn uniformly over ``[threshold, threshold + INTERCEPT_SPAN / slope]``: the
ramp's rising part and beyond it, so that neurons starting late can bend the decoded output
flat where the ramp saturates (as Nengo's BasalGanglia draws ``Uniform(epsilon, 1)``)."""

RATE_SPAN = 2.0
"""The neurons reach their maximum rates at ``x = threshold + RATE_SPAN / slope``; the decoders
are fitted over ``[threshold - 0.5 / slope, threshold + RATE_SPAN / slope]``."""

REGULARISATION = 0.03
"""Tikhonov regularisation of the decoders, relative to the largest rate (Nengo's ``reg``;
its default 0.1 assumes 10 % rate noise, a regular LIF pool filtered over 40 ms has less)."""

EVAL_POINTS = 400
"""Input values the decoders are fitted on (evenly spaced)."""


@pytree_dataclass
class LIFPool:
    """``n`` pools of ``neurons`` LIF neurons each; pool ``c`` stands in for rate unit ``c``.

    Build one with :meth:`ramp` (the tuning and decoders for a ramp output ``clip(slope (x -
    threshold), 0, 1)``). ``update(state, drive, dt, key)`` takes the ``(n,)`` unit input;
    ``output(state)`` gives the ``(n,)`` decoded rates; the state holds ``(n, neurons)`` arrays
    (``spikes`` 0/1 per neuron and step, recorded as ``<name>_spikes`` over ``(channel,
    neuron)``). ``noise`` is the standard deviation of a Gaussian current added to every neuron
    at every step (in units of the threshold).

    Parameters
    ----------
    n : number of units (pools).
    neurons : neurons per pool.
    gain, bias : ``(n, neurons)`` tuning of each neuron: current ``gain x + bias``.
    decoders : ``(n, neurons)`` decoding weights (output units per spike/s).
    initial_v : ``(n, neurons)`` membrane potentials at t = 0 (spread so that pools do not
        start in synchrony).
    tau_m, threshold, reset, refractory : the LIF membrane (:class:`~neurorat.populations.LIF`).
    tau_rate : time constant (s) of the filter from spikes to rates (the synapse).
    noise : current noise, as above.
    target : the output function the decoders were fitted to (a
        :class:`~neurorat.populations.Ramp` for :meth:`ramp`), or ``None``.
    """

    n: int = static()
    neurons: int = static()
    gain: object = None
    bias: object = None
    decoders: object = None
    initial_v: object = None
    tau_m: float = TAU_M
    threshold: float = 1.0
    reset: float = 0.0
    refractory: float = REFRACTORY
    tau_rate: float = 0.04
    noise: float = 0.0
    target: object = None

    spiking = True

    def __init__(
        self,
        n,
        neurons,
        gain,
        bias,
        decoders,
        initial_v=None,
        tau_m=TAU_M,
        threshold=1.0,
        reset=0.0,
        refractory=REFRACTORY,
        tau_rate=0.04,
        noise=0.0,
        target=None,
    ):
        check_size(n)
        _check_neurons(neurons)
        check_positive("tau_m", tau_m)
        check_positive("tau_rate", tau_rate)
        if initial_v is None:
            initial_v = np.full((n, neurons), reset, np.float32)
        arrays = dict(gain=gain, bias=bias, decoders=decoders, initial_v=initial_v)
        for name, value in arrays.items():
            if isinstance(value, np.ndarray | list):
                value = np.asarray(value, np.float32)
                if value.shape != (n, neurons):
                    raise ValueError(
                        f"{name} must have shape (n, neurons) = ({n}, {neurons}), got {value.shape}"
                    )
                if not np.all(np.isfinite(value)):
                    raise ValueError(f"{name} of the LIF pool is not finite")
                value.flags.writeable = False
            arrays[name] = value
        values = dict(n=n, neurons=neurons, **arrays, tau_m=tau_m, threshold=threshold,
                      reset=reset, refractory=refractory, tau_rate=tau_rate, noise=noise,
                      target=target)  # fmt: skip
        for name, value in values.items():
            object.__setattr__(self, name, value)

    @classmethod
    def ramp(
        cls,
        n: int,
        neurons: int,
        threshold: float,
        slope: float = 1.0,
        *,
        seed: int | np.random.SeedSequence = 0,
        tau_rate: float = 0.04,
        max_rates: tuple[float, float] = MAX_RATES,
        regularisation: float = REGULARISATION,
        tau_m: float = TAU_M,
        refractory: float = REFRACTORY,
        noise: float = 0.0,
    ) -> LIFPool:
        """Pools whose decoded output approximates the ramp ``clip(slope (x - threshold), 0,
        1)`` of a GPR unit (:class:`~neurorat.populations.Ramp`).

        Every neuron gets an intercept drawn uniformly over ``[threshold, threshold +
        INTERCEPT_SPAN / slope]`` and a rate drawn from ``max_rates`` at ``x = threshold +
        RATE_SPAN / slope`` (only positive encoders: a pool is silent, and its output exactly
        0, below the threshold, as the ramp); each pool draws its own neurons from ``seed`` (an
        integer or a ``numpy.random.SeedSequence``).
        The decoders are the regularised least-squares fit of the ramp from the analytic
        steady rates (:meth:`steady_rates`) at :data:`EVAL_POINTS` inputs.
        """
        check_size(n)
        _check_neurons(neurons)
        check_positive("tau_m", tau_m)
        slope = float(slope)
        if not slope > 0:
            raise ValueError(f"slope must be positive, got {slope!r}")
        low, high = (float(r) for r in max_rates)
        if not 0 < low <= high < 1.0 / refractory:
            raise ValueError(
                f"max_rates must satisfy 0 < low <= high < 1 / refractory = "
                f"{1.0 / refractory:g} spikes/s, got {max_rates!r}"
            )
        rng = np.random.default_rng(seed)
        top = threshold + RATE_SPAN / slope
        intercepts = rng.uniform(threshold, threshold + INTERCEPT_SPAN / slope, (n, neurons))
        rates = rng.uniform(low, high, (n, neurons))
        current = 1.0 / (1.0 - np.exp((refractory - 1.0 / rates) / tau_m))  # rate^-1 at top
        gain = (current - 1.0) / (top - intercepts)
        bias = 1.0 - gain * intercepts
        initial_v = rng.uniform(0.0, 1.0, (n, neurons))
        x = np.linspace(threshold - 0.5 / slope, top, EVAL_POINTS)
        target = np.clip(slope * (x - threshold), 0.0, 1.0)
        decoders = np.empty((n, neurons))
        for c in range(n):
            a = _steady_rates(gain[c] * x[:, None] + bias[c], tau_m, refractory)
            sigma2 = (regularisation * a.max()) ** 2 * x.size
            gram = a.T @ a + sigma2 * np.eye(neurons)
            decoders[c] = np.linalg.solve(gram, a.T @ target)
        return cls(n, neurons, gain, bias, decoders, initial_v, tau_m, 1.0, 0.0, refractory,
                   tau_rate, noise, Ramp(threshold=float(threshold), slope=slope))  # fmt: skip

    # ------------------------------------------------------------------ dynamics
    def initial_state(self) -> LIFState:
        """Potentials at ``initial_v``, not refractory, rates zero, no spikes."""
        zeros = jnp.zeros((self.n, self.neurons), jnp.float32)
        v = jnp.asarray(self.initial_v, jnp.float32)
        return LIFState(v=v, refractory=zeros, rate=zeros, spikes=zeros)

    def current(self, drive: jax.Array) -> jax.Array:
        """The ``(n, neurons)`` currents of a ``(n,)`` unit input."""
        return self.gain * jnp.asarray(drive)[..., None] + self.bias

    def update(self, state: LIFState, drive: jax.Array, dt: float, key=None) -> LIFState:
        """Advance by one step of ``dt`` seconds under the unit input ``drive`` ``(n,)``."""
        current = self.current(drive)
        if key is not None:
            current = current + self.noise * jax.random.normal(key, (self.n, self.neurons))
        return integrate_and_fire(self, state, current, dt)

    def output(self, state: LIFState) -> jax.Array:
        """The decoded rate of each pool, ``sum_i d_i r_i`` (rate units of the rate model)."""
        return jnp.sum(self.decoders * state.rate, axis=-1)

    # ------------------------------------------------------------------ analysis
    def steady_rates(self, drive) -> np.ndarray:
        """Analytic steady firing rates (spikes/s) ``(..., n, neurons)`` of every neuron for a
        constant unit input ``drive`` ``(..., n)`` (or a scalar for every unit)."""
        drive = np.broadcast_to(np.asarray(drive, np.float64), np.shape(drive)[:-1] + (self.n,))
        current = np.asarray(self.gain) * drive[..., None] + np.asarray(self.bias)
        return _steady_rates(current, self.tau_m, self.refractory, self.threshold, self.reset)

    def decode(self, drive) -> np.ndarray:
        """The pools' steady decoded output ``(..., n)`` for a constant input (no spikes: the
        fit of the ramp the decoders achieve)."""
        return np.sum(np.asarray(self.decoders) * self.steady_rates(drive), axis=-1)

    def fit_range(self) -> tuple[float, float]:
        """The input range the decoders of a :meth:`ramp` pool were fitted over."""
        if not isinstance(self.target, Ramp):
            raise ValueError("only a pool built by LIFPool.ramp knows the range it was fitted on")
        slope = float(self.target.slope)
        low = float(self.target.threshold) - 0.5 / slope
        return low, float(self.target.threshold) + RATE_SPAN / slope

    def decoding_error(self) -> np.ndarray:
        """The RMS difference ``(n,)`` between each pool's steady decoded output
        (:meth:`decode`) and its ``target`` over :data:`EVAL_POINTS` inputs of the fitted range:
        the static error of the rate-to-spikes mapping, which shrinks as the pool grows."""
        x = np.linspace(*self.fit_range(), EVAL_POINTS)
        error = (
            self.decode(np.repeat(x[:, None], self.n, axis=1)) - np.asarray(self.target(x))[:, None]
        )
        return np.sqrt(np.mean(error**2, axis=0))

    def input_matrix(self) -> np.ndarray:
        """The ``(n * neurons, n)`` matrix from unit inputs to neuron currents (without the
        bias): neuron ``(c, i)`` receives ``gain[c, i]`` times unit ``c``'s input."""
        eye = np.eye(self.n, dtype=np.float32)
        return (np.asarray(self.gain)[:, :, None] * eye[:, None, :]).reshape(-1, self.n)

    def decoder_matrix(self) -> np.ndarray:
        """The ``(n, n * neurons)`` matrix from neuron rates to the units' outputs."""
        eye = np.eye(self.n, dtype=np.float32)
        return (eye[:, :, None] * np.asarray(self.decoders)[None, :, :]).reshape(self.n, -1)


def _check_neurons(neurons) -> None:
    if not isinstance(neurons, numbers.Integral) or isinstance(neurons, bool) or neurons < 1:
        raise ValueError(f"neurons must be a positive integer per unit, got {neurons!r}")


def _steady_rates(current, tau_m, refractory, threshold=1.0, reset=0.0):
    """``1 / (refractory + tau_m ln((J - reset) / (J - threshold)))`` above the threshold, else
    0 (the formula of :meth:`~neurorat.populations.LIF.steady_rate`)."""
    current = np.asarray(current, np.float64)
    above = current > threshold
    safe = np.where(above, current, threshold + 1.0)
    isi = refractory + tau_m * np.log((safe - reset) / (safe - threshold))
    return np.where(above, 1.0 / isi, 0.0)
