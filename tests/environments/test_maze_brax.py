"""Brax backend: differential-drive motion, walls, stability, batch, and agreement with kinematics.

Compiles are expensive on a CPU (~10 s each), so all short scenarios run as ONE vmapped scan of
`SCENARIO_STEPS` steps over a batch of scenarios (module-scoped), on both backends; the
10,000-step stability run is the only other Brax compile.
"""

import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from neurorat.environments import Maze, PlusMaze, rollout
from neurorat.environments.maze import is_inside
from neurorat.runtime.cache import enable_compilation_cache

enable_compilation_cache()
pytestmark = pytest.mark.slow

MAZE = Maze()
RADIUS, AXLE, BODY = MAZE.robot.wheel_radius, MAZE.robot.axle_length, MAZE.robot.body_radius
SCENARIO_STEPS = 60
NAN = float("nan")

# name: (start pose, constant wheel command)
SCENARIOS = {
    "straight": ((-0.8, 0.0, 0.0), (10.0, 10.0)),
    "spin": ((0.0, 0.0, 0.3), (-5.0, 5.0)),
    "arc": ((0.0, -0.075, 0.0), (2.0, 10.0)),  # circle of radius 0.075 m about the centre
    "end_wall": ((0.5, 0.0, 0.0), (20.0, 20.0)),
    "side_wall": ((0.3, 0.0, math.radians(30)), (10.0, 10.0)),
    "nan": ((0.0, 0.0, 0.0), (NAN, NAN)),
    "huge": ((-0.8, 0.0, 0.0), (1e6, 1e6)),
}
NAMES = list(SCENARIOS)


def run_scenarios(env):
    poses = jnp.asarray([SCENARIOS[n][0] for n in NAMES], jnp.float32)
    commands = jnp.asarray([SCENARIOS[n][1] for n in NAMES], jnp.float32)
    actions = jnp.repeat(commands[:, None], SCENARIO_STEPS, axis=1)
    states = jax.vmap(env.reset_at)(poses)
    final, trace = jax.jit(jax.vmap(lambda s, a: rollout(env, s, a)))(states, actions)
    return states, final, trace


@pytest.fixture(scope="module")
def brax_env():
    return PlusMaze("brax")


@pytest.fixture(scope="module")
def brax_run(brax_env):
    return run_scenarios(brax_env)


@pytest.fixture(scope="module")
def kinematic_run():
    return run_scenarios(PlusMaze("kinematic"))


def scenario(trace, name):
    return jax.tree_util.tree_map(lambda x: np.asarray(x[NAMES.index(name)]), trace)


def test_straight_line_speed_matches_differential_drive(brax_run):
    trace = scenario(brax_run[2], "straight")
    x = trace["pose"][:, 0]
    # speed over steps 20-60, after the ~20 ms wheel servo has settled
    speed = (x[59] - x[19]) / (40 * 0.05)
    expected = RADIUS * (10.0 + 10.0) / 2
    # 1%: the soft tyre contact compresses ~0.2 mm of the 30 mm rolling radius (at most -0.7%;
    # measured -0.4%)
    assert speed == pytest.approx(expected, rel=0.01)
    assert np.abs(trace["pose"][:, 1]).max() < 2e-3  # drift sideways < 2 mm over 0.9 m
    assert np.abs(trace["pose"][:, 2]).max() < 5e-3  # heading held within 0.3 degrees


def test_turning_matches_differential_drive(brax_run):
    for name, (wl, wr) in (("spin", (-5.0, 5.0)), ("arc", (2.0, 10.0))):
        trace = scenario(brax_run[2], name)
        yaw = np.unwrap(trace["pose"][:, 2])
        rate = (yaw[59] - yaw[19]) / (40 * 0.05)
        # 2%: rolling-radius compression (at most -0.7%) plus sphere-tyre contact points that shift
        # sideways under a turning load
        assert rate == pytest.approx(RADIUS * (wr - wl) / AXLE, rel=0.02), name
        gyro = trace["obs"].gyro[20:]
        assert np.allclose(gyro, RADIUS * (wr - wl) / AXLE, rtol=0.02), name


