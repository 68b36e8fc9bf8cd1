"""Wrappers, in the style of Brax's, that make `PlusMaze` an environment RL trainers train on.

Brax's trainers (``brax.training.agents.ppo.train``, SAC, ...) feed ``state.obs`` straight into
``flax.linen.Dense``, so it must be an array (or a dict of arrays picked by ``obs_key``), and they
reset finished episodes with Brax's ``AutoResetWrapper``, which restores only ``pipeline_state``
and ``obs``. `PlusMaze` keeps the structured `Observation` for the brain and its task state in
``info``; `RLWrapper` adapts both::

    from brax.training.agents.ppo import train as ppo
    from neurorat.environments import PlusMaze, RelightWrapper, RLWrapper

    env = RLWrapper(RelightWrapper(PlusMaze("kinematic")))
    make_policy, params, metrics = ppo.train(env, num_timesteps=..., episode_length=500)

- `RLWrapper`: ``action`` in [-1, 1] (the range of Brax's tanh-normal policies) is scaled to
  wheel speeds by `Robot.max_wheel_speed`; ``obs`` is one float32 vector of `observation_size` entries, the `Observation`'s
  fields in declaration order (`observation_layout` names each field's slice; booleans are 0/1),
  or ``{obs_key: vector}``; the task state (`TaskState`) moves from ``info["task"]`` into
  ``pipeline_state["task"]`` (physics in ``pipeline_state["physics"]``), so an automatic reset
  restores the lights, the battery and the arm-to-reward mapping together with the rat.
- `RelightWrapper`: the recall stage's trial rule of `PlusMazeExperiment`: when the rat enters
  the centre with every light off, all four are lit again (without it, an episode has one
  trial: each arm pays once).

``reward`` is the task's: the battery's rise during the step, i.e. the arm's reward magnitude
on the step the rat touches the end wall of a lit arm, else 0. ``done`` is the env's (the task
never ends by itself; 1.0 only when the Brax rat tips over or goes non-finite), so episodes end
where Brax's ``EpisodeWrapper`` truncates them at ``episode_length``.
"""

from __future__ import annotations

# First: Brax, with MJX's "Failed to import warp" lines dropped (see _brax_import).
from neurorat.environments import _brax_import  # noqa: F401

# isort: split

import math

import jax
import jax.numpy as jnp
from brax.envs.base import Env, State, Wrapper

from neurorat.environments.observation import Observation
from neurorat.environments.task import set_lights


def observation_layout(env: Env) -> dict[str, slice]:
    """Where each sensor lies in the flat observation of `env` (a `PlusMaze` or a wrapper of one).

    Field paths in the `Observation`'s declaration order, e.g. ``{"vision.panel_direction":
    slice(0, 4), ..., "centre_floor": slice(32, 33)}``; the sizes come from the env's own
    observation (traced abstractly, nothing is computed), not from a second list of sizes.
    """
    obs = jax.eval_shape(env.reset, jax.random.PRNGKey(0)).obs
    if not isinstance(obs, Observation):
        raise TypeError(
            f"expected an env whose obs is an Observation (a PlusMaze), got obs of type "
            f"{type(obs).__name__}"
        )
    layout, start = {}, 0
    for path, leaf in jax.tree_util.tree_flatten_with_path(obs)[0]:
        size = math.prod(leaf.shape)
        layout[jax.tree_util.keystr(path, simple=True, separator=".")] = slice(start, start + size)
        start += size
    return layout


def flatten_observation(obs: Observation) -> jax.Array:
    """`obs` as one float32 vector (the last axis), in `observation_layout` order.

    Leading batch axes are kept: a batch of observations (``battery`` of shape ``(B,)``) gives
    ``(B, observation_size)``.
    """
    batch = jnp.shape(obs.battery)  # battery is a scalar per rat
    leaves = jax.tree_util.tree_leaves(obs)
    return jnp.concatenate([jnp.reshape(x, batch + (-1,)).astype(jnp.float32) for x in leaves], -1)


class RLWrapper(Wrapper):
    """`PlusMaze` as Brax's trainers expect it: a flat array observation and a resettable task.

    Args:
        env: a `PlusMaze` (or a wrapper of one, e.g. `RelightWrapper`) with its structured obs.
        obs_key: None (default) for ``obs`` = the flat vector; a name (e.g. ``"state"``) for
            ``obs = {obs_key: vector}``, the dict convention that Brax's networks select from
            with ``policy_obs_key`` / ``value_obs_key``.

    ``action`` (left, right) in [-1, 1] is scaled by the robot's ``max_wheel_speed`` (so 1 is
    full speed forward); beyond that range the env clips it. The env's ``info["task"]``
    travels as ``pipeline_state["task"]`` (and is absent from ``info``), so Brax's
    ``AutoResetWrapper`` resets it with the physics; ``reward``, ``done``, ``metrics`` and the
    rest of ``info`` pass through unchanged.
    """

    def __init__(self, env: Env, obs_key: str | None = None):
        if obs_key is not None and not (isinstance(obs_key, str) and obs_key):
            raise ValueError(f"obs_key must be None or a non-empty string, got {obs_key!r}")
        super().__init__(env)
        self.obs_key = obs_key
        #: ``{field path: slice}`` of the flat observation (see `observation_layout`).
        self.layout = observation_layout(env)
        self.max_wheel_speed = float(env.maze.robot.max_wheel_speed)

    def reset(self, rng: jax.Array) -> State:
        """The env's reset, with the flat observation and the task in ``pipeline_state``."""
        return self._outer(self.env.reset(rng))

    def step(self, state: State, action: jax.Array) -> State:
        """One step with wheel speeds ``action * max_wheel_speed`` on the state the env knows (the
        task back in ``info``); the result flattened."""
        inner = state.replace(
            pipeline_state=state.pipeline_state["physics"],
            info=state.info | {"task": state.pipeline_state["task"]},
        )
        return self._outer(self.env.step(inner, jnp.asarray(action) * self.max_wheel_speed))

    def _outer(self, state: State) -> State:
        flat = flatten_observation(state.obs)
        info = {k: v for k, v in state.info.items() if k != "task"}
        return state.replace(
            pipeline_state={"physics": state.pipeline_state, "task": state.info["task"]},
            obs=flat if self.obs_key is None else {self.obs_key: flat},
            info=info,
        )

    @property
    def observation_size(self) -> int | dict[str, tuple[int]]:
        """Length of the flat observation, or ``{obs_key: (length,)}`` with `obs_key`."""
        size = max(s.stop for s in self.layout.values())
        return size if self.obs_key is None else {self.obs_key: (size,)}


class RelightWrapper(Wrapper):
    """The recall stage's trials: entering the centre with every light off lights all four.

    The same rule as `PlusMazeExperiment`'s recall stage (a trial ends when no light is left
    and the rat is back on the centre sensor, which starts the next). The new lights show in
    the observation from the next step on, as with `set_lights`.
    """

    def step(self, state: State, action: jax.Array) -> State:
        """The env's step, then the lights relit if the rat came back to the centre."""
        state = self.env.step(state, action)
        task = state.info["task"]
        back = task.centre_entered & ~jnp.any(task.lit)
        return set_lights(state, task.lit | back)
