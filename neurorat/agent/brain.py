"""The rat's brain: the navigation system of Koene et al. (fig. 1) as one pure step function.

Data flow of one control step (``RatBrain.step``)::

    observation -> sensory processing -> parahippocampus -> hippocampus -> amygdala
        -> [circuit: touch, taste, vision, place_cells, amygdala, salience relays,
            dorsal basal ganglia (4 fixed action patterns), ventral basal ganglia
            (8 orienting sectors + the high-gain dorsal override)]
        -> selection (dis-inhibition) -> motor processing -> wheel speeds

Every module's output is a named population of one :class:`~neurorat.circuits.Circuit`
(recordable and lesionable by name: ``"amygdala"``, ``"place_cells"``, ``"ventral.stn"``,
``"stn"`` for both basal ganglia, ``"amygdala->ventral_salience"``...). The parts that are
algorithms rather than rate dynamics (place-cell recruitment, association learning, sector
pooling) compute the inputs of those populations and read their (lesioned) outputs, so a
lesion acts on everything downstream of what it silences.
"""

from __future__ import annotations

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np

from neurorat._pytree import pytree_dataclass
from neurorat.agent import amygdala as amy
from neurorat.agent import hippocampus as hip
from neurorat.agent import motor, sensory
from neurorat.agent import parahippocampus as php
from neurorat.circuits import Circuit, compile_circuit, lesion_gains, resolve_lesion
from neurorat.circuits.basal_ganglia import basal_ganglia
from neurorat.circuits.selection import CLOSELY_FOUGHT_FRACTION, DISINHIBITION_FRACTION
from neurorat.populations import LeakyIntegrator, Ramp

FIXED_ACTIONS = motor.FIXED_ACTIONS
ORIENTING = (*sensory.SECTORS, "dorsal_override")
WHISKERS = ("left", "right", "front")


@pytree_dataclass
class BrainParams:
    """Every array the brain step reads: the circuit's parameters (weights, lesion gains,
    dopamine) and each module's parameters."""

    circuit: object
    sensory: sensory.SensoryParams
    parahippocampus: php.ParahippocampalParams
    hippocampus: hip.HippocampalParams
    amygdala: amy.AmygdalaParams
    motor: motor.MotorParams
    rest_dorsal: jax.Array
    rest_ventral: jax.Array


@pytree_dataclass
class BrainState:
    """The brain between control steps."""

    circuit: object
    path_integration: sensory.PathIntegration
    hippocampus: hip.HippocampalState
    amygdala: amy.AmygdalaState
    motor: motor.MotorState
    battery: jax.Array
    key: jax.Array


@dataclasses.dataclass(frozen=True)
class BrainConfig:
    """Structural choices of the brain (changing them rebuilds the circuit).

    control_dt: seconds per control step (the environment's); substeps: circuit steps per
    control step (the basal ganglia integrate at control_dt / substeps); capacity: place-cell
    slots; override_gain / override_threshold: slope and threshold of the high-gain copy of the
    dorsal input into the ventral basal ganglia's override channel;
    variant / dopamine: the basal ganglia model (both are GPR 2001 in the paper).
    """

    control_dt: float = 0.05
    substeps: int = 5
    capacity: int = 128
    override_gain: float = 10.0
    override_threshold: float = 0.1
    variant: str = "gpr2001"
    dopamine: float = 0.2


