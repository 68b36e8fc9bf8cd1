"""Task logic of the differentially rewarded plus-maze task, in pure JAX.

Touching an arm's end wall (the bumper within `Maze.touch_margin` of it) turns that arm's light
off and, if the light was lit, delivers the arm's reward once: the battery charge rises by the
arm's reward magnitude (the rat senses reward as the change in charge). Entering the centre
floor sensor (a rising edge) advances the phase counter and raises ``centre_entered`` for that
step; a protocol (pre-training, guided training, recall) reads these and sets the lights with
`set_lights` between steps. The arm-to-reward mapping (``arm_reward``) lives in the state, so a
protocol can randomise it per seed under `jax.vmap` (`set_arm_rewards`).
"""

from __future__ import annotations

import dataclasses

import jax
import jax.numpy as jnp

from neurorat.environments.base import State
from neurorat.environments.geometry import segment_distances
from neurorat.environments.maze import Maze, as_jax, end_wall_index, wall_segments
from neurorat.environments.touch import centre_floor


@jax.tree_util.register_dataclass
@dataclasses.dataclass(frozen=True)
class TaskState:
    """State of the task (lives in ``State.info["task"]``).

    Attributes:
        lit: (4,) bool, which end-panel lights are on, in arm order (east, north, west, south).
        arm_reward: (4,) reward magnitude of each arm.
        battery: () battery charge (starts at the env's ``initial_charge``).
        phase_step: () int32, number of times the rat has entered the centre sensor.
        on_centre: () bool, the centre sensor reading at the end of the last step.
        centre_entered: () bool, whether the last step entered the centre (a phase step).
        touching: (4,) bool, which end walls the rat touched during the last step.
        visits: (4,) int32, rewarded visits per arm so far.
    """

    lit: jnp.ndarray
    arm_reward: jnp.ndarray
    battery: jnp.ndarray
    phase_step: jnp.ndarray
    on_centre: jnp.ndarray
    centre_entered: jnp.ndarray
    touching: jnp.ndarray
    visits: jnp.ndarray


def initial_task(
    arm_reward: jnp.ndarray, initial_charge: float = 0.0, on_centre: jnp.ndarray | bool = True
) -> TaskState:
    """Task state at the start: all lights lit, phase 0; `on_centre`: the start is on the sensor."""
    return TaskState(
        lit=jnp.ones(4, bool),
        arm_reward=jnp.asarray(arm_reward, jnp.float32),
        battery=jnp.asarray(initial_charge, jnp.float32),
        phase_step=jnp.zeros((), jnp.int32),
        on_centre=jnp.asarray(on_centre, bool),
        centre_entered=jnp.zeros((), bool),
        touching=jnp.zeros(4, bool),
        visits=jnp.zeros(4, jnp.int32),
    )


def end_wall_touches(maze: Maze, pose: jnp.ndarray) -> jnp.ndarray:
    """Which end walls (4,) the rat's bumper is within `touch_margin` of."""
    walls = as_jax(wall_segments(maze)[end_wall_index()])
    reach = maze.robot.body_radius + maze.touch_margin
    return segment_distances(pose[:2], walls) <= reach


def update_task(maze: Maze, task: TaskState, pose: jnp.ndarray) -> tuple[TaskState, jnp.ndarray]:
    """Apply end-wall touches and centre entries at the new `pose`; returns (task, reward)."""
    touching = end_wall_touches(maze, pose)
    rewarded = touching & task.lit
    reward = jnp.sum(jnp.where(rewarded, task.arm_reward, 0.0))
    on_centre = centre_floor(maze, pose)
    entered = on_centre & ~task.on_centre
    task = TaskState(
        lit=task.lit & ~touching,
        arm_reward=task.arm_reward,
        battery=task.battery + reward,
        phase_step=task.phase_step + entered.astype(jnp.int32),
        on_centre=on_centre,
        centre_entered=entered,
        touching=touching,
        visits=task.visits + rewarded.astype(jnp.int32),
    )
    return task, reward


def set_lights(state: State, lit: jnp.ndarray) -> State:
    """Env state with the end-panel lights set to `lit` (4,) in arm order.

    Pure: for use by protocols between steps (also under `jit` / `vmap`). The new lights show in
    the observation from the next `step` on.
    """
    task = state.info["task"]
    task = dataclasses.replace(task, lit=jnp.asarray(lit, bool).reshape(task.lit.shape))
    return state.replace(info=state.info | {"task": task})


def set_arm_rewards(state: State, arm_reward: jnp.ndarray) -> State:
    """Env state with the arm-to-reward mapping set to `arm_reward` (4,) in arm order."""
    task = state.info["task"]
    arm_reward = jnp.asarray(arm_reward, jnp.float32).reshape(task.arm_reward.shape)
    return state.replace(
        info=state.info | {"task": dataclasses.replace(task, arm_reward=arm_reward)}
    )


def lights(state: State) -> jnp.ndarray:
    """Which end-panel lights (4,) are lit, in arm order."""
    return state.info["task"].lit


def phase_step(state: State) -> jnp.ndarray:
    """How many times the rat has entered the centre sensor (the protocol's phase counter)."""
    return state.info["task"].phase_step
