"""A scripted rat (for demonstrations and tests): a waypoint tour of the arms using the true pose.

This is not a brain: it steers by the true pose in ``State.info["pose"]``. It visits the arm
ends in `order`, returning to the centre sensor after each, as in one trial of the task.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp

from neurorat.environments.base import State
from neurorat.environments.geometry import wrap_angle
from neurorat.environments.maze import Maze, arm_directions


def steer(pose: jnp.ndarray, target: jnp.ndarray, cruise: float = 12.0, gain: float = 10.0):
    """Wheel speeds (left, right) in rad/s turning towards `target` (2,) and driving on when aligned."""
    offset = target - pose[:2]
    bearing = wrap_angle(jnp.arctan2(offset[1], offset[0]) - pose[2])
    forward = cruise * jnp.clip(jnp.cos(bearing), 0.0, 1.0) ** 4
    turn = gain * bearing
    return jnp.stack([forward - turn, forward + turn])


def tour_waypoints(maze: Maze, order: tuple[int, ...]) -> jnp.ndarray:
    """Targets (2 * len(order), 2): each arm's end wall (slightly beyond it), then the centre."""
    ends = arm_directions()[list(order)] * (maze.arm_length + 0.1)
    points = [p for end in ends for p in (end, (0.0, 0.0))]
    return jnp.asarray(points, jnp.float32)


def tour(env, state: State, steps: int, order: tuple[int, ...] = (0, 1, 2, 3)):
    """Run `steps` control steps of the waypoint tour; returns (final state, trace dict).

    The trace has ``pose`` (T, 3), ``reward`` (T,), ``waypoint`` (T,) and ``obs``.
    """
    targets = tour_waypoints(env.maze, order)
    n = targets.shape[0]

    def one_step(carry, _):
        state, index = carry
        target = targets[jnp.minimum(index, n - 1)]
        action = jnp.where(index < n, steer(state.info["pose"], target), 0.0)
        state = env.step(state, action)
        task = state.info["task"]
        at_end = (index % 2 == 0) & jnp.any(task.touching)
        at_centre = (index % 2 == 1) & state.obs.centre_floor
        index = index + (at_end | at_centre).astype(jnp.int32)
        trace = {"pose": state.info["pose"], "reward": state.reward, "waypoint": index}
        return (state, index), trace | {"obs": state.obs}

    (state, _), trace = jax.lax.scan(one_step, (state, jnp.zeros((), jnp.int32)), None, steps)
    return state, trace
