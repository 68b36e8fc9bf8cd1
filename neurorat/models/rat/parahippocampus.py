"""Parahippocampus: egocentric directions turned into orientation-independent visual angles.

Koene et al. (sec. 2.1): "The output from parahippocampus is a vector specifying the visual angles
between the external landmarks and each visual object in the maze." Two codes are produced:

- ``stimulus_code`` (5, 4): for each in-maze stimulus, the angles from it to each landmark as
  (cos, sin) pairs -- the same whatever way the rat faces; valid when the stimulus and both
  landmarks are seen;
- ``place_code`` (4,): the configuration seen from the rat's own place -- the visual angle between
  the two landmarks (cos, sin) and their apparent sizes (which fall with distance) -- valid when
  both landmarks are seen. A landmark hidden behind a wall makes visual place recognition
  impossible at that step (the paper's 'landmark occluded' steps).
"""

from __future__ import annotations

import dataclasses

import jax
import jax.numpy as jnp

from neurorat.models.rat.area import Area, AreaStep, register
from neurorat.parameters import field, parameter_set


@parameter_set
class ParahippocampalParams:
    """``size_gain``: weight of landmark apparent size (rad) against the angle code in the place
    configuration (10: a 0.1 rad landmark counts as much as 1 rad of separation)."""

    size_gain: float = field(
        10.0, low=0.0, units="1/rad",
        doc="weight of landmark apparent size against the angle code in the place configuration",
        source="our choice: a 0.1 rad landmark counts as much as 1 rad of separation",
    )  # fmt: skip


def stimulus_code(vision, directions: jax.Array, visible: jax.Array):
    """Landmark-relative angle code (n, 4) of stimuli at egocentric ``directions`` (n,), and
    whether each is valid (n,)."""
    rel = vision.landmark_direction[None, :] - directions[:, None]  # (n, 2)
    code = jnp.concatenate([jnp.cos(rel), jnp.sin(rel)], axis=-1)
    valid = visible & jnp.all(vision.landmark_visible)
    return code, valid


def place_code(params: ParahippocampalParams, vision):
    """Orientation-independent configuration (4,) of the two landmarks seen from here."""
    d = vision.landmark_direction
    separation = d[0] - d[1]
    code = jnp.stack(
        [
            jnp.cos(separation),
            jnp.sin(separation),
            params.size_gain * vision.landmark_size[0],
            params.size_gain * vision.landmark_size[1],
        ]
    )
    return code, jnp.all(vision.landmark_visible)


# --------------------------------------------------------------------------------- the area
@dataclasses.dataclass(frozen=True)
class Parahippocampus(Area):
    """The parahippocampal codes, computed from vision (Koene et al. 2.1): the circuit inputs
    ``place_configuration`` (the landmark configuration seen from here) and ``stimulus_ahead``
    (the landmark code of the stimulus the rat stands at; set by the hippocampus for the
    learning phase)."""

    name: str = "parahippocampus"
    params = ParahippocampalParams


@register(Parahippocampus)
class ParahippocampusStep(AreaStep):
    """The place configuration and the stimuli's landmark codes, each step."""

    def circuit(self, c) -> None:
        """The inputs ``place_configuration`` and ``stimulus_ahead`` (area parahippocampus)."""
        c.add_input("place_configuration", 4, dim="configuration", area="parahippocampus")
        c.add_input("stimulus_ahead", 4, dim="code", area="parahippocampus")

    def sense(self, params, state, signals, lesioned, key):
        """The place configuration (zero where a landmark is hidden) and the codes of the
        stimuli in view."""
        vision, stim = signals["obs"].vision, signals["stimuli"]
        code, valid = place_code(params["parahippocampus"], vision)
        codes, code_valid = stimulus_code(vision, stim.direction, stim.visible)
        return state, {
            "place_valid": valid,
            "stimulus_codes": codes,
            "stimulus_codes_valid": code_valid,
            "place_configuration": jnp.where(valid, code, 0.0),
        }
