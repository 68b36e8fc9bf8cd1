"""Sensory processing: modality signals turned into saliences on one normalised range [0, 1].

The only constraint (Koene et al., sec. 2.1) is that no output carries information a rat could
not have: no true position, no panel identity. Vision reports unlabeled goal panels (direction,
size, lit) and the labeled maze centre and landmarks; touch a 3-element salience (left, right,
front); kinesthesia an estimate of position by path integration; reward the change in battery
charge.
"""

from __future__ import annotations

import dataclasses
import math

import jax
import jax.numpy as jnp

from neurorat._core.modules import pytree_dataclass
from neurorat.models.rat.area import Area, AreaStep, register
from neurorat.parameters import field, parameter_set
from neurorat.populations import LeakyIntegrator, Ramp
from neurorat.recordings.schema import Variable

N_SECTORS = 8
#: The ventral basal ganglia's eight egocentric direction sectors, counter-clockwise from ahead
#: (Koene et al., sec. 2.1: forward, forward-right, right, ... forward-left).
SECTORS = (
    "forward",
    "forward-left",
    "left",
    "backward-left",
    "backward",
    "backward-right",
    "right",
    "forward-right",
)
#: In-maze stimuli: the four (unlabeled) goal panels, then the (labeled) centre lamp.
N_STIMULI = 5
CENTRE = 4


@pytree_dataclass
class Stimuli:
    """Visible in-maze objects: 4 unlabeled goal panels then the centre lamp (5,) each."""

    direction: jax.Array
    size: jax.Array
    visible: jax.Array
    lit: jax.Array


_OPEN = "our choice: Koene et al. (sec. 2.1) leave the salience normalisation open"


@parameter_set
class SensoryParams:
    """Gains of the salience normalisation (the paper leaves them open; documented choices).

    ``size_reference``: apparent size (rad) at which visual salience saturates at 1 (a panel
    0.20 m wide seen from 0.4 m). ``panel_innate`` / ``centre_innate``: innate attractiveness of a
    lit panel / the lit centre lamp to the orienting system (light seeking), before any value.
    ``size_weight``: how much of that attractiveness grows with apparent size (nearer is more
    salient). ``frontal_bias``: how much less salient a stimulus straight behind is than one
    straight ahead (linear in angle; the orienting system favours what is in front, so the
    exploration order follows the starting orientation). ``reward_scale``: battery change that
    saturates the taste salience. ``odometry_noise``: relative noise of the wheel and gyro
    readings (drift for the hippocampus to correct).
    """

    size_reference: float = field(
        0.5, low=0.01, high=math.pi, units="rad",
        doc="apparent size at which visual salience saturates at 1 (a 0.20 m panel at 0.4 m); "
        "an apparent size is at most pi",
        source=_OPEN,
    )  # fmt: skip
    panel_innate: float = field(
        0.45, low=0.0, high=1.0, doc="innate (light-seeking) salience of a lit goal panel",
        source=_OPEN,
    )  # fmt: skip
    centre_innate: float = field(
        0.5, low=0.0, high=1.0, doc="innate salience of the lit centre lamp", source=_OPEN
    )
    size_weight: float = field(
        0.3, low=0.0, high=1.0, doc="part of the innate salience that grows with apparent size",
        source=_OPEN,
    )  # fmt: skip
    frontal_bias: float = field(
        0.5, low=0.0, high=1.0,
        doc="how much less salient a stimulus straight behind is than one straight ahead",
        source=_OPEN,
    )  # fmt: skip
    reward_scale: float = field(
        1.0, low=0.01, high=100.0, source=_OPEN,
        doc="battery change that saturates the taste salience (the rewards are 1 to 7)",
    )  # fmt: skip
    odometry_noise: float = field(
        0.02, low=0.0, high=1.0,
        doc="relative noise of the wheel and gyro readings (path-integration drift; 1: a noise "
        "as large as the reading)",
        source=_OPEN,
    )  # fmt: skip


