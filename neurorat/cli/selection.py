"""Command-line commands of the basal ganglia selection experiments.

``neurorat selection --out DIR`` runs the standard five-phase experiment (Gurney, Prescott &
Redgrave 2001 part II) and writes ``DIR/selection.nc`` and ``DIR/selection.png`` (``--neurons
lif``: with the spiking basal ganglia, at 0.1 ms, judged from 200 ms means);
``neurorat selection-sweep --out DIR`` runs the two-channel efficiency sweep (Prescott et al.
2006) and writes ``DIR/sweep.nc`` and ``DIR/sweep.png``. Both accept ``--lesion SPEC`` (repeat it
to combine terms with '+'); a bad spec, a bad number or an unwritable ``--out`` fails before
anything is simulated.
"""

from __future__ import annotations

import json
from pathlib import Path

import click

from neurorat.cli._common import SEED, Finite, interruptible, jax_setup, kept_files, parse_lesions
from neurorat.cli._output import OutputPath, prepare_output
from neurorat.models.gpr import VARIANTS, basal_ganglia, check_variant
from neurorat.models.spiking_basal_ganglia import (
    MAX_NEURONS_PER_CHANNEL,
    NEURONS,
    NEURONS_PER_CHANNEL,
    SPIKING_DT,
)

MAX_DT = 0.01
"""The largest time step (s): a quarter of the units' 40 ms time constant."""
MIN_DT = 1e-5
"""The smallest time step (s): 4000 steps per time constant; smaller only costs memory."""
MAX_CHANNELS = 100
MAX_DURATION = 60.0
"""The longest hold of a sweep pair (s): 1500 time constants (4 s settles every variant)."""
MIN_STEP = 0.01
"""The finest sweep grid step: 101 x 101 pairs in one batched run."""
REST_DURATION = 0.5
"""Seconds at rest before each sweep pair is held."""


def _variant(ctx, param, value):
    try:
        return check_variant(value)
    except ValueError as error:
        raise click.BadParameter(str(error), ctx=ctx, param=param) from None


def _circuit_and_lesion(ctx, variant, channels, dopamine, lesions, dt, steps, what, **neurons):
    """Build the circuit (``neurons``: the spiking options of :func:`_neurons`) and check the
    combined lesion against it and against the run's ``steps`` (before simulating)."""
    try:
        circuit = basal_ganglia(channels, dopamine, variant, **neurons)
    except ValueError as error:
        raise click.UsageError(str(error), ctx=ctx) from None
    return circuit, parse_lesions(lesions, circuit, dt=dt, steps=steps, what=what)


def _common(function):
    options = [
        click.option(
            "--variant",
            default="gpr2001",
            show_default=True,
            callback=_variant,
            help="model variant: " + ", ".join(VARIANTS),
        ),
        click.option(
            "--channels",
            default=6,
            show_default=True,
            type=click.IntRange(2, MAX_CHANNELS),
            help="number of action channels (one unit per channel in every nucleus)",
        ),
        click.option(
            "--dopamine",
            default=0.2,
            show_default=True,
            type=Finite(0.0, 1.0),
            help="dopamine level lambda (Gurney et al. 2001: 0.2)",
        ),
        click.option(
            "--lesion",
            "lesions",
            multiple=True,
            metavar="SPEC",
            help="lesion, e.g. 'stn', 'gpe->stn', 'stn=0.5', 'dopamine=0.05'; repeat to combine",
        ),
        click.option(
            "--dt",
            default=0.001,
            show_default=True,
            type=Finite(MIN_DT, MAX_DT),
            help="time step of the simulation, seconds (the units' time constant is 0.04 s)",
        ),
        click.option(
            "--out",
            required=True,
            type=OutputPath(file_okay=False, path_type=Path),
            help="output folder (created if missing; a folder holding another command's "
            "results is refused)",
        ),
    ]
    for option in reversed(options):
        function = option(function)
    return function


def spiking_options(function):
    """The ``--neurons``, ``--neurons-per-channel`` and ``--tuning-seed`` options (read them
    with :func:`neuron_options`)."""
    options = [
        click.option(
            "--neurons",
            type=click.Choice(NEURONS),
            default="rate",
            show_default=True,
            help="rate units (the published model) or 'lif': every unit a pool of leaky "
            "integrate-and-fire neurons (docs/spiking.md); simulations then run at --dt 0.0001 "
            "unless --dt is given",
        ),
        click.option(
            "--neurons-per-channel",
            type=click.IntRange(1, MAX_NEURONS_PER_CHANNEL),
            default=None,
            help=f"neurons per pool with --neurons lif (default {NEURONS_PER_CHANNEL})",
        ),
        click.option(
            "--tuning-seed",
            type=SEED,
            default=None,
            help="seed of the neurons' tuning with --neurons lif (default 0)",
        ),
    ]
    for option in reversed(options):
        function = option(function)
    return function


