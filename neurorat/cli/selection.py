"""Command-line commands of the basal ganglia selection experiments.

``neurorat selection --out DIR`` runs the standard five-phase experiment (Gurney, Prescott &
Redgrave 2001 part II) and writes ``DIR/selection.nc`` and ``DIR/selection.png``;
``neurorat selection-sweep --out DIR`` runs the two-channel efficiency sweep (Prescott et al.
2006) and writes ``DIR/sweep.nc`` and ``DIR/sweep.png``. Both accept ``--lesion SPEC`` (repeat it
to combine terms with '+'); a bad spec fails before anything is simulated.
"""

from __future__ import annotations

from pathlib import Path

import click

from neurorat.circuits.basal_ganglia import VARIANTS, basal_ganglia, check_variant
from neurorat.cli._common import parse_lesions


def _variant(ctx, param, value):
    try:
        return check_variant(value)
    except ValueError as error:
        raise click.BadParameter(str(error), ctx=ctx, param=param) from None


def _circuit_and_lesion(ctx, variant, channels, dopamine, lesions):
    """Build the circuit and check the combined lesion against it (before simulating)."""
    try:
        circuit = basal_ganglia(channels, dopamine, variant)
    except ValueError as error:
        raise click.UsageError(str(error), ctx=ctx) from None
    return circuit, parse_lesions(lesions, circuit)


def _common(function):
    options = [
        click.option(
            "--variant",
            default="gpr2001",
            show_default=True,
            callback=_variant,
            help="model variant: " + ", ".join(VARIANTS),
        ),
        click.option("--channels", default=6, show_default=True, type=click.IntRange(min=2)),
        click.option(
            "--dopamine",
            default=0.2,
            show_default=True,
            type=click.FloatRange(0.0, 1.0),
            help="dopamine level lambda (Gurney et al. 2001: 0.2)",
        ),
        click.option(
            "--lesion",
            "lesions",
            multiple=True,
            metavar="SPEC",
            help="lesion, e.g. 'stn', 'gpe->stn', 'stn=0.5', 'dopamine=0.05'; repeat to combine",
        ),
        click.option("--dt", default=0.001, show_default=True, type=click.FloatRange(min=1e-6)),
        click.option(
            "--out",
            required=True,
            type=click.Path(file_okay=False, path_type=Path),
            help="output folder",
        ),
    ]
    for option in reversed(options):
        function = option(function)
    return function


@click.command("selection")
@_common
@click.pass_context
def selection(ctx, variant, channels, dopamine, lesions, dt, out):
    """Run the standard five-phase selection experiment; write selection.nc and selection.png
    and print the phase-end GPi output and the selected channel of each phase."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from neurorat.experiments.selection import format_phase_table, phase_table, standard_experiment
    from neurorat.experiments.selection_plots import plot_selection
    from neurorat.recording import save

    circuit, lesion = _circuit_and_lesion(ctx, variant, channels, dopamine, lesions)
    ds = standard_experiment(variant, channels, dopamine, lesion, dt, circuit=circuit)
    out.mkdir(parents=True, exist_ok=True)
    save(ds, out / "selection.nc")
    fig, _ = plot_selection(ds)
    fig.savefig(out / "selection.png", dpi=120, bbox_inches="tight")
    plt.close(fig)
    click.echo(f"{variant}, {channels} channels, dopamine {dopamine:g}, lesion {lesion}")
    click.echo(format_phase_table(phase_table(ds)))
    click.echo(f"wrote {out / 'selection.nc'} and {out / 'selection.png'}")


@click.command("selection-sweep")
@_common
@click.option(
    "--step", default=0.05, show_default=True, type=click.FloatRange(0.0, 1.0, min_open=True)
)
@click.option(
    "--duration",
    default=4.0,
    show_default=True,
    type=click.FloatRange(min=0.0, min_open=True),
    help="seconds each salience pair is held (after 0.5 s at rest)",
)
@click.pass_context
def selection_sweep(ctx, variant, channels, dopamine, lesions, dt, out, step, duration):
    """Sweep the saliences of channels 1 and 2 over a grid (one batched run); write the
    efficiency grid to sweep.nc and heat maps to sweep.png."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from neurorat.experiments.selection import efficiency_sweep
    from neurorat.experiments.selection_plots import plot_sweep
    from neurorat.recording import save

    circuit, lesion = _circuit_and_lesion(ctx, variant, channels, dopamine, lesions)
    grid = efficiency_sweep(step, duration, variant, dopamine, lesion, dt=dt, circuit=circuit)
    out.mkdir(parents=True, exist_ok=True)
    save(grid, out / "sweep.nc")
    fig, _ = plot_sweep(grid)
    fig.savefig(out / "sweep.png", dpi=120, bbox_inches="tight")
    plt.close(fig)
    n = grid.sizes["salience_1"]
    mean = grid.efficiency.sel(channel=[1, 2]).mean().item()
    click.echo(
        f"{variant}, lesion {lesion}: {n}x{n} pairs, mean efficiency of channels 1-2 "
        f"{mean:.3f}, largest drift over the last 100 ms {float(grid.drift.max()):.2e}"
    )
    unsettled = int((grid.drift > 1e-4).sum())
    if unsettled:
        click.echo(
            f"warning: {unsettled} pairs still changed by more than 1e-4 over the last 100 ms; "
            "use a longer --duration",
            err=True,
        )
    click.echo(f"wrote {out / 'sweep.nc'} and {out / 'sweep.png'}")
