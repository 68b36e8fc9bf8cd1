"""``neurorat run plus-maze``: the seed paper's replication for one rat."""

from __future__ import annotations

import json
from pathlib import Path

import click

from neurorat.cli._common import parse_lesions


@click.command("run")
@click.argument("protocol", type=click.Choice(["plus-maze"]))
@click.option(
    "--seed", default=0, show_default=True, help="Start orientation, reward mapping, noise."
)
@click.option(
    "--physics",
    type=click.Choice(["brax", "kinematic"]),
    default="brax",
    show_default=True,
    help="Brax (MJX) rigid-body physics, or exact differential-drive kinematics (fast).",
)
@click.option(
    "--lesion", "lesions", multiple=True, help="Lesion spec (repeatable; see docs/lesions.md)."
)
@click.option("--out", type=click.Path(file_okay=False, path_type=Path), required=True)
@click.option(
    "--steps-per-stage",
    type=int,
    default=None,
    hidden=True,
    help="Shorten every stage to this many steps (tests and demos).",
)
def run(protocol, seed, physics, lesions, out, steps_per_stage):
    """Run the three stages of the plus-maze task (pre-training, training, recall) and write
    recording.nc, metrics.json and the figures into OUT."""
    from neurorat.experiments.plus_maze import PlusMazeExperiment, PlusMazeProtocol
    from neurorat.experiments.plus_maze_metrics import plus_maze_metrics
    from neurorat.experiments.plus_maze_plots import save_figures
    from neurorat.recording import save, write_json

    protocol_ = PlusMazeProtocol()
    if steps_per_stage is not None:
        protocol_ = PlusMazeProtocol(steps_per_stage, steps_per_stage, steps_per_stage)
    experiment = PlusMazeExperiment(physics, protocol=protocol_)
    lesion = parse_lesions(lesions, experiment.brain.circuit)
    total = experiment.protocol.total
    click.echo(
        f"plus maze: {total} control steps ({total * experiment.env.control_dt:.0f} s simulated) "
        f"on {physics} physics, seed {seed}, lesion {lesion}"
    )
    ds = experiment.run(seed, lesion, full=True, progress=True)
    out.mkdir(parents=True, exist_ok=True)
    save(ds, out / "recording.nc")
    metrics = plus_maze_metrics(ds)
    write_json(metrics, out / "metrics.json")
    figures = save_figures(ds, experiment.env.maze, out)
    click.echo(_summary(metrics))
    click.echo(
        f"wrote {out / 'recording.nc'}, {out / 'metrics.json'} and "
        f"{', '.join(p.name for p in figures)} in {out}"
    )


def _summary(m: dict) -> str:
    clean = m["clean_selection"]
    fought = m["closely_fought"]
    lines = [
        f"pre-training order (rewards): {m['pretraining_order']}",
        f"recall order (rewards):       {m['recall_order']}   all recall trials: {m['recall_trials']}",
        f"clean selection: overall {clean['overall']:.1%}, pre-training {clean['pretraining']:.1%}, "
        f"recall {clean['recall']:.1%}  (paper: 96.2%, 94.5%, 98.3%)",
        f"closely fought: pre-training {fought['pretraining']:.1%}, recall {fought['recall']:.1%} "
        "(paper: 37%, 22%)",
        f"place cells: {m['place_cells']} ({m['value_places']} value-associated)",
        f"landmark occluded: {json.dumps(m['landmark_occluded_steps'])}",
    ]
    return "\n".join(lines)
