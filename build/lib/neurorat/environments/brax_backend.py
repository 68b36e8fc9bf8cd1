"""Brax backend: the MJCF rat and maze stepped with a Brax pipeline (``mjx`` by default).

`BraxRat` is a `brax.envs.base.PipelineEnv` over the system loaded from `maze_mjcf`; its
``start`` / ``advance`` / ``pose`` methods give the same physics interface as `KinematicRat`, so
`PlusMaze` composes either with the same sensors and task logic. Its own ``reset`` / ``step``
(the `Env` interface) expose the bare physics with the generalized coordinates as observation.

Generalized coordinates: ``q = [x, y, z, qw, qx, qy, qz, left_wheel, right_wheel]`` (free joint,
then the two wheel hinges); ``ctrl`` = (left, right) wheel angular speed targets in rad/s.
"""

from __future__ import annotations

# First: Brax, with MJX's "Failed to import warp" lines dropped (see _brax_import).
from neurorat.environments import _brax_import  # noqa: F401

# isort: split

import math
import warnings

import jax
import jax.numpy as jnp
from brax.envs.base import PipelineEnv, State
from brax.io import mjcf

from neurorat.environments.maze import Maze
from neurorat.environments.mjcf import PHYSICS_DT, maze_mjcf

#: Pipelines that drive this wheeled model sensibly (``positional`` and ``spring`` do not).
PIPELINES = ("mjx", "generalized")


def yaw_quaternion(yaw: jnp.ndarray) -> jnp.ndarray:
    """Unit quaternion (w, x, y, z) of a rotation by `yaw` about +z."""
    return jnp.stack([jnp.cos(yaw / 2), 0.0 * yaw, 0.0 * yaw, jnp.sin(yaw / 2)])


def quaternion_yaw(quat: jnp.ndarray) -> jnp.ndarray:
    """Yaw (rad) of a unit quaternion (w, x, y, z)."""
    w, x, y, z = quat[0], quat[1], quat[2], quat[3]
    return jnp.arctan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))


def quaternion_up(quat: jnp.ndarray) -> jnp.ndarray:
    """World z component of the body's z axis (1 upright, 0 on its side, -1 upside down)."""
    x, y = quat[1], quat[2]
    return 1 - 2 * (x * x + y * y)


def load_system(maze: Maze):
    """Brax `System` of the maze (MJCF generated from `maze`, loaded with ``mjcf.loads``)."""
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message="Brax System, piplines")
        return mjcf.loads(maze_mjcf(maze))


class BraxRat(PipelineEnv):
    """The rat and maze in a Brax pipeline, with one control step = `n_frames` physics steps."""

    def __init__(self, maze: Maze, control_dt: float, pipeline: str = "mjx"):
        """Build the system from `maze`; `control_dt` must be a multiple of the 5 ms physics step."""
        if pipeline not in PIPELINES:
            raise ValueError(f"pipeline {pipeline!r} not in {PIPELINES}")
        n_frames = round(control_dt / PHYSICS_DT)
        if n_frames < 1 or not math.isclose(n_frames * PHYSICS_DT, control_dt, rel_tol=1e-6):
            raise ValueError(
                f"control_dt={control_dt} must be a positive multiple of the physics step "
                f"{PHYSICS_DT}"
            )
        super().__init__(load_system(maze), backend=pipeline, n_frames=n_frames)
        self.maze = maze

    def start(self, pose: jnp.ndarray):
        """Pipeline state with the rat resting on its wheels at `pose` (x, y, yaw)."""
        pose = jnp.asarray(pose, jnp.float32)
        z = jnp.asarray(self.sys.init_q[2], jnp.float32)
        q = jnp.concatenate([pose[:2], z[None], yaw_quaternion(pose[2]), jnp.zeros(2)])
        return self.pipeline_init(q, jnp.zeros(self.sys.qd_size()))

    def advance(self, pipeline_state, wheel_speed: jnp.ndarray):
        """Advance one control step with (left, right) wheel speed targets in rad/s."""
        return self.pipeline_step(pipeline_state, wheel_speed)

    def step(self, state: State, action: jax.Array) -> State:
        """Bare-physics `Env` step: `action` = (left, right) wheel speed targets in rad/s."""
        physics = self.advance(state.pipeline_state, action)
        return state.replace(pipeline_state=physics, obs=physics.q)

    def reset(self, rng: jax.Array) -> State:
        """Bare-physics `Env` reset: the rat at the centre facing a random direction."""
        yaw = jax.random.uniform(rng, (), minval=-jnp.pi, maxval=jnp.pi)
        physics = self.start(jnp.stack([0.0, 0.0, yaw]))
        zero = jnp.zeros(())
        return State(physics, physics.q, zero, zero)

    @staticmethod
    def pose(pipeline_state) -> jnp.ndarray:
        """True planar pose (x, y, yaw) of the rat body."""
        q = pipeline_state.q
        return jnp.stack([q[0], q[1], quaternion_yaw(q[3:7])])

    @staticmethod
    def wheel_angle(pipeline_state) -> jnp.ndarray:
        """Accumulated (left, right) wheel joint angles (rad)."""
        return pipeline_state.q[7:9]

    @staticmethod
    def upright(pipeline_state) -> jnp.ndarray:
        """Whether the rat stands on its wheels (body z axis within ~25 degrees of vertical)."""
        q = pipeline_state.q
        return (quaternion_up(q[3:7]) > 0.9) & jnp.all(jnp.isfinite(q))
