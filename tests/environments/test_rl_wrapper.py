"""`RLWrapper` / `RelightWrapper`: PlusMaze as an environment Brax's RL trainers train on."""

import dataclasses
import functools
import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from brax.envs.wrappers.training import wrap as brax_training_wrap

from neurorat.environments import (
    Observation,
    PlusMaze,
    RelightWrapper,
    RLWrapper,
    flatten_observation,
    lights,
    rollout,
    set_lights,
)

ENV = PlusMaze("kinematic")
MAX_SPEED = ENV.maze.robot.max_wheel_speed


def concatenated(obs: Observation) -> np.ndarray:
    """The structured observation concatenated by hand, in the documented field order."""
    v = obs.vision
    parts = [
        v.panel_direction,
        v.panel_size,
        v.panel_visible,
        v.panel_lit,
        v.landmark_direction,
        v.landmark_size,
        v.landmark_visible,
        v.centre_direction[..., None],
        v.centre_size[..., None],
        v.centre_visible[..., None],
        obs.whiskers,
        obs.odometry,
        obs.gyro[..., None],
        obs.battery[..., None],
        obs.centre_floor[..., None],
    ]
    return np.concatenate([np.asarray(p, np.float32) for p in parts], axis=-1)


@functools.cache
def paired_rollouts(steps: int = 60):
    """The same random wheel commands through the plain env and through the wrapper."""
    actions = jax.random.uniform(jax.random.PRNGKey(3), (steps, 2), minval=-1.0, maxval=1.0)
    key = jax.random.PRNGKey(1)
    wrapped = RLWrapper(ENV)
    _, plain = jax.jit(lambda: rollout(ENV, ENV.reset(key), actions * MAX_SPEED))()
    _, flat = jax.jit(lambda: rollout(wrapped, wrapped.reset(key), actions))()
    return plain, flat


def test_flat_observation_equals_the_structured_one_concatenated():
    plain, flat = paired_rollouts()
    expected = concatenated(plain["obs"])  # (T, 33)
    assert flat["obs"].dtype == jnp.float32
    np.testing.assert_array_equal(np.asarray(flat["obs"]), expected)
    # the rollout saw landmarks, lit panels and both signs of turning (not an all-zero check)
    assert expected[:, 20:22].any() and expected[:, 12:16].any()
    assert (expected[:, 30] > 0).any() and (expected[:, 30] < 0).any()
    # the rats moved the same way and got the same rewards
    np.testing.assert_array_equal(np.asarray(flat["pose"]), np.asarray(plain["pose"]))
    np.testing.assert_array_equal(np.asarray(flat["reward"]), np.asarray(plain["reward"]))


def test_layout_names_every_field_and_slices_the_flat_vector():
    plain, flat = paired_rollouts()
    layout = RLWrapper(ENV).layout
    leaves = {
        jax.tree_util.keystr(path, simple=True, separator="."): leaf
        for path, leaf in jax.tree_util.tree_flatten_with_path(plain["obs"])[0]
    }
    assert list(layout) == list(leaves)  # declaration order, every field once
    assert "vision.panel_lit" in layout and "centre_floor" in layout
    for name, where in layout.items():
        values = np.asarray(leaves[name], np.float32).reshape(flat["obs"].shape[0], -1)
        np.testing.assert_array_equal(np.asarray(flat["obs"][:, where]), values, err_msg=name)
    stops = [s.stop for s in layout.values()]
    assert [s.start for s in layout.values()] == [0, *stops[:-1]]  # contiguous


def test_observation_size_matches_the_observation():
    env = RLWrapper(ENV)
    state = jax.jit(env.reset)(jax.random.PRNGKey(0))
    # 4 panels x 4 + 2 landmarks x 3 + centre 3 + whiskers 3 + odometry 2 + gyro, battery, floor
    assert env.observation_size == state.obs.shape[-1] == 33
    assert env.action_size == 2 and env.backend == "kinematic"


