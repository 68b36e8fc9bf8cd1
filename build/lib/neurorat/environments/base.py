"""The environment interface of Brax (``brax.envs.base``'s ``Env`` and ``State``), without Brax.

Importing anything from Brax runs ``brax/__init__``, which imports MuJoCo and MJX, and
``brax.envs.base`` runs ``brax/envs/__init__``, which imports every Brax environment: about a
second of every start-up (``docs/benchmarks.md``). The kinematic rat needs none of it, so the
plus maze's ``Env`` and ``State`` are declared here with Brax's names, fields and methods;
Brax is imported only for Brax physics (:mod:`neurorat.environments.brax_backend`) and for
Brax's RL trainers (:mod:`neurorat.environments.wrappers`), whose wrappers use only what is
declared here (``state.replace``, the fields, ``env.reset``/``step``/``unwrapped``).
"""

from __future__ import annotations

import abc
import dataclasses
from typing import Any

import jax

from neurorat._pytree import pytree_dataclass


@pytree_dataclass
class State:
    """Environment state, field for field Brax's ``brax.envs.base.State``: the physics
    (``pipeline_state``), the observation, the step's reward, ``done``, and the ``metrics``
    and ``info`` dicts (wrappers add keys to them)."""

    pipeline_state: Any
    obs: Any
    reward: jax.Array
    done: jax.Array
    metrics: dict = dataclasses.field(default_factory=dict)
    info: dict = dataclasses.field(default_factory=dict)

    def replace(self, **changes) -> State:
        """A copy with the fields ``changes`` names set (Brax's ``State.replace``)."""
        return dataclasses.replace(self, **changes)


class Env(abc.ABC):
    """An environment with Brax's interface (``brax.envs.base.Env``): pure ``reset(rng)`` and
    ``step(state, action)``, the sizes of observation and action, and the physics backend."""

    @abc.abstractmethod
    def reset(self, rng: jax.Array) -> State:
        """Resets the environment to an initial state."""

    @abc.abstractmethod
    def step(self, state: State, action: jax.Array) -> State:
        """Runs one step of the environment's dynamics."""

    @property
    @abc.abstractmethod
    def observation_size(self):
        """The size of the observation returned by ``reset`` and ``step``."""

    @property
    @abc.abstractmethod
    def action_size(self) -> int:
        """The size of the action ``step`` expects."""

    @property
    @abc.abstractmethod
    def backend(self) -> str:
        """The physics backend the environment was built with."""

    @property
    def unwrapped(self) -> Env:
        """The environment itself (a wrapper gives the one it wraps)."""
        return self
