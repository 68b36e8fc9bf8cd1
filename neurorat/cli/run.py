"""``neurorat run plus-maze``: the seed paper's replication for one rat."""

from __future__ import annotations

from pathlib import Path

import click

from neurorat.cli._common import (
    PARAMS_HELP,
    SEED,
    interruptible,
    jax_setup,
    kept_files,
    parse_lesions,
    read_params_option,
)
from neurorat.cli._output import OutputPath, prepare_output
from neurorat.environments.constants import DEFAULT_PHYSICS, PHYSICS, PRETRAINING, RECALL

PROTOCOLS = ("plus-maze", "plus_maze")
"""``plus_maze`` is accepted as an alias of ``plus-maze`` (as ``neurorat lesion --protocol``)."""


@click.command("run")
@click.argument("protocol", type=click.Choice(PROTOCOLS))
@click.option(
    "--seed",
    type=SEED,
    default=0,
    show_default=True,
    help="Start orientation, reward mapping, noise (0 to 2**32 - 1).",
)
@click.option(
    "--physics",
    type=click.Choice(PHYSICS),
    default=DEFAULT_PHYSICS,
    show_default=True,
    help="Exact differential-drive kinematics (fast), or Brax (MJX) rigid-body physics "
    "(`make run` uses Brax).",
)
@click.option(
    "--lesion", "lesions", multiple=True, help="Lesion spec (repeatable; see docs/lesions.md)."
)
@click.option(
    "--set",
    "settings",
    multiple=True,
    metavar="PATH=VALUE",
    help="Set a brain parameter (repeatable), e.g. motor.fap_duration=0.5, "
    "hippocampus.place_width=0.25, dorsal.dopamine=0.1 (dopamine: both basal ganglia); an array "
    "as comma-separated numbers. brain.* paths (brain.capacity, brain.substeps, ...) and "
    "hippocampus.capacity are static: they rebuild the brain, which one run compiles anyway. "
    "Every path, its range and source: docs/brain.md.",
)
@click.option(
    "--params", "params_file", type=click.Path(dir_okay=False, path_type=Path), default=None,
    metavar="FILE", help=PARAMS_HELP + " A parameter set by both --params and --set is refused.",
)  # fmt: skip
@click.option(
    "--out",
    type=OutputPath(file_okay=False, path_type=Path),
    required=True,
    help="Folder to write recording.nc, metrics.json and the figures into (created if "
    "missing; a folder holding another command's results is refused).",
)
@click.option(
    "--steps-per-stage",
    type=click.IntRange(min=1),
    default=None,
    hidden=True,
    help="Shorten every stage to this many steps (tests and demos).",
)
@click.pass_context
def run(ctx, protocol, seed, physics, lesions, settings, params_file, out, steps_per_stage):
    """Run the three stages of the plus-maze task (pre-training, training, recall) and write
    recording.nc, metrics.json and the figures into OUT."""
    written = []
    with interruptible(lambda: kept_files(out, written)):
        from neurorat.experiments.plus_maze.experiment import (
            PlusMazeExperiment,
            PlusMazeProtocol,
        )

        protocol_ = PlusMazeProtocol()
        if steps_per_stage is not None:
            protocol_ = PlusMazeProtocol(steps_per_stage, steps_per_stage, steps_per_stage)
        parameters = _parameters(settings, physics, read_params_option(params_file))
        lesion = _lesion(lesions, parameters, protocol_.total)
        jax_setup()
        prepare_output(out, "run", dict(ctx.params, protocol="plus-maze", lesions=str(lesion)))
        from neurorat.experiments.plus_maze.metrics import plus_maze_metrics
        from neurorat.experiments.plus_maze.plots import save_figures
        from neurorat.recordings.netcdf import write_json

        experiment = PlusMazeExperiment(physics, protocol=protocol_, parameters=parameters)
        total = experiment.protocol.total
        set_text = f", parameters {' '.join(settings)}" if settings else ""
        if params_file is not None:
            set_text += f", parameter file {params_file}"
        click.echo(
            f"plus maze: {total} control steps ({total * experiment.env.control_dt:.0f} s "
            f"simulated) on {physics} physics, seed {seed}, lesion {lesion}{set_text}"
        )
        ds = _simulate(experiment, seed, lesion, out / "recording.nc")  # streamed to the file
        written.append(out / "recording.nc")
        metrics = plus_maze_metrics(ds)
        written.append(write_json(metrics, out / "metrics.json"))
        written += save_figures(ds, experiment.env.maze, out)
    click.echo(_summary(metrics))
    click.echo(
        f"wrote {out / 'recording.nc'}, {out / 'metrics.json'} and "
        f"{', '.join(p.name for p in written[2:])} in {out}"
    )


