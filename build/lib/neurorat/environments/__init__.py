"""The plus maze: geometry, Brax and kinematic physics, rat sensors and task logic.

Public API::

    Maze, Robot, Landmark               the one description of maze and robot geometry
    PlusMaze(physics="kinematic" | "brax", maze=Maze(), rewards=(7, 5, 3, 1), control_dt=0.05)
    PHYSICS, DEFAULT_PHYSICS, ARM_NAMES, DEFAULT_REWARDS   the task's names (neurorat.constants)
    Observation, Vision, TaskState      pytrees in ``State.obs`` and ``State.info["task"]``
    set_lights, set_arm_rewards, lights, phase_step     pure functions for protocols
    rollout, tour, steer                scripted / open-loop runs
    plot_maze                           top-view figure
    RLWrapper, RelightWrapper           for RL trainers: flat obs, resettable task, recall trials
    Env, State                          Brax's environment interface (neurorat.environments.base)

Brax (and with it MuJoCo and MJX) is imported only where it is used: Brax physics
(``PlusMaze("brax")``) and the RL wrappers, which load on first use.
"""

import importlib

from neurorat.environments.base import Env, State
from neurorat.environments.kinematic import KinematicState
from neurorat.environments.maze import ARM_NAMES, Landmark, Maze, Robot, wall_segments
from neurorat.environments.observation import Observation
from neurorat.environments.plus_maze import DEFAULT_PHYSICS, DEFAULT_REWARDS, PHYSICS, PlusMaze
from neurorat.environments.rollout import rollout
from neurorat.environments.scripted import steer, tour
from neurorat.environments.task import (
    TaskState,
    lights,
    phase_step,
    set_arm_rewards,
    set_lights,
)
from neurorat.environments.vision import Vision

_WRAPPERS = ("RLWrapper", "RelightWrapper", "flatten_observation", "observation_layout")
"""Names of :mod:`neurorat.environments.wrappers`, which imports Brax: loaded on first use."""


def __getattr__(name: str):
    if name in _WRAPPERS:
        value = getattr(importlib.import_module("neurorat.environments.wrappers"), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'neurorat.environments' has no attribute {name!r}")


def plot_maze(*args, **kwargs):
    """Top-view figure of the maze; see `neurorat.environments.plot.plot_maze`."""
    from neurorat.environments.plot import plot_maze as _plot_maze  # matplotlib only when used

    return _plot_maze(*args, **kwargs)


__all__ = [
    "ARM_NAMES",
    "DEFAULT_PHYSICS",
    "DEFAULT_REWARDS",
    "Env",
    "KinematicState",
    "Landmark",
    "Maze",
    "Observation",
    "PHYSICS",
    "PlusMaze",
    "RLWrapper",
    "RelightWrapper",
    "Robot",
    "State",
    "TaskState",
    "Vision",
    "flatten_observation",
    "lights",
    "observation_layout",
    "phase_step",
    "plot_maze",
    "rollout",
    "set_arm_rewards",
    "set_lights",
    "steer",
    "tour",
    "wall_segments",
]
