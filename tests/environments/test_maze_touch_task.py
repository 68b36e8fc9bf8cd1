"""Whiskers, the centre floor sensor and the task logic (lights, rewards, phase steps)."""

import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from neurorat.environments import Maze, PlusMaze, lights, phase_step, set_arm_rewards, set_lights
from neurorat.environments.task import initial_task, update_task
from neurorat.environments.touch import centre_floor, whiskers

MAZE = Maze()
R = MAZE.robot.body_radius
H = MAZE.half_width


def pose(x, y, yaw):
    return jnp.asarray([x, y, yaw], jnp.float32)


def test_whiskers_silent_in_open_space():
    # arm centre line and maze centre: the nearest wall is >= 0.15 m away, beyond 0.11 m reach
    for p in [pose(0.5, 0.0, 0.0), pose(0.0, 0.0, 0.7), pose(0.0, -0.6, -1.2)]:
        np.testing.assert_array_equal(np.asarray(whiskers(MAZE, p)), [0.0, 0.0, 0.0])


def test_whiskers_fire_on_the_correct_side():
    # in the east arm facing east; the north wall (y = +H) is on the rat's left
    left = whiskers(MAZE, pose(0.5, H - R - 0.01, 0.0))
    right = whiskers(MAZE, pose(0.5, -(H - R - 0.01), 0.0))
    front = whiskers(MAZE, pose(MAZE.arm_length - R - 0.01, 0.0, 0.0))
    # 0.01 m from the bumper with 0.05 m reach: salience (0.05 - 0.01) / 0.05 = 0.8
    np.testing.assert_allclose(np.asarray(left), [0.8, 0.0, 0.0], atol=1e-5)
    np.testing.assert_allclose(np.asarray(right), [0.0, 0.8, 0.0], atol=1e-5)
    np.testing.assert_allclose(np.asarray(front), [0.0, 0.0, 0.8], atol=1e-5)
    # facing west in the same spot, the north wall is on the right
    flipped = whiskers(MAZE, pose(0.5, H - R - 0.01, math.pi))
    np.testing.assert_allclose(np.asarray(flipped), [0.0, 0.8, 0.0], atol=1e-5)
    assert float(jnp.max(whiskers(MAZE, pose(0.5, H - R, 0.0)))) == pytest.approx(1.0)


def test_centre_sensor_fires_only_in_the_centre():
    assert bool(centre_floor(MAZE, pose(0.0, 0.0, 0.0)))
    assert bool(centre_floor(MAZE, pose(0.07, -0.07, 2.0)))  # 0.099 m < 0.10 m
    for x, y in [(0.08, 0.07), (0.3, 0.0), (0.0, -0.9), (0.12, 0.0)]:
        assert not bool(centre_floor(MAZE, pose(x, y, 0.0)))


def test_end_wall_touch_turns_off_that_light_and_rewards_once():
    task = initial_task(jnp.asarray([7.0, 5.0, 3.0, 1.0]), on_centre=False)
    at_north_end = pose(0.0, MAZE.arm_length - R - 0.005, math.pi / 2)
    task, reward = update_task(MAZE, task, at_north_end)
    np.testing.assert_array_equal(np.asarray(task.lit), [True, False, True, True])
    assert float(reward) == 5.0 and float(task.battery) == 5.0
    # staying against the wall delivers nothing more
    for _ in range(3):
        task, reward = update_task(MAZE, task, at_north_end)
        assert float(reward) == 0.0
    assert float(task.battery) == 5.0
    np.testing.assert_array_equal(np.asarray(task.visits), [0, 1, 0, 0])
    # near but not touching (3 cm from the wall, margin 1 cm) does nothing
    task2, reward2 = update_task(MAZE, task, pose(MAZE.arm_length - R - 0.03, 0.0, 0.0))
    assert float(reward2) == 0.0 and bool(task2.lit[0])


def test_centre_entry_advances_the_phase_counter_on_entry_only():
    task = initial_task(jnp.ones(4), on_centre=True)
    steps = [pose(0.0, 0.0, 0.0), pose(0.3, 0.0, 0.0), pose(0.05, 0.0, 0.0), pose(0.0, 0.0, 0.0)]
    counts, entered = [], []
    for p in steps:
        task, _ = update_task(MAZE, task, p)
        counts.append(int(task.phase_step))
        entered.append(bool(task.centre_entered))
    assert counts == [0, 0, 1, 1]
    assert entered == [False, False, True, False]


def test_protocol_sets_lights_and_rewards_purely():
    env = PlusMaze("kinematic")
    state = env.reset(jax.random.PRNGKey(0))
    np.testing.assert_array_equal(np.asarray(lights(state)), [True] * 4)
    guided = set_lights(state, jnp.asarray([False, False, True, False]))
    np.testing.assert_array_equal(np.asarray(lights(guided)), [False, False, True, False])
    np.testing.assert_array_equal(np.asarray(lights(state)), [True] * 4)  # input unchanged
    swapped = set_arm_rewards(guided, jnp.asarray([1.0, 3.0, 5.0, 7.0]))
    assert float(swapped.info["task"].arm_reward[3]) == 7.0
    assert int(phase_step(swapped)) == 0
    # the next observation shows only the lit west panel as lit
    after = env.step(swapped, jnp.zeros(2))
    assert int(after.obs.vision.panel_lit.sum()) <= 1


def test_shuffled_rewards_are_a_permutation_per_seed():
    env = PlusMaze("kinematic", shuffle_rewards=True)
    states = jax.vmap(env.reset)(jax.random.split(jax.random.PRNGKey(3), 16))
    mappings = np.asarray(states.info["task"].arm_reward)
    np.testing.assert_array_equal(np.sort(mappings, axis=1), np.tile([1.0, 3.0, 5.0, 7.0], (16, 1)))
    assert len({tuple(m) for m in mappings}) > 1


def test_start_heading_is_random_from_the_seed():
    env = PlusMaze("kinematic")
    yaws = np.asarray(
        jax.vmap(env.reset)(jax.random.split(jax.random.PRNGKey(0), 64)).metrics["yaw"]
    )
    again = np.asarray(
        jax.vmap(env.reset)(jax.random.split(jax.random.PRNGKey(0), 64)).metrics["yaw"]
    )
    np.testing.assert_array_equal(yaws, again)
    assert yaws.min() < -2.0 and yaws.max() > 2.0  # 64 uniform draws cover most of the circle
