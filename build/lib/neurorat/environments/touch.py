"""Touch: whiskers (left / right / front wall salience) and the centre floor touch sensor.

Whiskers report, per sector of the body frame -- left (30 to 150 degrees), right (-150 to -30)
and front (-30 to 30) -- the deflection salience of the nearest wall: for every wall segment its
closest point to the rat's centre is found, and the wall counts for the sector that contains that
point's bearing. A whisker reaches `Robot.whisker_reach` beyond the bumper, so the salience is
``clip((body_radius + reach - distance) / reach, 0, 1)``: 0 with no wall within reach, 1 with the
bumper against the wall. Walls behind (|bearing| > 150 degrees) are not felt. In a corner two
sectors fire.
"""

from __future__ import annotations

import math

import jax.numpy as jnp

from neurorat.environments.geometry import closest_points, wrap_angle
from neurorat.environments.maze import Maze, as_jax, wall_segments

#: Half-width of the front sector; the side sectors reach from it to `SIDE_LIMIT`.
FRONT_HALF = math.radians(30.0)
SIDE_LIMIT = math.radians(150.0)


def whiskers(maze: Maze, pose: jnp.ndarray) -> jnp.ndarray:
    """Touch salience (3,) in [0, 1] at the left, right and front of the rat at `pose`."""
    r = maze.robot
    reach = r.body_radius + r.whisker_reach
    closest = closest_points(pose[:2], as_jax(wall_segments(maze)))
    offset = closest - pose[:2]
    dist = jnp.linalg.norm(offset, axis=-1)
    bearing = wrap_angle(jnp.arctan2(offset[:, 1], offset[:, 0]) - pose[2])
    salience = jnp.clip((reach - dist) / r.whisker_reach, 0.0, 1.0)
    left = (bearing > FRONT_HALF) & (bearing <= SIDE_LIMIT)
    right = (bearing < -FRONT_HALF) & (bearing >= -SIDE_LIMIT)
    front = jnp.abs(bearing) <= FRONT_HALF
    sectors = jnp.stack([left, right, front])  # (3, S)
    return jnp.max(jnp.where(sectors, salience[None], 0.0), axis=-1)


def centre_floor(maze: Maze, pose: jnp.ndarray) -> jnp.ndarray:
    """Whether the centre floor touch sensor is pressed (rat centre within `centre_radius`)."""
    return jnp.linalg.norm(pose[:2]) <= maze.centre_radius