def test_obs_key_gives_the_dict_form():
    env = RLWrapper(ENV, obs_key="state")
    state = jax.jit(env.reset)(jax.random.PRNGKey(0))
    assert list(state.obs) == ["state"] and state.obs["state"].shape == (33,)
    assert env.observation_size == {"state": (33,)}
    plain = jax.jit(ENV.reset)(jax.random.PRNGKey(0))
    np.testing.assert_array_equal(np.asarray(state.obs["state"]), concatenated(plain.obs))


def test_flatten_keeps_batch_axes():
    obs = jax.jit(jax.vmap(ENV.reset))(jax.random.split(jax.random.PRNGKey(0), 3)).obs
    flat = jax.jit(flatten_observation)(obs)
    assert flat.shape == (3, 33)
    np.testing.assert_array_equal(np.asarray(flat), concatenated(obs))


def test_jit_vmap_and_scan():
    env = RLWrapper(RelightWrapper(ENV))
    batch, steps = 3, 25
    actions = jax.random.uniform(jax.random.PRNGKey(2), (steps, batch, 2), minval=-1, maxval=1)

    @jax.jit
    def run(keys):
        state = jax.vmap(env.reset)(keys)
        return jax.lax.scan(lambda s, a: (jax.vmap(env.step)(s, a), s.obs), state, actions)

    final, obs = run(jax.random.split(jax.random.PRNGKey(0), batch))
    assert obs.shape == (steps, batch, env.observation_size)
    assert final.reward.shape == final.done.shape == (batch,)
    assert np.isfinite(np.asarray(obs)).all()
    np.testing.assert_array_equal(np.asarray(final.done), 0.0)  # the kinematic task never ends


def test_action_one_is_full_speed():
    env = RLWrapper(ENV)
    state = jax.jit(env.reset)(jax.random.PRNGKey(0))
    moved = jax.jit(env.step)(state, jnp.ones(2))
    step_length = np.linalg.norm(np.asarray(moved.info["pose"][:2] - state.info["pose"][:2]))
    expected = ENV.maze.robot.wheel_radius * MAX_SPEED * ENV.control_dt  # 0.6 m/s x 50 ms
    assert step_length == pytest.approx(expected, rel=1e-5)


def test_brax_autoreset_restores_the_task_with_the_rat():
    """Brax's AutoResetWrapper restores only pipeline_state and obs: the task must live there,
    or lights turned off in one episode stay off (and the battery keeps rising) in the next."""
    env = brax_training_wrap(RLWrapper(ENV), episode_length=2)
    step = jax.jit(env.step)
    state = jax.jit(env.reset)(jax.random.split(jax.random.PRNGKey(0), 2))
    state = step(state, jnp.zeros((2, 2)))
    task = state.pipeline_state["task"]
    spent = dataclasses.replace(task, lit=jnp.zeros_like(task.lit), battery=task.battery + 5.0)
    state = state.replace(pipeline_state=state.pipeline_state | {"task": spent})
    state = step(state, jnp.zeros((2, 2)))  # the episode's last step: reset
    np.testing.assert_array_equal(np.asarray(state.done), 1.0)
    np.testing.assert_array_equal(np.asarray(state.pipeline_state["task"].lit), True)
    np.testing.assert_array_equal(np.asarray(state.pipeline_state["task"].battery), 0.0)
    assert "task" not in state.info


def test_relight_lights_all_arms_on_return_to_the_centre():
    # 0.3 m/s for 10 steps of 50 ms: from 0.20 m out, facing the centre, to 0.05 m (on it)
    toward_centre = jnp.full((10, 2), 0.5 * MAX_SPEED)
    start = jax.jit(ENV.reset_at)(jnp.array([0.2, 0.0, math.pi]))
    cases = [
        (RelightWrapper(ENV), jnp.zeros(4, bool), [True] * 4),
        (ENV, jnp.zeros(4, bool), [False] * 4),
    ]
    # lights still lit somewhere: the rule does not relight on entering the centre
    cases.append((RelightWrapper(ENV), jnp.eye(4, dtype=bool)[1], [False, True, False, False]))
    for env, lit, expected in cases:
        state, _ = jax.jit(functools.partial(rollout, env))(set_lights(start, lit), toward_centre)
        assert bool(state.info["task"].on_centre)
        np.testing.assert_array_equal(np.asarray(lights(state)), expected)


