"""``neurorat lesion``: a lesion study from the command line (see ``docs/lesions.md``).

Every ``--condition`` is checked against the protocol's circuit before anything runs (a bad spec
is a usage error, exit code 2, naming the bad part and the nearest valid name). The work is
estimated and printed, the batches run with a progress bar, each finished batch is written to
``OUT/batches/`` (so rerunning the same command resumes), and at the end ``OUT/study.nc``,
``OUT/summary.csv`` and ``OUT/study.png`` are written and the summary table printed. A study
that does not fit in memory or on disk (or, without ``--yes``, takes over a day) is refused
before any work, and one SIGINT or SIGTERM stops it cleanly (exit 130 / 143).
"""

from __future__ import annotations

import contextlib
from pathlib import Path

import click

from neurorat._core.atomic import atomic_path
from neurorat.cli._common import PARAMS_HELP
from neurorat.cli._output import OutputPath
from neurorat.environments.constants import DEFAULT_PHYSICS, PHYSICS, STAGES

KEY_PANELS_PER_ROW = 3
MAX_HOURS = 24
"""A study estimated to take longer is refused unless --yes is given."""


def _parse_seeds(ctx, param, value):
    from neurorat._core.seeds import SeedError, parse_seeds

    if value is None:
        return None
    try:
        return parse_seeds(value)
    except SeedError as error:
        raise click.BadParameter(str(error), ctx=ctx, param=param) from None


@click.command("lesion")
@click.option(
    "--protocol",
    type=click.Choice(["plus-maze", "plus_maze", "selection"]),
    default="plus-maze",
    show_default=True,
    help="plus-maze: the closed-loop replication; selection: the basal ganglia experiment.",
)
@click.option(
    "--condition",
    "conditions",
    multiple=True,
    required=True,
    metavar="[NAME:]SPEC",
    help="A group: a lesion spec ('sham', 'amygdala', 'stn=0.5', 'gpe->stn', "
    "'dopamine=0.05', 'amygdala@5000:6500steps'), optionally named 'NAME:SPEC'. A spec may set "
    "parameters, alone or with lesion terms: 'wide:hippocampus.place_width=0.25+amygdala', "
    "'ventral.dopamine=0.05' (any parameter of docs/brain.md; all conditions run vmapped in one "
    "compile, so a static one such as brain.capacity is refused: one study per value). Repeat.",
)
@click.option(
    "--seeds",
    default=None,
    metavar="N|A-B|A,B,...",
    callback=_parse_seeds,
    help="Animals per group, the same in every group: a count '20' (seeds 0..19), a range "
    "'1000-1099' (both ends included) or a list '3,5,8'. Default: 20 for a new study, the "
    "study's own seeds when resuming one.",
)
@click.option(
    "--physics",
    type=click.Choice(PHYSICS),
    default=DEFAULT_PHYSICS,
    show_default=True,
    help="Plus maze physics: exact kinematics (fast) or Brax rigid bodies (~100x slower).",
)
@click.option(
    "--batch-size", default=16, show_default=True, type=int, help="Runs per vmapped batch."
)
@click.option(
    "--record/--no-record",
    default=False,
    show_default=True,
    help="Also keep every run's recording in study.nc (about 11 MB per plus-maze run).",
)
@click.option(
    "--params", "params_file", type=click.Path(dir_okay=False, path_type=Path), default=None,
    metavar="FILE", help=PARAMS_HELP + " Its per-run parameters are added to every condition "
    "(a condition setting one of them too is refused).",
)  # fmt: skip
@click.option(
    "--out", type=OutputPath(file_okay=False, path_type=Path), required=True, help="Output folder."
)
@click.option(
    "--scheduler",
    default=None,
    metavar="ADDRESS",
    help="Run the batches on a Dask cluster: its scheduler's address, e.g. "
    "tcp://127.0.0.1:8786 (needs neurorat[distributed]; see docs/scaling.md). This process "
    "still writes every file, so the study is the same and resumes alike.",
)
@click.option(
    "--scheduler-timeout",
    type=click.FloatRange(1.0, 7 * 24 * 3600.0),
    default=60.0,
    show_default=True,
    metavar="SECONDS",
    help="With --scheduler: how long to wait for a first worker when the scheduler has none "
    "(a message says it waits; then the study is refused).",
)
@click.option(
    "--neurons",
    type=click.Choice(["rate", "lif"]),
    default="rate",
    show_default=True,
    help="plus-maze: rate-coded rats, or spiking rats (both basal ganglia as pools of LIF "
    "neurons, brain.neurons=lif; 40-110x slower than rate rats with 50 neurons per channel), "
    "whose study also reports every pool's mean firing rate and its change from sham "
    "(OUT/firing_rates.md; docs/spiking.md).",
)
@click.option(
    "--neurons-per-channel",
    type=click.IntRange(min=1, max=2000),
    default=None,
    help="LIF neurons per nucleus and channel of a spiking rat (--neurons lif; default 100).",
)
@click.option("--steps-per-stage", type=click.IntRange(min=1), default=None, hidden=True,
              help="Testing: plus-maze stage length / selection phase length in steps.")  # fmt: skip
