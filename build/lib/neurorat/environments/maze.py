"""The plus maze and the rat robot, described once.

`Maze` is the single source of geometry: the MJCF model (`mjcf.py`), the wall segments used by
the kinematic backend, the whiskers and visual occlusion, the visual objects and the task logic
(end-wall touches, the centre floor sensor) are all derived from it.

The seed paper (Koene et al.) leaves all dimensions open; the defaults are rat-scale choices:

- arms 1.0 m from the maze centre to the inner face of the end wall, 0.30 m wide, walls 0.15 m high
  and 0.02 m thick (a real rat plus maze has arms of ~0.5-1 m and ~0.1 m wide; the robot is
  bigger than a rat, so the arms are wider);
- the robot is a 0.06 m radius disc (its bumper), two sphere wheels of radius 0.03 m on an axle
  of 0.10 m, eyes 0.09 m above the floor, whiskers reaching 0.05 m beyond the bumper;
- the four arms point east (+x, arm 0), north (+y, arm 1), west (-x, arm 2) and south (-y, arm 3);
- a lamp (the centre beacon) hangs 0.30-0.40 m above the maze centre; a floor touch sensor of
  radius 0.10 m sits under it;
- two external landmarks of different shape and colour stand outside the maze, at different
  distances and not symmetric about any maze axis, so that they tell the arms apart; they are
  1.2 and 1.0 m tall, so they are seen over the walls except when the rat is close to a wall
  that stands between it and the landmark (eye 0.09 m, walls 0.15 m).

Coordinates: metres, x east, y north, z up, the maze centre at the origin, yaw counter-clockwise
from +x.
"""

from __future__ import annotations

import dataclasses
import math

import jax.numpy as jnp
import numpy as np

from neurorat.constants import ARM_NAMES  # noqa: F401  (re-exported: the arms' compass names)


@dataclasses.dataclass(frozen=True)
class Landmark:
    """An external landmark: a vertical prism outside the maze.

    Attributes:
        name: label (landmarks are labeled objects for the rat).
        position: (x, y) of its axis in metres.
        radius: radius (cylinder) or half-side (box) in metres; vision treats it as a disc.
        height: height of its top above the floor in metres.
        shape: ``"cylinder"`` or ``"box"`` (physics and plotting only).
        rgba: colour.
    """

    name: str
    position: tuple[float, float]
    radius: float
    height: float
    shape: str
    rgba: tuple[float, float, float, float]


@dataclasses.dataclass(frozen=True)
class Robot:
    """The wheeled rat robot (dimensions in metres, masses in kg, speeds in rad/s).

    The drive is a differential drive: ``speed = wheel_radius * (wl + wr) / 2`` and
    ``yaw_rate = wheel_radius * (wr - wl) / axle_length`` for wheel angular speeds ``wl, wr``.
    """

    body_radius: float = 0.06  # the bumper disc: the only part that touches walls
    wheel_radius: float = 0.03
    axle_length: float = 0.10  # distance between the two wheel contact points
    max_wheel_speed: float = 20.0  # rad/s -> 0.6 m/s top speed
    eye_height: float = 0.09
    whisker_reach: float = 0.05  # beyond the bumper
    body_mass: float = 0.5
    wheel_mass: float = 0.05


