"""Motor processing: selected actions turned into left / right wheel speeds (Koene et al., 2.1).

- Dorsal fixed action patterns from a look-up table: away from a wall on the right, on the left,
  in front, and stay to consume food. (The paper's example: away from a wall on the left is a
  weak backward motion of the left wheel and a strong backward motion of the right wheel.)
- Orienting: every perceived stimulus direction is a potential movement command (turn towards
  it, go forward the more the nearer it is to straight ahead); the ventral output inhibits the
  commands outside the selected sector; the rest are summed weighted by visual salience.
- No clean selection (none, or more than one action dis-inhibited): the wheels stop and a
  restlessness level builds up; at its threshold the rat makes a random left or right turn with
  some forward motion.
"""

from __future__ import annotations

import dataclasses

import jax
import jax.numpy as jnp

from neurorat._core.modules import pytree_dataclass
from neurorat._core.sorting import argsort
from neurorat.analysis.selection import CLOSELY_FOUGHT_FRACTION, DISINHIBITION_FRACTION
from neurorat.models.rat.area import Area, AreaStep, register
from neurorat.models.rat.basal_ganglia import FIXED_ACTIONS
from neurorat.models.rat.modes import MotorMode
from neurorat.models.rat.sensory import sector_of
from neurorat.parameters import field, parameter_set
from neurorat.recordings.schema import Variable

CONSUME = FIXED_ACTIONS.index("consume")


_OPEN = "our choice: Koene et al. (sec. 2.1) give no numbers"
TOP_SPEED = 0.6
"""The robot's top speed, m/s: wheel radius 0.03 m x top wheel speed 20 rad/s
(:class:`neurorat.environments.maze.Robot`)."""


@parameter_set
class MotorParams:
    """Wheel commands as fractions of the top wheel speed, and restlessness timing (s).

    ``fap_table`` (4, 2): (left, right) wheel fractions of each fixed action pattern.
    ``forward`` / ``turn_gain``: orienting speed (m/s) and turn rate (rad/s per rad of error).
    ``restlessness_threshold``: seconds of indecision before a random turn of
    ``restless_turn_duration`` seconds with wheels ``restless_turn`` (outer, inner fractions).
    ``fap_duration``: once elicited, a fixed action pattern runs this long whatever the input
    ("once elicited, the overall form of the pattern is uninfluenced by further external cues",
    Koene et al. citing Tinbergen).
    """

    fap_table: jax.Array = field(
        ((-0.35, -0.05), (-0.05, -0.35), (-0.4, -0.1), (0.0, 0.0)), low=-1.0, high=1.0,
        doc="(left, right) wheel fractions of each fixed action pattern (avoid right, left, "
        "front wall; consume)",
        source="Koene et al. sec. 2.1 (away from a wall on the left: a weak backward motion of "
        "the left wheel, a strong one of the right); magnitudes our choice",
    )  # fmt: skip
    forward: float = field(
        0.25, low=0.0, high=TOP_SPEED, units="m/s", source=_OPEN,
        doc=f"orienting speed (at most the robot's top speed, {TOP_SPEED:g} m/s: wheel radius x "
        "top wheel speed)",
    )  # fmt: skip
    turn_gain: float = field(
        4.0, low=0.0, high=100.0, units="1/s",
        doc="orienting turn rate per rad of direction error",
        source=_OPEN,
    )  # fmt: skip
    restlessness_threshold: float = field(
        1.0, low=0.0, high=60.0, units="s", doc="indecision before a random turn", source=_OPEN
    )
    restlessness_decay: float = field(
        0.3, low=0.0, high=100.0, units="1/s",
        doc="rate at which restlessness calms down while an action runs cleanly (it builds "
        "during indecision and wall-avoidance reflexes)",
        source="our completion of the paper's restlessness (docs/replication.md; tuned on "
        "seeds 0-99): the paper resets it on any clean selection",
    )  # fmt: skip
    restless_turn_duration: float = field(
        0.6, low=0.0, high=10.0, units="s", doc="length of a random turn", source=_OPEN
    )
    restless_turn: jax.Array = field(
        (0.4, -0.2), low=-1.0, high=1.0,
        doc="(outer, inner) wheel fractions of a random turn (with some forward motion)",
        source="Koene et al. sec. 2.1 (a random left or right turn with some forward motion); "
        "magnitudes our choice",
    )  # fmt: skip
    fap_duration: float = field(
        0.4, low=0.0, high=10.0, units="s", doc="how long a fixed action pattern runs once elicited",
        source="Koene et al. citing Tinbergen: once elicited, a pattern is uninfluenced by "
        "further cues; length our choice",
    )  # fmt: skip
    disinhibition: float = field(
        DISINHIBITION_FRACTION, low=0.0, high=1.0,
        doc="a channel is selected (dis-inhibited) when its GPi output is below this fraction "
        "of its resting level; the motor module and the read-outs use the same value",
        source="see docs/replication.md (selection definitions): Gurney et al. 2001 select by "
        "dis-inhibition below the resting level",
    )  # fmt: skip
    closely_fought: float = field(
        1.0, low=0.0, high=1.0,
        doc="a decision is closely fought when the runner-up's GPi output is below this "
        "fraction of its resting level (a read-out: the motor module does not use it)",
        source="the paper's criterion (Koene et al. sec. 5, half the resting level: "
        f"{CLOSELY_FOUGHT_FRACTION}) cannot hold on a clean step unless 'selected' is stricter "
        "than half rest; ours is 0.9 x rest, so a closely fought decision is a runner-up below "
        "its resting level (docs/replication.md, selection definitions)",
    )  # fmt: skip