def test_refusals_name_the_bad_value():
    with pytest.raises(ValueError, match="obs_key must be None or a non-empty string, got ''"):
        RLWrapper(ENV, obs_key="")
    with pytest.raises(TypeError, match="obs is an Observation.*got obs of type"):
        RLWrapper(RLWrapper(ENV))


def test_brax_ppo_trains_on_the_kinematic_plus_maze():
    """Brax's own PPO trainer runs a few updates on the wrapped maze and reports finite metrics
    (on the bare PlusMaze it fails inside flax.linen.Dense: IndexError)."""
    from brax.training.agents.ppo import networks as ppo_networks
    from brax.training.agents.ppo import train as ppo

    small = functools.partial(
        ppo_networks.make_ppo_networks,
        policy_hidden_layer_sizes=(32,),
        value_hidden_layer_sizes=(32,),
    )
    progress = []
    _, params, metrics = ppo.train(
        RLWrapper(RelightWrapper(ENV)),
        num_timesteps=1000,
        num_envs=4,
        episode_length=50,
        unroll_length=10,
        batch_size=4,
        num_minibatches=4,
        num_updates_per_batch=1,
        num_evals=2,
        num_eval_envs=4,
        network_factory=small,
        seed=0,
        progress_fn=lambda step, m: progress.append((step, m)),
    )
    assert len(progress) == 2 and progress[-1][0] > 0  # an evaluation after training
    for key in ("eval/episode_reward", "training/policy_loss", "training/v_loss"):
        assert key in metrics and math.isfinite(float(metrics[key])), key
    assert all(np.isfinite(np.asarray(x)).all() for x in jax.tree_util.tree_leaves(params))


def test_metrics_sum_to_per_episode_counts_and_the_pose_is_in_info():
    """Brax's evaluator sums ``metrics`` over an episode (``eval/episode_<name>``): the sums are
    the episode's reward, rewarded visits, touches, centre and arm entries, counted here from
    the task state step by step; the pose (a level, meaningless summed) is in ``info``."""
    from brax.envs.wrappers.training import EvalWrapper

    wrapped = RLWrapper(RelightWrapper(ENV))
    evaluator = EvalWrapper(brax_training_wrap(wrapped, episode_length=400))
    steps = 400
    # drive straight out of the centre along an arm and back, then turn: touches, entries
    forward = jnp.tile(jnp.array([[1.0, 1.0]]), (40, 1))
    turn = jnp.tile(jnp.array([[1.0, -1.0]]), (9, 1))
    back = jnp.tile(jnp.array([[-1.0, -1.0]]), (40, 1))
    pattern = jnp.concatenate([forward, back, turn])
    actions = jnp.tile(pattern, (steps // pattern.shape[0] + 1, 1))[:steps]

    def run(key):
        state = evaluator.reset(key[None])

        def step(state, action):
            state = evaluator.step(state, action[None])
            task = state.pipeline_state["task"]
            return state, (state.reward[0], task.touching[0], task.on_centre[0],
                           task.centre_entered[0], state.info["x"][0])  # fmt: skip

        return jax.lax.scan(step, state, actions)

    final, (reward, touching, on_centre, entered, x) = jax.jit(run)(jax.random.PRNGKey(2)[None][0])
    sums = final.info["eval_metrics"].episode_metrics
    reward, touching, on_centre = np.asarray(reward), np.asarray(touching), np.asarray(on_centre)
    start = np.ones((1, 4), bool) & False
    new_touches = np.sum(touching & ~np.concatenate([start, touching[:-1]]))
    left_centre = np.sum(np.concatenate([[True], on_centre[:-1]]) & ~on_centre)
    np.testing.assert_allclose(float(sums["reward"][0]), reward.sum(), rtol=1e-6)
    assert float(sums["rewarded_visits"][0]) == np.sum(reward > 0)
    assert float(sums["touches"][0]) == new_touches > 0
    assert float(sums["arm_entries"][0]) == left_centre > 0
    assert float(sums["centre_entries"][0]) == np.sum(np.asarray(entered))
    assert not {"x", "y", "yaw", "battery", "upright"} & set(sums)
    assert np.ptp(np.asarray(x)) > 0.3  # the true pose travels in info
