"""Hippocampus: a place-cell map with fixed capacity, drift correction, and distal place
recognition (Koene et al., sec. 2.1).

Spatial mapping: the parahippocampal place configuration is compared with every stored one
(Gaussian tuning of width ``place_width``). If no stored configuration matches well
(best match below ``recruit_threshold``) a new place cell is recruited in the next free slot,
storing the configuration and the path-integration place estimate. If a good match exists
(above ``match_threshold``) but its stored place differs from path integration by more than
``drift_threshold`` metres, path integration is assumed to have drifted and is reset to the
match's place.

Distal place recognition: when the rat stands at a stimulus (it is straight ahead and near), the
most active place cell stores that stimulus's landmark-relative code -- a place-stimulus
association, the plastic projection :data:`PLACE_STIMULUS` (rule
:class:`~neurorat.circuits.plasticity.Imprint`). Seen later from afar, a stimulus whose code roughly matches a stored one (tuning
``view_width``, broad because only the gross landmark distribution -- both on the left, both on
the right... -- stays the same from a distance) is recognised as the stimulus at that place. These
matches feed the amygdala.

The capacity is fixed (``capacity`` slots) so the whole layer is one static-shaped array and
the brain step jits; unrecruited slots are silent.

Place-cell spikes (a spiking rat, ``BrainConfig(neurons="lif")``): each place cell also drives
one leaky integrate-and-fire neuron (:func:`place_cell_neurons`) whose steady firing rate is
``peak_rate`` times the cell's output (0..1, :func:`place_cell_drive`: the inverse of the LIF
rate curve). The neurons only observe: the rest of the brain reads the place cells' rates, and
their spikes are recorded (``place_cells_spikes``) for electrophysiology.
"""

from __future__ import annotations

import dataclasses
import math

import jax
import jax.numpy as jnp
import numpy as np

from neurorat._core.modules import pytree_dataclass
from neurorat.circuits.plasticity import Imprint, Recruitment
from neurorat.models.rat.area import Area, AreaStep, Gate, register
from neurorat.models.rat.parahippocampus import PLACE_CODES
from neurorat.models.rat.sensory import (
    PathIntegration,
    align_to_landmarks,
    integrate_path,
    relay,
    start_path_integration,
)
from neurorat.parameters import field, parameter_set
from neurorat.populations import LIF, LIFState
from neurorat.populations.lif import integrate_and_fire
from neurorat.populations.lif_pool import REFRACTORY, TAU_M
from neurorat.recordings.schema import Variable

_NONE_GIVEN = "our choice: Koene et al. give no thresholds"

PLACE_MAP = "parahippocampus->place_cells"
"""The plastic projection whose weights are the stored place configurations (one row per cell;
rule :func:`recruitment_rule`, transfer ``"gaussian_match"``)."""

PLACE_STIMULUS = "stimulus_ahead->place_cells"
"""The plastic projection whose weights are the place-stimulus associations: the landmark code
of the stimulus stored with each place cell (one row per cell; rule :func:`association_rule`,
transfer ``"stored"``: a memory read by :func:`distal_recognition`, it drives nothing)."""


