"""``neurorat maze --out DIR``: draw the plus maze and a scripted tour of its arms (top view)."""

from __future__ import annotations

from pathlib import Path

import click


@click.command("maze")
@click.option(
    "--out",
    "out_dir",
    required=True,
    type=click.Path(file_okay=False, path_type=Path),
    help="Folder to write maze.png into (created if missing).",
)
@click.option(
    "--physics",
    type=click.Choice(["brax", "kinematic"]),
    default="kinematic",
    show_default=True,
    help="Physics backend driving the scripted rat.",
)
@click.option(
    "--steps",
    type=click.IntRange(min=1),
    default=450,
    show_default=True,
    help="Control steps (50 ms each) of the scripted tour.",
)
@click.option("--seed", type=int, default=0, show_default=True, help="Seed of the start heading.")
def maze(out_dir: Path, physics: str, steps: int, seed: int) -> None:
    """Draw the maze geometry and a scripted rat visiting each arm (DIR/maze.png)."""
    import jax
    import matplotlib.pyplot as plt
    import numpy as np

    from neurorat._jax_setup import enable_compilation_cache
    from neurorat.environments import PlusMaze, tour
    from neurorat.environments.plot import plot_maze

    enable_compilation_cache()
    env = PlusMaze(physics=physics)
    state = env.reset(jax.random.PRNGKey(seed))
    final, trace = jax.jit(lambda s: tour(env, s, steps))(state)
    poses = np.asarray(trace["pose"])
    trajectory = np.concatenate([np.asarray(state.info["pose"])[None], poses])
    fig, ax = plot_maze(env.maze, trajectory=trajectory, lit=np.asarray(final.info["task"].lit))
    charge = float(final.info["task"].battery)
    ax.set_title(f"plus maze, scripted tour ({physics}, {steps} steps, battery {charge:g})")
    out_dir.mkdir(parents=True, exist_ok=True)
    path = out_dir / "maze.png"
    fig.savefig(path, dpi=120, bbox_inches="tight")
    plt.close(fig)
    click.echo(f"wrote {path}")