def _parameters(settings, physics: str, from_file=None) -> dict:
    """The ``--set`` options as checked parameter settings, with those of a ``--params`` file
    (``from_file``, checked already; a parameter set by both is refused), each in its range and
    together (:func:`neurorat.models.rat.interactions.check_together`); a usage error names the
    bad one."""
    from neurorat.models.rat.brain import brain_parameters
    from neurorat.models.rat.conditions import configured
    from neurorat.models.rat.config import BrainConfig
    from neurorat.models.rat.interactions import check_together
    from neurorat.parameters import ParameterError

    try:
        parameters = brain_parameters().parse_all(settings)
    except ParameterError as error:
        raise click.BadParameter(str(error), param_hint="'--set'") from None
    both = [p for p in parameters if p in (from_file or {})]
    if both:
        raise click.BadParameter(
            f"parameter {both[0]!r} is set by both --set and --params: set it once",
            param_hint="'--set'",
        )
    parameters = {**(from_file or {}), **parameters}
    try:
        check_together(configured(BrainConfig(), parameters), physics)
    except ParameterError as error:
        raise click.BadParameter(str(error), param_hint="'--set'") from None
    return parameters


def _lesion(specs, parameters: dict, steps: int):
    """The ``--lesion`` options combined and checked against the brain built with the ``--set``
    ``parameters`` (names, parameter terms, windows); a parameter set by both is refused. The
    condition is resolved here, once (a :class:`~neurorat.circuits.ResolvedLesion`), and
    the run uses it as it is."""
    from neurorat.lesion import LesionError
    from neurorat.models.rat.brain import BrainConfig, brain_condition, configured

    config = configured(BrainConfig(), parameters)
    try:
        condition = brain_condition(parse_lesions(specs), config, steps=steps,
                                    what="the plus-maze protocol")  # fmt: skip
    except LesionError as error:
        raise click.BadParameter(str(error), param_hint="'--lesion'") from None
    both = [p for p in condition.settings if p in parameters]
    if both:
        raise click.BadParameter(
            f"parameter {both[0]!r} is set by both --set and --lesion: set it once",
            param_hint="'--set'",
        )
    return condition


def _simulate(experiment, seed, lesion, path):
    """The closed-loop run, its recording streamed to ``path`` chunk by chunk (the Dataset
    returned reads it lazily); a lesion the run refuses (a window outside it) is a usage
    error."""
    from neurorat.cli._common import Diverged
    from neurorat.lesion import LesionError
    from neurorat.runtime import interrupt as _interrupt
    from neurorat.runtime.finite import NonFiniteError
    from neurorat.runtime.progress import TqdmProgressMeter
    from neurorat.runtime.recording import Recording

    try:
        ds = experiment.run(seed, lesion, recording=Recording(file=path), meter=TqdmProgressMeter())
    except LesionError as error:
        raise click.BadParameter(str(error), param_hint="'--lesion'") from None
    except NonFiniteError as error:  # stopped at the chunk where it turned non-finite: exit 3
        raise Diverged(error, Path(path).parent) from None
    _interrupt.check()  # a signal swallowed inside XLA stops the command before it writes
    return ds


