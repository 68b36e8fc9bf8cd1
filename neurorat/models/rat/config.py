"""The structural choices of the rat's brain, declared once (:class:`BrainConfig`): changing any
of them rebuilds the circuit, so all are static (the parameters ``brain.<field>``)."""

from __future__ import annotations

from neurorat.errors import ParameterError
from neurorat.models.gpr import VARIANTS
from neurorat.models.rat.parahippocampus import PLACE_CODES
from neurorat.models.spiking_basal_ganglia import MAX_NEURONS_PER_CHANNEL, NEURONS, SPIKING_DT
from neurorat.parameters import field, parameter_set

OVERRIDE_COPIES = ("sum", "max")
"""What the dorsal override copies (``brain.override_copy``): the sum of the dorsal saliences,
or the largest of them (a max-pooled projection)."""

SPIKE_RECORDS = ("counts", "times")
"""What a spiking rat may record of its spikes (``BrainConfig.spike_record``)."""

_OVERRIDE = (
    "our choice: the override saturates at a dorsal salience of 0.2, about where the 4-channel "
    "dorsal basal ganglia begin to select (c ~ 0.22)"
)


@parameter_set(pytree=False)
class BrainConfig:
    """Structural choices of the brain (changing them rebuilds the circuit; all are static).

    control_dt: seconds per control step (the environment's); substeps: circuit steps per
    control step (the basal ganglia integrate at control_dt / substeps); capacity: place-cell
    slots; place_code: the form of the place cells' input (:mod:`~neurorat.models.rat.parahippocampus`);
    override_gain / override_threshold: slope and threshold of the high-gain copy of the
    dorsal input into the ventral basal ganglia's override channel; override_copy: what it
    copies (the summed dorsal saliences, or the largest); override_inhibition: its inhibition of
    the orienting channels;
    variant / dopamine: the basal ganglia model (both are GPR 2001 in the paper); ``dopamine``
    is the default level of both basal ganglia and the level their resting output (the
    selection threshold) is computed at -- the circuit parameters ``dorsal.dopamine`` /
    ``ventral.dopamine`` (``dopamine`` for both) change the level without rebuilding;
    neurons / neurons_per_channel: rate units, or pools of LIF neurons in both basal ganglia
    (the spiking rat: the circuit then steps at 0.1 ms, :func:`circuit_substeps`, and the rest
    of the brain reads each pool's decoded rate averaged over the control step;
    ``docs/spiking.md``).
    """

    control_dt: float = field(
        0.05, low=0.01, high=0.2, static=True, units="s",
        doc="seconds per control step (at least 10 ms, the relays' time constant; at most 0.2 s, "
        "so that a fixed action pattern, 0.4 s, lasts two steps; a multiple of 5 ms on Brax "
        "physics and of 0.1 ms for spiking rats: docs/brain.md)",
        source="our choice: the paper leaves the step open; 50 ms lets the robot complete its "
        "visits within each stage's step budget",
    )  # fmt: skip
    substeps: int = field(
        5, low=1, high=100, static=True,
        doc="circuit steps per control step (the circuit integrates at control_dt / substeps)",
        source="our choice: 10 ms steps, a quarter of the basal ganglia's 40 ms time constant",
    )  # fmt: skip
    capacity: int = field(
        128, low=1, high=1024, static=True, units="cells",
        doc="place-cell slots (the map's array size)",
        source="our choice: room for the paper's map (fig. 4)",
    )  # fmt: skip
    override_gain: float = field(
        10.0, low=0.0, high=100.0, static=True,
        doc="slope of the high-gain copy of the dorsal input on the ventral override channel",
        source=_OVERRIDE,
    )  # fmt: skip
    override_threshold: float = field(
        0.1, low=0.0, high=1.0, static=True, doc="threshold of that copy", source=_OVERRIDE
    )
    override_copy: str = field(
        "sum", choices=OVERRIDE_COPIES, static=True,
        doc="what the dorsal override copies: 'sum', the summed dorsal saliences (not the "
        "paper's), or 'max', the most salient dorsal signal (the paper's)",
        source="Koene et al. sec. 2.1: 'a high gain copy of the most salient signal to the "
        "dorsal pathway is used as an additional input to the ventral path'; the default is "
        "ours (docs/replication.md, mechanisms)",
    )  # fmt: skip
    override_inhibition: float = field(
        1.0, low=0.0, high=10.0, static=True,
        doc="weight of the dorsal copy's inhibition of the 8 orienting channels (0: the copy "
        "only drives the override channel)",
        source="our completion of the paper's dorsal override (Koene et al. 2.1; "
        "docs/replication.md): without it a salient orienting channel stays dis-inhibited "
        "beside the override channel and the rat stops at walls",
    )  # fmt: skip
    place_code: str = field(
        "landmarks", choices=tuple(PLACE_CODES), static=True,
        doc="the place cells' input: 'landmarks', the angle between the two landmarks and their "
        "apparent sizes (not the paper's), or 'objects', the visual angles between the "
        "landmarks and each visual object in the maze (the paper's)",
        source="Koene et al. sec. 2.1: 'a vector specifying the visual angles between the "
        "external landmarks and each visual object in the maze'; the default is ours "
        "(docs/replication.md, mechanisms)",
    )  # fmt: skip
    variant: str = field(
        "gpr2001", choices=VARIANTS, static=True, doc="the basal ganglia model of both loops",
        source="Gurney, Prescott & Redgrave 2001 in the paper",
    )  # fmt: skip
    dopamine: float = field(
        0.2, low=0.0, high=1.0, static=True,
        doc="default dopamine level of both basal ganglia, and the level their resting output "
        "(the selection threshold) is computed at",
        source="Gurney, Prescott & Redgrave 2001, part II",
    )  # fmt: skip
    neurons: str = field(
        "rate", choices=NEURONS, static=True,
        doc="the basal ganglia's units: 'rate' (one leaky integrator per nucleus and channel) "
        "or 'lif' (a pool of LIF neurons each; the whole circuit then steps at 0.1 ms, "
        "control_dt / 0.1 ms substeps, and substeps is not used)",
        source="issue 15; the spiking form of docs/spiking.md (Eliasmith & Anderson 2003)",
    )  # fmt: skip
    neurons_per_channel: int = field(
        100, low=1, high=MAX_NEURONS_PER_CHANNEL, static=True, units="neurons",
        doc="LIF neurons per nucleus and channel (neurons='lif' only)",
        source="Nengo's BasalGanglia default n_neurons_per_ensemble",
    )  # fmt: skip
    spike_record: str = field(
        "counts", choices=SPIKE_RECORDS, static=True,
        doc="what a spiking rat records of its pools' spikes: 'counts' (each neuron's spikes "
        "per control step, <pool>_spikes) or 'times' (also the circuit step of each spike "
        "within the control step, <pool>_spike_steps, so that NWB's Units hold its time to "
        "the 0.1 ms step; neurons='lif' only; docs/spiking.md)",
        source="issue 22 (spike times in NWB's Units table)",
    )  # fmt: skip