@parameter_set
class HippocampalParams:
    """Thresholds of the place-cell layer (documented defaults; the paper gives none).

    capacity: place-cell slots (static: the layer's array size; in the brain it is
        ``BrainConfig.capacity``).
    place_width: tuning width of a place cell in configuration space (a ~0.25 m place field at
        the default parahippocampal gains).
    recruit_threshold: recruit a new cell when the best match is below this.
    match_threshold: a match this good may correct path integration.
    drift_threshold: metres between path integration and the matched place before correcting.
    view_width: tuning width (in code units, ~rad) of distal stimulus recognition.
    ahead: a stimulus within this angle (rad) of straight ahead ...
    near_size: ... and at least this apparent size (rad) is the stimulus 'at' the place.
    peak_rate: firing rate (spikes/s) of a place cell's spiking neuron at full output (1); read
        by a spiking brain only (:func:`place_cell_drive`).
    """

    capacity: int = field(
        128, low=1, high=1024, static=True, units="cells",
        doc="place-cell slots (the layer's array size)",
        source="our choice: room for the paper's map (fig. 4)",
    )  # fmt: skip
    place_width: float = field(
        0.15, low=0.001, high=10.0,
        doc="tuning width of a place cell in configuration space (~0.25 m place fields)",
        source=_NONE_GIVEN,
    )  # fmt: skip
    recruit_threshold: float = field(
        0.45, positive=True, high=1.0, source=_NONE_GIVEN,
        doc="recruit a new cell when the best match is below this (above 0: a threshold of 0 "
        "would never recruit, and the recruitment rule refuses it)",
    )  # fmt: skip
    match_threshold: float = field(
        0.8, low=0.0, high=1.0, doc="a match this good may correct path integration",
        source=_NONE_GIVEN,
    )  # fmt: skip
    drift_threshold: float = field(
        0.2, low=0.0, high=10.0, units="m",
        doc="distance between path integration and the matched place before correcting",
        source=_NONE_GIVEN,
    )  # fmt: skip
    view_width: float = field(
        0.6, low=0.01, high=2 * math.pi, units="rad",
        doc="tuning width of distal stimulus recognition",
        source=_NONE_GIVEN,
    )  # fmt: skip
    ahead: float = field(
        0.35, low=0.0, high=math.pi, units="rad",
        doc="a stimulus within this angle of straight ahead (and near) is 'at' the place",
        source=_NONE_GIVEN,
    )  # fmt: skip
    near_size: float = field(
        1.2, low=0.0, high=math.pi, units="rad",
        doc="apparent size above which a stimulus ahead is 'at' the place",
        source=_NONE_GIVEN,
    )  # fmt: skip
    peak_rate: float = field(
        20.0, positive=True, high=200.0, units="spikes/s",
        doc="firing rate of a place cell's spiking neuron at full output (1), the rate mapped "
        "linearly from the output; read by a spiking brain (brain.neurons='lif') only",
        source="our choice within the in-field peak rates of rat hippocampal place cells, of "
        "the order of 10-40 Hz (place units: O'Keefe & Dostrovsky 1971, Brain Res 34:171); at "
        "most 200 so that an inter-spike interval spans 50 spiking steps of 0.1 ms (as the "
        "MAX_RATES of the LIF pools)",
    )  # fmt: skip


@pytree_dataclass
class HippocampalState:
    """The place cells' algorithmic side: place (N, 2) in the path-integration frame, recruited
    flags (N,: the rows of :data:`PLACE_MAP` occupied) and counters. The stored configurations
    are the weights of :data:`PLACE_MAP`, the place-stimulus associations those of
    :data:`PLACE_STIMULUS`."""

    place: jax.Array
    recruited: jax.Array
    recruited_at: jax.Array
    corrections: jax.Array


def empty_map(params: HippocampalParams) -> HippocampalState:
    """No place cell recruited yet."""
    n = params.capacity
    return HippocampalState(
        place=jnp.zeros((n, 2)),
        recruited=jnp.zeros(n, bool),
        recruited_at=jnp.full(n, -1, jnp.int32),
        corrections=jnp.zeros((), jnp.int32),
    )


def recruitment_rule(params: HippocampalParams) -> Recruitment:
    """The learning rule of :data:`PLACE_MAP`: recruit a cell for a configuration whose best
    match (tuning ``place_width``) is below ``recruit_threshold``,
    :class:`~neurorat.circuits.plasticity.Recruitment`."""
    return Recruitment(threshold=params.recruit_threshold, width=params.place_width)


def map_place(
    params: HippocampalParams,
    state: HippocampalState,
    configuration: jax.Array,
    valid: jax.Array,
    output: jax.Array,
    pi_position: jax.Array,
    step: jax.Array,
):
    """One mapping step: note the cell recruited this step, or correct drifted path integration.

    ``configuration`` (N, 4) is the weights of :data:`PLACE_MAP` after this step's learning:
    a row that is occupied now and was not before is a newly recruited cell, which stores the
    path-integration place ``pi_position`` and the ``step``. ``output`` is the place cells'
    (possibly lesioned) output, the only thing downstream areas see: a silenced hippocampus
    corrects nothing. Returns (state, corrected path-integration position, recruited?,
    corrected?)."""
    new_cell = jnp.any(configuration != 0, axis=-1) & ~state.recruited
    recruit = jnp.any(new_cell)
    recruited = state.recruited | new_cell
    place = jnp.where(new_cell[:, None], pi_position, state.place)
    recruited_at = jnp.where(new_cell, step, state.recruited_at)

    best = jnp.argmax(output)
    far = jnp.linalg.norm(state.place[best] - pi_position) > params.drift_threshold
    correct = valid & (output[best] >= params.match_threshold) & far
    position = jnp.where(correct, state.place[best], pi_position)
    new = HippocampalState(
        place=place,
        recruited=recruited,
        recruited_at=recruited_at,
        corrections=state.corrections + correct.astype(jnp.int32),
    )
    return new, position, recruit, correct


