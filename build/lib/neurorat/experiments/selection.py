"""The basal ganglia selection experiments: the standard five-phase schedule and the two-channel
efficiency sweep.

The standard experiment follows Gurney, Prescott & Redgrave (2001) part II (fig. 2a style; the
schedule is the one in ``shared/reference/gpr-model.md``): six channels, all salience 0 at first;
at t = 1 s channel 1 gets 0.4; at t = 2 s channel 2 gets 0.6; from t = 3 s to 4 s channel 1 is
raised to 0.6; from t = 4 s it is back to 0.4; end at 5 s. The sweep follows Prescott et al.
(2006): two channels over a grid of saliences 0..1 in steps of 0.05, each pair run to
convergence, reporting the selection efficiency of each channel.
"""

from __future__ import annotations

import numpy as np
import xarray as xr

from neurorat.circuits.basal_ganglia import basal_ganglia
from neurorat.circuits.resolution import resolve_lesion
from neurorat.circuits.selection import (
    NO_WINNER,
    clean_selection,
    disinhibited,
    efficiency,
    resting_level,
    selected,
)
from neurorat.recording import json_attr
from neurorat.records import Attr, Dim, Schema, Variable
from neurorat.simulation import simulate

PHASES = (
    ("rest", {}),
    ("c1=0.4", {1: 0.4}),
    ("c1=0.4 c2=0.6", {1: 0.4, 2: 0.6}),
    ("c1=0.6 c2=0.6", {1: 0.6, 2: 0.6}),
    ("c1=0.4 c2=0.6", {1: 0.4, 2: 0.6}),
)
"""The five phases of the standard experiment as ``(label, {channel: salience})``, channels
numbered from 1 (Gurney et al. 2001 part II; ``shared/reference/gpr-model.md``)."""

PHASE_DURATION = 1.0
"""Seconds per phase of the standard experiment (Gurney et al. 2001 part II)."""

SWEEP_STEP = 0.05
"""Salience grid step of the two-channel sweep (Prescott et al. 2006)."""

RECORDING = Schema(
    "selection",
    dims=(
        Dim("time", "steps of dt"),
        Dim("channel", "the basal ganglia's action channels, numbered from 1"),
    ),
    coords=(
        Variable("time", ("time",), "s", "end of each step, (i + 1) * dt", "float64"),
        Variable("phase", ("time",), "", "phase number (1-5) of each step", "int64"),
    ),
    variables=(
        Variable(
            "salience", ("time", "channel"), "1", "the input schedule: each channel's salience"
        ),
    ),
    attrs=(
        Attr("dt", "time step (s)"),
        Attr("duration", "run length (s)"),
        Attr("lesion", "the lesion string (a JSON list of them for several conditions)"),
        Attr("seed", "the noise seed"),
        Attr("circuit", "the circuit's name"),
        Attr("structure", "JSON of the circuit's structure (`circuit.to_dict()`)"),
        Attr("parameters", "JSON of the circuit parameters used (e.g. the dopamine level)"),
        Attr("neurorat_version", "the neurorat version that wrote it"),
        Attr("command_line", "the command that wrote it (`-` from Python)"),
        Attr("variant", "basal ganglia variant (`gpr2001`, ...)"),
        Attr("phases", "JSON list of the phase labels (`rest`, `c1=0.4`, ...)"),
        Attr("phase_duration", "seconds per phase"),
        Attr("experiment", "a one-line description"),
    ),
)
"""What :func:`standard_experiment` records (``selection.nc``), besides the circuit's nuclei
(:func:`selection_schema` adds them)."""


def selection_schema(circuit, steps: int | None = None) -> Schema:
    """:data:`RECORDING` with the populations of ``circuit`` (a basal ganglia circuit) over
    ``(time, channel)`` and, if given, the number of ``steps``."""
    schema = RECORDING.with_circuit(circuit)
    return schema if steps is None else schema.extended(dims=[Dim("time", "", size=int(steps))])