def _summary(m: dict) -> str:
    """The run's main read-outs beside the figures the paper reports (``PAPER_FRACTIONS``):
    selection by the paper's definitions first, then as the motor module judged it."""
    from neurorat.experiments.plus_maze.metrics import PAPER
    from neurorat.experiments.plus_maze.metrics import PAPER_FRACTIONS as P

    clean, undecided, fought = m["clean_selection"], m["indecision"], m["closely_fought"]
    motor, loose = m["clean_selection_motor"], m["closely_fought_loosened"]
    r = m["read_out"]
    counts = m["landmark_occluded_steps"]
    lines = [
        f"pre-training order (rewards): {m['pretraining_order']}",
        f"recall order (rewards):       {m['recall_order']}   all recall trials: {m['recall_trials']}",
        f"selection, the paper's definitions (selected: GPi at most {r['selected']:g} x rest; "
        f"closely fought: the runner-up below {r['closely_fought']:g} x rest):",
        f"  clean selection: pre-training {clean[PRETRAINING]:.1%}, recall {clean[RECALL]:.1%}, "
        f"overall {clean['overall']:.1%}  (paper: {_percent(PAPER['clean_selection'][PRETRAINING])}, "
        f"{_percent(PAPER['clean_selection'][RECALL])}, "
        f"{_percent(PAPER['clean_selection']['overall'])})",
        f"  indecision: pre-training {undecided[PRETRAINING]:.1%}, recall "
        f"{undecided[RECALL]:.1%}  (paper: {_percent(P['indecision'][PRETRAINING])}, "
        f"{_percent(P['indecision'][RECALL])})",
        f"  closely fought: pre-training {fought[PRETRAINING]:.1%}, recall {fought[RECALL]:.1%}  "
        f"(paper: {_percent(PAPER['closely_fought'][PRETRAINING])}, "
        f"{_percent(PAPER['closely_fought'][RECALL])})",
        f"  landmark occluded: {counts['total']} steps ({m['landmark_occluded']['overall']:.1%}; "
        f"paper {_percent(P['landmark_occluded']['overall'])}), of them with indecision "
        f"{counts['with_indecision']} ({_percent_or_none(m['occluded_indecision']['overall'])}; "
        f"paper {_percent(P['occluded_indecision']['overall'])}), under dorsal control "
        f"{counts['with_dorsal_control']} "
        f"({_percent_or_none(m['occluded_dorsal_control']['overall'])}; paper "
        f"{_percent(P['occluded_dorsal_control']['overall'])})",
        f"selection as the motor acted (motor threshold): clean pre-training "
        f"{motor[PRETRAINING]:.1%}, recall {motor[RECALL]:.1%}; closely fought (loosened, "
        f"runner-up below 1.0 x rest) pre-training {loose[PRETRAINING]:.1%}, recall "
        f"{loose[RECALL]:.1%}",
        f"place cells: {m['place_cells']} ({m['value_places']} value-associated)",
        _stall_line(m["stall"]),
    ]
    return "\n".join(lines)


def _percent_or_none(fraction: float) -> str:
    """A fraction in percent, ``n/a`` for NaN (no step to take it of)."""
    return "n/a" if fraction != fraction else f"{fraction:.1%}"


def _stall_line(s: dict) -> str:
    """The stall measure as one line of the summary."""
    verdict = "stalled" if s["stalled"] else "no stall"
    return (
        f"stall: {verdict} (longest time without a visit or a return to the centre while a "
        f"light was lit: {s['longest_idle_s']:.0f} s from t = {s['longest_idle_start_s']:.0f} s; "
        f"a stall is {s['stall_threshold_s']:.0f} s or more)"
    )


def _percent(fraction: float) -> str:
    """``0.962`` -> ``96.2%``, ``0.37`` -> ``37%`` (the paper's figures as it prints them)."""
    return f"{round(100 * fraction, 1):g}%"