def stimulus_ahead(
    params: HippocampalParams, codes: jax.Array, code_valid: jax.Array, stim
) -> jax.Array:
    """The landmark code (4,) of the goal panel straight ahead (within ``ahead``) and near
    (apparent size above ``near_size``), the largest if several: the stimulus the rat stands
    at, the presynaptic pattern of :data:`PLACE_STIMULUS`; zeros when there is none."""
    panel = jnp.arange(codes.shape[0]) < 4
    at = (
        panel
        & code_valid
        & (jnp.abs(stim.direction) < params.ahead)
        & (stim.size > params.near_size)
    )
    which = jnp.argmax(jnp.where(at, stim.size, -1.0))
    return jnp.where(jnp.any(at), codes[which], 0.0)


def association_rule(params: HippocampalParams) -> Imprint:
    """The learning rule of :data:`PLACE_STIMULUS`: store the code of the stimulus ahead with
    the most active place cell when that cell's output is above half ``match_threshold``,
    :class:`~neurorat.circuits.plasticity.Imprint`."""
    return Imprint(threshold=0.5 * params.match_threshold)


def distal_recognition(
    params: HippocampalParams, associations: jax.Array, codes: jax.Array, code_valid: jax.Array
) -> jax.Array:
    """Match (n_stimuli, N) of each visible stimulus's code with the stimulus associated with
    each place (``associations`` (N, 4): the weights of :data:`PLACE_STIMULUS`; a zero row is a
    place without one), Gaussian of width ``view_width``."""
    d2 = jnp.sum((codes[:, None, :] - associations[None, :, :]) ** 2, axis=-1)
    match = jnp.exp(-d2 / (2 * params.view_width**2))
    stored = jnp.any(associations != 0, axis=-1)
    return jnp.where(code_valid[:, None] & stored[None, :], match, 0.0)


# ------------------------------------------------------------------------ place-cell spikes
MIN_RATE = 1.0
"""Place-cell firing rates (spikes/s) below this are silent (no current, the neuron rests). The
drive of a rate ``f`` lies about ``exp(-1 / (f tau_m))`` above the threshold (``2e-22`` at
1 Hz); float32 resolves it down to ``exp(-87)`` (0.57 Hz), and a drive that underflowed to the
threshold itself would let the membrane creep up to it and fire spuriously. An inter-spike
interval over a second also outlasts most passes through a place field."""


def place_cell_neurons(capacity: int) -> LIF:
    """The spiking neurons of the place cells: one :class:`~neurorat.populations.LIF` neuron per
    slot, with the membrane of the spiking basal ganglia's pools (Nengo's LIF defaults,
    ``tau_m`` 20 ms and refractory 2 ms,
    :data:`~neurorat.populations.lif_pool.TAU_M`, :data:`~neurorat.populations.lif_pool.
    REFRACTORY`). The potential is written relative to the threshold (threshold 0, reset and
    rest -1: the usual membrane with threshold 1 and reset 0, shifted by 1), so that the drives
    of low rates, a hair above the threshold, keep their float32 precision."""
    return LIF(capacity, tau_m=TAU_M, threshold=0.0, reset=-1.0, refractory=REFRACTORY)


def place_cell_drive(neurons: LIF, output: jax.Array, peak_rate) -> jax.Array:
    """The drive of each place cell's neuron (the membrane's steady potential, relative to the
    threshold as in :func:`place_cell_neurons`) that makes it fire at ``f = peak_rate *
    clip(output, 0, 1)`` spikes/s: the inverse of the LIF rate curve ``1 / f = refractory +
    tau_m ln((u + 1) / u)``, ``u = 1 / expm1((1 / f - refractory) / tau_m)``; ``-1`` (no current:
    the neuron rests) where ``f`` is below :data:`MIN_RATE`. A silenced (lesioned) place cell,
    output 0, never fires."""
    rate = peak_rate * jnp.clip(output, 0.0, 1.0)
    firing = rate >= MIN_RATE
    safe = jnp.where(firing, rate, MIN_RATE)
    z = (1.0 / safe - neurons.refractory) / neurons.tau_m
    return jnp.where(firing, 1.0 / jnp.expm1(z), -1.0)