def circuit_substeps(config: BrainConfig) -> int:
    """Circuit steps per control step: ``config.substeps`` for rate units; for spiking ones
    (``neurons="lif"``) as many as put the circuit's step at
    :data:`~neurorat.models.spiking_basal_ganglia.SPIKING_DT` (500 for 50 ms)."""
    if config.neurons == "rate":
        return config.substeps
    substeps = round(config.control_dt / SPIKING_DT)
    if substeps < 1 or abs(substeps * SPIKING_DT - config.control_dt) > 1e-9:
        raise ParameterError(
            f"brain.control_dt = {config.control_dt:g} s is not a whole number of spiking steps "
            f"of {SPIKING_DT:g} s (brain.neurons='lif'): give a multiple of {SPIKING_DT:g} s"
        )
    return substeps


def check_config(config: BrainConfig) -> BrainConfig:
    """``config`` if its fields agree with one another; raises :class:`ParameterError` naming
    the disagreement otherwise (a control step off the spiking grid, :func:`circuit_substeps`;
    spike times asked of a brain without spiking neurons)."""
    circuit_substeps(config)
    if config.spike_record == "times" and config.neurons != "lif":
        raise ParameterError(
            "brain.spike_record = 'times' records the spike times of spiking neurons; this "
            f"brain has none (brain.neurons = {config.neurons!r}): set brain.neurons=lif"
        )
    return config
