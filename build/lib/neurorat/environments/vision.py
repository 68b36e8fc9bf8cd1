"""Vision: egocentric direction, apparent size and visibility of the maze's coloured objects.

The paper's rat has two 160-degree eyes: a 320-degree field with a 40-degree blind area behind.
Its visual processing reports, per colour, the mean location and the number of pixels. Here each
object is sampled at `SAMPLES` points across its visible width (a disc's diameter perpendicular
to the line of sight, or a panel's width along its wall). A sample is seen when it lies in the
field of view and the sight line from the eye to the object's top clears every wall it crosses
(2.5-D occlusion: a wall at fraction ``t`` of the way blocks the sight line when
``eye_height + t * (top - eye_height) < wall_height``, so tall external landmarks are seen over
the walls except from close to a wall, while objects inside the maze are hidden by walls).

Per object:

- ``direction``: circular mean of the seen samples' egocentric bearings, radians, 0 = straight
  ahead, positive = to the left (counter-clockwise), in (-pi, pi]; 0 when not seen;
- ``size``: apparent angular size (radians) times the fraction of samples seen (the "number of
  pixels"); 0 when not seen;
- ``visible``: whether any sample is seen.

The eye is at the robot's centre (both eyes share one viewpoint; their fields abut ahead and
leave the blind area behind). Goal panels are unlabeled: `Vision` lists them sorted by direction
(right-behind first, counter-clockwise), unseen panels last, each with its ``lit`` flag, so their
order carries no information about which arm they belong to. Landmarks and the centre beacon
have fixed slots (labeled).
"""

from __future__ import annotations

import dataclasses
import math

import jax
import jax.numpy as jnp

from neurorat._kernels import argsort
from neurorat.environments.geometry import ray_segment_hits, wrap_angle
from neurorat.environments.maze import Maze, as_jax, panel_segments, wall_segments

#: Half of the 320-degree visual field (radians); beyond it is the 40-degree blind area.
HALF_FIELD = math.radians(160.0)
#: Sample points per object ("pixels" across its width).
SAMPLES = 7
#: Panels' tops are just below the wall top (they are painted on the end walls).
PANEL_TOP_FRACTION = 0.95


@jax.tree_util.register_dataclass
@dataclasses.dataclass(frozen=True)
class Vision:
    """What the eyes report (see the module docstring for the meaning of each field).

    Attributes:
        panel_direction, panel_size, panel_visible, panel_lit: (4,) unlabeled goal panels,
            sorted by direction, unseen last (unseen: direction 0, size 0, not lit).
        landmark_direction, landmark_size, landmark_visible: (2,) labeled external landmarks,
            in `Maze.landmarks` order.
        centre_direction, centre_size, centre_visible: () the labeled lamp above the centre.
    """

    panel_direction: jnp.ndarray
    panel_size: jnp.ndarray
    panel_visible: jnp.ndarray
    panel_lit: jnp.ndarray
    landmark_direction: jnp.ndarray
    landmark_size: jnp.ndarray
    landmark_visible: jnp.ndarray
    centre_direction: jnp.ndarray
    centre_size: jnp.ndarray
    centre_visible: jnp.ndarray


def _fractions() -> jnp.ndarray:
    """Sample offsets in (-1, 1): the midpoints of `SAMPLES` equal bins."""
    return (2 * jnp.arange(SAMPLES) + 1) / SAMPLES - 1


def disc_samples(eye: jnp.ndarray, centres: jnp.ndarray, radii: jnp.ndarray):
    """Sample points (O, K, 2) across discs as seen from `eye`, and their angular sizes (O,)."""
    offset = centres - eye
    dist = jnp.linalg.norm(offset, axis=-1)
    unit = offset / jnp.maximum(dist, 1e-9)[:, None]
    across = jnp.stack([-unit[:, 1], unit[:, 0]], axis=-1)
    points = centres[:, None] + _fractions()[None, :, None] * radii[:, None, None] * across[:, None]
    size = 2 * jnp.arcsin(jnp.clip(radii / jnp.maximum(dist, 1e-9), 0.0, 1.0))
    return points, size


