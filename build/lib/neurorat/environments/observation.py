"""The observation: only what a rat could sense (no true pose, no arm identities).

`Observation` fields:

- ``vision``: a `Vision` (unlabeled panels with ``lit`` flags, labeled landmarks and centre);
- ``whiskers``: (3,) touch salience in [0, 1], left, right, front;
- ``odometry``: (2,) left and right wheel rotation during the last control step (rad);
- ``gyro``: () mean yaw rate over the last control step (rad/s, positive counter-clockwise);
- ``battery``: () battery charge (the voltmeter; reward = its change);
- ``centre_floor``: () bool, the centre floor touch sensor.
"""

from __future__ import annotations

import dataclasses

import jax
import jax.numpy as jnp

from neurorat.environments.geometry import wrap_angle
from neurorat.environments.maze import Maze
from neurorat.environments.task import TaskState
from neurorat.environments.touch import centre_floor, whiskers
from neurorat.environments.vision import Vision, look


@jax.tree_util.register_dataclass
@dataclasses.dataclass(frozen=True)
class Observation:
    """What the rat senses after a step (see the module docstring)."""

    vision: Vision
    whiskers: jnp.ndarray
    odometry: jnp.ndarray
    gyro: jnp.ndarray
    battery: jnp.ndarray
    centre_floor: jnp.ndarray


def observe(
    maze: Maze,
    pose: jnp.ndarray,
    previous_pose: jnp.ndarray,
    wheel_rotation: jnp.ndarray,
    task: TaskState,
    dt: float,
) -> Observation:
    """Sensor readings at `pose` after moving from `previous_pose` during `dt` seconds."""
    return Observation(
        vision=look(maze, pose, task.lit),
        whiskers=whiskers(maze, pose),
        odometry=jnp.asarray(wheel_rotation, jnp.float32),
        gyro=wrap_angle(pose[2] - previous_pose[2]) / dt,
        battery=task.battery,
        centre_floor=centre_floor(maze, pose),
    )