def brain_circuit(config: BrainConfig = BrainConfig()):
    """The circuit of the rat's brain (populations grouped by area; see the module docstring),
    as a :class:`~neurorat.circuits.CircuitDescription`."""
    c = Circuit("rat brain")
    fast = 0.01  # s: sensory and associative relays settle within one control step

    def relay(n, tau=fast):
        return LeakyIntegrator(n, tau=tau, output=Ramp(0.0, 1.0))

    c.add_input("whiskers", 3, dim="whisker", coords=WHISKERS)
    c.add_input("reward", 1, dim="taste_unit")
    c.add_input("visual_salience", sensory.N_SECTORS, dim="sector", coords=sensory.SECTORS)
    c.add_input("place_input", config.capacity, dim="cell")
    c.add_input("value", sensory.N_SECTORS, dim="sector")
    c.add_population("touch", relay(3), area="sensory", dim="whisker")
    # Taste lingers ~0.5 s after a reward: the feeding impulse that holds the rat at the food.
    c.add_population("taste", relay(1, tau=0.5), area="sensory", dim="taste_unit")
    c.add_population("vision", relay(sensory.N_SECTORS), area="sensory", dim="sector")
    c.add_population("place_cells", relay(config.capacity), area="hippocampus", dim="cell")
    c.add_population("amygdala", relay(sensory.N_SECTORS), area="amygdala", dim="sector")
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
    c.connect("place_input", "place_cells", 1.0)
    c.connect("value", "amygdala", 1.0)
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
    c.connect("dorsal_copy", "ventral_salience", pattern=override)
    dorsal = basal_ganglia(4, dopamine=config.dopamine, variant=config.variant)
    ventral = basal_ganglia(len(ORIENTING), dopamine=config.dopamine, variant=config.variant)
    c.include(
        dorsal,
        "dorsal",
        sources={"salience": "dorsal_salience"},
        area="dorsal_basal_ganglia",
        coords={"channel": FIXED_ACTIONS},
    )
    c.include(
        ventral,
        "ventral",
        sources={"salience": "ventral_salience"},
        area="ventral_basal_ganglia",
        coords={"channel": ORIENTING},
    )
    return c.build()


