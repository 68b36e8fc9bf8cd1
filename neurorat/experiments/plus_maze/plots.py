"""Figures of a plus-maze recording: trajectories per stage, the place map (the seed paper's
fig. 4) and the basal ganglia output over time. Each returns ``(fig, ax)`` or ``(fig, axes)``."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import xarray as xr  # noqa: E402

from neurorat.environments import plot_maze  # noqa: E402
from neurorat.environments.constants import STAGES  # noqa: E402
from neurorat.experiments.plus_maze.metrics import place_map, reward_order, trials  # noqa: E402


def plot_trajectory(ds: xr.Dataset, maze, stage: str, ax=None):
    """The rat's true path during ``stage`` on the maze outline, with the visit order."""
    d = ds.isel(time=np.nonzero(ds.stage.values == stage)[0])
    fig, ax = plot_maze(maze, ax=ax, lit=np.ones(4, bool))
    ax.plot(d.x.values, d.y.values, lw=0.6, color="tab:blue", alpha=0.8)
    ax.plot(d.x.values[0], d.y.values[0], "o", color="tab:green", ms=5, label="start")
    orders = [reward_order(ds, t) for t in trials(ds, stage)]
    shown = "; ".join(" ".join(str(r) for r in o) for o in orders[:4]) or "none"
    ax.set_title(f"{stage}: visits (reward) {shown}", fontsize=9)
    return fig, ax


def plot_place_map(ds: xr.Dataset, maze, ax=None):
    """Place cells as asterisks where they were recruited; circles mark the places associated
    with a value in the amygdala (size by value) -- the seed paper's fig. 4."""
    pm = place_map(ds)
    fig, ax = plot_maze(maze, ax=ax)
    ax.plot(pm.x, pm.y, "*", color="k", ms=7, label=f"place cells ({pm.sizes['cell']})")
    valued = pm.value.values > 0.1
    ax.scatter(
        pm.x.values[valued],
        pm.y.values[valued],
        s=300 * pm.value.values[valued],
        facecolors="none",
        edgecolors="tab:red",
        lw=1.5,
        label="value-associated places",
    )
    ax.legend(loc="lower left", fontsize=7)
    ax.set_title("hippocampal place map", fontsize=10)
    return fig, ax


def plot_brain_selection(ds: xr.Dataset, axes=None):
    """Ventral and dorsal GPi output per channel over time, stages shaded."""
    if axes is None:
        fig, axes = plt.subplots(2, 1, figsize=(12, 6), sharex=True)
    else:
        fig = axes[0].figure
    for ax, name, dim in zip(
        axes, ("ventral.gpi", "dorsal.gpi"), ("ventral_channel", "dorsal_channel"), strict=True
    ):
        data = ds[name]
        for label in data[dim].values:
            ax.plot(ds.time.values, data.sel({dim: label}).values, lw=0.5, label=str(label))
        ax.set_ylabel(f"{name} output")
        ax.legend(fontsize=6, ncol=5, loc="upper right")
        for stage, colour in zip(STAGES, ("0.95", "0.88", "0.95"), strict=True):
            t = ds.time.values[ds.stage.values == stage]
            if len(t):
                ax.axvspan(t[0], t[-1], color=colour, zorder=-1)
                ax.text((t[0] + t[-1]) / 2, ax.get_ylim()[1] * 0.95, stage, ha="center", fontsize=8)
    axes[-1].set_xlabel("time (s)")
    return fig, axes


def save_figures(ds: xr.Dataset, maze, out) -> list:
    """Write ``place_map.png``, ``trajectory_<stage>.png`` and ``selection.png`` into ``out``,
    each atomically (a failed write leaves no half-written figure)."""
    from pathlib import Path

    from neurorat._core.atomic import atomic_path

    out = Path(out)
    written = []

    def save(fig, name):
        try:
            with atomic_path(out / name) as tmp:
                fig.savefig(tmp, format="png", dpi=110)
        finally:
            plt.close(fig)
        written.append(out / name)

    save(plot_place_map(ds, maze)[0], "place_map.png")
    for stage in STAGES:
        save(plot_trajectory(ds, maze, stage)[0], f"trajectory_{stage}.png")
    save(plot_brain_selection(ds)[0], "selection.png")
    return written
