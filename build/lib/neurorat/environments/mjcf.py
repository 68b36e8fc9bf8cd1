"""MJCF (MuJoCo XML) of the plus maze and the wheeled rat, generated from a `Maze`.

Collision filtering (MuJoCo: two geoms collide when ``contype_a & conaffinity_b`` or
``contype_b & conaffinity_a`` is non-zero):

- floor: contype 0, conaffinity 1 -- touched by the wheels and casters only;
- walls: contype 0, conaffinity 2 -- touched by the bumper only (wheels touching walls would
  climb them);
- wheels and casters: contype 1, conaffinity 0; bumper: contype 2, conaffinity 0;
- panels, beacon, landmarks and the chassis shell: no collisions (visual only).

Stack pitfalls handled here: sphere wheels (MJX has no cylinder-box collision), armature on the
wheel joints (a velocity servo on a tiny wheel inertia goes to NaN), 10 solver iterations (4
flipped the robot), and a `<material>` (``mjx.ray`` needs one).
"""

from __future__ import annotations

import numpy as np

from neurorat.environments.maze import Maze, arm_directions

#: Physics time step (s) and solver settings.
PHYSICS_DT = 0.005
SOLVER_ITERATIONS = 10
WHEEL_ARMATURE = 2e-3  # kg m^2; with kv below the servo time constant is ~20 ms
WHEEL_KV = 0.1  # N m s / rad, velocity servo gain
CASTER_RADIUS = 0.01


def _f(values) -> str:
    return " ".join(f"{float(v):.6g}" for v in np.atleast_1d(values))


def _rgba(rgba) -> str:
    return _f(rgba)


def wall_boxes(maze: Maze) -> list[tuple[np.ndarray, np.ndarray, float]]:
    """Wall boxes as (centre xyz, half sizes xyz, yaw) whose inner faces are `wall_segments`."""
    h, length, t, hz = maze.half_width, maze.arm_length, maze.wall_thickness, maze.wall_height / 2
    boxes = []
    for k, u in enumerate(arm_directions()):
        yaw = k * np.pi / 2
        n = np.array([-u[1], u[0]])
        side_len = (length + t - h) / 2  # from the centre square corner out past the end wall
        mid = (h + length + t) / 2
        for side in (-1.0, 1.0):
            centre = mid * u + side * (h + t / 2) * n
            boxes.append((np.array([*centre, hz]), np.array([side_len, t / 2, hz]), yaw))
        end = (length + t / 2) * u
        boxes.append((np.array([*end, hz]), np.array([t / 2, h + t, hz]), yaw))
    return boxes


