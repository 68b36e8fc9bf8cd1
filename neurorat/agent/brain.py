"""The rat's brain: the navigation system of Koene et al. (fig. 1) as one pure step function.

Data flow of one control step (``RatBrain.step``)::

    observation -> sensory processing -> parahippocampus -> hippocampus -> amygdala
        -> [circuit: touch, taste, vision, place_cells, amygdala, salience relays,
            dorsal basal ganglia (4 fixed action patterns), ventral basal ganglia
            (8 orienting sectors + the high-gain dorsal override)]
        -> selection (dis-inhibition) -> motor processing -> wheel speeds
        -> [circuit, learning phase: parahippocampus->place_cells recruits,
            place_cells->amygdala learns from the reward]

Every module's output is a named population of one :class:`~neurorat.circuits.Circuit`
(recordable and lesionable by name: ``"amygdala"``, ``"place_cells"``, ``"ventral.stn"``,
``"stn"`` for both basal ganglia, ``"amygdala->ventral_salience"``...). The parts that are
still algorithms rather than rate dynamics (the place estimates and drift correction of the
hippocampal map, the place-stimulus associations, sector pooling) compute the inputs of those
populations and read their (lesioned) outputs, so a lesion acts on everything downstream of what
it silences.

Place-cell recruitment is the plastic projection ``parahippocampus->place_cells`` (rule
:class:`~neurorat.circuits.plasticity.Recruitment`, transfer ``gaussian_match``): its weights are
the stored place configurations, and a configuration that matches none is stored in the next
free row. It learns in the same learning phase as the place values (below).

The place-value association is a plastic projection of the circuit, ``place_cells->amygdala``
(rule :class:`~neurorat.circuits.plasticity.RewardMax`, modulator the input ``reward_size``):
its weights (one row over the place cells) are the value of each place; the amygdala reads them
(lesion-scaled) to value the stimuli in view, and they drive ``place_reward``, the value of the
place the rat is at. It learns once per control step, from the settled place-cell output, in a
learning phase after the control step's substeps: one more circuit step whose only kept result
is the learnt weights (``reward_size`` is given to that step alone, so the substeps learn
nothing). ``place_cells->amygdala`` lesions the association while the place cells fire;
``learning(place_cells->amygdala)@0:300steps`` stops its learning in a window.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping

import jax
import jax.numpy as jnp
import numpy as np

from neurorat._kernels import argsort
from neurorat._names import unknown_name_message
from neurorat._pytree import pytree_dataclass
from neurorat.agent import amygdala as amy
from neurorat.agent import hippocampus as hip
from neurorat.agent import motor, sensory
from neurorat.agent import parahippocampus as php
from neurorat.circuits import (
    Circuit,
    CircuitParams,
    CircuitState,
    compile_circuit,
    lesion_gains,
    resolve_lesion,
)
from neurorat.circuits.basal_ganglia import VARIANTS, basal_ganglia
from neurorat.circuits.compiler import WEIGHTS_PREFIX
from neurorat.circuits.resolution import ResolvedLesion, parameter_names
from neurorat.circuits.spiking_basal_ganglia import MAX_NEURONS_PER_CHANNEL, NEURONS, SPIKING_DT
from neurorat.lesion import Lesion
from neurorat.parameters import ParameterError, ParameterSpace, ParameterSpec, field, parameter_set
from neurorat.parameters import specs as declarations
from neurorat.parameters import values as declared_values
from neurorat.populations import LeakyIntegrator, LIFState, Ramp

FIXED_ACTIONS = motor.FIXED_ACTIONS
PLACE_MAP = hip.PLACE_MAP
PLACE_STIMULUS = hip.PLACE_STIMULUS
ORIENTING = (*sensory.SECTORS, "dorsal_override")
WHISKERS = ("left", "right", "front")
PLACE_SPIKES = "place_cells_spikes"
"""The record of the place cells' spikes in a spiking brain: each cell's spike count over the
control step (:func:`~neurorat.agent.hippocampus.fire_place_cells`)."""
TUNING_SEEDS = {"dorsal": 0, "ventral": 1}
"""The seeds of the spiking neurons' tuning in each loop (``neurons="lif"``): fixed, so every
rat has the same neurons (the run's seed draws the rest), and different, so the two loops never
share neurons."""


@pytree_dataclass
class BrainParams:
    """Every array the brain step reads: the circuit's parameters (weights, lesion gains,
    dopamine), each module's parameters, and the resting GPi output of the dorsal (4) and
    ventral (9) basal ganglia (the selection threshold is a fraction of it)."""

    circuit: CircuitParams
    sensory: sensory.SensoryParams
    parahippocampus: php.ParahippocampalParams
    hippocampus: hip.HippocampalParams
    amygdala: amy.AmygdalaParams
    motor: motor.MotorParams
    rest_dorsal: jax.Array
    rest_ventral: jax.Array


@pytree_dataclass
class BrainState:
    """The brain between control steps. ``place_neurons``: the place cells' spiking neurons
    (:func:`~neurorat.agent.hippocampus.place_cell_neurons`) in a spiking brain
    (``neurons="lif"``), ``None`` with rate units."""

    circuit: CircuitState
    path_integration: sensory.PathIntegration
    hippocampus: hip.HippocampalState
    motor: motor.MotorState
    battery: jax.Array
    key: jax.Array
    place_neurons: LIFState | None = None

    @property
    def place_value(self) -> jax.Array:
        """The value learnt for each place (cell,): the weights of the plastic projection
        ``place_cells->amygdala`` (its one row; batch dims kept)."""
        return self.circuit.weights[amy.PLACE_VALUE][..., 0, :]

    @property
    def place_stimulus(self) -> jax.Array:
        """The landmark code of the stimulus associated with each place (cell, 4): the weights
        of the plastic projection ``stimulus_ahead->place_cells`` (zero rows: none)."""
        return self.circuit.weights[PLACE_STIMULUS]

    @property
    def has_stimulus(self) -> jax.Array:
        """Whether each place cell stores a place-stimulus association (cell,)."""
        return jnp.any(self.place_stimulus != 0, axis=-1)


_OVERRIDE = (
    "our choice: the override saturates at a dorsal salience of 0.2, about where the 4-channel "
    "dorsal basal ganglia begin to select (c ~ 0.22)"
)


@parameter_set(pytree=False)
class BrainConfig:
    """Structural choices of the brain (changing them rebuilds the circuit; all are static).

    control_dt: seconds per control step (the environment's); substeps: circuit steps per
    control step (the basal ganglia integrate at control_dt / substeps); capacity: place-cell
    slots; override_gain / override_threshold: slope and threshold of the high-gain copy of the
    dorsal input into the ventral basal ganglia's override channel;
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
    override_inhibition: float = field(
        1.0, low=0.0, high=10.0, static=True,
        doc="weight of the dorsal copy's inhibition of the 8 orienting channels (0: the copy "
        "only drives the override channel)",
        source="our completion of the paper's dorsal override (Koene et al. 2.1; "
        "docs/replication.md): without it a salient orienting channel stays dis-inhibited "
        "beside the override channel and the rat stops at walls",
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


MODULES = {
    "sensory": sensory.SensoryParams,
    "parahippocampus": php.ParahippocampalParams,
    "hippocampus": hip.HippocampalParams,
    "amygdala": amy.AmygdalaParams,
    "motor": motor.MotorParams,
}
"""The brain's modules and their parameter classes: ``RatBrain(motor=MotorParams(...))``, and
the first part of their parameters' paths (``motor.fap_duration``)."""

ALIASES = {"hippocampus.capacity": ("brain.capacity",)}
"""Parameter paths that stand for others: the place-cell layer's size is the brain's."""


def brain_parameters(config: BrainConfig | None = None, circuit=None):
    """Every parameter of the rat's brain under its dotted path, as a
    :class:`~neurorat.parameters.ParameterSpace`: ``brain.<field>`` (:class:`BrainConfig`, all
    static), ``<module>.<field>`` for each of :data:`MODULES` (``motor.fap_duration``), and the
    circuit parameters ``dorsal.dopamine`` and ``ventral.dopamine`` (``dopamine`` sets both).
    Defaults are those of ``config`` (and of ``circuit``, default ``brain_circuit(config)``)."""
    config = BrainConfig() if config is None else config
    circuit = brain_circuit(config) if circuit is None else circuit
    declared = {
        f"brain.{name}": dataclasses.replace(spec, default=getattr(config, name))
        for name, spec in declarations(BrainConfig).items()
    }
    for module, cls in MODULES.items():
        for name, spec in declarations(cls).items():
            if f"{module}.{name}" not in ALIASES:
                declared[f"{module}.{name}"] = spec
    aliases = dict(ALIASES)
    for name, p in circuit.parameters.items():
        declared[name] = ParameterSpec(
            name, "float", p.default, low=p.low, high=p.high, doc=p.doc,
            source="circuit parameter; default brain.dopamine (Gurney et al. 2001)",
        )  # fmt: skip
        short = name.rsplit(".", 1)[-1]
        if short != name and short not in circuit.parameters:
            aliases[short] = parameter_names(circuit, short)
    return ParameterSpace(declared, aliases, namespaces=("brain", *MODULES))


def configured(config: BrainConfig, settings) -> BrainConfig:
    """``config`` with the ``brain.*`` entries of checked ``settings`` applied."""
    changes = {p.split(".", 1)[1]: v for p, v in settings.items() if p.startswith("brain.")}
    return dataclasses.replace(config, **changes) if changes else config


@dataclasses.dataclass(frozen=True)
class BrainCondition:
    """One condition of a run, resolved once (by :func:`brain_condition` or
    :meth:`RatBrain.condition`): ``lesion`` the whole parsed condition (its label), ``resolved``
    its circuit terms resolved against the brain's circuit (windows in control steps), and
    ``settings`` the parameters it sets for the run (path -> value, checked). Everything
    downstream (the parameter pytree, the provenance, the gain table's size) reads this form."""

    lesion: Lesion
    resolved: ResolvedLesion
    settings: Mapping[str, object] = dataclasses.field(default_factory=dict)

    def __str__(self) -> str:
        return str(self.lesion)


def brain_condition(
    lesion, config: BrainConfig | None = None, *, circuit=None, space=None, steps=None,
    what: str = "the run",
) -> BrainCondition:  # fmt: skip
    """A condition (the lesion grammar, with parameter settings ``path=value``) checked and
    resolved against the brain, once, before anything is built. A static parameter
    (``brain.*``, ``hippocampus.capacity``) cannot be set per run: it changes array shapes or
    the circuit, so it is refused here (give it to ``RatBrain(parameters=...)`` or ``neurorat
    run --set``). With the run's ``steps`` (control steps), a window that would never act is
    refused. A :class:`BrainCondition` passes through (checked against ``steps``); a
    :class:`~neurorat.circuits.ResolvedLesion` is taken as the circuit terms of a condition
    without settings. Raises :class:`~neurorat.lesion.LesionError`."""
    config = BrainConfig() if config is None else config
    circuit = brain_circuit(config) if circuit is None else circuit
    if isinstance(lesion, BrainCondition):
        if steps is None:
            return lesion
        resolved = resolve_lesion(lesion.resolved, circuit, config.control_dt, steps=steps,
                                  what=what)  # fmt: skip
        return dataclasses.replace(lesion, resolved=resolved)
    if isinstance(lesion, ResolvedLesion):  # resolved already: circuit terms only
        resolved = resolve_lesion(lesion, circuit, config.control_dt, steps=steps, what=what)
        return BrainCondition(resolved.lesion, resolved, {})
    space = brain_parameters(config, circuit) if space is None else space
    whole = Lesion.parse(lesion)
    terms, settings = space.split(whole, per_run=True)
    resolved = resolve_lesion(terms, circuit, config.control_dt, steps=steps, what=what)
    return BrainCondition(whole, resolved, settings)


def check_condition(lesion, config: BrainConfig | None = None, *, circuit=None, space=None):
    """A condition checked against the brain before anything is built: ``(lesion terms,
    settings)`` of :func:`brain_condition`. Raises :class:`~neurorat.lesion.LesionError`."""
    condition = brain_condition(lesion, config, circuit=circuit, space=space)
    return condition.resolved.lesion, dict(condition.settings)


def brain_circuit(config: BrainConfig | None = None):
    """The circuit of the rat's brain (populations grouped by area; see the module docstring),
    as a :class:`~neurorat.circuits.CircuitDescription`; ``config`` default ``BrainConfig()``."""
    config = BrainConfig() if config is None else config
    c = Circuit("rat brain")
    fast = 0.01  # s: sensory and associative relays settle within one control step

    def relay(n, tau=fast):
        return LeakyIntegrator(n, tau=tau, output=Ramp(0.0, 1.0))

    c.add_input("whiskers", 3, dim="whisker", coords=WHISKERS)
    c.add_input("reward", 1, dim="taste_unit")
    c.add_input("visual_salience", sensory.N_SECTORS, dim="sector", coords=sensory.SECTORS)
    # the parahippocampal codes (computed from vision, Koene et al. 2.1): the landmark
    # configuration seen from here, and the landmark code of the stimulus the rat stands at
    c.add_input("place_configuration", 4, dim="configuration", area="parahippocampus")
    c.add_input("stimulus_ahead", 4, dim="code", area="parahippocampus")
    c.add_input("value", sensory.N_SECTORS, dim="sector")
    c.add_input("reward_size", 1, dim="value_unit")
    c.add_population("touch", relay(3), area="sensory", dim="whisker")
    # Taste lingers ~0.5 s after a reward: the feeding impulse that holds the rat at the food.
    c.add_population("taste", relay(1, tau=0.5), area="sensory", dim="taste_unit")
    c.add_population("vision", relay(sensory.N_SECTORS), area="sensory", dim="sector")
    c.add_population("place_cells", relay(config.capacity), area="hippocampus", dim="cell")
    c.add_population("amygdala", relay(sensory.N_SECTORS), area="amygdala", dim="sector")
    c.add_population("place_reward", relay(1), area="amygdala", dim="value_unit")
    c.add_population(
        "dorsal_salience",
        relay(4, tau=0.005),
        area="dorsal_basal_ganglia",
        dim="dorsal_channel",
        coords=FIXED_ACTIONS,
    )
    c.add_population(
        "ventral_salience",
        relay(len(ORIENTING), tau=0.005),
        area="ventral_basal_ganglia",
        dim="ventral_channel",
        coords=ORIENTING,
    )
    c.connect("whiskers", "touch", 1.0)
    c.connect("reward", "taste", 10.0)
    c.connect("visual_salience", "vision", 1.0)
    # Place-cell recruitment (Koene et al. 2.1): the place cells read the parahippocampal
    # configuration with a Gaussian match of the stored ones (the weights, one row per cell);
    # a configuration matching none recruits a new cell (learnt in the learning phase).
    c.connect(
        "place_configuration",
        "place_cells",
        pattern=np.zeros((config.capacity, 4)),
        name=PLACE_MAP,
        rule=hip.recruitment_rule(hip.HippocampalParams(capacity=config.capacity)),
        transfer="gaussian_match",
        width=hip.HippocampalParams().place_width,
    )
    # The place-stimulus associations (Koene et al. 2.1, distal place recognition): the code of
    # the stimulus the rat stands at is stored with the most active place cell (the gate, read
    # as the modulator); the weights are a memory the hippocampus reads to recognise stimuli
    # seen from afar, so the projection drives nothing ("stored").
    c.connect(
        "stimulus_ahead",
        "place_cells",
        pattern=np.zeros((config.capacity, 4)),
        name=PLACE_STIMULUS,
        rule=hip.association_rule(hip.HippocampalParams(capacity=config.capacity)),
        modulator="place_cells",
        transfer="stored",
    )
    c.connect("value", "amygdala", 1.0)
    # The place-value association (Koene et al. 2.1): learnt from reward, read by the amygdala.
    c.connect(
        "place_cells",
        "place_reward",
        pattern=np.zeros((1, config.capacity)),
        name=amy.PLACE_VALUE,
        rule=amy.association_rule(),
        modulator="reward_size",
    )
    # Dorsal channels: away from a wall on the right (right whisker), on the left, in front;
    # consume food (taste).
    c.connect(
        "touch", "dorsal_salience", pattern=np.array([[0, 1, 0], [1, 0, 0], [0, 0, 1], [0, 0, 0]])
    )
    c.connect("taste", "dorsal_salience", pattern=np.array([[0], [0], [0], [1]]))
    to_sectors = np.vstack([np.eye(sensory.N_SECTORS), np.zeros((1, sensory.N_SECTORS))])
    c.connect("vision", "ventral_salience", pattern=to_sectors)
    c.connect("amygdala", "ventral_salience", pattern=to_sectors)
    # The high-gain copy of the dorsal input on the ventral override channel: a unit summing the
    # dorsal saliences through a steep ramp (slope `override_gain`) from `override_threshold`,
    # saturating at c = 0.2, about where the dorsal basal ganglia (4 channels) begin to select
    # (c ~ 0.22), so collision and feeding override navigation as the dorsal side takes over.
    c.add_population(
        "dorsal_copy",
        LeakyIntegrator(1, tau=0.005, output=Ramp(config.override_threshold, config.override_gain)),
        area="ventral_basal_ganglia",
        dim="copy_unit",
    )
    c.connect("dorsal_salience", "dorsal_copy", 1.0, "all_to_all")
    override = np.zeros((len(ORIENTING), 1))
    override[-1] = 1.0
    # ... and the same copy inhibits the orienting channels, so that a collision or feeding
    # impulse overrides navigation (Koene et al. 2.1: the dorsal and ventral basal ganglia must
    # not dis-inhibit competing actions at once; in GPR a second strong channel would otherwise
    # stay selected beside the override channel)
    override[:-1] = -config.override_inhibition
    c.connect("dorsal_copy", "ventral_salience", pattern=override)
    dorsal = loop_circuit(config, "dorsal")
    ventral = loop_circuit(config, "ventral")
    c.include(
        dorsal,
        "dorsal",
        sources={"salience": "dorsal_salience"},
        area="dorsal_basal_ganglia",
        coords={"channel": FIXED_ACTIONS},
        share_parameters=False,
    )
    c.include(
        ventral,
        "ventral",
        sources={"salience": "ventral_salience"},
        area="ventral_basal_ganglia",
        coords={"channel": ORIENTING},
        share_parameters=False,
    )
    return c.build()


def loop_circuit(config: BrainConfig, loop: str):
    """The basal ganglia of one loop (``"dorsal"``: the 4 fixed action patterns, ``"ventral"``:
    the orienting channels and the override) as ``config`` builds them: rate units, or pools of
    ``config.neurons_per_channel`` LIF neurons tuned from :data:`TUNING_SEEDS`."""
    if loop not in TUNING_SEEDS:
        raise ValueError(unknown_name_message("loop", str(loop), TUNING_SEEDS))
    n = 4 if loop == "dorsal" else len(ORIENTING)
    if config.neurons == "rate":
        return basal_ganglia(n, dopamine=config.dopamine, variant=config.variant)
    return basal_ganglia(
        n, dopamine=config.dopamine, variant=config.variant, neurons=config.neurons,
        neurons_per_channel=config.neurons_per_channel, seed=TUNING_SEEDS[loop],
    )  # fmt: skip


def circuit_substeps(config: BrainConfig) -> int:
    """Circuit steps per control step: ``config.substeps`` for rate units; for spiking ones
    (``neurons="lif"``) as many as put the circuit's step at
    :data:`~neurorat.circuits.spiking_basal_ganglia.SPIKING_DT` (500 for 50 ms)."""
    if config.neurons == "rate":
        return config.substeps
    substeps = round(config.control_dt / SPIKING_DT)
    if substeps < 1 or abs(substeps * SPIKING_DT - config.control_dt) > 1e-9:
        raise ParameterError(
            f"brain.control_dt = {config.control_dt:g} s is not a whole number of spiking steps "
            f"of {SPIKING_DT:g} s (brain.neurons='lif'): give a multiple of {SPIKING_DT:g} s"
        )
    return substeps


class RatBrain:
    """The navigation system; ``step(params, state, observation) -> (state, wheels, record)``.

    ``params(lesion=...)`` gives the parameter pytree (a lesion in the string grammar of
    :mod:`neurorat.lesion`, windows in seconds or control ``steps``, which may also set
    parameters: ``"amygdala+motor.fap_duration=0.5"``); ``initial_state(key)`` the naive brain.
    Both are pytrees, so a batch of lesions, parameter values and seeds vmaps through one
    compiled closed loop.

    ``parameters`` maps dotted paths to values (``{"motor.fap_duration": 0.5}``; every path is
    listed by :func:`brain_parameters` and in ``docs/brain.md``): the brain's own values, which
    a lesion's settings override run by run. ``brain.*`` paths change the structure
    (:class:`BrainConfig`). Module parameter objects may be given whole
    (``motor=MotorParams(...)``, the modules of :data:`MODULES`). Unknown names and bad values
    are refused (:class:`~neurorat.parameters.ParameterError`) before anything is built.
    """

    def __init__(
        self, config: BrainConfig | None = None, robot=None, *, parameters=None, **modules
    ):
        from neurorat.environments import Robot

        config = BrainConfig() if config is None else config
        if not isinstance(config, BrainConfig):
            raise ParameterError(f"config must be a BrainConfig, got {type(config).__name__}")
        for name, value in modules.items():
            if name not in MODULES:
                raise ParameterError(unknown_name_message("brain module", name, MODULES))
            if not isinstance(value, MODULES[name]):
                raise ParameterError(
                    f"{name}= must be a {MODULES[name].__name__}, got {type(value).__name__}"
                )
        settings = brain_parameters(config).check(parameters)
        config = configured(config, settings)
        given = modules.get("hippocampus")
        if given is not None and given.capacity != config.capacity:
            raise ParameterError(
                f"hippocampus= has capacity {given.capacity} but the brain has "
                f"{config.capacity} place-cell slots: set brain.capacity (BrainConfig.capacity)"
            )
        self.config = config
        self.robot = Robot() if robot is None else robot
        self.circuit = brain_circuit(config)
        self.parameter_space = brain_parameters(config, self.circuit)
        self.substeps = circuit_substeps(config)
        """Circuit steps per control step (:func:`circuit_substeps`)."""
        self.dt = config.control_dt / self.substeps
        self.compiled = compile_circuit(self.circuit, self.dt)
        self._step = self.compiled.step
        defaults = {name: cls() for name, cls in MODULES.items()}
        defaults["hippocampus"] = hip.HippocampalParams(capacity=config.capacity)
        self._modules = {**defaults, **modules}
        self._settings = {p: v for p, v in settings.items() if not p.startswith("brain.")}
        self._index = self.compiled.index
        self._rest = _resting_levels(config)
        self._spikes = tuple(
            f"{name}_spikes" for name, spec in self.circuit.populations.items() if spec.spiking
        )
        self.place_neurons = hip.place_cell_neurons(config.capacity) if self._spikes else None
        """The place cells' spiking neurons (a spiking brain; ``None`` with rate units): they
        observe the place cells, and their spikes are recorded as ``place_cells_spikes``."""

    # ----------------------------------------------------------------- parameters and state
    def condition(self, lesion=None, *, steps: int | None = None, what: str = "the run"):
        """``lesion`` (a condition of the lesion grammar, possibly with parameter settings)
        resolved once against the brain: a :class:`BrainCondition`, which :meth:`params`,
        :meth:`parameter_values` and :meth:`lesion_entries` then read as it is. With the run's
        ``steps`` (control steps) a window that would never act is refused."""
        return brain_condition(
            lesion, self.config, circuit=self.circuit, space=self.parameter_space, steps=steps,
            what=what,
        )  # fmt: skip

    def _resolve(self, lesion, parameters):
        """The resolved condition and every non-static setting a run uses: the brain's own,
        overridden by ``parameters`` and by the condition's settings (the two may not both set
        one parameter)."""
        condition = self.condition(lesion)
        settings = condition.settings
        extra = self.parameter_space.check(parameters)
        for path in extra:
            if self.parameter_space[path].static:
                raise ParameterError(
                    f"parameter {path!r} is static: give it to RatBrain(parameters=...)"
                )
            if path in settings:
                raise ParameterError(
                    f"parameter {path!r} is set both by the lesion ({condition}) and by "
                    "parameters=: set it once"
                )
        return condition, {**self._settings, **extra, **settings}

    def _module_params(self, settings) -> dict:
        changes: dict[str, dict] = {}
        for path, value in settings.items():
            module, _, name = path.partition(".")
            if module in MODULES:
                changes.setdefault(module, {})[name] = value
        return {
            m: dataclasses.replace(obj, **changes[m]) if m in changes else obj
            for m, obj in self._modules.items()
        }

    def params(self, lesion=None, entries: int | None = None, parameters=None) -> BrainParams:
        """Parameters with ``lesion`` applied (validated against the brain's names) and its
        parameter settings, and the settings of ``parameters`` (path -> value) for this run."""
        condition, settings = self._resolve(lesion, parameters)
        m = self._module_params(settings)
        circuit = {p: v for p, v in settings.items() if p in self.circuit.parameters}
        circuit_params = self.compiled.params(condition.resolved, entries=entries, **circuit)
        # the recruitment and association rules read the hippocampal thresholds of this run
        rules = {
            **circuit_params.rules,
            PLACE_MAP: hip.recruitment_rule(m["hippocampus"]),
            PLACE_STIMULUS: hip.association_rule(m["hippocampus"]),
        }
        return BrainParams(
            circuit=dataclasses.replace(circuit_params, rules=rules),
            sensory=m["sensory"],
            parahippocampus=m["parahippocampus"],
            hippocampus=m["hippocampus"],
            amygdala=m["amygdala"],
            motor=m["motor"],
            rest_dorsal=jnp.asarray(self._rest[0]),
            rest_ventral=jnp.asarray(self._rest[1]),
        )

    def resolve(self, lesion, **run):
        """The circuit terms of ``lesion`` (its parameter settings split off) resolved against the
        brain's circuit, windows in steps counting control steps (``run``: the ``steps`` and
        ``what`` of :func:`~neurorat.circuits.resolve_lesion`)."""
        return self.condition(lesion, **run).resolved

    def parameter_values(self, lesion=None, parameters=None) -> dict:
        """Every parameter a run with ``lesion`` (and ``parameters``) uses, path -> value as
        plain JSON (arrays as nested lists), in the order of :func:`brain_parameters`. For
        provenance: the ``parameters`` attr of a recording."""
        condition, settings = self._resolve(lesion, parameters)
        modules = self._module_params(settings)
        circuit = condition.resolved.parameter_values()
        used = {f"brain.{k}": v for k, v in declared_values(self.config).items()}
        for module, obj in modules.items():
            used |= {f"{module}.{k}": v for k, v in declared_values(obj).items()}
        used |= {k: float(settings.get(k, v)) for k, v in circuit.items()}
        return {path: used[path] for path in self.parameter_space}

    def lesion_entries(self, lesions) -> int:
        """Gain-table entries needed to stack ``lesions`` (for vmapped studies)."""
        return max(self.condition(x).resolved.entries for x in lesions)

    def initial_state(self, key) -> BrainState:
        """A naive brain: no place cells, no place values (the weights of
        ``place_cells->amygdala`` are zero), path integration at the origin (and a spiking
        brain's place-cell neurons at rest)."""
        k_circuit, k_brain = jax.random.split(key)
        neurons = self.place_neurons
        return BrainState(
            circuit=self.compiled.initial_state(k_circuit),
            path_integration=sensory.start_path_integration(),
            hippocampus=hip.empty_map(hip.HippocampalParams(capacity=self.config.capacity)),
            motor=motor.calm(),
            battery=jnp.zeros(()),
            key=k_brain,
            place_neurons=None if neurons is None else neurons.initial_state(),
        )

    # ----------------------------------------------------------------- the step
    def step(self, params: BrainParams, state: BrainState, obs):
        """One control step from an environment ``Observation`` to wheel speeds (rad/s)."""
        key, k_pi, k_motor = jax.random.split(state.key, 3)
        cfg, robot = self.config, self.robot
        t = (state.circuit.step + self.substeps).astype(jnp.float32) * self.dt
        gains = lesion_gains(params.circuit.lesion_table, t)
        pc_gain = gains[self._index["place_cells"]]

        # sensory processing
        vision = obs.vision
        stim = sensory.stimuli(vision)
        reward = obs.battery - state.battery
        pi = sensory.integrate_path(
            params.sensory,
            state.path_integration,
            obs.odometry,
            obs.gyro,
            cfg.control_dt,
            robot.wheel_radius,
            k_pi,
        )
        pi = sensory.align_to_landmarks(pi, vision)

        # parahippocampus and hippocampus
        place_code, place_valid = php.place_code(params.parahippocampus, vision)
        codes, code_valid = php.stimulus_code(vision, stim.direction, stim.visible)
        # distal recognition reads the place-stimulus associations as their lesioned projection
        # carries them
        recognition = gains[self._index[PLACE_STIMULUS]] * hip.distal_recognition(
            params.hippocampus, state.place_stimulus, codes, code_valid
        )

        # amygdala: values of the stimuli in view (from the learnt place values, as the
        # lesioned projection carries them), pooled into direction sectors
        place_value = state.place_value * gains[self._index[amy.PLACE_VALUE]]
        perceived = sensory.visual_salience(params.sensory, stim.size)
        values = amy.stimulus_values(
            params.amygdala, place_value, stim, recognition, pc_gain, perceived
        )
        innate = sensory.innate_salience(params.sensory, stim, obs.centre_floor)

        inputs = {
            "whiskers": sensory.touch_salience(obs.whiskers),
            "reward": sensory.reward_salience(params.sensory, reward)[None],
            "visual_salience": sensory.pool_sectors(stim.direction, innate),
            "place_configuration": jnp.where(place_valid, place_code, 0.0),
            "value": sensory.pool_sectors(stim.direction, values),
        }

        def substep(circuit_state, _):
            # nothing is learnt in the substeps: the weights are those of the control step's start
            new = self._step(params.circuit, circuit_state, inputs)[0]
            return dataclasses.replace(new, weights=state.circuit.weights), None

        # the inputs are held over the control step; only the last substep's outputs are read
        place_neurons = state.place_neurons
        if self._spikes:  # spiking pools: their spikes are counted over the control step
            circuit_state, out, place_neurons = self._spiking_substeps(params, state, inputs)
        else:
            circuit_state, _ = jax.lax.scan(substep, state.circuit, None, length=self.substeps - 1)
            circuit_state, out = self._step(params.circuit, circuit_state, inputs)
        circuit_state = dataclasses.replace(circuit_state, weights=state.circuit.weights)

        # learning phase: parahippocampus->place_cells recruits a cell for a novel configuration,
        # place_cells->amygdala learns from the settled place-cell output and this step's
        # reward, stimulus_ahead->place_cells stores the stimulus the rat stands at with the
        # most active place cell; only the learnt weights of this extra circuit step are kept
        strength = amy.reward_strength(params.amygdala, reward, gains[self._index["amygdala"]])
        ahead = hip.stimulus_ahead(params.hippocampus, codes, code_valid, stim)
        learning = {**inputs, "reward_size": strength[None], "stimulus_ahead": ahead}
        learnt, _ = self._step(params.circuit, circuit_state, learning)
        circuit_state = dataclasses.replace(
            circuit_state, weights=learnt.weights, traces=learnt.traces
        )

        # hippocampal mapping (the place of a newly recruited cell, drift correction) reads the
        # stored configurations and the (lesioned) place cells
        place_cells = out["place_cells"]
        hippocampus, position, recruited, corrected = hip.map_place(
            params.hippocampus,
            state.hippocampus,
            learnt.weights[hip.PLACE_MAP],
            place_valid,
            place_cells,
            pi.position,
            state.circuit.step // self.substeps,
        )
        pi = sensory.PathIntegration(position, pi.heading, pi.aligned)

        # selection is dis-inhibition of the output nuclei
        gpi_d, gpi_v = out["dorsal.gpi"], out["ventral.gpi"]
        theta_d = params.motor.disinhibition * params.rest_dorsal
        theta_v = params.motor.disinhibition * params.rest_ventral
        dorsal_selected = gpi_d < theta_d
        ventral_selected = (gpi_v < theta_v)[:-1]
        release = jnp.clip((theta_v - gpi_v) / theta_v, 0.0, 1.0)[:-1]
        salience_v = out["ventral_salience"]
        runner_up = argsort(-salience_v)[1]
        closely_fought = (
            gpi_v[runner_up] < params.motor.closely_fought * params.rest_ventral[runner_up]
        )

        # motor processing
        stim_release = release[sensory.sector_of(stim.direction)] * stim.visible
        orienting = motor.orienting_command(
            params.motor,
            stim.direction,
            sensory.visual_salience(params.sensory, stim.size),
            stim_release * (values + innate > 0),
            robot,
        )
        wheels, motor_state, clean, mode = motor.act(
            params.motor,
            state.motor,
            dorsal_selected,
            ventral_selected,
            orienting,
            cfg.control_dt,
            k_motor,
            robot.max_wheel_speed,
        )

        new = BrainState(
            circuit_state, pi, hippocampus, motor_state, obs.battery, key, place_neurons
        )
        record = {
            **{k: v for k, v in out.items() if not k.startswith(WEIGHTS_PREFIX)},
            "wheels": wheels,
            "mode": mode,
            "clean_selection": clean,
            "closely_fought": closely_fought,
            "dorsal_selected": dorsal_selected,
            "ventral_selected": ventral_selected,
            "restlessness": motor_state.restlessness,
            "pi_position": pi.position,
            "pi_heading": pi.heading,
            "landmark_occluded": ~jnp.all(vision.landmark_visible),
            "recruited": recruited,
            "corrected": corrected,
            "reward_sensed": reward,
            "learnt_place_value": new.place_value,
        }
        return new, wheels, record

    def _spiking_substeps(self, params: BrainParams, state: BrainState, inputs):
        """The control step's circuit steps with spiking pools: the state after them, the
        outputs the rest of the brain reads and the place cells' neurons after them. A spiking
        pool's output is its decoded rate averaged over the control step's steps (read once per
        50 ms, the decoded rate of a few regularly firing neurons would alias into slow
        sawtooth waves, and selection would follow the sampling phase), ``<name>_spikes`` is
        each neuron's spike count over the control step (a spike counts where the pool's output
        gain is above 0, as a spike train's ``> 0``: a silenced pool counts none) and
        ``<name>_spike_count`` their sum over the pool's neurons and channels (what a batch
        keeps for the mean firing rates). ``place_cells_spikes`` is each place cell's spike
        count over the control step, its neuron driven at every step by that step's (lesioned)
        place-cell output (:func:`~neurorat.agent.hippocampus.fire_place_cells`); the neurons
        only observe. Every other output is the last step's."""
        pools = tuple(k[: -len("_spikes")] for k in self._spikes)
        neurons, peak_rate = self.place_neurons, params.hippocampus.peak_rate

        def substep(carry, _):
            circuit_state, place, sums = carry
            new, out = self._step(params.circuit, circuit_state, inputs)
            new = dataclasses.replace(new, weights=state.circuit.weights)
            place = hip.fire_place_cells(neurons, place, out["place_cells"], peak_rate, self.dt)
            sums = {**{k: sums[k] + (out[k] > 0) for k in self._spikes},
                    **{k: sums[k] + out[k] for k in pools},
                    PLACE_SPIKES: sums[PLACE_SPIKES] + place.spikes}  # fmt: skip
            return (new, place, sums), None

        zero = {k: jnp.zeros_like(state.circuit.populations[k[: -len("_spikes")]].spikes)
                for k in self._spikes}  # fmt: skip
        zero |= {k: jnp.zeros((self.circuit.populations[k].n,), jnp.float32) for k in pools}
        zero[PLACE_SPIKES] = jnp.zeros((self.config.capacity,), jnp.float32)
        (circuit_state, place, sums), _ = jax.lax.scan(
            substep, (state.circuit, state.place_neurons, zero), None, length=self.substeps - 1
        )
        circuit_state, out = self._step(params.circuit, circuit_state, inputs)
        place = hip.fire_place_cells(neurons, place, out["place_cells"], peak_rate, self.dt)
        spikes = {k: sums[k] + (out[k] > 0) for k in self._spikes}
        spikes[PLACE_SPIKES] = sums[PLACE_SPIKES] + place.spikes
        counts = {f"{k}_spike_count": jnp.sum(spikes[f"{k}_spikes"]) for k in pools}
        rates = {k: (sums[k] + out[k]) / self.substeps for k in pools}
        return circuit_state, {**out, **spikes, **counts, **rates}, place


REST_DURATION = 2.0
"""Seconds of zero salience the resting GPi output is computed over (50 time constants of the
40 ms units); a spiking loop's rest is the mean over the last :data:`REST_WINDOW` of them."""

REST_WINDOW = 1.0
"""Seconds at the end of the rest over which a spiking GPi is averaged: 25 time constants of
its 40 ms synapse, so the threshold is not one sample of a fluctuating rate."""


def _resting_levels(config: BrainConfig):
    """Resting GPi output of the dorsal (4) and ventral (9) basal ganglia, zero salience.

    A rate loop's rest is its GPi output after :data:`REST_DURATION` seconds of zero salience
    at the brain's circuit step, as :func:`~neurorat.circuits.selection.resting_level` gives it;
    both loops are measured by one compiled program (:func:`_rate_rests`), the same values bit
    for bit (``tests/agent/test_resting_levels.py``)."""
    if config.neurons != "rate":
        return [_spiking_rest(loop_circuit(config, loop)) for loop in TUNING_SEEDS]
    dt = config.control_dt / config.substeps
    loops = [
        basal_ganglia(n, dopamine=config.dopamine, variant=config.variant)
        for n in (4, len(ORIENTING))
    ]
    return [np.asarray(rest, np.float32) for rest in _rate_rests(loops, dt)]


def _rate_rests(loops, dt: float) -> list:
    """The final GPi output of each rate circuit in ``loops`` after :data:`REST_DURATION`
    seconds of zero salience at step ``dt`` (noise seed 0), all in one jitted program: each
    loop runs the chunk runner :func:`~neurorat.simulation.simulate` uses, from the state and
    parameters it builds, so the values are its own. Eagerly that was ~270 small programs
    traced and compiled or loaded one by one (``docs/benchmarks.md``)."""
    compiled = [compile_circuit(bg, dt) for bg in loops]
    steps = int(round(REST_DURATION / dt))
    params = [c.params(None) for c in compiled]  # intact (the loops' own sham, not a condition)
    zeros = [np.zeros((steps, bg.inputs["salience"].size), np.float32) for bg in loops]
    key = (tuple(id(c) for c in compiled), steps)
    if key not in _REST_PROGRAMS:

        def rests(params, zeros, keys):
            out = []
            for c, p, zero in zip(compiled, params, zeros, strict=True):
                state = jax.tree.map(lambda a: a[0], jax.vmap(c.initial_state)(keys))
                runner = c.runner(("gpi",), False, False, False)
                _, records = runner(p, state, {"salience": zero})
                out.append(records["gpi"][-1])
            return out

        _REST_PROGRAMS.clear()  # one brain's loops at a time (compiled circuits are cached)
        _REST_PROGRAMS[key] = (compiled, jax.jit(rests))
    _, program = _REST_PROGRAMS[key]
    return program(params, zeros, jnp.stack([jax.random.PRNGKey(0)]))


_REST_PROGRAMS: dict = {}


def _spiking_rest(bg) -> np.ndarray:
    """The resting GPi output of a spiking basal ganglia: the mean decoded rate over the last
    :data:`REST_WINDOW` seconds of :data:`REST_DURATION` at zero salience, at the spiking step."""
    from neurorat.simulation import simulate

    zero = np.zeros(bg.inputs["salience"].size, np.float32)
    ds = simulate(bg, {"salience": zero}, SPIKING_DT, duration=REST_DURATION, record=["gpi"])
    late = ds.gpi.where(ds.time > REST_DURATION - REST_WINDOW + 1e-9, drop=True)
    return np.asarray(late.mean("time").values, np.float32)
