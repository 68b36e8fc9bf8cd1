"""``neurorat fit``: fit the brain's open parameters to target statistics (:mod:`neurorat.fit`).

Everything is checked before any work (the target file, every ``--free`` range against the
declared parameter space, the seeds, the options, the output folder): a problem is one line and
exit status 2. Each generation's candidates run as one vmapped plus-maze study; every output is
written after every generation, and rerunning the same command resumes (a larger
``--generations`` continues a finished fit). One SIGINT or SIGTERM stops it (exit 130 or 143).
"""

from __future__ import annotations

from pathlib import Path

import click

from neurorat.environments.constants import DEFAULT_PHYSICS, PHYSICS, STAGES


@click.command("fit")
@click.option(
    "--targets",
    type=click.Path(dir_okay=False, path_type=Path),
    default=None,
    help="Target file (TOML: each measure, target, tolerance and its source; docs/fit.md) "
    "[default: the paper's, neurorat/fit/targets/koene.toml].",
)
@click.option(
    "--out", type=click.Path(file_okay=False, path_type=Path), required=True,
    help="Output folder: fit.nc, best.toml, convergence.png, tradeoff.png, report.md (and the "
    "state it resumes from).",
)  # fmt: skip
@click.option(
    "--free",
    "free",
    multiple=True,
    metavar="PATH=LOW:HIGH",
    help="Search PATH over [LOW, HIGH] (repeatable): adds a parameter to the default set or "
    "narrows one of it, e.g. motor.disinhibition=0.3:0.95; the range must lie inside the "
    "parameter's declared range (docs/brain.md).",
)
@click.option(
    "--default-free/--no-default-free",
    default=True,
    show_default=True,
    help="Start from the paper's open gains (docs/fit.md), or search only the --free ones.",
)
@click.option("--population", type=int, default=16, show_default=True,
              help="Candidates per generation (CMA-ES population).")  # fmt: skip
@click.option("--generations", type=int, default=20, show_default=True,
              help="Generations to run (a resumed fit continues up to this many).")  # fmt: skip
@click.option(
    "--seeds", default="0-15", show_default=True, metavar="N|A-B|A,B,...",
    help="Development rats per candidate and group (seeds 0-99 only; unseen seeds are for "
    "neurorat replicate --params best.toml).",
)  # fmt: skip
@click.option(
    "--physics", type=click.Choice(PHYSICS), default=DEFAULT_PHYSICS, show_default=True,
    help="Plus maze physics of every run.",
)  # fmt: skip
@click.option("--sigma", type=float, default=0.25, show_default=True,
              help="CMA-ES initial step size, a fraction of every search range.")  # fmt: skip
@click.option("--seed", type=int, default=0, show_default=True, help="The optimiser's seed.")
@click.option("--batch-size", type=int, default=64, show_default=True,
              help="Runs per vmapped batch of a generation's study.")  # fmt: skip
@click.option("--steps-per-stage", type=click.IntRange(min=1), default=None, hidden=True,
              help="Testing: the length of each plus-maze stage in control steps.")  # fmt: skip
@click.option("--quiet", is_flag=True, hidden=True, help="No progress bar.")
@click.pass_context
def fit(ctx, targets, out, free, default_free, population, generations, seeds, physics, sigma,
        seed, batch_size, steps_per_stage, quiet):  # fmt: skip
    """Fit the brain's open parameters to target statistics by CMA-ES, each generation's
    candidates x rats as one vmapped plus-maze study on development seeds; write OUT/fit.nc,
    OUT/best.toml (for --params of run, lesion and replicate), OUT/convergence.png,
    OUT/tradeoff.png and OUT/report.md after every generation, and print the report.

    Rerun the same command to resume. A bad target file, range, seed or option, or a folder
    holding another fit, is a usage error (exit 2) before anything runs."""
    from neurorat.cli._common import interruptible, jax_setup
    from neurorat.cli._output import prepare_output
    from neurorat.errors import FitError
    from neurorat.fit.search import plan_fit, run_fit

    options = dict.fromkeys(STAGES, steps_per_stage) if steps_per_stage is not None else None
    try:
        plan = plan_fit(
            targets, out, free=free, default_free=default_free, population=population,
            generations=generations, seeds=seeds, physics=physics, sigma=sigma, seed=seed,
            batch_size=batch_size, protocol_options=options,
        )  # fmt: skip
    except FitError as error:
        raise click.UsageError(str(error), ctx=ctx) from None
    prepare_output(out, "fit", {
        "targets": str(plan.targets.path), "free": list(free), "default_free": default_free,
        "population": population, "generations": generations, "seeds": seeds,
        "physics": physics, "sigma": sigma, "seed": seed, "batch_size": batch_size,
        "steps_per_stage": steps_per_stage,
    })  # fmt: skip
    click.echo(plan.describe())
    jax_setup()
    from neurorat.runtime.progress import NoProgressMeter, TqdmProgressMeter

    def kept():
        return (f"every finished generation is kept in {out} (fit.nc, best.toml, state.pkl); "
                "rerun the same command to resume")  # fmt: skip

    with interruptible(kept):
        result = run_fit(plan, meter=NoProgressMeter() if quiet else TqdmProgressMeter())
    click.echo("\n" + (out / "report.md").read_text())
    names = ("fit.nc", "best.toml", "convergence.png", "tradeoff.png", "report.md")
    click.echo(f"{result.generations} generations; wrote " + ", ".join(str(out / n) for n in names))
