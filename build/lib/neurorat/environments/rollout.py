"""Open-loop rollouts: one `jax.lax.scan` of `PlusMaze.step` over a sequence of wheel commands."""

from __future__ import annotations

import jax
import jax.numpy as jnp

from neurorat.environments.base import Env, State


def rollout(env: Env, state: State, actions: jnp.ndarray) -> tuple[State, dict]:
    """Step `env` from `state` through `actions` (T, 2); returns the final state and a trace.

    The trace holds, per step, the true ``pose`` (T, 3), ``reward`` (T,), ``done`` (T,) and
    ``obs`` (the observation pytree with a leading time axis). Wrap in `jax.jit` (and `jax.vmap`
    over a batch of states and actions) at the call site.
    """

    def one_step(state, action):
        state = env.step(state, action)
        trace = {
            "pose": state.info["pose"],
            "reward": state.reward,
            "done": state.done,
            "obs": state.obs,
        }
        return state, trace

    return jax.lax.scan(one_step, state, actions)