def standard_schedule(n_channels: int = 6, dt: float = 0.001, phase_duration=PHASE_DURATION):
    """Salience ``(time, channel)`` and phase number ``(time,)`` of the five-phase schedule.

    Step ``k`` covers ``[k dt, (k + 1) dt)`` and is labelled by its end ``(k + 1) dt`` (as in
    :func:`neurorat.simulate`), so the sample at exactly ``t = p * phase_duration`` is the last
    one of phase ``p``.
    """
    if n_channels < 2:
        raise ValueError(f"the standard experiment needs at least 2 channels, got {n_channels}")
    per_phase = int(round(phase_duration / dt))
    if per_phase < 1:
        raise ValueError(f"phase_duration {phase_duration} s is shorter than dt {dt} s")
    salience = np.zeros((per_phase * len(PHASES), n_channels), np.float32)
    phase = np.repeat(np.arange(1, len(PHASES) + 1), per_phase)
    for p, (_, values) in enumerate(PHASES, start=1):
        for channel, value in values.items():
            salience[phase == p, channel - 1] = value
    return salience, phase


def standard_experiment(
    variant: str = "gpr2001",
    n_channels: int = 6,
    dopamine: float = 0.2,
    lesion=None,
    dt: float = 0.001,
    *,
    conditions=None,
    phase_duration: float = PHASE_DURATION,
    circuit=None,
    record=None,
    **circuit_options,
) -> xr.Dataset:
    """Run the five-phase selection experiment (Gurney et al. 2001 part II, fig. 2a style).

    Parameters
    ----------
    variant, n_channels, dopamine : passed to :func:`~neurorat.circuits.basal_ganglia`
        (ignored when ``circuit`` is given), as are further ``circuit_options`` (``weights=``,
        ``thresholds=`` ...). ``dopamine`` is the circuit's default level: a lesion term
        ``dopamine=LEVEL`` takes precedence over it (``dopamine=0.3`` with the lesion
        ``"dopamine=0.05"`` runs, and records, 0.05).
    lesion : one lesion (string, :class:`~neurorat.Lesion` or a resolved one). A window that
        does not overlap the 5 phases is refused (:class:`~neurorat.LesionError`) before
        anything runs.
    dt : time step (s).
    conditions : a batch of lesions instead (a list, or a dict label -> lesion), run as one
        vmapped program with a leading ``condition`` dim, as in :func:`~neurorat.simulate`.
    phase_duration : seconds per phase (1 s in the reference schedule).
    circuit : a pre-built basal ganglia circuit to run instead of building one.
    record : what to record, as in :func:`~neurorat.simulate` (default: every population and,
        for a spiking circuit, its spikes).

    Returns
    -------
    Dataset with every nucleus (``striatum_d1`` ... ``gpi``, plus the loop for
    ``prescott2006``) over ``(condition?, time, channel)``, the input ``salience`` over
    ``(time, channel)``, a ``phase`` coordinate (1..5) on ``time`` and attrs ``variant``,
    ``phases`` (JSON labels), ``phase_duration`` and ``parameters``: JSON of the parameters the
    run used, ``{"dopamine": LEVEL}`` with the effective level (per condition for a list or dict
    of lesions, as in :func:`~neurorat.simulate`).
    """
    if circuit is None:
        circuit = basal_ganglia(n_channels, dopamine, variant, **circuit_options)
    n_channels = circuit.inputs["salience"].size
    salience, phase = standard_schedule(n_channels, dt, phase_duration)
    lesion, conditions = _resolve(
        circuit, lesion, conditions, salience.shape[0], dt, "the selection experiment"
    )
    ds = simulate(
        circuit, {"salience": salience}, dt, lesion=lesion, conditions=conditions, record=record
    )
    declared = RECORDING.variable("salience")
    ds["salience"] = (declared.dims, salience)
    ds = selection_schema(circuit).annotate(ds.assign_coords(phase=("time", phase)))
    ds.attrs.update(
        variant=_variant_of(circuit, variant),
        phases=json_attr([label for label, _ in PHASES]),
        phase_duration=float(phase_duration),
        experiment="standard five-phase selection (Gurney et al. 2001 part II)",
    )
    return ds


