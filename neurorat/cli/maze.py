"""``neurorat maze --out DIR``: draw the plus maze and a scripted tour of its arms (top view)."""

from __future__ import annotations

from pathlib import Path

import click

from neurorat.cli._common import SEED, jax_setup
from neurorat.cli._output import OutputPath, prepare_output
from neurorat.environments.constants import DEFAULT_PHYSICS, PHYSICS


@click.command("maze")
@click.option(
    "--out",
    "out_dir",
    required=True,
    type=OutputPath(file_okay=False, path_type=Path),
    help="Folder to write maze.png into (created if missing; a folder holding another "
    "command's results is refused).",
)
@click.option(
    "--physics",
    type=click.Choice(PHYSICS),
    default=DEFAULT_PHYSICS,
    show_default=True,
    help="Physics backend driving the scripted rat.",
)
@click.option(
    "--steps",
    type=click.IntRange(1, 100_000),
    default=450,
    show_default=True,
    help="Control steps (50 ms each) of the scripted tour.",
)
@click.option("--seed", type=SEED, default=0, show_default=True, help="Seed of the start heading.")
@click.pass_context
def maze(ctx, out_dir: Path, physics: str, steps: int, seed: int) -> None:
    """Draw the maze geometry and a scripted rat visiting each arm (DIR/maze.png)."""
    jax_setup()
    prepare_output(out_dir, "maze", ctx.params)
    import jax
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    from neurorat._core.atomic import atomic_path
    from neurorat.environments import PlusMaze, tour
    from neurorat.environments.plot import plot_maze

    env = PlusMaze(physics=physics)
    state = env.reset(jax.random.PRNGKey(seed))
    final, trace = jax.jit(lambda s: tour(env, s, steps))(state)
    poses = np.asarray(trace["pose"])
    trajectory = np.concatenate([np.asarray(state.info["pose"])[None], poses])
    fig, ax = plot_maze(env.maze, trajectory=trajectory, lit=np.asarray(final.info["task"].lit))
    charge = float(final.info["task"].battery)
    ax.set_title(f"plus maze, scripted tour ({physics}, {steps} steps, battery {charge:g})")
    path = out_dir / "maze.png"
    try:
        with atomic_path(path) as tmp:
            fig.savefig(tmp, format="png", dpi=120, bbox_inches="tight")
    finally:
        plt.close(fig)
    click.echo(f"wrote {path}")
