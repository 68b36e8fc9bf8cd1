"""Amygdala: values associated with stimuli and with hippocampal places (Koene et al., 2.1).

- Stimulus values: lit lights carry a pre-conditioned value (the paper's setup, sec. 4):
  ``lit_value`` / ``centre_value``, and the share ``preconditioned_light`` of the light-seeking
  salience (by default 0: light seeking is an innate salience of the sensory pathway; 1: the
  paper's "strong value for lit objects", held in the amygdala, so an amygdala lesion removes
  it).
- Place values: whenever reward arrives, the active place cells become associated with it,
  with a strength set by the size of the reward (``value = reward / reward_max``, kept at the
  largest value seen: repeated rewards of the same size do not inflate it). The association is
  the plastic projection ``place_cells->amygdala`` of the brain's circuit (:data:`PLACE_VALUE`,
  rule :func:`association_rule`): its weights live in the circuit state, and it can be
  lesioned, its learning switched off in a window, and its weights recorded.
- The value of a stimulus seen from afar is its stimulus value plus the value of the place it is
  recognised as belonging to (hippocampal distal recognition), and is assigned to the
  egocentric direction in which the stimulus is perceived.
"""

from __future__ import annotations

import dataclasses

import jax.numpy as jnp
import numpy as np

from neurorat.circuits.plasticity.reward_max import RewardMax
from neurorat.models.rat.area import Area, AreaStep, Gate, register
from neurorat.models.rat.sensory import N_SECTORS, pool_sectors, relay
from neurorat.parameters import field, parameter_set
from neurorat.recordings.schema import Variable


@parameter_set
class AmygdalaParams:
    """``lit_value``: pre-conditioned value of a lit goal light; ``centre_value``: of the lit
    centre lamp; ``place_gain``: value added by a place associated with the largest reward;
    ``reward_max``: reward magnitude that gives full association (the paper's largest, 7)."""

    lit_value: float = field(
        0.05, low=0.0, high=10.0, doc="pre-conditioned value of a lit goal light",
        source="Koene et al. sec. 4 (lit lights carry a pre-conditioned value); level our choice",
    )  # fmt: skip
    centre_value: float = field(
        0.05, low=0.0, high=10.0, doc="pre-conditioned value of the lit centre lamp",
        source="our choice",
    )  # fmt: skip
    place_gain: float = field(
        1.0, low=0.0, high=10.0, doc="value added by a place associated with the largest reward",
        source="our choice (tuned on seeds 0-99)",
    )  # fmt: skip
    reward_max: float = field(
        7.0, low=0.1, high=100.0, doc="reward that gives full place-value association",
        source="the paper's largest reward, 7 (Koene et al. sec. 4)",
    )  # fmt: skip
    preconditioned_light: float = field(
        0.0, low=0.0, high=1.0,
        doc="share of the light-seeking salience of lit objects (sensory.panel_innate, "
        "sensory.centre_innate) held in the amygdala as their pre-conditioned value, so that an "
        "amygdala lesion removes it (1: the paper's form; 0: all innate in the sensory pathway)",
        source="Koene et al. sec. 4: 'the Amygdala module was pre-coded with a strong value for "
        "lit objects'; the default is ours (docs/replication.md, mechanisms)",
    )  # fmt: skip


PLACE_VALUE = "place_cells->amygdala"
"""The plastic projection carrying the place-value association (its weights, one row over the
place cells, are the value learnt for each place)."""


def association_rule() -> RewardMax:
    """The place-value learning rule: a reward-gated maximum over the active place cells (output
    at least half the peak), :class:`~neurorat.circuits.plasticity.RewardMax`."""
    return RewardMax(active_fraction=0.5)


def reward_strength(params: AmygdalaParams, reward):
    """The rule's third factor: the reward sensed this step (as the amygdala senses it: a
    silenced amygdala senses, and learns, nothing), in units of ``reward_max``."""
    return reward / params.reward_max


def preconditioned_light(params: AmygdalaParams, innate):
    """The light-seeking salience of the stimuli (5,) split in two: what stays an innate
    salience of the sensory pathway, and what the amygdala holds as the lit objects'
    pre-conditioned value (``preconditioned_light`` of it; an amygdala lesion silences this
    part). With the default share 0 the first is ``innate`` exactly and the second zero."""
    held = params.preconditioned_light * innate
    return innate - held, held


