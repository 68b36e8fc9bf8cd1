"""``neurorat lesion``: a lesion study from the command line (see ``docs/lesions.md``).

Every ``--condition`` is checked against the protocol's circuit before anything runs (a bad spec
is a usage error, exit code 2, naming the bad part and the nearest valid name). The work is
estimated and printed, the batches run with a progress bar, each finished batch is written to
``OUT/batches/`` (so rerunning the same command resumes), and at the end ``OUT/study.nc``,
``OUT/summary.csv`` and ``OUT/study.png`` are written and the summary table printed.
"""

from __future__ import annotations

from pathlib import Path

import click

from neurorat._atomic import atomic_path

KEY_PANELS_PER_ROW = 3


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
    "'dopamine=0.05', 'amygdala@5000:6500steps'), optionally named 'NAME:SPEC'. Repeat.",
)
@click.option(
    "--seeds", default=20, show_default=True, type=int, help="Animals per group (seeds 0..N-1)."
)
@click.option(
    "--physics",
    type=click.Choice(["kinematic", "brax"]),
    default="kinematic",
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
    "--out", type=click.Path(file_okay=False, path_type=Path), required=True, help="Output folder."
)
@click.option("--steps-per-stage", type=click.IntRange(min=1), default=None, hidden=True,
              help="Testing: plus-maze stage length / selection phase length in steps.")  # fmt: skip
@click.option("--resamples", type=click.IntRange(min=99), default=9999, hidden=True,
              help="Bootstrap and permutation resamples of the summary.")  # fmt: skip
@click.option("--quiet", is_flag=True, hidden=True, help="No progress bar.")
@click.pass_context
def lesion(ctx, protocol, conditions, seeds, physics, batch_size, record, out, steps_per_stage,
           resamples, quiet):  # fmt: skip
    """Run a lesion study: every --condition x --seeds animals of the protocol, as vmapped
    batches; write OUT/study.nc, OUT/summary.csv and OUT/study.png and print the summary
    (mean, 95% bootstrap CI, Hedges' g and permutation p-value against sham). Rerun the same
    command to resume an interrupted study."""
    from neurorat.lesion import LesionError
    from neurorat.studies import StudyError, plan_study, run_study

    options = None
    if steps_per_stage is not None:
        if protocol == "selection":
            options = {"phase_duration": steps_per_stage * 0.001}
        else:
            options = dict.fromkeys(("pretraining", "training", "recall"), steps_per_stage)
    try:
        plan = plan_study(
            protocol, list(conditions), seeds, physics, out=out, batch_size=batch_size,
            record=record, protocol_options=options,
        )  # fmt: skip
    except LesionError as error:
        raise click.BadParameter(str(error), ctx=ctx, param_hint="'--condition'") from None
    except StudyError as error:
        raise click.UsageError(str(error), ctx=ctx) from None
    click.echo(plan.describe())
    try:
        ds = run_study(plan, progress=not quiet)
    except KeyboardInterrupt:
        click.echo(
            f"\ninterrupted: finished batches are kept in {out / 'batches'}; rerun the same "
            "command to resume",
            err=True,
        )
        ctx.exit(130)
    written = [out / "study.nc"]
    written += _summarise(ds, plan, out, resamples)
    click.echo("wrote " + ", ".join(str(p) for p in written))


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
    return [out / "summary.csv", png]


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