@click.option("--resamples", type=click.IntRange(min=99), default=9999, hidden=True,
              help="Bootstrap and permutation resamples of the summary.")  # fmt: skip
@click.option(
    "--yes",
    is_flag=True,
    help=f"Run even when the estimated time is over {MAX_HOURS} h (the memory and disk checks "
    "still hold).",
)
@click.option("--quiet", is_flag=True, hidden=True, help="No progress bar.")
@click.pass_context
def lesion(ctx, protocol, conditions, seeds, physics, batch_size, record, params_file, out,
           scheduler, scheduler_timeout, neurons, neurons_per_channel, steps_per_stage, resamples, yes,
           quiet):  # fmt: skip
    """Run a lesion study: every --condition x --seeds animals of the protocol, as vmapped
    batches; write OUT/study.nc, OUT/summary.csv and OUT/study.png and print the summary
    (mean, 95% bootstrap CI, Hedges' g and permutation p-value against sham). Rerun the same
    command to resume an interrupted study (without --seeds it keeps the study's seeds).

    Before anything runs, the study is checked and sized: a bad condition or seed, an unwritable
    --out, a folder holding another command's results, or a study that needs more memory or
    disk than there is (or more than 24 h without --yes) is a usage error (exit 2). A
    SIGINT or SIGTERM stops it at the next chunk of the batch in flight (exit 130 or 143); the
    finished batches are kept."""
    from neurorat.runtime import interrupt as _interrupt
    from neurorat.studies import store

    with _interrupt.handling():
        try:
            brain = _brain_options(ctx, protocol, neurons, neurons_per_channel)
            ds, plan = _study(ctx, protocol, conditions, seeds, physics, batch_size, record, out,
                              scheduler, steps_per_stage, resamples, yes, quiet,
                              brain=brain, scheduler_timeout=scheduler_timeout,
                              params=params_file)  # fmt: skip
            _interrupt.check()
            written = [out / "study.nc"]
            written += _summarise(ds, plan, out, resamples)
        except KeyboardInterrupt as error:
            if store.batch_files(out):
                hint = f"the finished batches are kept in {out / store.BATCHES}; rerun the same "
                hint += "command to resume"
            else:
                hint = "no batch had finished, so nothing was kept; rerun the same command to "
                hint += "start again"
            click.echo(f"interrupted: {hint}", err=True)
            ctx.exit(_interrupt.exit_code(error))
    click.echo("wrote " + ", ".join(str(p) for p in written))
    report_failures(ctx, ds)


def report_failures(ctx, ds) -> None:
    """Name every failed run of the study (:mod:`neurorat.studies.failures`) and exit with
    status 3 after everything is written; nothing when every run finished."""
    from neurorat.runtime.finite import EXIT_STATUS
    from neurorat.studies.failures import failures

    failed = failures(ds)
    if not failed:
        return
    click.echo(
        f"{len(failed)} of {ds.sizes['condition'] * ds.sizes['seed']} runs failed: their state "
        "turned non-finite, so they are recorded as failed (variable 'failure' of study.nc) and "
        "left out of every statistic:",
        err=True,
    )
    for condition, seed, reason in failed[:20]:
        click.echo(f"  {condition} / seed {seed}: {reason}", err=True)
    if len(failed) > 20:
        click.echo(f"  ... and {len(failed) - 20} more", err=True)
    ctx.exit(EXIT_STATUS)


