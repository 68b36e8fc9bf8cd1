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
"""

# First: Brax, with MJX's "Failed to import warp" lines dropped (see _brax_import).
from neurorat.environments import _brax_import  # noqa: F401, I001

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
from neurorat.environments.wrappers import (
    RelightWrapper,
    RLWrapper,
    flatten_observation,
    observation_layout,
)


def plot_maze(*args, **kwargs):
    """Top-view figure of the maze; see `neurorat.environments.plot.plot_maze`."""
    from neurorat.environments.plot import plot_maze as _plot_maze  # matplotlib only when used

    return _plot_maze(*args, **kwargs)


__all__ = [
    "ARM_NAMES",
    "DEFAULT_PHYSICS",
    "DEFAULT_REWARDS",
    "KinematicState",
    "Landmark",
    "Maze",
    "Observation",
    "PHYSICS",
    "PlusMaze",
    "RLWrapper",
    "RelightWrapper",
    "Robot",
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
