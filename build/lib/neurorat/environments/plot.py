"""Top-view plot of the maze (walls, panels, centre sensor, landmarks) and a trajectory."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")  # noqa: E402 (figures are written to files; no display needed)
import matplotlib.patches as mpatches
import matplotlib.pyplot as plt
import numpy as np

from neurorat.environments.maze import (
    ARM_NAMES,
    Maze,
    arm_directions,
    panel_segments,
    wall_segments,
)


def plot_maze(maze: Maze, ax=None, trajectory=None, lit=None):
    """Draw `maze` from above; returns ``(fig, ax)``.

    Args:
        maze: the maze description.
        ax: axes to draw into (a new figure when None).
        trajectory: optional (T, 2) or (T, 3) array of poses (x, y[, yaw]) drawn as a line with
            its start and end marked.
        lit: optional (4,) bool, which panels to draw lit (all lit when None; grey when off).
    """
    if ax is None:
        fig, ax = plt.subplots(figsize=(6, 6))
    else:
        fig = ax.figure
    lit = np.ones(4, bool) if lit is None else np.asarray(lit, bool)
    for a, b in wall_segments(maze):
        ax.plot([a[0], b[0]], [a[1], b[1]], color="0.3", lw=2.5, solid_capstyle="round")
    for k, ((a, b), rgba) in enumerate(zip(panel_segments(maze), maze.panel_colours, strict=True)):
        colour = rgba if lit[k] else (0.6, 0.6, 0.6, 1.0)
        ax.plot([a[0], b[0]], [a[1], b[1]], color=colour, lw=6, solid_capstyle="butt")
        label_at = arm_directions()[k] * (maze.arm_length + 0.3)
        ax.text(*label_at, f"arm {k}\n{ARM_NAMES[k]}", ha="center", va="center", fontsize=8)
    ax.add_patch(
        mpatches.Circle((0, 0), maze.centre_radius, fc=(1, 1, 0.6, 0.5), ec="0.5", ls="--")
    )
    ax.plot(0, 0, marker="*", color="goldenrod", ms=10, label="centre lamp")
    for lm in maze.landmarks:
        if lm.shape == "box":
            patch = mpatches.Rectangle(
                (lm.position[0] - lm.radius, lm.position[1] - lm.radius),
                2 * lm.radius,
                2 * lm.radius,
                color=lm.rgba,
            )
        else:
            patch = mpatches.Circle(lm.position, lm.radius, color=lm.rgba)
        ax.add_patch(patch)
        ax.text(lm.position[0], lm.position[1] + lm.radius + 0.08, lm.name, ha="center", fontsize=8)
    if trajectory is not None:
        traj = np.asarray(trajectory)
        ax.plot(traj[:, 0], traj[:, 1], color="tab:blue", lw=1, label="trajectory")
        ax.plot(*traj[0, :2], "o", color="tab:green", label="start")
        ax.plot(*traj[-1, :2], "s", color="tab:red", label="end")
        if traj.shape[1] > 2:
            ax.arrow(
                traj[-1, 0],
                traj[-1, 1],
                0.1 * np.cos(traj[-1, 2]),
                0.1 * np.sin(traj[-1, 2]),
                width=0.01,
                color="tab:red",
            )
    extent = max(
        maze.arm_length + 0.3,
        *(max(abs(c) for c in lm.position) + lm.radius + 0.2 for lm in maze.landmarks),
    )
    ax.set_xlim(-extent, extent)
    ax.set_ylim(-extent, extent)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.legend(loc="lower right", fontsize=7)
    return fig, ax