def segment_samples(eye: jnp.ndarray, segments: jnp.ndarray):
    """Sample points (O, K, 2) along flat panels and their angular sizes (O,) from `eye`."""
    a, b = segments[:, 0], segments[:, 1]
    s = (_fractions() + 1) / 2
    points = a[:, None] + s[None, :, None] * (b - a)[:, None]
    bearing_a = jnp.arctan2(a[:, 1] - eye[1], a[:, 0] - eye[0])
    bearing_b = jnp.arctan2(b[:, 1] - eye[1], b[:, 0] - eye[0])
    return points, jnp.abs(wrap_angle(bearing_b - bearing_a))


def seen_samples(
    pose: jnp.ndarray,
    points: jnp.ndarray,
    tops: jnp.ndarray,
    walls: jnp.ndarray,
    eye_height: float,
    wall_height: float,
):
    """Egocentric bearings (O, K) of sample points and whether each is seen (O, K)."""
    eye, yaw = pose[:2], pose[2]
    delta = (points - eye).reshape(-1, 2)
    t, hit = ray_segment_hits(eye, delta, walls)  # (O*K, S)
    top = jnp.repeat(tops, points.shape[1])[:, None]
    sight_height = eye_height + t * (top - eye_height)
    blocked = hit & (t < 1 - 1e-4) & (sight_height < wall_height)
    unoccluded = ~jnp.any(blocked, axis=-1).reshape(points.shape[:2])
    bearing = wrap_angle(jnp.arctan2(delta[:, 1], delta[:, 0]) - yaw).reshape(points.shape[:2])
    return bearing, unoccluded & (jnp.abs(bearing) <= HALF_FIELD)


def summarise(bearing: jnp.ndarray, seen: jnp.ndarray, angular_size: jnp.ndarray):
    """Per-object (direction, size, visible) from sample bearings and visibility (O, K)."""
    weight = seen.astype(bearing.dtype)
    direction = jnp.arctan2(
        jnp.sum(weight * jnp.sin(bearing), -1), jnp.sum(weight * jnp.cos(bearing), -1)
    )
    visible = jnp.any(seen, axis=-1)
    direction = jnp.where(visible, wrap_angle(direction), 0.0)
    return direction, angular_size * jnp.mean(weight, axis=-1), visible


def look(maze: Maze, pose: jnp.ndarray, lit: jnp.ndarray) -> Vision:
    """What the rat at `pose` (x, y, yaw) sees in `maze` with end-panel lights `lit` (4,)."""
    eye = pose[:2]
    walls = as_jax(wall_segments(maze))
    eye_h, wall_h = maze.robot.eye_height, maze.wall_height

    panel_points, panel_extent = segment_samples(eye, as_jax(panel_segments(maze)))
    round_centres = as_jax([(0.0, 0.0), *(lm.position for lm in maze.landmarks)])
    round_radii = as_jax([maze.beacon_radius, *(lm.radius for lm in maze.landmarks)])
    round_points, round_extent = disc_samples(eye, round_centres, round_radii)

    points = jnp.concatenate([panel_points, round_points])
    extent = jnp.concatenate([panel_extent, round_extent])
    tops = as_jax(
        [maze.wall_height * PANEL_TOP_FRACTION] * 4
        + [maze.beacon_top]
        + [lm.height for lm in maze.landmarks]
    )
    bearing, seen = seen_samples(pose, points, tops, walls, eye_h, wall_h)
    direction, size, visible = summarise(bearing, seen, extent)

    p_dir, p_size, p_vis = direction[:4], size[:4], visible[:4]
    p_lit = jnp.asarray(lit, bool) & p_vis
    order = argsort(jnp.where(p_vis, p_dir, 10.0))  # unlabeled: by direction, unseen last
    return Vision(
        panel_direction=p_dir[order],
        panel_size=p_size[order],
        panel_visible=p_vis[order],
        panel_lit=p_lit[order],
        landmark_direction=direction[5:],
        landmark_size=size[5:],
        landmark_visible=visible[5:],
        centre_direction=direction[4],
        centre_size=size[4],
        centre_visible=visible[4],
    )
