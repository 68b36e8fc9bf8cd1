"""The spiking basal ganglia: every GPR unit (one per nucleus and channel) becomes a pool of
leaky integrate-and-fire neurons.

:func:`spiking_circuit` takes a rate circuit built of leaky integrators with ramp outputs (the
basal ganglia of :func:`~neurorat.circuits.basal_ganglia`, any variant) and replaces each
population by a :class:`~neurorat.populations.LIFPool` of the same size: the units stay the
channels, the projections, lesion targets, parameters and areas stay those of the rate circuit
(so lesions, recordings and diagrams work unchanged), and each channel's output is the decoded
rate of its pool (``docs/spiking.md`` gives the mapping and its sources):

- tuning: neuron ``i`` of channel ``c`` gets the current ``gain_i u_c + bias_i`` from the
  channel's summed input ``u_c``, intercepts spread above the unit's threshold epsilon and
  maximum rates drawn from :data:`~neurorat.populations.lif_pool.MAX_RATES` (per-neuron
  heterogeneity, drawn from ``seed``);
- membrane: Nengo's LIF defaults (``tau_m`` 20 ms, refractory 2 ms);
- synapse: spikes are filtered with the rate unit's time constant (40 ms in GPR 2001), so the
  circuit's dynamics keep the rate model's time scale;
- decoding: regularised least-squares decoders make a pool's steady output the unit's ramp,
  ``clip(m (u - epsilon), 0, 1)``, with an error that shrinks as the pool grows.
"""

from __future__ import annotations

import numbers

import numpy as np

from neurorat._seeds import check_seed
from neurorat.circuits.builder import Circuit
from neurorat.circuits.description import CircuitDescription, as_description
from neurorat.circuits.errors import CircuitError
from neurorat.populations import LeakyIntegrator, LIFPool, Ramp

NEURONS = ("rate", "lif")
"""The neuron types :func:`~neurorat.circuits.basal_ganglia` builds with (``neurons=``)."""

NEURONS_PER_CHANNEL = 100
"""Default pool size: Nengo's ``BasalGanglia`` default ``n_neurons_per_ensemble``."""

SPIKING_DT = 1e-4
"""The time step (s) the spiking circuits are run at: 0.1 ms, a fiftieth of the shortest
inter-spike interval of :data:`~neurorat.populations.lif_pool.MAX_RATES`."""

MAX_NEURONS_PER_CHANNEL = 2000
"""The largest pool :func:`spiking_circuit` builds (the decoders solve a square system of this
size per channel)."""


def check_neurons_per_channel(value) -> int:
    """``value`` must be a whole number of neurons in ``[1, MAX_NEURONS_PER_CHANNEL]``."""
    if (
        not isinstance(value, numbers.Integral)
        or isinstance(value, bool)
        or not 1 <= value <= MAX_NEURONS_PER_CHANNEL
    ):
        raise ValueError(
            f"neurons_per_channel must be an integer in [1, {MAX_NEURONS_PER_CHANNEL}], got "
            f"{value!r}"
        )
    return int(value)