def _brain_options(ctx, protocol, neurons, neurons_per_channel) -> dict:
    """``--neurons`` / ``--neurons-per-channel`` as the plus-maze study's brain options (a
    usage error for the selection protocol, or a pool size without ``--neurons lif``)."""
    if neurons_per_channel is not None and neurons != "lif":
        raise click.UsageError("--neurons-per-channel needs --neurons lif", ctx=ctx)
    if neurons == "rate":
        return {}
    if protocol == "selection":
        raise click.UsageError(
            "--neurons lif is for the plus-maze protocol (a spiking selection experiment: "
            "neurorat selection --neurons lif)", ctx=ctx,
        )  # fmt: skip
    brain = {"neurons": neurons}
    if neurons_per_channel is not None:
        brain["neurons_per_channel"] = neurons_per_channel
    return brain


def _study(ctx, protocol, conditions, seeds, physics, batch_size, record, out, scheduler,
           steps_per_stage, resamples, yes, quiet, *, command="lesion", brain=None,
           scheduler_timeout=None, params=None):  # fmt: skip
    """Plan, check, size and run the study (every refusal before any work); ``command`` names
    the command whose results ``out`` holds (``neurorat replicate`` runs its study here too);
    ``brain``: the plus-maze study's brain options (``{"neurons": "lif"}``); ``params``: a
    ``--params`` file, whose per-run parameters are added to every condition and whose static
    brain options join ``brain``."""
    from neurorat.cli._common import (
        jax_setup,
        read_params_option,
        study_parameters,
    )
    from neurorat.cli._output import MANIFEST, hold_output, prepare_output
    from neurorat.lesion import LesionError
    from neurorat.studies import StudyError, plan_study, run_study

    terms, file_brain = study_parameters(read_params_option(params), protocol)
    both = sorted(set(file_brain) & set(brain or {}))
    if both:
        raise click.BadParameter(f"brain.{both[0]} is set by both --params and --neurons",
                                 param_hint="'--params'")  # fmt: skip
    brain = {**file_brain, **(brain or {})}
    existed = out.exists()
    jax_setup()  # a bad NEURORAT_JAX_CACHE is refused before anything is written
    # one writer per study folder, from reading its manifest to writing study.nc
    hold_output(out, f"'neurorat {command}' study")
    options = None
    if steps_per_stage is not None:
        if protocol == "selection":
            options = {"phase_duration": steps_per_stage * 0.001}
        else:
            options = dict.fromkeys(STAGES, steps_per_stage)
    if brain:
        options = {**(options or {}), **brain}
    try:
        plan = plan_study(
            protocol, list(conditions), seeds, physics, out=out, batch_size=batch_size,
            record=record, protocol_options=options, parameters=terms,
        )  # fmt: skip
    except LesionError as error:
        raise click.BadParameter(str(error), ctx=ctx, param_hint="'--condition'") from None
    except StudyError as error:
        raise click.UsageError(str(error), ctx=ctx) from None
    client = None
    if scheduler is not None:  # reach the cluster before anything is written
        from neurorat.studies.distributed import close_quietly, connect

        try:  # quiet: the command says in one line what went wrong with the cluster
            client, _ = connect(scheduler, workers_timeout=scheduler_timeout, quiet=True,
                                notify=lambda text: click.echo(text, err=True))  # fmt: skip
        except StudyError as error:
            raise click.BadParameter(str(error), ctx=ctx, param_hint="'--scheduler'") from None
        ctx.call_on_close(lambda: close_quietly(client))
    prepare_output(out, command, {
        "protocol": protocol, "conditions": list(conditions), "seeds": seeds_text(plan.seeds),
        "physics": physics, "batch_size": batch_size, "record": record,
        "steps_per_stage": steps_per_stage, "scheduler": scheduler, **(brain or {}),
        "params": None if params is None else str(params),
    })  # fmt: skip
    problems = plan.resource_problems(summary_bytes(len(plan.seeds), resamples), "the summary")
    seconds = plan.estimate_seconds()
    if seconds > MAX_HOURS * 3600 and not yes:
        problems.append(
            f"about {seconds / 3600:,.0f} h of computing (over {MAX_HOURS} h: pass --yes to "
            "run it anyway)"
        )
    if problems:
        if not existed:  # a refused study leaves no folder behind
            (out / MANIFEST).unlink(missing_ok=True)
            with contextlib.suppress(OSError):
                out.rmdir()
        raise click.UsageError(plan.refusal(problems), ctx=ctx)
    click.echo(plan.describe())
    try:
        from neurorat.runtime.progress import NoProgressMeter, TqdmProgressMeter

        meter = NoProgressMeter() if quiet else TqdmProgressMeter()
        return run_study(plan, meter=meter, scheduler=client), plan
    except StudyError as error:
        raise click.UsageError(str(error), ctx=ctx) from None