@dataclasses.dataclass(frozen=True)
class Maze:
    """Frozen description of the plus maze from which every other part is generated.

    Attributes:
        arm_length: distance from the maze centre to the inner face of each end wall (m).
        arm_width: inner width of each arm (m).
        wall_height: wall height (m).
        wall_thickness: wall thickness (m); walls lie outside the inner faces.
        panel_width: width of the coloured panel on each end wall (m), centred on the wall.
        panel_colours: rgba of the four end panels when lit (grey when off), in arm order.
        centre_radius: radius of the centre floor touch sensor (m).
        beacon_radius: radius of the lamp above the centre (m).
        beacon_bottom, beacon_top: heights of the lamp's lower and upper ends (m).
        touch_margin: the rat touches an end wall when its bumper is within this distance (m).
        landmarks: the two external landmarks.
        robot: the robot's dimensions.
    """

    arm_length: float = 1.0
    arm_width: float = 0.30
    wall_height: float = 0.15
    wall_thickness: float = 0.02
    panel_width: float = 0.20
    panel_colours: tuple[tuple[float, float, float, float], ...] = (
        (1.0, 0.2, 0.2, 1.0),
        (0.2, 0.8, 0.2, 1.0),
        (0.2, 0.4, 1.0, 1.0),
        (1.0, 0.8, 0.1, 1.0),
    )
    centre_radius: float = 0.10
    beacon_radius: float = 0.05
    beacon_bottom: float = 0.30
    beacon_top: float = 0.40
    touch_margin: float = 0.01
    landmarks: tuple[Landmark, ...] = (
        Landmark("tower", (1.9, 1.3), 0.15, 1.2, "cylinder", (0.9, 0.1, 0.6, 1.0)),
        Landmark("block", (-1.2, 2.1), 0.12, 1.0, "box", (0.1, 0.7, 0.8, 1.0)),
    )
    robot: Robot = Robot()

    def __post_init__(self):
        """Validate the description at build time (errors at the boundary)."""
        r = self.robot
        if self.arm_width <= 2 * r.body_radius:
            raise ValueError(
                f"arm_width={self.arm_width} must exceed the robot diameter {2 * r.body_radius}"
            )
        if self.arm_length <= self.arm_width:
            raise ValueError(f"arm_length={self.arm_length} must exceed arm_width={self.arm_width}")
        if not 0 < self.panel_width <= self.arm_width:
            raise ValueError(f"panel_width={self.panel_width} must be in (0, arm_width]")
        if len(self.panel_colours) != 4:
            raise ValueError(f"need 4 panel colours, got {len(self.panel_colours)}")
        if len(self.landmarks) != 2:
            raise ValueError(f"need 2 landmarks, got {len(self.landmarks)}")
        for lm in self.landmarks:
            if lm.shape not in ("cylinder", "box"):
                raise ValueError(f"landmark shape {lm.shape!r} not in ('cylinder', 'box')")
            if max(abs(lm.position[0]), abs(lm.position[1])) - lm.radius <= (
                self.arm_length + self.wall_thickness
            ) and min(abs(lm.position[0]), abs(lm.position[1])) - lm.radius <= (
                self.arm_width / 2 + self.wall_thickness
            ):
                raise ValueError(f"landmark {lm.name!r} at {lm.position} overlaps the maze")

    @property
    def half_width(self) -> float:
        """Half the arm width (m)."""
        return self.arm_width / 2


def arm_directions() -> np.ndarray:
    """Unit vectors (4, 2) along the arms, in arm order (east, north, west, south)."""
    angles = np.arange(4) * (math.pi / 2)
    return np.stack([np.cos(angles), np.sin(angles)], axis=-1).round(12)


def wall_segments(maze: Maze) -> np.ndarray:
    """Inner faces of all maze walls as line segments, shape (12, 2, 2) [segment, end, xy].

    Per arm: the right side wall, the left side wall (both from the centre square's corner out
    to the end wall) and the end wall; arm k's three segments are rows 3k, 3k+1, 3k+2.
    """
    h, length = maze.half_width, maze.arm_length
    segments = []
    for u in arm_directions():
        n = np.array([-u[1], u[0]])  # left normal of the arm axis
        segments.append([h * u - h * n, length * u - h * n])  # right side wall
        segments.append([h * u + h * n, length * u + h * n])  # left side wall
        segments.append([length * u - h * n, length * u + h * n])  # end wall
    return np.asarray(segments, dtype=np.float32)


def end_wall_index() -> np.ndarray:
    """Row of each arm's end wall in `wall_segments` (arm order)."""
    return np.arange(4) * 3 + 2


def panel_segments(maze: Maze) -> np.ndarray:
    """The four coloured end panels as segments on the end walls' inner faces, (4, 2, 2)."""
    w, length = maze.panel_width / 2, maze.arm_length
    panels = []
    for u in arm_directions():
        n = np.array([-u[1], u[0]])
        panels.append([length * u - w * n, length * u + w * n])
    return np.asarray(panels, dtype=np.float32)


def is_inside(maze: Maze, xy: np.ndarray, clearance: float = 0.0) -> np.ndarray:
    """Whether points (..., 2) lie in the maze's free space, at least `clearance` from all walls."""
    xy = np.asarray(xy, float)
    ax, ay = np.abs(xy[..., 0]), np.abs(xy[..., 1])
    h, length = maze.half_width, maze.arm_length
    inside = ((ay <= h) & (ax <= length)) | ((ax <= h) & (ay <= length))
    seg = wall_segments(maze).astype(float)
    a, e = seg[:, 0], seg[:, 1] - seg[:, 0]
    rel = xy[..., None, :] - a
    s = np.clip(np.sum(rel * e, -1) / np.sum(e * e, -1), 0.0, 1.0)
    dist = np.linalg.norm(rel - s[..., None] * e, axis=-1).min(axis=-1)
    return inside & (dist >= clearance)


def as_jax(array: np.ndarray) -> jnp.ndarray:
    """Geometry constant as a float32 JAX array."""
    return jnp.asarray(array, dtype=jnp.float32)