def fire_place_cells(
    neurons: LIF, state: LIFState, output: jax.Array, peak_rate, dt: float
) -> LIFState:
    """One step of ``dt`` seconds of the place cells' neurons (:func:`place_cell_neurons`)
    driven by the place cells' ``output`` (:func:`place_cell_drive`); the state's ``spikes``
    are this step's (0/1 per cell). ``dt`` should be the spiking step (0.1 ms): at the rate
    brain's 10 ms a spike train of 20 spikes/s is not resolved."""
    return integrate_and_fire(neurons, state, place_cell_drive(neurons, output, peak_rate), dt)


# --------------------------------------------------------------------------------- the area
T = ("time",)

PLACE_SPIKES = "place_cells_spikes"
"""The record of the place cells' spikes in a spiking brain: each cell's spike count over the
control step (:func:`fire_place_cells`)."""

PLACE_CELL_SPIKES = Variable(
    PLACE_SPIKES, T + ("cell",), "spikes",
    "spike count over the control step of each place cell's LIF neuron (a spiking brain, "
    "brain.neurons='lif'; docs/spiking.md)", "float32", f"brain.{PLACE_SPIKES}",
)  # fmt: skip
"""Recorded by a spiking brain only."""


@pytree_dataclass
class HippocampusState:
    """The hippocampus between control steps: the path-integration estimate it corrects
    (:class:`~neurorat.models.rat.sensory.PathIntegration`), the place map
    (:class:`HippocampalState`) and, in a spiking brain, the place cells' spiking neurons
    (``None`` with rate units)."""

    path_integration: PathIntegration
    map: HippocampalState
    place_neurons: LIFState | None = None


@dataclasses.dataclass(frozen=True)
class Hippocampus(Area):
    """The place cells, their recruitment and place-stimulus associations (plastic projections
    of the circuit), path integration with drift correction, and distal place recognition; a
    stored association is read as the projection :data:`PLACE_STIMULUS` carries it (its gain
    scales the recognition)."""

    name: str = "hippocampus"
    gates: tuple = (Gate("out", "recognition", PLACE_STIMULUS),)
    records: tuple = (
        Variable("recruited", T, "", "a place cell was recruited this step", "bool",
                 "brain.recruited", "always"),
        Variable("corrected", T, "", "path integration was reset by a place-cell match (drift "
                 "correction)", "bool", "brain.corrected", "always"),
        Variable("pi_position", T + ("xy",), "m", "path-integration estimate of position "
                 "(path-integration frame)", "float32", "brain.pi_position"),
        Variable("pi_heading", T, "rad", "path-integration heading", "float32",
                 "brain.pi_heading"),
        Variable("place_recruited_at", ("cell",), "",
                 "control step at which each slot was recruited (negative: never)", "int32",
                 "final.areas.hippocampus.map.recruited_at", "always"),
        Variable("place_estimate", ("cell", "xy"), "m",
                 "the place stored with each cell (path-integration frame)", "float32",
                 "final.areas.hippocampus.map.place", "always"),
        Variable("place_has_stimulus", ("cell",), "",
                 "the cell stores a place-stimulus association", "bool", "final.has_stimulus",
                 "always"),
        Variable("place_stimulus", ("cell", "code"), "1", "the landmark code of the stimulus "
                 "associated with each place: the learnt weights of the plastic projection "
                 "stimulus_ahead->place_cells at the end of the run (zeros: none)", "float32",
                 "final.place_stimulus", "always"),
    )  # fmt: skip
    noisy: bool = True
    params = HippocampalParams