def stimuli(vision) -> Stimuli:
    """The in-maze stimuli from a `Vision` reading (the centre lamp is always lit)."""
    return Stimuli(
        direction=jnp.concatenate([vision.panel_direction, vision.centre_direction[None]]),
        size=jnp.concatenate([vision.panel_size, vision.centre_size[None]]),
        visible=jnp.concatenate([vision.panel_visible, vision.centre_visible[None]]),
        lit=jnp.concatenate([vision.panel_lit, vision.centre_visible[None]]),
    )


def visual_salience(params: SensoryParams, size: jax.Array) -> jax.Array:
    """Normalised visual salience in [0, 1] from apparent size (the 'number of pixels')."""
    return jnp.clip(size / params.size_reference, 0.0, 1.0)


def innate_salience(params: SensoryParams, stim: Stimuli, on_centre: jax.Array) -> jax.Array:
    """Innate light-seeking salience (5,) of each lit, visible stimulus.

    The centre lamp is not attractive while the rat stands on the centre floor sensor (it has
    arrived there)."""
    centre = jnp.arange(N_STIMULI) == CENTRE  # selects, not scatters (one-kernel loops)
    base = jnp.where(centre, params.centre_innate, params.panel_innate)
    grow = 1.0 - params.size_weight + params.size_weight * visual_salience(params, stim.size)
    seen = stim.visible & stim.lit & ~(centre & on_centre)
    return jnp.where(seen, base * grow * frontal_weight(params, stim.direction), 0.0)


def frontal_weight(params: SensoryParams, direction: jax.Array) -> jax.Array:
    """Salience weight of a stimulus at egocentric ``direction``: 1 ahead, falling linearly to
    ``1 - frontal_bias`` behind."""
    return 1.0 - params.frontal_bias * jnp.abs(direction) / math.pi


def sector_of(direction: jax.Array) -> jax.Array:
    """Index of the 45-degree sector (0 = ahead, counter-clockwise) holding each direction."""
    width = 2 * math.pi / N_SECTORS
    return jnp.mod(jnp.round(direction / width), N_SECTORS).astype(jnp.int32)


def pool_sectors(direction: jax.Array, value: jax.Array) -> jax.Array:
    """Max-pool values (n,) into the 8 direction sectors (Koene et al.: 'pooled using the max
    operator'); empty sectors are 0."""
    onehot = sector_of(direction)[:, None] == jnp.arange(N_SECTORS)[None, :]
    return jnp.max(jnp.where(onehot, value[:, None], 0.0), axis=0)


def touch_salience(whiskers: jax.Array) -> jax.Array:
    """Whisker deflection (left, right, front) already lies in [0, 1]."""
    return jnp.clip(whiskers, 0.0, 1.0)


def reward_salience(params: SensoryParams, reward: jax.Array) -> jax.Array:
    """Taste salience in [0, 1] from the change in battery charge this step."""
    return jnp.clip(reward / params.reward_scale, 0.0, 1.0)


# --------------------------------------------------------------------------- path integration
@pytree_dataclass
class PathIntegration:
    """Kinesthetic estimate of the rat's place: position (2,) in metres and heading (rad) in a
    frame whose 0-degree direction is the bisector of the two landmarks seen at the start,
    whose origin is the starting place; ``aligned`` once the landmarks have been located."""

    position: jax.Array
    heading: jax.Array
    aligned: jax.Array


def start_path_integration() -> PathIntegration:
    """At the start: at the origin, heading unknown (0) until the landmarks are located."""
    return PathIntegration(jnp.zeros(2), jnp.zeros(()), jnp.zeros((), bool))


def integrate_path(
    params: SensoryParams,
    pi: PathIntegration,
    odometry: jax.Array,
    gyro: jax.Array,
    dt: float,
    wheel_radius: float,
    key: jax.Array,
) -> PathIntegration:
    """Sum the orientation and position changes of one step (Koene et al., sec. 2.1), with
    relative noise ``odometry_noise`` on each reading."""
    noise = 1.0 + params.odometry_noise * jax.random.normal(key, (2,))
    distance = wheel_radius * jnp.mean(odometry) * noise[0]
    turn = gyro * dt * noise[1]
    mid = pi.heading + turn / 2
    position = pi.position + distance * jnp.stack([jnp.cos(mid), jnp.sin(mid)])
    return PathIntegration(position, _wrap(pi.heading + turn), pi.aligned)