def summary_bytes(n_seeds: int, resamples: int) -> int:
    """Memory the summary's bootstrap and permutation tests hold for one metric of one group:
    ``resamples`` resamples of ``n_seeds`` values, and the BCa jackknife's ``n_seeds**2``."""
    return 16 * n_seeds * (resamples + n_seeds)


def seeds_text(seeds) -> str | list:
    """The seeds as the text --seeds takes (a range as 'A-B'), for the output manifest."""
    if isinstance(seeds, range) and seeds.step == 1:
        return f"{seeds.start}-{seeds.stop - 1}"
    return [int(s) for s in seeds] if len(seeds) <= 1000 else f"{len(seeds)} seeds"


def _summarise(ds, plan, out: Path, resamples: int) -> list[Path]:
    """Summary table (printed and summary.csv) and the group comparison figure."""
    from neurorat.analysis import format_summary, summarize_groups, summary_to_csv

    metrics = [m for m in plan.protocol.metric_docs if m in ds.data_vars]
    table = ds[metrics]
    if table.sizes["seed"] < 2:
        click.echo("one seed per group: no confidence intervals or tests (use --seeds 2 or more)")
    summary = summarize_groups(table, control=plan.control, n_resamples=resamples)
    summary_to_csv(summary, out / "summary.csv")
    note = "" if plan.control_is_sham else " (no sham condition: against the first condition)"
    click.echo(f"\nsummary: effect size (Hedges' g) and p-value against {plan.control!r}{note}")
    click.echo(format_summary(summary))
    png = _figure(ds, plan, out / "study.png", resamples)
    written = [out / "summary.csv", png]
    if getattr(plan.protocol, "pools", None):  # a spiking rat: its pools' firing rates
        written.append(_firing_rates(ds, plan, out, resamples))
    return written


def _firing_rates(ds, plan, out: Path, resamples: int) -> Path:
    """Each pool's mean firing rate and its change from the control, printed and written to
    OUT/firing_rates.md (atomically)."""
    from neurorat.studies.firing_rates import firing_rate_table, format_firing_rates

    text = format_firing_rates(firing_rate_table(ds, plan.control, n_resamples=resamples))
    click.echo("\n" + text)
    path = out / "firing_rates.md"
    with atomic_path(path) as tmp:
        Path(tmp).write_text(text)
    return path


def _figure(ds, plan, path: Path, resamples: int) -> Path:
    """A grid of group comparisons, one panel per key metric, written atomically."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from neurorat.plots import group_comparison

    keys = [m for m in plan.protocol.key_metrics if m in ds.data_vars]
    ncols = min(KEY_PANELS_PER_ROW, len(keys))
    nrows = -(-len(keys) // ncols)
    width = max(3.5, 1.1 * ds.sizes["condition"] + 1.5)
    fig, axes = plt.subplots(nrows, ncols, figsize=(width * ncols, 3.6 * nrows), squeeze=False,
                             layout="constrained")  # fmt: skip
    for ax, metric in zip(axes.flat, keys, strict=False):
        group_comparison(ds, metric, ax=ax, control=plan.control, n_resamples=resamples)
        ax.set_title(metric, fontsize="medium", pad=16)
        ax.tick_params(axis="x", labelrotation=20)
        if ax.get_legend() is not None:
            ax.get_legend().remove()
    for ax in axes.flat[len(keys) :]:
        ax.set_visible(False)
    seeds = ds.sizes["seed"]
    fig.suptitle(
        f"{plan.protocol.name} study, {plan.protocol.physics} physics, {seeds} seeds per group; "
        f"points: animals, black: mean and 95% CI; p vs {plan.control}"
    )
    try:
        with atomic_path(path) as tmp:
            fig.savefig(tmp, format="png", dpi=110)
    finally:
        plt.close(fig)
    return path
