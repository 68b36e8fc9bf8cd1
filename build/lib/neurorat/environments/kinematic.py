"""Kinematic backend: exact differential-drive motion with disc-against-segment wall collision.

The robot is a disc of radius ``robot.body_radius``. Over one control step the wheel speeds are
constant, so the body moves on an exact circular arc (or a straight line when the wheels turn
equally). The arc is split into just enough sub-arcs that none is longer than half the body
radius (one sub-arc at the default 50 ms step), and after each the disc is pushed out of any
wall it penetrates, along the wall's normal: the robot stops at walls it drives into head-on
and slides along walls it meets at an angle. Heading is not changed by collisions. Wheels keep
turning against a wall (they slip), so odometry reports the commanded wheel rotation.
"""

from __future__ import annotations

import dataclasses
import math

import jax
import jax.numpy as jnp

from neurorat.environments.geometry import closest_points, wrap_angle
from neurorat.environments.maze import Maze, Robot, as_jax, wall_segments


@jax.tree_util.register_dataclass
@dataclasses.dataclass(frozen=True)
class KinematicState:
    """Pipeline state of the kinematic backend.

    Attributes:
        pose: (3,) x, y (m) and yaw (rad, wrapped to (-pi, pi]).
        wheel_angle: (2,) accumulated left and right wheel angles (rad).
    """

    pose: jnp.ndarray
    wheel_angle: jnp.ndarray


def arc_step(pose: jnp.ndarray, speed: jnp.ndarray, yaw_rate: jnp.ndarray, dt: float):
    """Exact pose after moving at constant `speed` (m/s) and `yaw_rate` (rad/s) for `dt` s."""
    x, y, yaw = pose[0], pose[1], pose[2]
    dyaw = yaw_rate * dt
    turning = jnp.abs(dyaw) > 1e-6
    safe_rate = jnp.where(turning, yaw_rate, 1.0)
    arc_dx = speed / safe_rate * (jnp.sin(yaw + dyaw) - jnp.sin(yaw))
    arc_dy = -speed / safe_rate * (jnp.cos(yaw + dyaw) - jnp.cos(yaw))
    # Second-order midpoint heading for tiny turns: error O(dyaw^2 * speed * dt).
    mid = yaw + dyaw / 2
    line_dx, line_dy = speed * dt * jnp.cos(mid), speed * dt * jnp.sin(mid)
    dx = jnp.where(turning, arc_dx, line_dx)
    dy = jnp.where(turning, arc_dy, line_dy)
    return jnp.stack([x + dx, y + dy, wrap_angle(yaw + dyaw)])


def push_out_of_walls(xy: jnp.ndarray, radius: float, segments: jnp.ndarray) -> jnp.ndarray:
    """Move a disc centre `xy` (2,) out of every wall segment it penetrates, one wall at a time.

    Walls are processed in sequence so that two walls meeting at a corner do not push twice.
    """
    for _ in range(2):  # a second pass settles concave corners (end-wall corners)
        for k in range(segments.shape[0]):
            closest = closest_points(xy, segments[k : k + 1])[0]
            offset = xy - closest
            dist = jnp.linalg.norm(offset)
            normal = offset / jnp.maximum(dist, 1e-9)
            depth = jnp.maximum(radius - dist, 0.0)
            xy = xy + depth * normal
    return xy


@dataclasses.dataclass(frozen=True)
class KinematicRat:
    """Differential-drive kinematics in the maze: ``start`` and ``advance`` on `KinematicState`."""

    maze: Maze
    control_dt: float

    @property
    def robot(self) -> Robot:
        """The robot description."""
        return self.maze.robot

    @property
    def n_subarcs(self) -> int:
        """Number of collision checks per control step (each sub-arc <= half the body radius)."""
        r = self.robot
        longest = r.wheel_radius * r.max_wheel_speed * self.control_dt
        return max(1, math.ceil(longest / (0.5 * r.body_radius)))

    def start(self, pose: jnp.ndarray) -> KinematicState:
        """State at `pose` (3,) with both wheel angles zero."""
        return KinematicState(pose=jnp.asarray(pose, jnp.float32), wheel_angle=jnp.zeros(2))

    def advance(self, state: KinematicState, wheel_speed: jnp.ndarray) -> KinematicState:
        """Advance one control step with (left, right) wheel angular speeds in rad/s."""
        r = self.robot
        wl, wr = wheel_speed[0], wheel_speed[1]
        speed = r.wheel_radius * (wl + wr) / 2
        yaw_rate = r.wheel_radius * (wr - wl) / r.axle_length
        segments = as_jax(wall_segments(self.maze))
        dt = self.control_dt / self.n_subarcs
        pose = state.pose
        for _ in range(self.n_subarcs):
            pose = arc_step(pose, speed, yaw_rate, dt)
            xy = push_out_of_walls(pose[:2], r.body_radius, segments)
            pose = jnp.concatenate([xy, pose[2:]])
        wheel_angle = state.wheel_angle + wheel_speed * self.control_dt
        return KinematicState(pose=pose, wheel_angle=wheel_angle)

    @staticmethod
    def pose(state: KinematicState) -> jnp.ndarray:
        """True pose (x, y, yaw)."""
        return state.pose

    @staticmethod
    def wheel_angle(state: KinematicState) -> jnp.ndarray:
        """Accumulated (left, right) wheel angles (rad)."""
        return state.wheel_angle

    @staticmethod
    def upright(state: KinematicState) -> jnp.ndarray:
        """The kinematic rat never tips over."""
        return jnp.ones((), bool)
