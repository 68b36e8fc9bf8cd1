"""The plus maze: geometry, Brax and kinematic physics, rat sensors and task logic.

Public API::

    Maze, Robot, Landmark               the one description of maze and robot geometry
    PlusMaze(physics="kinematic" | "brax", maze=Maze(), rewards=(7, 5, 3, 1), control_dt=0.05)
    PHYSICS, DEFAULT_PHYSICS, ARM_NAMES, DEFAULT_REWARDS   the task's names (neurorat.environments.constants)
    Observation, Vision, TaskState      pytrees in ``State.obs`` and ``State.info["task"]``
    set_lights, set_arm_rewards, lights, phase_step     pure functions for protocols
    rollout, tour, steer                scripted / open-loop runs
    plot_maze                           top-view figure
    RLWrapper, RelightWrapper           for RL trainers: flat obs, resettable task, recall trials
    Env, State                          Brax's environment interface (neurorat.environments.base)

Brax (and with it MuJoCo and MJX) is imported only where it is used: Brax physics
(``PlusMaze("brax")``) and the RL wrappers, which load on first use.
"""

from neurorat._core.lazy import lazy_attributes

_NAMES = {
    "Env": "base",
    "State": "base",
    "KinematicState": "kinematic",
    "ARM_NAMES": "constants",
    "DEFAULT_PHYSICS": "constants",
    "DEFAULT_REWARDS": "constants",
    "PHYSICS": "constants",
    "Landmark": "maze",
    "Maze": "maze",
    "Robot": "maze",
    "wall_segments": "maze",
    "Observation": "observation",
    "PlusMaze": "plus_maze",
    "rollout": "open_loop",
    "steer": "scripted",
    "tour": "scripted",
    "TaskState": "task",
    "lights": "task",
    "phase_step": "task",
    "set_arm_rewards": "task",
    "set_lights": "task",
    "Vision": "vision",
    "plot_maze": "plot",
    "RLWrapper": "wrappers",
    "RelightWrapper": "wrappers",
    "flatten_observation": "wrappers",
    "observation_layout": "wrappers",
}

__getattr__, __dir__, __all__ = lazy_attributes(
    __name__, {name: f"{__name__}.{module}" for name, module in _NAMES.items()}
)
