"""Kinematic backend: exact differential drive, walls, bad input, jit / vmap / scan."""

import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from neurorat.environments import Maze, PlusMaze, rollout, tour
from neurorat.environments.maze import is_inside
from neurorat.runtime.cache import enable_compilation_cache

enable_compilation_cache()

MAZE = Maze()
RADIUS, AXLE = MAZE.robot.wheel_radius, MAZE.robot.axle_length
# The kinematic rat integrates the arc exactly; the remaining error is float32 rounding of
# positions of order 1 m accumulated over tens of steps: 1e-5 m and 1e-5 rad.
EXACT = 1e-5


@pytest.fixture(scope="module")
def env():
    return PlusMaze("kinematic")


@pytest.fixture(scope="module")
def run(env):
    return jax.jit(lambda s, a: rollout(env, s, a))


def test_straight_line_speed(env, run):
    state = env.reset_at(jnp.asarray([-0.8, 0.0, 0.0]))
    wl = wr = 10.0
    _, trace = run(state, jnp.full((20, 2), wl))
    speed = RADIUS * (wl + wr) / 2
    x = np.asarray(trace["pose"][:, 0])
    np.testing.assert_allclose(x, -0.8 + speed * env.dt * np.arange(1, 21), atol=EXACT)
    np.testing.assert_allclose(np.asarray(trace["pose"][:, 1:]), 0.0, atol=EXACT)


def test_turning_on_an_exact_arc(env, run):
    # turning radius v / w = 0.075 m about the maze centre: stays clear of all walls
    wl, wr = 2.0, 10.0
    v, w = RADIUS * (wl + wr) / 2, RADIUS * (wr - wl) / AXLE
    state = env.reset_at(jnp.asarray([0.0, -v / w, 0.0]))
    _, trace = run(state, jnp.tile(jnp.asarray([wl, wr]), (20, 1)))
    t = env.dt * np.arange(1, 21)
    expected = np.stack([v / w * np.sin(w * t), -v / w * np.cos(w * t)], -1)
    np.testing.assert_allclose(np.asarray(trace["pose"][:, :2]), expected, atol=EXACT)
    np.testing.assert_allclose(np.asarray(trace["obs"].gyro), w, atol=1e-4)  # finite-diff of yaw
    np.testing.assert_allclose(
        np.asarray(trace["obs"].odometry), np.tile([wl, wr], (20, 1)) * env.dt, atol=1e-6
    )


def test_spin_in_place(env, run):
    state = env.reset_at(jnp.asarray([0.0, 0.0, 0.0]))
    _, trace = run(state, jnp.tile(jnp.asarray([-5.0, 5.0]), (20, 1)))
    w = RADIUS * 10.0 / AXLE
    yaw = np.unwrap(np.asarray(trace["pose"][:, 2]))
    np.testing.assert_allclose(yaw, w * env.dt * np.arange(1, 21), atol=EXACT)
    np.testing.assert_allclose(np.asarray(trace["pose"][:, :2]), 0.0, atol=EXACT)


def test_stops_at_end_wall_and_slides_along_side_wall(env, run):
    state = env.reset_at(jnp.asarray([0.5, 0.0, 0.0]))
    _, trace = run(state, jnp.full((40, 2), 20.0))
    x = np.asarray(trace["pose"][:, 0])
    stop = MAZE.arm_length - MAZE.robot.body_radius
    assert x.max() <= stop + 1e-6  # never into the wall (push-out is exact up to rounding)
    assert x[-1] == pytest.approx(stop, abs=1e-6)
    # heading 30 degrees into the north wall of the east arm: slides east along it
    state = env.reset_at(jnp.asarray([0.3, 0.0, math.radians(30)]))
    _, trace = run(state, jnp.full((40, 2), 10.0))
    y = np.asarray(trace["pose"][:, 1])
    assert y.max() <= MAZE.half_width - MAZE.robot.body_radius + 1e-6
    assert float(trace["pose"][-1, 0]) > 0.6  # kept moving along the wall


