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

import jax
import jax.numpy as jnp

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