def neuron_options(ctx, neurons, per_channel, seed) -> dict:
    """The :func:`~neurorat.models.gpr` options of :func:`spiking_options`
    (``{}`` for rate units; a usage error if spiking options are given with them)."""
    if neurons == "rate":
        for name, value in (("--neurons-per-channel", per_channel), ("--tuning-seed", seed)):
            if value is not None:
                raise click.UsageError(f"{name} is for --neurons lif", ctx=ctx)
        return {}
    per_channel = NEURONS_PER_CHANNEL if per_channel is None else per_channel
    return dict(neurons="lif", neurons_per_channel=per_channel, seed=seed or 0)


def _neurons(ctx, neurons, per_channel, seed, dt):
    """``(basal_ganglia options, dt)``: :func:`neuron_options` and the spiking time step where
    ``--dt`` was not given."""
    options = neuron_options(ctx, neurons, per_channel, seed)
    if options and ctx.get_parameter_source("dt") is click.core.ParameterSource.DEFAULT:
        dt = SPIKING_DT
    return options, dt


def _options(ctx, lesion) -> dict:
    """The command's options for the output manifest (the lesion in its combined form)."""
    return dict(ctx.params, lesions=str(lesion))


def _save_figure(fig, path: Path) -> Path:
    """Write ``fig`` as a PNG atomically and close it."""
    import matplotlib.pyplot as plt

    from neurorat._core.atomic import atomic_path

    try:
        with atomic_path(path) as tmp:
            fig.savefig(tmp, format="png", dpi=120, bbox_inches="tight")
    finally:
        plt.close(fig)
    return path


def _run(experiment, *args, **kwargs):
    """Simulate; a lesion the run refuses (a window outside it) is a usage error."""
    from neurorat.lesion import LesionError
    from neurorat.runtime import interrupt as _interrupt

    try:
        result = experiment(*args, **kwargs)
    except LesionError as error:
        raise click.BadParameter(str(error), param_hint="'--lesion'") from None
    _interrupt.check()  # a signal swallowed inside XLA stops the command before it writes
    return result


@click.command("selection")
@_common
@spiking_options
@click.option(
    "--spikes",
    "spike_trains",
    multiple=True,
    metavar="POPULATION",
    help="with --neurons lif, also record this population's spike trains (e.g. gpi; "
    "repeatable) for rasters and PETHs (neurorat plot)",
)
@click.pass_context
def selection(ctx, variant, channels, dopamine, lesions, dt, out, neurons, neurons_per_channel,
              tuning_seed, spike_trains):  # fmt: skip
    """Run the standard five-phase selection experiment; write selection.nc and selection.png
    and print the phase-end GPi output and the selected channel of each phase (with
    --neurons lif: the mean over the last 200 ms of each phase)."""
    spiking, dt = _neurons(ctx, neurons, neurons_per_channel, tuning_seed, dt)
    if spike_trains and not spiking:
        raise click.UsageError("--spikes is for --neurons lif", ctx=ctx)
    written = []
    with interruptible(lambda: kept_files(out, written)):
        from neurorat.experiments.selection import experiment as experiments

        steps = len(experiments.PHASES) * round(experiments.PHASE_DURATION / dt)
        circuit, lesion = _circuit_and_lesion(ctx, variant, channels, dopamine, lesions, dt,
                                              steps, "the selection experiment",
                                              **spiking)  # fmt: skip
        for name in spike_trains:  # before anything is written
            if name not in circuit.populations:
                from neurorat._core.names import unknown_name_message

                message = unknown_name_message("population", name, circuit.populations)
                raise click.BadParameter(message, param_hint="'--spikes'")
        jax_setup()
        prepare_output(out, "selection", dict(_options(ctx, lesion), dt=dt))
        import matplotlib

        matplotlib.use("Agg")

        from neurorat.experiments.selection.plots import plot_selection
        from neurorat.recordings.netcdf import save

        if spiking:
            from neurorat.experiments.selection.spiking import (
                phase_means,
                spiking_experiment,
            )

            ds = _run(spiking_experiment, variant, lesion=lesion, dt=dt, circuit=circuit,
                      seed=spiking["seed"], spikes=spike_trains)  # fmt: skip
        else:
            ds = _run(
                experiments.standard_experiment, variant, channels, dopamine, lesion, dt,
                circuit=circuit,
            )  # fmt: skip
        written.append(save(ds, out / "selection.nc"))
        written.append(_save_figure(plot_selection(ds)[0], out / "selection.png"))
    used = json.loads(ds.attrs["parameters"])["dopamine"]
    click.echo(f"{variant}, {channels} channels, dopamine {used:g}, lesion {lesion}")
    if spiking:
        click.echo(
            f"spiking: {spiking['neurons_per_channel']} LIF neurons per channel, tuning seed "
            f"{spiking['seed']}, dt {dt:g} s; mean over the last 200 ms of each phase"
        )
        click.echo(experiments.format_phase_table(phase_means(ds)))
    else:
        click.echo(experiments.format_phase_table(experiments.phase_table(ds)))
    click.echo(f"wrote {out / 'selection.nc'} and {out / 'selection.png'}")