def test_never_leaves_the_maze_under_random_commands(env, run):
    actions = jax.random.uniform(jax.random.PRNGKey(1), (20, 2), minval=-20, maxval=20)
    state = env.reset(jax.random.PRNGKey(2))
    for _ in range(10):  # 200 random steps through the same compiled scan
        state, trace = run(state, actions[::-1] if _ % 2 else actions + 10.0)
        xy = np.asarray(trace["pose"][:, :2])
        assert np.all(is_inside(MAZE, xy, clearance=MAZE.robot.body_radius - 1e-5))


def test_nan_and_out_of_range_commands(env, run):
    state = env.reset_at(jnp.asarray([0.0, 0.0, 0.0]))
    bad = jnp.asarray([[jnp.nan, jnp.nan]] * 5 + [[1e6, 1e6]] * 5 + [[jnp.inf, -jnp.inf]] * 10)
    final, trace = run(state, bad)
    leaves = jax.tree_util.tree_leaves(final)
    assert all(np.all(np.isfinite(np.asarray(x, float))) for x in leaves)
    np.testing.assert_allclose(np.asarray(trace["pose"][:5]), 0.0, atol=EXACT)  # NaN = stop
    np.testing.assert_allclose(  # 1e6 rad/s is clipped to the 20 rad/s top speed
        float(trace["pose"][9, 0] - trace["pose"][4, 0]), 5 * RADIUS * 20.0 * env.dt, atol=EXACT
    )
    np.testing.assert_allclose(np.asarray(final.info["wheel_speed"]), [20.0, -20.0])


def test_bad_physics_name_suggests_nearest():
    with pytest.raises(ValueError, match=r"physics 'kinematics'.*did you mean 'kinematic'"):
        PlusMaze("kinematics")
    with pytest.raises(ValueError, match=r"'brax', 'kinematic'"):
        PlusMaze("mujoco")


def test_jit_vmap_batch_shapes(env):
    batch = 8
    states = jax.jit(jax.vmap(env.reset))(jax.random.split(jax.random.PRNGKey(0), batch))
    actions = jnp.ones((batch, 15, 2)) * jnp.arange(batch)[:, None, None]
    final, trace = jax.jit(jax.vmap(lambda s, a: rollout(env, s, a)))(states, actions)
    assert trace["pose"].shape == (batch, 15, 3)
    assert trace["obs"].vision.panel_direction.shape == (batch, 15, 4)
    assert trace["obs"].vision.landmark_size.shape == (batch, 15, 2)
    assert trace["obs"].whiskers.shape == (batch, 15, 3)
    assert final.reward.shape == (batch,)
    assert set(final.metrics) >= {"x", "y", "yaw", "battery", "phase_step", "upright"}
    # rats with different commands went different distances
    assert (
        len(
            np.unique(
                np.round(
                    np.asarray(final.metrics["x"]) ** 2 + np.asarray(final.metrics["y"]) ** 2, 4
                )
            )
        )
        > 1
    )


def test_scripted_tour_collects_all_rewards_in_order(env):
    state = env.reset(jax.random.PRNGKey(5))
    final, trace = jax.jit(lambda s: tour(env, s, 450, order=(2, 0, 3, 1)))(state)
    rewards = np.asarray(trace["reward"])
    np.testing.assert_array_equal(rewards[rewards > 0], [3.0, 7.0, 1.0, 5.0])
    assert float(final.info["task"].battery) == 16.0
    assert not bool(final.info["task"].lit.any())
    assert int(final.info["task"].phase_step) >= 3  # returned to the centre between visits
    # the obs carries no true pose
    obs_fields = {f for f in final.obs.__dataclass_fields__}
    assert obs_fields == {"vision", "whiskers", "odometry", "gyro", "battery", "centre_floor"}