def test_kinematic_and_brax_agree_in_open_space(brax_run, kinematic_run):
    duration = SCENARIO_STEPS * 0.05
    for name in ("straight", "spin", "arc"):
        wl, wr = SCENARIOS[name][1]
        speed, yaw_rate = RADIUS * (wl + wr) / 2, abs(RADIUS * (wr - wl) / AXLE)
        b, k = scenario(brax_run[2], name), scenario(kinematic_run[2], name)
        pos_err = np.linalg.norm(b["pose"][:, :2] - k["pose"][:, :2], axis=-1).max()
        yaw_err = np.abs(np.angle(np.exp(1j * (b["pose"][:, 2] - k["pose"][:, 2])))).max()
        # The kinematic rat reaches the commanded wheel speed at once; the brax wheels lag by the
        # velocity servo's time constant (inertia ~2.3e-3 kg m^2 / kv 0.1 = 23 ms; bound 30 ms)
        # and roll ~1% slower (tyre compression; see the speed tests). So the two may differ
        # by (30 ms + 1% of the run) times the speed: 1.8 cm / 0.18 rad here at most.
        lag, slow = 0.03, 0.01 * duration
        assert pos_err < speed * (lag + slow) + 1e-3, (name, pos_err)  # + 1 mm start-up settling
        assert yaw_err < yaw_rate * (lag + slow) + 5e-3, (name, yaw_err)  # + 0.3 degrees


def test_both_backends_stop_at_walls(brax_run, kinematic_run):
    for run, penetration in ((brax_run, 0.01), (kinematic_run, 1e-6)):
        # brax: the soft bumper contact may sink a few mm into the wall; kinematic: exact
        end = scenario(run[2], "end_wall")["pose"]
        stop = MAZE.arm_length - BODY
        assert end[:, 0].max() <= stop + penetration
        assert end[-1, 0] >= stop - 0.01  # it did reach the wall and stays there
        assert np.ptp(end[-20:, 0]) < 2e-3  # stopped, not bouncing
        side = scenario(run[2], "side_wall")["pose"]
        assert side[:, 1].max() <= MAZE.half_width - BODY + penetration
        touching = scenario(run[2], "end_wall")["obs"].whiskers[-1]
        assert touching[2] > 0.8 and touching[0] == 0 and touching[1] == 0


def test_touching_end_wall_rewards_once_on_brax(brax_run):
    _, final, trace = brax_run
    k = NAMES.index("end_wall")
    rewards = np.asarray(trace["reward"][k])
    assert rewards.sum() == 7.0 and (rewards > 0).sum() == 1
    np.testing.assert_array_equal(np.asarray(final.info["task"].lit[k]), [False, True, True, True])


def test_bad_commands_never_put_nan_in_the_state(brax_run):
    _, final, trace = brax_run
    for leaf in jax.tree_util.tree_leaves(final):
        assert np.all(np.isfinite(np.asarray(leaf, float)))
    nan_run = scenario(trace, "nan")["pose"]
    assert np.abs(nan_run[:, :2]).max() < 1e-3  # NaN = stop: stays put
    huge = scenario(trace, "huge")["pose"][:, 0]
    # clipped to the 20 rad/s top speed: 0.6 m/s (1% as for the straight-line speed)
    assert (huge[29] - huge[9]) / (20 * 0.05) == pytest.approx(RADIUS * 20.0, rel=0.01)


def test_batch_shapes_and_same_obs_structure(brax_run, kinematic_run):
    b_final, k_final = brax_run[1], kinematic_run[1]
    assert jax.tree_util.tree_structure(b_final.obs) == jax.tree_util.tree_structure(k_final.obs)
    b_shapes = jax.tree_util.tree_map(lambda x: (x.shape, x.dtype), b_final.obs)
    k_shapes = jax.tree_util.tree_map(lambda x: (x.shape, x.dtype), k_final.obs)
    assert b_shapes == k_shapes
    assert b_final.obs.vision.panel_direction.shape == (len(NAMES), 4)
    assert set(b_final.metrics) == set(k_final.metrics)
    assert np.all(np.asarray(b_final.metrics["upright"]) == 1.0)


def test_upright_and_finite_over_10000_random_steps(brax_env):
    # piecewise-constant random wheel commands, held 10 steps each, over the full speed range
    commands = jax.random.uniform(jax.random.PRNGKey(7), (1000, 2), minval=-20.0, maxval=20.0)
    actions = jnp.repeat(commands, 10, axis=0)
    state = brax_env.reset(jax.random.PRNGKey(8))

    def run(state, actions):
        final, trace = rollout(brax_env, state, actions)
        return final, trace["pose"], trace["done"]

    final, poses, done = jax.jit(run)(state, actions)
    poses = np.asarray(poses)
    assert np.all(np.isfinite(poses))
    assert float(np.asarray(done).max()) == 0.0  # done = not upright or not finite
    assert float(final.metrics["upright"]) == 1.0
    # inside the maze, the bumper sinking at most 1 cm into a wall
    assert np.all(is_inside(MAZE, poses[:, :2], clearance=BODY - 0.01))
    # it moved around: random commands carried it well away from the start
    assert np.linalg.norm(poses[:, :2], axis=-1).max() > 0.3