class RatBrain:
    """The navigation system; ``step(params, state, observation) -> (state, wheels, record)``.

    ``params(lesion=...)`` gives the parameter pytree (a lesion in the string grammar of
    :mod:`neurorat.lesion`, windows in seconds or control ``steps``); ``initial_state(key)``
    the naive brain. Both are pytrees, so a batch of lesions and seeds vmaps through one
    compiled closed loop.
    """

    def __init__(self, config: BrainConfig = BrainConfig(), robot=None, **module_params):
        from neurorat.environments import Robot

        self.config = config
        self.robot = Robot() if robot is None else robot
        self.circuit = brain_circuit(config)
        self.dt = config.control_dt / config.substeps
        self.compiled = compile_circuit(self.circuit, self.dt)
        self._step = self.compiled.step
        self._modules = module_params
        self._index = self.compiled.index
        self._rest = _resting_levels(config)

    # ----------------------------------------------------------------- parameters and state
    def params(self, lesion=None, entries: int | None = None) -> BrainParams:
        """Parameters with ``lesion`` applied (resolved against the brain's circuit, windows in
        seconds or control steps; a :class:`~neurorat.circuits.ResolvedLesion` is used as is)."""
        lesion = self.resolve(lesion)
        m = self._modules
        return BrainParams(
            circuit=self.compiled.params(lesion, entries=entries),
            sensory=m.get("sensory", sensory.SensoryParams()),
            parahippocampus=m.get("parahippocampus", php.ParahippocampalParams()),
            hippocampus=m.get("hippocampus", hip.HippocampalParams(capacity=self.config.capacity)),
            amygdala=m.get("amygdala", amy.AmygdalaParams()),
            motor=m.get("motor", motor.MotorParams()),
            rest_dorsal=jnp.asarray(self._rest[0]),
            rest_ventral=jnp.asarray(self._rest[1]),
        )

    def resolve(self, lesion, **run):
        """``lesion`` resolved against the brain's circuit, windows in steps counting control
        steps (``run``: the ``steps`` and ``what`` of :func:`~neurorat.circuits.resolve_lesion`)."""
        return resolve_lesion(lesion, self.circuit, self.config.control_dt, **run)

    def lesion_entries(self, lesions) -> int:
        """Gain-table entries needed to stack ``lesions`` (for vmapped studies)."""
        return max(self.resolve(x).entries for x in lesions)

    def initial_state(self, key) -> BrainState:
        """A naive brain: no place cells, no place values, path integration at the origin."""
        k_circuit, k_brain = jax.random.split(key)
        return BrainState(
            circuit=self.compiled.initial_state(k_circuit),
            path_integration=sensory.start_path_integration(),
            hippocampus=hip.empty_map(hip.HippocampalParams(capacity=self.config.capacity)),
            amygdala=amy.naive_amygdala(self.config.capacity),
            motor=motor.calm(),
            battery=jnp.zeros(()),
            key=k_brain,
        )

    # ----------------------------------------------------------------- the step
    def step(self, params: BrainParams, state: BrainState, obs):
        """One control step from an environment ``Observation`` to wheel speeds (rad/s)."""
        key, k_pi, k_motor = jax.random.split(state.key, 3)
        cfg, robot = self.config, self.robot
        t = (state.circuit.step + cfg.substeps).astype(jnp.float32) * self.dt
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
        activity = hip.place_match(params.hippocampus, state.hippocampus, place_code, place_valid)
        recognition = hip.distal_recognition(
            params.hippocampus, state.hippocampus, codes, code_valid
        )

        # amygdala: values of the stimuli in view, pooled into direction sectors
        values = amy.stimulus_values(params.amygdala, state.amygdala, stim, recognition, pc_gain)
        innate = sensory.innate_salience(params.sensory, stim, obs.centre_floor)

        inputs = {
            "whiskers": sensory.touch_salience(obs.whiskers),
            "reward": sensory.reward_salience(params.sensory, reward)[None],
            "visual_salience": sensory.pool_sectors(stim.direction, innate),
            "place_input": activity,
            "value": sensory.pool_sectors(stim.direction, values),
        }

        def substep(circuit_state, _):
            return self._step(params.circuit, circuit_state, inputs)[0], None

        # the inputs are held over the control step; only the last substep's outputs are read
        circuit_state, _ = jax.lax.scan(substep, state.circuit, None, length=cfg.substeps - 1)
        circuit_state, out = self._step(params.circuit, circuit_state, inputs)

        # hippocampal mapping and association learning read the (lesioned) place-cell output
        place_cells = out["place_cells"]
        hippocampus, position, recruited, corrected = hip.map_place(
            params.hippocampus,
            state.hippocampus,
            place_code,
            place_valid,
            activity,
            place_cells,
            pi.position,
            state.circuit.step // cfg.substeps,
        )
        hippocampus = hip.associate_stimulus(
            params.hippocampus, hippocampus, place_cells, codes, code_valid, stim
        )
        pi = sensory.PathIntegration(position, pi.heading, pi.aligned)
        amygdala_gain = gains[self._index["amygdala"]]
        amygdala = amy.learn(params.amygdala, state.amygdala, reward * amygdala_gain, place_cells)

        # selection is dis-inhibition of the output nuclei
        gpi_d, gpi_v = out["dorsal.gpi"], out["ventral.gpi"]
        theta_d = DISINHIBITION_FRACTION * params.rest_dorsal
        theta_v = DISINHIBITION_FRACTION * params.rest_ventral
        dorsal_selected = gpi_d < theta_d
        ventral_selected = (gpi_v < theta_v)[:-1]
        release = jnp.clip((theta_v - gpi_v) / theta_v, 0.0, 1.0)[:-1]
        salience_v = out["ventral_salience"]
        runner_up = jnp.argsort(-salience_v)[1]
        closely_fought = gpi_v[runner_up] < CLOSELY_FOUGHT_FRACTION * params.rest_ventral[runner_up]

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

        new = BrainState(circuit_state, pi, hippocampus, amygdala, motor_state, obs.battery, key)
        record = {
            **{k: v for k, v in out.items()},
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
        }
        return new, wheels, record


def _resting_levels(config: BrainConfig):
    """Resting GPi output of the dorsal (4) and ventral (9) basal ganglia, zero salience."""
    from neurorat.circuits.selection import resting_level

    dt = config.control_dt / config.substeps
    rests = []
    for n in (4, len(ORIENTING)):
        bg = basal_ganglia(n, dopamine=config.dopamine, variant=config.variant)
        rests.append(np.asarray(resting_level(bg, dt=dt, duration=2.0).values, np.float32))
    return rests
