"""The differentially rewarded plus-maze protocol (Koene et al., sec. 4 and 5) as an
environment wrapper: the lights, the rewards and the stage schedule.

Three stages, 10,250 control steps in all (:class:`PlusMazeProtocol`):

1. pre-training test (3000 steps): all lights lit; no reward (the amygdala holds only the
   pre-conditioned light value); the rat explores in an order set by its starting orientation
   while the hippocampus maps the maze; when every light is off and the rat is back on the centre
   sensor, all are lit again (a new trial);
2. training (3500 steps): guided trials -- only the light of the arm to visit next is lit, in
   descending order of reward; touching its end wall delivers the arm's reward; on return to the
   centre the next arm is lit; the amygdala learns place values;
3. recall (3750 steps): all lights lit, each turned off when visited (and rewarded); relit as in
   pre-training.

:class:`TaskProtocol` wraps the plus maze (as Brax's wrappers wrap an environment,
``brax/envs/wrappers/training.py``): ``reset`` draws the seed's arm-to-reward mapping and
withholds the rewards of pre-training, ``step`` runs the maze's step and then the protocol's
schedule; its state (:class:`ProtocolState`: the true mapping, the next guided arm, the step
count) rides in ``state.info["protocol"]``, so the closed loop that runs it only runs.
"""

from __future__ import annotations

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np

from neurorat._core.modules import pytree_dataclass
from neurorat._core.sorting import argsort
from neurorat.environments.base import Env, State, Wrapper
from neurorat.environments.maze import Maze
from neurorat.environments.task import set_arm_rewards, set_lights


@dataclasses.dataclass(frozen=True)
class PlusMazeProtocol:
    """Stage lengths in control steps (the paper's 3000, 3500, 3750) and whether pre-training
    visits are rewarded (no: pre-training is the untrained control)."""

    pretraining: int = 3000
    training: int = 3500
    recall: int = 3750
    pretraining_rewards: bool = False

    @property
    def total(self) -> int:
        """Control steps of the whole protocol."""
        return self.pretraining + self.training + self.recall

    @property
    def boundaries(self) -> tuple[int, int]:
        """First step of training and of recall."""
        return self.pretraining, self.pretraining + self.training

    def stage_of(self, step: np.ndarray) -> np.ndarray:
        """Stage index (0, 1, 2) of each 0-based step."""
        a, b = self.boundaries
        return (np.asarray(step) >= a).astype(int) + (np.asarray(step) >= b).astype(int)


def maze_for_brain() -> Maze:
    """The maze of the replication: arms 0.40 m wide (room for the 0.12 m robot and its
    whiskers to turn), a centre lamp 0.16 m across, and whisker-range touches -- a touch of the
    end wall's panel counts when the bumper is within 4 cm of it (whisker contact), before the
    collision reflex backs off."""
    return Maze(arm_width=0.40, panel_width=0.25, touch_margin=0.04, beacon_radius=0.08)


@pytree_dataclass
class ProtocolState:
    """The true arm-to-reward mapping (4,), the index of the next guided arm and the number of
    steps taken."""

    arm_reward: jax.Array
    guide: jax.Array
    step: jax.Array


class TaskProtocol(Wrapper):
    """The plus maze run under ``protocol`` (a :class:`PlusMazeProtocol`): see the module
    docstring."""

    def __init__(self, env: Env, protocol: PlusMazeProtocol = PlusMazeProtocol()):
        super().__init__(env)
        self.protocol = protocol

    def reset(self, rng: jax.Array) -> State:
        """The maze's reset, its rewards withheld in pre-training (unless the protocol rewards
        it), and the protocol's state: the seed's true mapping, no guided arm, step 0."""
        state = self.env.reset(rng)
        mapping = state.info["task"].arm_reward
        if not self.protocol.pretraining_rewards:
            state = set_arm_rewards(state, jnp.zeros(4))
        zero = jnp.zeros((), jnp.int32)
        return state.replace(info=state.info | {"protocol": ProtocolState(mapping, zero, zero)})

    def step(self, state: State, action: jax.Array) -> State:
        """The maze's step, then the lights and rewards after it.

        A stage starts with every light off, so the rat returns to the lit centre; its first
        trial begins when the rat enters the centre: all lights lit (pre-training, recall), or
        the next guided arm's light (training, in descending order of reward). A trial ends when
        no light is left and the rat is back on the centre sensor, which starts the next trial.
        """
        pstate = state.info["protocol"]
        state = self.env.step(state, action)
        train_start, recall_start = self.protocol.boundaries
        nxt = pstate.step + 1
        task = state.info["task"]
        stage = (nxt >= train_start).astype(jnp.int32) + (nxt >= recall_start)
        stage_start = (nxt == train_start) | (nxt == recall_start)
        back = task.centre_entered & ~jnp.any(task.lit) & ~stage_start
        guide = jnp.where(nxt == train_start, -1, pstate.guide)
        guide = jnp.where(back & (stage == 1), (guide + 1) % 4, guide)
        guided = jax.nn.one_hot(argsort(-pstate.arm_reward)[guide], 4) > 0
        lit = jnp.where(stage_start, jnp.zeros(4, bool), task.lit)
        lit = jnp.where(back, jnp.where(stage == 1, guided, jnp.ones(4, bool)), lit)
        state = set_lights(state, lit)
        rewards = jnp.where(nxt >= train_start, pstate.arm_reward, task.arm_reward)
        state = set_arm_rewards(state, rewards)
        protocol = ProtocolState(pstate.arm_reward, guide, nxt)
        return state.replace(info=state.info | {"protocol": protocol})