def stimulus_values(params: AmygdalaParams, place_value, stim, recognition, perceived=1.0):
    """Value (5,) of each visible stimulus: pre-conditioned light value plus the value of the
    place it is best recognised at (``place_gain`` times the max over places of recognition x
    place value; ``place_value`` (N,): the weights of :data:`PLACE_VALUE` as the amygdala reads
    them, lesion gain applied; ``recognition`` (5, N)), times how strongly the stimulus is
    perceived (``perceived`` (5,) in [0, 1]: its normalised visual salience, the 'number of
    pixels'), so a panel seen only as a sliver past a corner carries little of its value. In
    the brain ``place_gain`` is the weight of the hippocampus's contribution, scaled by the
    place cells' gain (a silenced hippocampus recognises nothing)."""
    place = params.place_gain * jnp.max(recognition * place_value[None, :], axis=-1)
    centre = jnp.arange(stim.lit.shape[-1]) == stim.lit.shape[-1] - 1  # selects, not scatters
    base = jnp.where(centre, params.centre_value, params.lit_value)
    lit = stim.visible & stim.lit
    return jnp.where(lit, (base + jnp.where(centre, 0.0, place)) * perceived, 0.0)


# --------------------------------------------------------------------------------- the area
T = ("time",)


@dataclasses.dataclass(frozen=True)
class Amygdala(Area):
    """Values of the stimuli in view and of places: the populations ``amygdala`` (values by
    direction sector) and ``place_reward`` (the value of the place the rat is at), and the
    plastic projection :data:`PLACE_VALUE`. The place cells carry the hippocampus's
    contribution (their gain scales ``place_gain``); the reward the amygdala senses is scaled by
    its own gain (a silenced amygdala learns nothing)."""

    name: str = "amygdala"
    gates: tuple = (
        Gate("param", "place_gain", "place_cells"),
        Gate("in", "reward_sensed", "amygdala"),
    )
    records: tuple = (
        Variable("learnt_place_value", T + ("cell",), "1",
                 "the weights of the plastic projection place_cells->amygdala after the step "
                 "(the value learnt for each place so far)", "float32",
                 "brain.learnt_place_value"),
        Variable("place_value", ("cell",), "1", "the value the amygdala associated with each "
                 "place: the learnt weights of the plastic projection place_cells->amygdala at "
                 "the end of the run", "float32", "final.place_value", "always"),
    )  # fmt: skip
    params = AmygdalaParams


@register(Amygdala)
class AmygdalaStep(AreaStep):
    """The amygdala's populations and the place-value association; the values of the stimuli
    in view before the circuit, the reward strength for the learning phase."""

    learning_inputs = ("reward_size",)

    def circuit(self, c) -> None:
        """Inputs ``value`` (by sector) and ``reward_size`` (the learning rule's third factor);
        populations ``amygdala`` and ``place_reward``; the place-value association
        :data:`PLACE_VALUE` (Koene et al. 2.1), learnt from reward."""
        n = self.config.capacity
        c.add_input("value", N_SECTORS, dim="sector")
        c.add_input("reward_size", 1, dim="value_unit")
        c.add_population("amygdala", relay(N_SECTORS), area="amygdala", dim="sector")
        c.add_population("place_reward", relay(1), area="amygdala", dim="value_unit")
        c.connect("value", "amygdala", 1.0)
        c.connect("place_cells", "place_reward", pattern=np.zeros((1, n)), name=PLACE_VALUE,
                  rule=association_rule(), modulator="reward_size")  # fmt: skip

    def sense(self, params, state, signals, lesioned, key):
        """The values of the stimuli in view (from the learnt place values as the lesioned
        projection carries them), pooled into sectors, and the reward strength."""
        p, stim = params["amygdala"], signals["stimuli"]
        place_value = lesioned.weights(PLACE_VALUE)[..., 0, :]
        values = stimulus_values(p, place_value, stim, signals["recognition"],
                                 signals["perceived"])  # fmt: skip
        # the share of light seeking held here as the lit objects' pre-conditioned value
        # (amygdala.preconditioned_light; 0: all of it innate in the sensory pathway)
        innate, held = preconditioned_light(p, signals["innate"])
        values = values + held
        return state, {
            "values": values,
            "innate": innate,
            "visual_salience": pool_sectors(stim.direction, innate),
            "value": pool_sectors(stim.direction, values),
            "reward_size": reward_strength(p, signals["reward_sensed"])[None],
        }

    def act(self, params, state, signals, lesioned, key):
        """The place values learnt so far (recorded)."""
        return state, {"learnt_place_value": lesioned.memory(PLACE_VALUE)[..., 0, :]}