@pytree_dataclass
class MotorState:
    """Restlessness level (s of indecision), the random turn in progress (time left, sign) and
    the fixed action pattern in progress (time left, which)."""

    restlessness: jax.Array
    turn_left: jax.Array
    turn_sign: jax.Array
    fap_left: jax.Array
    fap: jax.Array


def calm() -> MotorState:
    """No restlessness, no turn or fixed action pattern under way."""
    zero = jnp.zeros(())
    return MotorState(zero, zero, jnp.ones(()), zero, jnp.zeros((), jnp.int32))


def orienting_command(params: MotorParams, direction, salience, release, robot):
    """Wheel speeds (2,) in rad/s from the potential movement commands of the stimuli (n,):
    each turns towards its ``direction`` and goes forward the more the nearer it is to straight
    ahead; ``release`` (n,) in [0, 1] is the ventral dis-inhibition of its sector; the released
    commands are summed weighted by visual ``salience`` (differential drive of ``robot``)."""
    weight = salience * release
    speed = params.forward * jnp.maximum(jnp.cos(direction), 0.0) ** 2  # m/s
    turn = params.turn_gain * direction  # rad/s
    half = turn * robot.axle_length / 2
    left = (speed - half) / robot.wheel_radius
    right = (speed + half) / robot.wheel_radius
    total = jnp.maximum(jnp.sum(weight), 1e-6)
    command = jnp.stack([jnp.sum(weight * left), jnp.sum(weight * right)]) / total
    return jnp.where(jnp.sum(weight) > 1e-6, command, 0.0)


def is_clean(n_dorsal, n_ventral):
    """A clean selection (Koene et al. 2.1): exactly one action dis-inhibited over both loops
    (``n_dorsal`` fixed action patterns and ``n_ventral`` orienting sectors; the override
    channel is not an action). Works on JAX and NumPy counts alike, so the motor module and the
    read-outs share this one definition."""
    return (n_dorsal + n_ventral) == 1


def act(
    params: MotorParams,
    state: MotorState,
    dorsal_selected: jax.Array,
    ventral_selected: jax.Array,
    orienting: jax.Array,
    dt: float,
    key: jax.Array,
    max_speed: float,
):
    """Wheel speeds (2,) in rad/s and the new motor state.

    ``dorsal_selected`` (4,) and ``ventral_selected`` (8,) are boolean dis-inhibition masks;
    ``orienting`` (2,) the orienting command (rad/s); table entries are fractions of
    ``max_speed``. Returns (command, state, clean, mode) with ``mode`` a
    :class:`~neurorat.models.rat.modes.MotorMode` value: a fixed action pattern, orienting, stopped
    (indecision) or a random turn."""
    clean = is_clean(jnp.sum(dorsal_selected), jnp.sum(ventral_selected))
    running = state.fap_left > 0
    elicited = clean & jnp.any(dorsal_selected) & ~running
    which = jnp.where(elicited, jnp.argmax(dorsal_selected), state.fap)
    fap_left = jnp.where(elicited, params.fap_duration, jnp.maximum(state.fap_left - dt, 0.0))
    dorsal = elicited | running
    ventral = clean & jnp.any(ventral_selected) & ~dorsal
    fap = max_speed * params.fap_table[which]

    turning = state.turn_left > 0
    # restlessness builds while no action is cleanly selected and while a wall-avoidance reflex
    # runs (navigation blocked), and calms down slowly while an action runs cleanly, so a rat
    # caught between a wall reflex and orienting into the same wall also turns away at random
    avoiding = dorsal & (which != CONSUME)
    frustrated = (~clean | avoiding) & ~turning
    calmer = state.restlessness * jnp.exp(-params.restlessness_decay * dt)
    restlessness = jnp.where(turning, 0.0, jnp.where(frustrated, state.restlessness + dt, calmer))
    start = restlessness >= params.restlessness_threshold
    sign = jnp.where(start, jnp.where(jax.random.bernoulli(key), 1.0, -1.0), state.turn_sign)
    turn_left = jnp.where(
        start, params.restless_turn_duration, jnp.maximum(state.turn_left - dt, 0)
    )
    restlessness = jnp.where(start, 0.0, restlessness)
    outer, inner = params.restless_turn[0], params.restless_turn[1]
    random_turn = max_speed * jnp.where(
        sign > 0, jnp.stack([inner, outer]), jnp.stack([outer, inner])
    )
    turning = turn_left > 0

    command = jnp.where(
        dorsal, fap, jnp.where(turning, random_turn, jnp.where(ventral, orienting, 0.0))
    )
    mode = jnp.where(
        dorsal,
        int(MotorMode.FIXED_ACTION),
        jnp.where(
            turning,
            int(MotorMode.RANDOM_TURN),
            jnp.where(ventral, int(MotorMode.ORIENTING), int(MotorMode.STOPPED)),
        ),
    )
    return command, MotorState(restlessness, turn_left, sign, fap_left, which), clean, mode


