"""The stall figure of docs/replication.md: one development rat (seed 8, from the tuning range
0-99) that stalls in recall with the default brain: its recall trajectory, the same zoomed on
the junction corner where it is caught, and its motor mode over time (wall-avoidance reflexes
alternating with orienting into the same corner, and the random turns of restlessness).

    python docs/scripts/stall_figure.py [--seed 8] [--out docs/images/replication/stall.png]
"""

from __future__ import annotations

import argparse

import matplotlib

from neurorat.runtime.recording import Recording

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from neurorat.environments.constants import RECALL  # noqa: E402
from neurorat.experiments.plus_maze.experiment import PlusMazeExperiment  # noqa: E402
from neurorat.experiments.plus_maze.metrics import reward_order, stall, trials  # noqa: E402
from neurorat.experiments.plus_maze.plots import plot_trajectory  # noqa: E402
from neurorat.models.rat.modes import MotorMode  # noqa: E402


def main(seed: int, out: str) -> None:
    fig, axes = plt.subplots(2, 2, figsize=(10, 8), gridspec_kw={"height_ratios": [3, 1]})
    exp = PlusMazeExperiment("kinematic")
    ds = exp.run(seed, recording=Recording(variables="metrics"))
    for column, title in enumerate((f"seed {seed}, recall", "the junction, zoomed")):
        s = stall(ds)
        orders = [reward_order(ds, t) for t in trials(ds, RECALL)]
        plot_trajectory(ds, exp.env.maze, RECALL, ax=axes[0, column])
        verdict = "stalled" if s["stalled"] else "no stall"
        axes[0, column].set_title(
            f"{title}\nrecall trials {orders}\n{verdict}: longest idle {s['longest_idle_s']:.0f} s",
            fontsize=9,
        )
        recall = ds.stage.values == RECALL
        t = ds.time.values[recall]
        mode = ds["mode"].values[recall]
        ax = axes[1, column]
        for m in MotorMode:
            ax.fill_between(t, 0, 1, where=mode == m.value, step="mid", alpha=0.8, label=m.label,
                            transform=ax.get_xaxis_transform(), linewidth=0)  # fmt: skip
        ax.set_yticks([])
        ax.set_xlabel("time (s)")
        ax.set_title("motor mode in recall", fontsize=9)
        if column == 1:
            ax.legend(fontsize=7, loc="upper right", ncol=2)
            axes[0, 1].set_xlim(-0.4, 0.4)
            axes[0, 1].set_ylim(-0.4, 0.4)
            start = s["longest_idle_start_s"]
            for a in axes[1]:
                a.axvline(start, color="k", lw=1)
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    print(f"wrote {out}")


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seed", type=int, default=8)
    parser.add_argument("--out", default="docs/images/replication/stall.png")
    args = parser.parse_args()
    main(args.seed, args.out)