def spiking_circuit(
    circuit,
    neurons_per_channel: int = NEURONS_PER_CHANNEL,
    seed: int = 0,
    *,
    noise: float = 0.0,
    **pool_options,
) -> CircuitDescription:
    """The spiking form of a rate circuit: every population (a
    :class:`~neurorat.populations.LeakyIntegrator` with a :class:`~neurorat.populations.Ramp`
    output) becomes a :class:`~neurorat.populations.LIFPool` of ``neurons_per_channel``
    neurons per unit, tuned by :meth:`~neurorat.populations.LIFPool.ramp` to the unit's
    threshold and slope, its spikes filtered with the unit's time constant.

    ``seed`` draws every neuron's tuning and initial potential (population ``k`` of the circuit
    uses the seed sequence ``(seed, k)``, so two populations never share neurons); ``noise`` is
    the current noise of every neuron (standard deviation per step, in units of the firing
    threshold; drawn from the simulation's seed). ``pool_options`` (``max_rates``,
    ``regularisation``, ``tau_m``, ``refractory``) go to :meth:`~neurorat.populations.LIFPool.
    ramp`. Everything else of the circuit (inputs, projections, parameters, areas, coords) is
    kept, so lesion targets and record names are the rate circuit's.
    """
    description = as_description(circuit)
    neurons_per_channel = check_neurons_per_channel(neurons_per_channel)
    seed = check_seed(seed)
    builder = Circuit.from_description(description)
    for k, spec in enumerate(description.population_specs):
        unit = spec.population
        ramp = getattr(unit, "output_function", None)
        if not isinstance(unit, LeakyIntegrator) or not isinstance(ramp, Ramp):
            raise CircuitError(
                f"population {spec.name!r} is a {type(unit).__name__}"
                + (f" with a {type(ramp).__name__} output" if ramp is not None else "")
                + ": only leaky integrators with a Ramp output (the GPR units) have a spiking form"
            )
        tau = np.asarray(unit.tau)
        if tau.ndim:
            raise CircuitError(f"population {spec.name!r} has one time constant per unit; the "
                               "spiking form needs one for the population")  # fmt: skip
        pool = LIFPool.ramp(
            spec.n,
            neurons_per_channel,
            float(ramp.threshold),
            float(ramp.slope),
            seed=np.random.SeedSequence([int(seed), k]),
            tau_rate=float(tau),
            noise=noise,
            **pool_options,
        )
        builder.set_population(spec.name, pool)
    return builder.build()


def neurons_per_channel(circuit) -> int | None:
    """The pool size of a spiking circuit (``None`` for a rate circuit)."""
    for spec in as_description(circuit).population_specs:
        if isinstance(spec.population, LIFPool):
            return spec.population.neurons
    return None


def decoding_error(circuit) -> float:
    """The quadratic mean, over every pool of a spiking circuit, of its RMS static decoding
    error (:meth:`~neurorat.populations.LIFPool.decoding_error`): ``eps(n)``, the typical error
    of one pool's output, which shrinks as the pools grow."""
    errors = [
        spec.population.decoding_error()
        for spec in as_description(circuit).population_specs
        if isinstance(spec.population, LIFPool)
    ]
    if not errors:
        raise CircuitError("decoding_error needs a spiking circuit (LIFPool populations)")
    return float(np.sqrt(np.mean(np.concatenate(errors) ** 2)))


def error_bound(circuit, population: str = "gpi", *, independent: bool = False) -> float:
    """A first-order bound ``K eps(n)`` on how far the steady output of ``population`` in a
    spiking circuit may lie from the rate model's.

    ``eps(n)`` is :func:`decoding_error`; ``K = 1 + sum_p |w_p| f_p`` counts the pool errors
    that reach one unit of ``population`` directly, all taken with the same sign: its own pool
    (1) and, for every projection ``p`` from a population, its largest absolute weight times
    its fan-in ``f_p`` (1 for ``one_to_one``, the source size for ``all_to_all``, one less for
    ``all_but_self``, the row's nonzeros for a matrix). For GPR (2001) GPi with N channels,
    ``K = 1 + 0.9 N + 0.3 + 1`` (7.7 for N = 6). Indirect paths (errors of STN reaching GPi
    through GPe) are left out: they pass the STN-GPe loop, whose negative feedback (loop gain
    0.9 N) damps them.

    With ``independent=True`` the pool errors are taken as independent instead of aligned:
    ``K = sqrt(1 + sum_p w_p^2 f_p)`` (2.64 for GPR 2001 GPi with 6 channels), the scale of
    the typical (RMS) error rather than its worst case.
    """
    d = as_description(circuit)
    if population not in d.populations:
        from neurorat._names import unknown_name_message

        raise CircuitError(unknown_name_message("population", population, d.populations))
    k = 1.0
    for p in d.projection_specs:
        if p.target != population or p.source not in d.populations:
            continue
        n_source = d.populations[p.source].n
        fan_in = {"one_to_one": 1, "all_to_all": n_source, "all_but_self": n_source - 1}.get(
            p.pattern
        )
        if fan_in is None:
            fan_in = int(np.max(np.count_nonzero(np.asarray(p.weight), axis=-1)))
        w = float(np.max(np.abs(p.weight)))
        k += w**2 * fan_in if independent else w * fan_in
    return (np.sqrt(k) if independent else k) * decoding_error(d)