def phase_table(ds: xr.Dataset, theta=None) -> xr.Dataset:
    """Phase-end read-outs of a :func:`standard_experiment` recording.

    Returns a Dataset over ``(condition?, phase, channel)``: ``gpi`` (GPi output at the last
    sample of each phase), ``salience``, ``efficiency`` (vs the resting level = end of phase 1),
    ``disinhibited`` (below ``theta``, default 0.9 x rest) and, over ``(condition?, phase)``,
    ``selected`` (hard rule: the winning channel, or -1) and ``clean`` (exactly one channel
    dis-inhibited).
    """
    rest = resting_level(ds.gpi)
    ends = _phase_ends(ds)
    gpi = ds.gpi.isel(time=ends).swap_dims(time="phase").drop_vars("time")
    sal = ds.salience.isel(time=ends).swap_dims(time="phase").drop_vars("time")
    table = xr.Dataset(
        {
            "gpi": gpi,
            "salience": sal,
            "resting_level": rest,
            "efficiency": efficiency(gpi, rest),
            "disinhibited": disinhibited(gpi, rest, theta),
            "selected": selected(gpi, "hard", theta=theta, rest=rest),
            "clean": clean_selection(gpi, rest, theta),
        }
    )
    table.attrs.update({k: v for k, v in ds.attrs.items() if k in ("variant", "lesion", "phases")})
    return table


def format_phase_table(table: xr.Dataset) -> str:
    """A plain-text table of :func:`phase_table`: one row per phase (and condition)."""
    labels = [label for label, _ in PHASES]
    channels = list(table.channel.values)
    head = f"{'phase':<18}" + "".join(f"{'gpi ' + str(c):>9}" for c in channels) + "  selected"
    blocks = []
    conditions = table.condition.values if "condition" in table.dims else [None]
    for condition in conditions:
        t = table if condition is None else table.sel(condition=condition)
        lines = [] if condition is None else [f"condition: {condition}"]
        lines.append(f"resting level: {float(t.resting_level.mean()):.4f}")
        lines.append(head)
        for i, p in enumerate(t.phase.values):
            label = labels[i] if i < len(labels) else str(p)
            values = "".join(f"{v:9.4f}" for v in t.gpi.sel(phase=p).values)
            winner = int(t.selected.sel(phase=p))
            if winner == NO_WINNER:
                n = int(t.disinhibited.sel(phase=p).sum())
                text = "none" if n == 0 else f"none ({n} channels dis-inhibited, tie)"
            else:
                text = f"channel {winner}" + ("" if bool(t.clean.sel(phase=p)) else " (not clean)")
            lines.append(f"{p}: {label:<15}" + values + "  " + text)
        blocks.append("\n".join(lines))
    return "\n\n".join(blocks)


