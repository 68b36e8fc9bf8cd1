"""Amygdala: values associated with stimuli and with hippocampal places (Koene et al., 2.1).

- Stimulus values: lit lights carry a pre-conditioned value (the paper's setup, sec. 4).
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

import jax.numpy as jnp

from neurorat.circuits.plasticity.reward_max import RewardMax
from neurorat.parameters import field, parameter_set


@parameter_set
class AmygdalaParams:
    """``lit_value``: pre-conditioned value of a lit goal light; ``centre_value``: of the lit
    centre lamp; ``place_gain``: value added by a place associated with the largest reward;
    ``reward_max``: reward magnitude that gives full association (the paper's largest, 7)."""

    lit_value: float = field(
        0.05, low=0.0, doc="pre-conditioned value of a lit goal light",
        source="Koene et al. sec. 4 (lit lights carry a pre-conditioned value); level our choice",
    )  # fmt: skip
    centre_value: float = field(
        0.05, low=0.0, doc="pre-conditioned value of the lit centre lamp", source="our choice"
    )
    place_gain: float = field(
        1.0, low=0.0, doc="value added by a place associated with the largest reward",
        source="our choice (tuned on seeds 0-99)",
    )  # fmt: skip
    reward_max: float = field(
        7.0, positive=True, doc="reward that gives full place-value association",
        source="the paper's largest reward, 7 (Koene et al. sec. 4)",
    )  # fmt: skip


PLACE_VALUE = "place_cells->amygdala"
"""The plastic projection carrying the place-value association (its weights, one row over the
place cells, are the value learnt for each place)."""


def association_rule() -> RewardMax:
    """The place-value learning rule: a reward-gated maximum over the active place cells (output
    at least half the peak), :class:`~neurorat.circuits.plasticity.RewardMax`."""
    return RewardMax(active_fraction=0.5)


def reward_strength(params: AmygdalaParams, reward, gain):
    """The rule's third factor: the reward sensed this step times the amygdala's output ``gain``
    (a silenced amygdala learns nothing), in units of ``reward_max``."""
    return (reward * gain) / params.reward_max


def stimulus_values(params: AmygdalaParams, place_value, stim, recognition, gain, perceived=1.0):
    """Value (5,) of each visible stimulus: pre-conditioned light value plus the value of the
    place it is best recognised at (max over places of recognition x place value;
    ``place_value`` (N,): the weights of :data:`PLACE_VALUE` as the amygdala reads them,
    lesion gain applied; ``recognition`` (5, N), scaled by the hippocampal output ``gain``: a
    silenced hippocampus recognises nothing), times how strongly the stimulus is perceived
    (``perceived`` (5,) in [0, 1]: its normalised visual salience, the 'number of pixels'),
    so a panel seen only as a sliver past a corner carries little of its value."""
    place = gain * params.place_gain * jnp.max(recognition * place_value[None, :], axis=-1)
    centre = jnp.arange(stim.lit.shape[-1]) == stim.lit.shape[-1] - 1  # selects, not scatters
    base = jnp.where(centre, params.centre_value, params.lit_value)
    lit = stim.visible & stim.lit
    return jnp.where(lit, (base + jnp.where(centre, 0.0, place)) * perceived, 0.0)
