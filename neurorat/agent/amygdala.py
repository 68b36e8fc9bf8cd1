"""Amygdala: values associated with stimuli and with hippocampal places (Koene et al., 2.1).

- Stimulus values: lit lights carry a pre-conditioned value (the paper's setup, sec. 4).
- Place values: whenever reward arrives, the active place cells become associated with it,
  with a strength set by the size of the reward (``value = reward / reward_max``, kept at the
  largest value seen: repeated rewards of the same size do not inflate it).
- The value of a stimulus seen from afar is its stimulus value plus the value of the place it is
  recognised as belonging to (hippocampal distal recognition), and is assigned to the
  egocentric direction in which the stimulus is perceived.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp

from neurorat._pytree import pytree_dataclass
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
        0.8, low=0.0, doc="value added by a place associated with the largest reward",
        source="our choice",
    )  # fmt: skip
    reward_max: float = field(
        7.0, positive=True, doc="reward that gives full place-value association",
        source="the paper's largest reward, 7 (Koene et al. sec. 4)",
    )  # fmt: skip


@pytree_dataclass
class AmygdalaState:
    """Place-value association weights (N,) from the place cells."""

    place_value: jax.Array


def naive_amygdala(capacity: int) -> AmygdalaState:
    """No place value learnt yet (only the pre-conditioned light value)."""
    return AmygdalaState(place_value=jnp.zeros(capacity))


def learn(params: AmygdalaParams, state: AmygdalaState, reward, place_cells) -> AmygdalaState:
    """Associate the active places with a reward of size ``reward`` (no-op without reward)."""
    strength = jnp.clip(reward / params.reward_max, 0.0, 1.0)
    peak = jnp.maximum(jnp.max(place_cells), 1e-6)
    active = place_cells >= 0.5 * peak  # the places active here, not every faint match
    candidate = jnp.where(active, strength * place_cells / peak, 0.0)
    value = jnp.where(reward > 0, jnp.maximum(state.place_value, candidate), state.place_value)
    return AmygdalaState(place_value=value)


def stimulus_values(params: AmygdalaParams, state: AmygdalaState, stim, recognition, gain):
    """Value (5,) of each visible stimulus: pre-conditioned light value plus the value of the
    place it is best recognised at (max over places of recognition x place value;
    ``recognition`` (5, N), scaled by the hippocampal output ``gain``: a silenced hippocampus
    recognises nothing)."""
    place = gain * params.place_gain * jnp.max(recognition * state.place_value[None, :], axis=-1)
    base = jnp.full(stim.lit.shape, params.lit_value).at[-1].set(params.centre_value)
    lit = stim.visible & stim.lit
    return jnp.where(lit, base + place.at[-1].set(0.0), 0.0)
