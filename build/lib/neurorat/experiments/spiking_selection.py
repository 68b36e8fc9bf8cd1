"""The selection experiments read out for spiking circuits: means over a window, not samples.

A spiking basal ganglia (``basal_ganglia(..., neurons="lif")``) runs the same five-phase
experiment as the rate model (:func:`~neurorat.experiments.selection.standard_experiment`, at
the spiking time step); its GPi output is a decoded population rate that fluctuates with the
spikes, so each phase is judged from the mean over its last :data:`WINDOW` seconds
(:func:`phase_means`, the same table as :func:`~neurorat.experiments.selection.phase_table`).
The two-channel sweep (:func:`spiking_sweep`) accumulates those means inside the scan instead
of recording every step (a 0.1 ms sweep would record gigabytes), and returns the Dataset of
:func:`~neurorat.experiments.selection.efficiency_sweep`.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
import xarray as xr

from neurorat.circuits.basal_ganglia import basal_ganglia
from neurorat.circuits.compiler import compile_circuit
from neurorat.circuits.resolution import resolve_lesion
from neurorat.circuits.selection import clean_selection, disinhibited, efficiency, selected
from neurorat.circuits.spiking_basal_ganglia import (
    NEURONS_PER_CHANNEL,
    SPIKING_DT,
    error_bound,
    neurons_per_channel,
)
from neurorat.experiments.selection import SWEEP_STEP, _variant_of, standard_experiment

WINDOW = 0.2
"""Seconds at the end of each phase (or hold) over which rates are averaged (issue 15: "the
mean rates over the last 200 ms of each phase"): five time constants of the 40 ms synapse, so
the mean spans about 2.5 independent samples of the filtered rate of every neuron."""

NUCLEI_RECORDED = ("striatum_d1", "striatum_d2", "stn", "gpe", "gpi")


def spiking_experiment(
    variant: str = "gpr2001",
    n_channels: int = 6,
    dopamine: float = 0.2,
    lesion=None,
    dt: float = SPIKING_DT,
    *,
    neurons_per_channel: int = NEURONS_PER_CHANNEL,
    seed: int = 0,
    circuit=None,
    conditions=None,
    spikes: tuple[str, ...] = (),
) -> xr.Dataset:
    """The standard five-phase experiment with the spiking basal ganglia: the recording of
    :func:`~neurorat.experiments.selection.standard_experiment` (every population's decoded
    rate over ``(time, channel)``) at ``dt`` (0.1 ms), with attrs ``neurons`` (``"lif"``),
    ``neurons_per_channel``, ``tuning_seed`` (the seed of the neurons' tuning) and
    ``gpi_error_bound``. ``spikes`` names populations whose spike trains are recorded too, as
    ``<name>_spikes`` over ``(time, channel, neuron)`` (uint8, compressed in NetCDF: 5 s of a
    100-neuron GPi is 30 MB in memory).
    ``circuit`` replaces the circuit built from the other arguments (``seed`` is then only
    recorded: give the seed it was built with)."""
    if circuit is None:
        circuit = basal_ganglia(n_channels, dopamine, variant, neurons="lif",
                                neurons_per_channel=neurons_per_channel, seed=seed)  # fmt: skip
    spikes = tuple(spikes)
    for name in spikes:
        if name not in circuit.populations:
            from neurorat._names import unknown_name_message

            raise ValueError(unknown_name_message("population", str(name), circuit.populations))
    record = list(circuit.populations) + [f"{name}_spikes" for name in spikes]
    ds = standard_experiment(
        variant, lesion=lesion, dt=dt, circuit=circuit, conditions=conditions, record=record
    )
    for name in spikes:
        trains = ds[f"{name}_spikes"]
        ds[f"{name}_spikes"] = trains.astype(np.uint8).assign_attrs(trains.attrs)
        ds[f"{name}_spikes"].encoding.update(zlib=True, complevel=4)
    ds.attrs.update(
        neurons="lif",
        neurons_per_channel=int(_pool_size(circuit)),
        tuning_seed=int(seed),
        gpi_error_bound=error_bound(circuit),
    )
    return ds


def phase_means(
    ds: xr.Dataset, window: float = WINDOW, theta=None, tie_tolerance: float | None = None
) -> xr.Dataset:
    """The table of :func:`~neurorat.experiments.selection.phase_table` from the mean over the
    last ``window`` seconds of each phase instead of its last sample: ``gpi``, ``salience``,
    ``resting_level`` (the mean of phase 1's window), ``efficiency``, ``disinhibited``,
    ``selected`` (hard rule) and ``clean``. Works for rate and spiking recordings alike.

    Two channels within ``tie_tolerance`` of each other tie (no winner under the hard rule).
    It defaults to twice the recording's ``gpi_error_bound`` attr (a spiking recording of
    :func:`spiking_experiment`: two channels equal in the rate model may each lie that far from
    it, :func:`~neurorat.circuits.spiking_basal_ganglia.error_bound`), else to 1e-4 (the
    default of :func:`~neurorat.circuits.selected`)."""
    if tie_tolerance is None:
        tie_tolerance = 2.0 * float(ds.attrs.get("gpi_error_bound", 0.5e-4))
    if not 0 < window:
        raise ValueError(f"window must be a positive number of seconds, got {window!r}")
    gpi, salience = [], []
    phases = np.unique(ds.phase.values)
    for p in phases:
        in_phase = ds.time.where(ds.phase == p, drop=True)
        end = float(in_phase.max())
        if end - float(in_phase.min()) + float(ds.attrs.get("dt", 0.0)) < window - 1e-9:
            raise ValueError(f"window {window} s is longer than phase {p}")
        keep = (ds.phase == p) & (ds.time > end - window + 1e-9)
        gpi.append(ds.gpi.where(keep, drop=True).mean("time"))
        salience.append(ds.salience.where(keep, drop=True).mean("time"))
    gpi = xr.concat(gpi, dim=xr.DataArray(phases, dims="phase", name="phase"))
    sal = xr.concat(salience, dim=xr.DataArray(phases, dims="phase", name="phase"))
    rest = gpi.sel(phase=phases[0], drop=True)
    table = xr.Dataset(
        {
            "gpi": gpi,
            "salience": sal,
            "resting_level": rest,
            "efficiency": efficiency(gpi, rest),
            "disinhibited": disinhibited(gpi, rest, theta),
            "selected": selected(gpi, "hard", theta=theta, rest=rest, tie_tolerance=tie_tolerance),
            "clean": clean_selection(gpi, rest, theta),
        }
    )
    table.attrs.update({k: v for k, v in ds.attrs.items() if k in ("variant", "lesion", "phases")})
    table.attrs.update(window=float(window), tie_tolerance=float(tie_tolerance))
    return table


def spiking_sweep(
    step: float = SWEEP_STEP,
    duration: float = 1.0,
    variant: str = "gpr2001",
    dopamine: float = 0.2,
    lesion=None,
    *,
    n_channels: int = 6,
    dt: float = SPIKING_DT,
    rest_duration: float = 0.5,
    window: float = WINDOW,
    neurons_per_channel: int = NEURONS_PER_CHANNEL,
    seed: int = 0,
    circuit=None,
) -> xr.Dataset:
    """The two-channel efficiency sweep (Prescott et al. 2006) of a spiking basal ganglia,
    as :func:`~neurorat.experiments.selection.efficiency_sweep` returns it.

    All pairs run as one vmapped scan; each run rests ``rest_duration`` seconds (the resting
    level is the mean GPi output over its last ``window`` seconds), then holds ``(c1, c2)``
    for ``duration`` seconds (``gpi`` is the mean over the last ``window``). ``drift`` is the
    largest change of any channel's windowed mean between the last two windows. ``duration``
    defaults to 1 s: the GPR (2001) circuit settles within 0.5 s (use more for
    ``prescott2006``).
    """
    if not 0 < step <= 1:
        raise ValueError(f"step must lie in (0, 1], got {step}")
    if circuit is None:
        circuit = basal_ganglia(n_channels, dopamine, variant, neurons="lif",
                                neurons_per_channel=neurons_per_channel, seed=seed)  # fmt: skip
    n_channels = circuit.inputs["salience"].size
    n_rest, n_hold, n_window = (int(round(t / dt)) for t in (rest_duration, duration, window))
    if n_window < 1 or n_rest < n_window or n_hold < 2 * n_window:
        raise ValueError(
            f"rest_duration ({rest_duration} s) must hold one window ({window} s) and duration "
            f"({duration} s) two"
        )
    total = n_rest + n_hold
    resolved = resolve_lesion(lesion, circuit, dt, steps=total, what="each run of the sweep")
    compiled = compile_circuit(circuit, dt)
    params = compiled.params(resolved)
    levels = np.round(np.arange(0.0, 1.0 + step / 2, step), 10)
    c1, c2 = (a.ravel() for a in np.meshgrid(levels, levels, indexing="ij"))
    pairs = np.zeros((c1.size, n_channels), np.float32)
    pairs[:, 0], pairs[:, 1] = c1, c2
    starts = jnp.asarray([n_rest - n_window, total - 2 * n_window, total - n_window])

    def run(pair):
        def body(carry, k):
            state, sums = carry
            salience = jnp.where(k < n_rest, 0.0, 1.0) * pair
            state, out = compiled.step(params, state, {"salience": salience})
            inside = (k >= starts) & (k < starts + n_window)
            return (state, sums + inside[:, None] * out["gpi"][None, :]), None

        init = (compiled.initial_state(), jnp.zeros((3, n_channels), jnp.float32))
        (_, sums), _ = jax.lax.scan(body, init, jnp.arange(total))
        return sums / n_window

    means = np.asarray(jax.jit(jax.vmap(run))(jnp.asarray(pairs)))
    rest = means[0, 0]
    shape = (levels.size, levels.size)
    gpi = xr.DataArray(means[:, 2].reshape(shape + (n_channels,)),
                       dims=("salience_1", "salience_2", "channel"))  # fmt: skip
    drift = np.abs(means[:, 2] - means[:, 1]).max(axis=-1).reshape(shape)
    out = xr.Dataset(
        {
            "gpi": gpi,
            "efficiency": efficiency(gpi, rest),
            "resting_level": ("channel", rest),
            "drift": (("salience_1", "salience_2"), drift),
        },
        coords={
            "salience_1": levels,
            "salience_2": levels,
            "channel": list(circuit.inputs["salience"].coords or range(1, n_channels + 1)),
        },
    )
    out.attrs.update(
        dt=float(dt),
        variant=_variant_of(circuit, variant),
        lesion=str(resolved),
        step=float(step),
        hold_duration=float(duration),
        rest_duration=float(rest_duration),
        window=float(window),
        neurons="lif",
        neurons_per_channel=int(_pool_size(circuit)),
        tuning_seed=int(seed),
        gpi_error_bound=error_bound(circuit),
        experiment="two-channel efficiency sweep (Prescott et al. 2006), spiking, windowed means",
    )
    return out


def _pool_size(circuit) -> int:
    size = neurons_per_channel(circuit)
    if size is None:
        raise ValueError("expected a spiking circuit (basal_ganglia(..., neurons='lif'))")
    return size