def align_to_landmarks(pi: PathIntegration, vision) -> PathIntegration:
    """The first time both landmarks are seen, turn the frame so that the direction between
    them (the bisector of their egocentric directions) is 0 degrees."""
    both = jnp.all(vision.landmark_visible)
    d = vision.landmark_direction
    bisector = jnp.arctan2(jnp.sum(jnp.sin(d)), jnp.sum(jnp.cos(d)))
    now = both & ~pi.aligned
    heading = jnp.where(now, _wrap(-bisector), pi.heading)
    return PathIntegration(pi.position, heading, pi.aligned | both)


def _wrap(angle):
    return jnp.arctan2(jnp.sin(angle), jnp.cos(angle))


# --------------------------------------------------------------------------------- the area
WHISKERS = ("left", "right", "front")
"""The whisker groups, in the order of the touch salience."""

T = ("time",)


@dataclasses.dataclass(frozen=True)
class Sensory(Area):
    """Sensory processing: touch, taste and vision relays of the circuit, and the saliences
    that drive them (the area's parameters: :class:`SensoryParams`)."""

    name: str = "sensory"
    records: tuple = (
        Variable("reward_sensed", T, "1", "the change in battery charge the brain sensed",
                 "float32", "brain.reward_sensed"),
        Variable("landmark_occluded", T, "", "a landmark is hidden behind a wall", "bool",
                 "brain.landmark_occluded", "always"),
    )  # fmt: skip
    params = SensoryParams


@register(Sensory)
class SensoryStep(AreaStep):
    """The sensory relays (``touch``, ``taste``, ``vision``) and their inputs; each step, the
    stimuli in view, the reward sensed (the change in battery charge) and the saliences."""

    def circuit(self, c) -> None:
        """Inputs ``whiskers``, ``reward``, ``visual_salience``; relays ``touch``, ``taste``
        (lingering ~0.5 s after a reward: the feeding impulse that holds the rat at the food)
        and ``vision``."""
        c.add_input("whiskers", 3, dim="whisker", coords=WHISKERS)
        c.add_input("reward", 1, dim="taste_unit")
        c.add_input("visual_salience", N_SECTORS, dim="sector", coords=SECTORS)
        c.add_population("touch", relay(3), area="sensory", dim="whisker")
        c.add_population("taste", relay(1, tau=0.5), area="sensory", dim="taste_unit")
        c.add_population("vision", relay(N_SECTORS), area="sensory", dim="sector")
        c.connect("whiskers", "touch", 1.0)
        c.connect("reward", "taste", 10.0)
        c.connect("visual_salience", "vision", 1.0)

    def initial_state(self):
        """The last battery reading (to sense its change): none yet."""
        return jnp.zeros(())

    def sense(self, params, battery, signals, lesioned, key):
        """The stimuli in view, their perceived size and innate salience, the reward sensed,
        and the relays' inputs."""
        obs, p = signals["obs"], params["sensory"]
        vision = obs.vision
        stim = stimuli(vision)
        reward = obs.battery - battery
        innate = innate_salience(p, stim, obs.centre_floor)
        return obs.battery, {
            "stimuli": stim,
            "reward_sensed": reward,
            "perceived": visual_salience(p, stim.size),
            "innate": innate,
            "landmark_occluded": ~jnp.all(vision.landmark_visible),
            "whiskers": touch_salience(obs.whiskers),
            "reward": reward_salience(p, reward)[None],
            "visual_salience": pool_sectors(stim.direction, innate),
        }


def relay(n: int, tau: float = 0.01) -> LeakyIntegrator:
    """A fast relay population (``tau`` 10 ms: it settles within one control step), output
    clipped to [0, 1]."""
    return LeakyIntegrator(n, tau=tau, output=Ramp(0.0, 1.0))