@register(Hippocampus)
class HippocampusStep(AreaStep):
    """The place-cell layer and its plastic projections; path integration (from the sensed
    odometry and gyroscope, aligned to the landmarks), distal recognition and the stimulus
    ahead before the circuit; the map's bookkeeping and drift correction after it."""

    learning_inputs = ("stimulus_ahead",)

    def __init__(self, area, config, robot):
        super().__init__(area, config, robot)
        self.spiking = config.neurons != "rate"
        self.neurons = place_cell_neurons(config.capacity) if self.spiking else None
        """The place cells' spiking neurons (a spiking brain; ``None`` with rate units): they
        observe the place cells, and their spikes are recorded as ``place_cells_spikes``."""

    def records(self) -> tuple:
        """The area's variables, and the place cells' spikes in a spiking brain."""
        return (*self.area.records, PLACE_CELL_SPIKES) if self.spiking else self.area.records

    def circuit(self, c) -> None:
        """The place cells, reading the parahippocampal configuration through
        :data:`PLACE_MAP` (a Gaussian match of the stored configurations, one row per cell; a
        configuration matching none recruits a new cell in the learning phase), and
        :data:`PLACE_STIMULUS`: the code of the stimulus the rat stands at stored with the most
        active place cell (the gate, read as the modulator); the weights are a memory the
        hippocampus reads to recognise stimuli seen from afar, so the projection drives nothing
        (``"stored"``)."""
        n = self.config.capacity
        defaults = HippocampalParams(capacity=n)
        c.add_population("place_cells", relay(n), area="hippocampus", dim="cell")
        code = PLACE_CODES[self.config.place_code]  # the place code's size (its form is static)
        c.connect(
            "place_configuration", "place_cells", pattern=np.zeros((n, code)), name=PLACE_MAP,
            rule=recruitment_rule(defaults), transfer="gaussian_match",
            width=HippocampalParams().place_width,
        )  # fmt: skip
        c.connect(
            "stimulus_ahead", "place_cells", pattern=np.zeros((n, 4)), name=PLACE_STIMULUS,
            rule=association_rule(defaults), modulator="place_cells", transfer="stored",
        )  # fmt: skip

    def rules(self, params) -> dict:
        """Recruitment and association read the hippocampal thresholds of this run."""
        p = params["hippocampus"]
        return {PLACE_MAP: recruitment_rule(p), PLACE_STIMULUS: association_rule(p)}

    def initial_state(self) -> HippocampusState:
        """Path integration at the origin, no place cell recruited yet (and a spiking brain's
        place-cell neurons at rest)."""
        return HippocampusState(
            start_path_integration(),
            empty_map(HippocampalParams(capacity=self.config.capacity)),
            None if self.neurons is None else self.neurons.initial_state(),
        )

    def sense(self, params, state, signals, lesioned, key):
        """Path integration over this step, the recognition of the stimuli in view (gated by
        :data:`PLACE_STIMULUS`) and the code of the stimulus ahead (for the learning phase)."""
        obs, p = signals["obs"], params["hippocampus"]
        pi = integrate_path(params["sensory"], state.path_integration, obs.odometry, obs.gyro,
                            self.config.control_dt, self.robot.wheel_radius, key)  # fmt: skip
        pi = align_to_landmarks(pi, obs.vision)
        codes, valid = signals["stimulus_codes"], signals["stimulus_codes_valid"]
        recognition = distal_recognition(p, lesioned.memory(PLACE_STIMULUS), codes, valid)
        ahead = stimulus_ahead(p, codes, valid, signals["stimuli"])
        state = dataclasses.replace(state, path_integration=pi)
        return state, {"recognition": recognition, "stimulus_ahead": ahead}

    def substep(self, params, state, outputs, dt):
        """A spiking brain's place-cell neurons, driven by this circuit step's (lesioned)
        place-cell output; their spikes are counted over the control step."""
        neurons = fire_place_cells(self.neurons, state.place_neurons, outputs["place_cells"],
                                   params["hippocampus"].peak_rate, dt)  # fmt: skip
        return dataclasses.replace(state, place_neurons=neurons), {PLACE_SPIKES: neurons.spikes}

    def act(self, params, state, signals, lesioned, key):
        """The place of a newly recruited cell and drift correction, from the stored
        configurations after learning and the (lesioned) place cells."""
        pi = state.path_integration
        place_map, position, recruited, corrected = map_place(
            params["hippocampus"], state.map, lesioned.memory(PLACE_MAP), signals["place_valid"],
            signals["place_cells"], pi.position, signals["control_step"],
        )  # fmt: skip
        pi = PathIntegration(position, pi.heading, pi.aligned)
        state = dataclasses.replace(state, path_integration=pi, map=place_map)
        return state, {
            "recruited": recruited,
            "corrected": corrected,
            "pi_position": pi.position,
            "pi_heading": pi.heading,
        }