@click.command("selection-sweep")
@_common
@click.option(
    "--step",
    default=0.05,
    show_default=True,
    type=Finite(MIN_STEP, 1.0),
    help="grid step of both saliences (0.05: a 21 x 21 grid)",
)
@click.option(
    "--duration",
    default=4.0,
    show_default=True,
    type=Finite(0.0, MAX_DURATION, min_open=True),
    help="seconds each salience pair is held (after 0.5 s at rest)",
)
@spiking_options
@click.pass_context
def selection_sweep(ctx, variant, channels, dopamine, lesions, dt, out, step, duration, neurons,
                    neurons_per_channel, tuning_seed):  # fmt: skip
    """Sweep the saliences of channels 1 and 2 over a grid (one batched run); write the
    efficiency grid to sweep.nc and heat maps to sweep.png (with --neurons lif: from the mean
    over the last 200 ms of the hold and of the rest)."""
    spiking, dt = _neurons(ctx, neurons, neurons_per_channel, tuning_seed, dt)
    if spiking:
        from neurorat.experiments.selection.spiking import WINDOW, spiking_sweep

        if duration < 2 * WINDOW:
            raise click.BadParameter(
                f"with --neurons lif the hold must last two {WINDOW:g} s windows, got "
                f"{duration:g} s",
                param_hint="'--duration'",
            )
    if duration < dt:
        raise click.BadParameter(
            f"{duration:g} s is shorter than one time step (--dt {dt:g} s)",
            param_hint="'--duration'",
        )
    written = []
    with interruptible(lambda: kept_files(out, written)):
        from neurorat.experiments.selection import experiment as experiments

        steps = round(REST_DURATION / dt) + round(duration / dt)
        circuit, lesion = _circuit_and_lesion(ctx, variant, channels, dopamine, lesions, dt,
                                              steps, "each run of the sweep",
                                              **spiking)  # fmt: skip
        jax_setup()
        prepare_output(out, "selection-sweep", dict(_options(ctx, lesion), dt=dt))
        import matplotlib

        matplotlib.use("Agg")

        from neurorat.experiments.selection.plots import plot_sweep
        from neurorat.recordings.netcdf import save

        if spiking:
            grid = _run(spiking_sweep, step, duration, variant, dopamine, lesion, dt=dt,
                        rest_duration=REST_DURATION, circuit=circuit,
                        seed=spiking["seed"])  # fmt: skip
        else:
            grid = _run(
                experiments.efficiency_sweep, step, duration, variant, dopamine, lesion, dt=dt,
                rest_duration=REST_DURATION, circuit=circuit,
            )  # fmt: skip
        written.append(save(grid, out / "sweep.nc"))
        written.append(_save_figure(plot_sweep(grid)[0], out / "sweep.png"))
    n = grid.sizes["salience_1"]
    mean = grid.efficiency.sel(channel=[1, 2]).mean().item()
    click.echo(
        f"{variant}, lesion {lesion}: {n}x{n} pairs, mean efficiency of channels 1-2 "
        f"{mean:.3f}, largest drift "
        + ("between the last two 200 ms means" if spiking else "over the last 100 ms")
        + f" {float(grid.drift.max()):.2e}"
    )
    unsettled = int((grid.drift > 1e-4).sum())
    if unsettled and not spiking:  # spiking means fluctuate: drift there is noise too
        click.echo(
            f"warning: {unsettled} pairs still changed by more than 1e-4 over the last 100 ms; "
            "use a longer --duration",
            err=True,
        )
    click.echo(f"wrote {out / 'sweep.nc'} and {out / 'sweep.png'}")