# --------------------------------------------------------------------------------- the area
T = ("time",)
_MODES = ", ".join(f"{m.value}: {m.label}" for m in MotorMode)


@dataclasses.dataclass(frozen=True)
class Motor(Area):
    """Motor processing: what the basal ganglia select (dis-inhibition of their output nuclei
    below ``disinhibition`` times the resting level) turned into wheel speeds; restlessness and
    random turns on indecision."""

    name: str = "motor"
    records: tuple = (
        Variable("wheels", T + ("wheel",), "rad/s", "wheel speed commands", "float32",
                 "brain.wheels", "always"),
        Variable("mode", T, "", f"motor mode ({_MODES}; labels in attr mode_labels)", "int32",
                 "brain.mode", "always"),
        Variable("clean_selection", T, "", "exactly one action selected at the motor's "
                 "threshold (motor.disinhibition x rest; the paper's read-outs: "
                 "plus_maze.selection)", "bool", "brain.clean_selection", "always"),
        Variable("closely_fought", T, "", "the runner-up ventral channel below "
                 "motor.closely_fought x rest (a loosened definition; the paper's: "
                 "plus_maze.selection)", "bool", "brain.closely_fought", "always"),
        Variable("dorsal_selected", T + ("dorsal_channel",), "", "dis-inhibited dorsal channels",
                 "bool", "brain.dorsal_selected"),
        Variable("ventral_selected", T + ("sector",), "", "dis-inhibited orienting sectors",
                 "bool", "brain.ventral_selected"),
        Variable("restlessness", T, "s", "accumulated indecision", "float32",
                 "brain.restlessness"),
    )  # fmt: skip
    noisy: bool = True
    params = MotorParams


@register(Motor)
class MotorStep(AreaStep):
    """Selection from the output nuclei, the orienting command and the wheels, after the
    circuit."""

    def initial_state(self) -> MotorState:
        """Calm: no restlessness, nothing under way."""
        return calm()

    def act(self, params, state, signals, lesioned, key):
        """Selection is dis-inhibition of the output nuclei; the orienting command from the
        stimuli released by the ventral loop; the wheels."""
        p, stim, robot = params["motor"], signals["stimuli"], self.robot
        gpi_d, gpi_v = signals["dorsal.gpi"], signals["ventral.gpi"]
        rest_d, rest_v = signals["rest_dorsal"], signals["rest_ventral"]
        theta_d = p.disinhibition * rest_d
        theta_v = p.disinhibition * rest_v
        dorsal_selected = gpi_d < theta_d
        ventral_selected = (gpi_v < theta_v)[:-1]
        release = jnp.clip((theta_v - gpi_v) / theta_v, 0.0, 1.0)[:-1]
        runner_up = argsort(-signals["ventral_salience"])[1]
        closely_fought = gpi_v[runner_up] < p.closely_fought * rest_v[runner_up]
        stim_release = release[sector_of(stim.direction)] * stim.visible
        values, innate = signals["values"], signals["innate"]
        orienting = orienting_command(p, stim.direction, signals["perceived"],
                                      stim_release * (values + innate > 0), robot)  # fmt: skip
        wheels, state, clean, mode = act(p, state, dorsal_selected, ventral_selected, orienting,
                                         self.config.control_dt, key, robot.max_wheel_speed)  # fmt: skip
        return state, {
            "wheels": wheels,
            "mode": mode,
            "clean_selection": clean,
            "closely_fought": closely_fought,
            "dorsal_selected": dorsal_selected,
            "ventral_selected": ventral_selected,
            "restlessness": state.restlessness,
        }