def maze_mjcf(maze: Maze) -> str:
    """MJCF XML string of the maze with the rat at the origin (its free joint sets the pose)."""
    r = maze.robot
    lines = [
        '<mujoco model="plus_maze">',
        '  <compiler angle="radian" autolimits="true"/>',
        f'  <option timestep="{PHYSICS_DT}" iterations="{SOLVER_ITERATIONS}" ls_iterations="10"'
        ' integrator="implicitfast"/>',
        "  <asset>",
        '    <material name="floor" rgba="0.85 0.85 0.8 1"/>',
        '    <material name="wall" rgba="0.55 0.55 0.6 1"/>',
        "  </asset>",
        "  <worldbody>",
        '    <geom name="floor" type="plane" size="4 4 0.1" material="floor"'
        ' contype="0" conaffinity="1" condim="1"/>',
    ]
    for i, (centre, half, yaw) in enumerate(wall_boxes(maze)):
        lines.append(
            f'    <geom name="wall{i}" type="box" pos="{_f(centre)}" size="{_f(half)}"'
            f' euler="0 0 {yaw:.6g}" material="wall" contype="0" conaffinity="2"/>'
        )
    for k, (u, rgba) in enumerate(zip(arm_directions(), maze.panel_colours, strict=True)):
        pos = np.array([*(maze.arm_length - 0.002) * u, maze.wall_height / 2])
        half = [0.001, maze.panel_width / 2, maze.wall_height / 2 * 0.9]
        lines.append(
            f'    <geom name="panel{k}" type="box" pos="{_f(pos)}" size="{_f(half)}"'
            f' euler="0 0 {k * np.pi / 2:.6g}" rgba="{_rgba(rgba)}" contype="0" conaffinity="0"/>'
        )
    beacon_z = (maze.beacon_bottom + maze.beacon_top) / 2
    beacon_half = (maze.beacon_top - maze.beacon_bottom) / 2
    lines.append(
        f'    <geom name="beacon" type="capsule" pos="0 0 {beacon_z:.6g}"'
        f' size="{maze.beacon_radius:.6g} {max(beacon_half - maze.beacon_radius, 1e-3):.6g}"'
        ' rgba="1 1 0.7 1" contype="0" conaffinity="0"/>'
    )
    for lm in maze.landmarks:
        pos = _f([*lm.position, lm.height / 2])
        if lm.shape == "box":
            size = _f([lm.radius, lm.radius, lm.height / 2])
            geom_type = "box"
        else:  # a capsule stands in for the cylinder (MJX collides no cylinders)
            size = _f([lm.radius, max(lm.height / 2 - lm.radius, 1e-3)])
            geom_type = "capsule"
        lines.append(
            f'    <geom name="{lm.name}" type="{geom_type}" pos="{pos}" size="{size}"'
            f' rgba="{_rgba(lm.rgba)}" contype="0" conaffinity="0"/>'
        )
    half_axle = r.axle_length / 2
    caster_z = CASTER_RADIUS - r.wheel_radius
    caster_x = r.body_radius - CASTER_RADIUS - 0.005
    lines += [
        f'    <body name="rat" pos="0 0 {r.wheel_radius:.6g}">',
        '      <freejoint name="root"/>',
        f'      <geom name="bumper" type="sphere" size="{r.body_radius:.6g}" pos="0 0 0.02"'
        f' mass="{r.body_mass:.6g}" rgba="0.5 0.4 0.35 0.6" contype="2" conaffinity="0"/>',
        f'      <geom name="head" type="sphere" size="0.02" pos="{r.body_radius * 0.8:.6g} 0 0.05"'
        ' mass="0.001" rgba="0.9 0.7 0.6 1" contype="0" conaffinity="0"/>',
    ]
    for x in (caster_x, -caster_x):
        lines.append(
            f'      <geom name="caster{"_front" if x > 0 else "_rear"}" type="sphere"'
            f' size="{CASTER_RADIUS}" pos="{x:.6g} 0 {caster_z:.6g}" mass="0.001" condim="1"'
            ' contype="1" conaffinity="0" rgba="0.2 0.2 0.2 1"/>'
        )
    for side, y in (("left", half_axle), ("right", -half_axle)):
        lines += [
            f'      <body name="{side}_wheel" pos="0 {y:.6g} 0">',
            f'        <joint name="{side}" type="hinge" axis="0 1 0"'
            f' armature="{WHEEL_ARMATURE}" damping="0.0001"/>',
            f'        <geom name="{side}_tyre" type="sphere" size="{r.wheel_radius:.6g}"'
            f' mass="{r.wheel_mass:.6g}" friction="1.2 0.005 0.0001" condim="3" contype="1"'
            ' conaffinity="0" rgba="0.1 0.1 0.1 1"/>',
            "      </body>",
        ]
    lines += ["    </body>", "  </worldbody>", "  <actuator>"]
    for side in ("left", "right"):
        lines.append(
            f'    <velocity name="{side}_motor" joint="{side}" kv="{WHEEL_KV}"'
            f' ctrlrange="{-r.max_wheel_speed:.6g} {r.max_wheel_speed:.6g}"/>'
        )
    lines += ["  </actuator>", "</mujoco>"]
    return "\n".join(lines) + "\n"
