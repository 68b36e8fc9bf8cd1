"""Parahippocampus: egocentric directions turned into orientation-independent visual angles.

Koene et al. (sec. 2.1): "The output from parahippocampus is a vector specifying the visual angles
between the external landmarks and each visual object in the maze." Two codes are produced:

- ``stimulus_code`` (5, 4): for each in-maze stimulus, the angles from it to each landmark as
  (cos, sin) pairs -- the same whatever way the rat faces; valid when the stimulus and both
  landmarks are seen. This is the paper's code, object by object; distal place recognition reads
  it.
- ``place_code``: the configuration seen from the rat's own place, the input of the place cells,
  in one of two forms (:data:`PLACE_CODES`, the brain's static ``brain.place_code``):

  * ``"landmarks"`` (the default): **not** the paper's code. The visual angle between the two
    landmarks (cos, sin) and their apparent sizes (which fall with distance), 4 numbers; the
    in-maze objects play no part in it.
  * ``"objects"``: the paper's code. The visual angles between each landmark and each visual
    object in the maze, as (cos, sin) pairs: the centre lamp (labelled: its 4 numbers first),
    then the goal panels, which are unlabeled, in an order that does not depend on the rat's
    heading (counter-clockwise from the first landmark); an object not seen gives zeros. 20
    numbers, scaled by ``object_gain``.

  Either is valid only when both landmarks are seen: a landmark hidden behind a wall makes
  visual place recognition impossible at that step (the paper's 'landmark occluded' steps).
"""

from __future__ import annotations

import dataclasses
import math

import jax
import jax.numpy as jnp

from neurorat._core.sorting import argsort
from neurorat.models.rat.area import Area, AreaStep, register
from neurorat.parameters import field, parameter_set

PLACE_CODES = {"landmarks": 4, "objects": 20}
"""The forms of the place code and their sizes (see the module docstring)."""


@parameter_set
class ParahippocampalParams:
    """``size_gain``: weight of landmark apparent size (rad) against the angle code in the place
    configuration (10: a 0.1 rad landmark counts as much as 1 rad of separation; the
    ``"landmarks"`` code only). ``object_gain``: scale of the ``"objects"`` code (the place
    cells' tuning width is in its units)."""

    size_gain: float = field(
        10.0, low=0.0, high=100.0, units="1/rad",
        doc="weight of landmark apparent size against the angle code in the place configuration "
        "(brain.place_code='landmarks')",
        source="our choice: a 0.1 rad landmark counts as much as 1 rad of separation",
    )  # fmt: skip
    object_gain: float = field(
        0.3, low=0.001, high=100.0,
        doc="scale of the landmark-object angle code (brain.place_code='objects'), against the "
        "place cells' tuning width",
        source="our choice (development seeds 0-7): at 1.0 the map fills all 128 place-cell "
        "slots, at 0.3 it holds 79-97 cells",
    )  # fmt: skip


def stimulus_code(vision, directions: jax.Array, visible: jax.Array):
    """Landmark-relative angle code (n, 4) of stimuli at egocentric ``directions`` (n,), and
    whether each is valid (n,)."""
    rel = vision.landmark_direction[None, :] - directions[:, None]  # (n, 2)
    code = jnp.concatenate([jnp.cos(rel), jnp.sin(rel)], axis=-1)
    valid = visible & jnp.all(vision.landmark_visible)
    return code, valid


def place_code(params: ParahippocampalParams, vision, form: str = "landmarks"):
    """Orientation-independent configuration seen from here (``PLACE_CODES[form]`` numbers) and
    whether it is valid (both landmarks seen); ``form`` is static (see the module docstring)."""
    if form == "objects":
        return object_code(params, vision)
    if form != "landmarks":
        raise ValueError(f"place code form {form!r}: expected one of {tuple(PLACE_CODES)}")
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


def object_code(params: ParahippocampalParams, vision):
    """The paper's place code (20,): the (cos, sin) of the visual angle between each landmark and
    each visual object in the maze (:func:`stimulus_code` of the lamp, then of the panels
    counter-clockwise from the first landmark; zeros for an object not seen), times
    ``object_gain``; valid when both landmarks are seen."""
    lamp, lamp_valid = stimulus_code(
        vision, vision.centre_direction[None], vision.centre_visible[None]
    )
    panels, panel_valid = stimulus_code(vision, vision.panel_direction, vision.panel_visible)
    # the panels are unlabeled: order them by their angle counter-clockwise from landmark 1,
    # which does not depend on the rat's heading; the unseen ones last
    angle = jnp.mod(vision.panel_direction - vision.landmark_direction[0], 2 * math.pi)
    order = argsort(jnp.where(panel_valid, angle, jnp.inf))
    panels, panel_valid = panels[order], panel_valid[order]
    code = jnp.concatenate(
        [
            jnp.where(lamp_valid[:, None], lamp, 0.0).reshape(-1),
            jnp.where(panel_valid[:, None], panels, 0.0).reshape(-1),
        ]
    )
    return params.object_gain * code, jnp.all(vision.landmark_visible)


# --------------------------------------------------------------------------------- the area
@dataclasses.dataclass(frozen=True)
class Parahippocampus(Area):
    """The parahippocampal codes, computed from vision (Koene et al. 2.1): the circuit inputs
    ``place_configuration`` (the configuration seen from here, in the form
    ``brain.place_code`` chooses) and ``stimulus_ahead`` (the landmark code of the stimulus the
    rat stands at; set by the hippocampus for the learning phase)."""

    name: str = "parahippocampus"
    params = ParahippocampalParams


@register(Parahippocampus)
class ParahippocampusStep(AreaStep):
    """The place configuration and the stimuli's landmark codes, each step."""

    def circuit(self, c) -> None:
        """The inputs ``place_configuration`` (its size that of the place code's form) and
        ``stimulus_ahead`` (area parahippocampus)."""
        size = PLACE_CODES[self.config.place_code]
        c.add_input("place_configuration", size, dim="configuration", area="parahippocampus")
        c.add_input("stimulus_ahead", 4, dim="code", area="parahippocampus")

    def sense(self, params, state, signals, lesioned, key):
        """The place configuration (zero where a landmark is hidden) and the codes of the
        stimuli in view."""
        vision, stim = signals["obs"].vision, signals["stimuli"]
        code, valid = place_code(params["parahippocampus"], vision, self.config.place_code)
        codes, code_valid = stimulus_code(vision, stim.direction, stim.visible)
        return state, {
            "place_valid": valid,
            "stimulus_codes": codes,
            "stimulus_codes_valid": code_valid,
            "place_configuration": jnp.where(valid, code, 0.0),
        }