def efficiency_sweep(
    step: float = SWEEP_STEP,
    duration: float = 4.0,
    variant: str = "gpr2001",
    dopamine: float = 0.2,
    lesion=None,
    *,
    n_channels: int = 6,
    dt: float = 0.001,
    rest_duration: float = 0.5,
    circuit=None,
    **circuit_options,
) -> xr.Dataset:
    """Selection efficiency of channels 1 and 2 over a grid of their two saliences
    (Prescott et al. 2006; grid 0..1 in steps of ``step`` = 0.05, i.e. 21 x 21 pairs).

    All pairs run as ONE batched (vmapped) simulation (``simulate(..., batch_dim="pair")``).
    Each run starts with ``rest_duration`` seconds of zero salience (the resting level is read
    at its end), then holds the pair ``(c1, c2)`` (other channels 0) for ``duration`` seconds;
    the settled GPi output is the last sample. The default 4 s hold (100 time constants) is
    needed by ``prescott2006``, whose loop settles slowly near its switching boundary (after
    2 s GPi still drifts by 1.6e-2 per 100 ms at c = (0.15, 0.25)); ``drift`` reports it.

    ``dopamine`` and ``lesion`` (one lesion) are as in :func:`standard_experiment` (a ``dopamine=LEVEL``
    lesion term takes precedence; a window must overlap the ``rest_duration + duration`` of each
    run, counted from its start).

    Returns
    -------
    Dataset with ``efficiency`` and ``gpi`` over ``(salience_1, salience_2, channel)``,
    ``resting_level`` over ``channel`` and ``drift`` over ``(salience_1, salience_2)`` (the
    largest change of any channel's GPi output over the last 100 ms: a convergence check), and
    attrs including ``parameters`` (JSON: ``{"dopamine": LEVEL}``, the level the run used).
    """
    if not 0 < step <= 1:
        raise ValueError(f"step must lie in (0, 1], got {step}")
    if isinstance(lesion, list | tuple | dict):
        raise ValueError("efficiency_sweep takes one lesion; combine terms with '+' or loop")
    if circuit is None:
        circuit = basal_ganglia(n_channels, dopamine, variant, **circuit_options)
    n_channels = circuit.inputs["salience"].size
    levels = np.round(np.arange(0.0, 1.0 + step / 2, step), 10)
    n_rest = int(round(rest_duration / dt))
    n_hold = int(round(duration / dt))
    if n_rest < 1 or n_hold < 1:
        raise ValueError("rest_duration and duration must each be at least one step dt")
    lesion, _ = _resolve(circuit, lesion, None, n_rest + n_hold, dt, "each run of the sweep")
    c1, c2 = (a.ravel() for a in np.meshgrid(levels, levels, indexing="ij"))
    pairs = np.zeros((c1.size, n_channels), np.float32)
    pairs[:, 0], pairs[:, 1] = c1, c2
    salience = np.zeros((c1.size, n_rest + n_hold, n_channels), np.float32)
    salience[:, n_rest:, :] = pairs[:, None, :]
    ds = simulate(
        circuit, {"salience": salience}, dt, lesion=lesion, record=["gpi"], batch_dim="pair"
    )
    rest = ds.gpi.isel(pair=0, time=n_rest - 1, drop=True)
    last = ds.gpi.isel(time=-1, drop=True)
    window = max(1, int(round(0.1 / dt)))
    drift = np.abs(ds.gpi.isel(time=-1) - ds.gpi.isel(time=-1 - min(window, n_hold - 1)))
    shape = (levels.size, levels.size)

    def grid(da, with_channel=True):
        values = np.asarray(da).reshape(shape + ((n_channels,) if with_channel else ()))
        dims = ("salience_1", "salience_2") + (("channel",) if with_channel else ())
        return xr.DataArray(values, dims=dims)

    gpi = grid(last)
    out = xr.Dataset(
        {
            "gpi": gpi,
            "efficiency": efficiency(gpi, np.asarray(rest)),
            "resting_level": ("channel", np.asarray(rest)),
            "drift": grid(drift.max("channel"), with_channel=False),
        },
        coords={"salience_1": levels, "salience_2": levels, "channel": ds.channel.values},
    )
    out.attrs.update({k: v for k, v in ds.attrs.items() if k != "structure"})
    out.attrs.update(
        variant=_variant_of(circuit, variant),
        lesion=str(lesion),
        step=float(step),
        hold_duration=float(duration),
        rest_duration=float(rest_duration),
        experiment="two-channel efficiency sweep (Prescott et al. 2006)",
    )
    return out


def _resolve(circuit, lesion, conditions, steps: int, dt: float, what: str):
    """Resolve the lesion, or each condition, once against ``circuit``, refusing windows outside
    the run before simulating."""

    def one(x):
        return resolve_lesion(x, circuit, dt, steps=steps, what=what)

    if conditions is None:
        return one(lesion), None
    if isinstance(conditions, dict):
        return lesion, {k: one(v) for k, v in conditions.items()}
    if isinstance(conditions, list | tuple):
        return lesion, [one(v) for v in conditions]
    return lesion, conditions  # simulate() says what conditions= must be


def _phase_ends(ds) -> list[int]:
    phase = np.asarray(ds.phase.values)
    return [int(np.flatnonzero(phase == p)[-1]) for p in np.unique(phase)]


def _variant_of(circuit, default) -> str:
    name = circuit.name
    if name.startswith("basal_ganglia[") and name.endswith("]"):
        return name[len("basal_ganglia[") : -1]
    return str(default)


from neurorat.experiments.selection_plots import plot_selection, plot_sweep  # noqa: E402

__all__ = [
    "PHASES",
    "PHASE_DURATION",
    "RECORDING",
    "SWEEP_STEP",
    "efficiency_sweep",
    "format_phase_table",
    "phase_table",
    "plot_selection",
    "plot_sweep",
    "selection_schema",
    "standard_experiment",
    "standard_schedule",
]
