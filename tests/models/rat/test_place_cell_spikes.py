"""Place-cell spikes of a spiking rat: one LIF neuron per place cell firing at ``peak_rate``
times the cell's output, recorded as ``place_cells_spikes``; they observe only, and their rate
maps peak where the place cells' rate maps do."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest
import xarray as xr
from click.testing import CliRunner

from neurorat.analysis import rate_map
from neurorat.cli import main
from neurorat.experiments.plus_maze.experiment import PlusMazeExperiment, PlusMazeProtocol
from neurorat.experiments.plus_maze.records import default_plus_maze_schema
from neurorat.models.rat import hippocampus as hip
from neurorat.parameters import ParameterError
from neurorat.populations.lif_pool import REFRACTORY, TAU_M

DT = 1e-4  # the spiking step
LIF = {"brain.neurons": "lif", "brain.neurons_per_channel": 5}


def _count(outputs, peak_rate, duration):
    neurons = hip.place_cell_neurons(outputs.size)

    def step(state, _):
        state = hip.fire_place_cells(neurons, state, outputs, peak_rate, DT)
        return state, state.spikes

    _, spikes = jax.lax.scan(step, neurons.initial_state(), None, length=round(duration / DT))
    return np.asarray(spikes).sum(axis=0)


def test_a_place_cell_neuron_fires_at_peak_rate_times_the_output():
    outputs = jnp.array([0.0, 0.04, 0.05, 0.1, 0.25, 0.5, 0.75, 1.0, 1.5])
    duration, peak = 10.0, 20.0
    counts = _count(outputs, peak, duration)
    rate = peak * np.clip(np.asarray(outputs), 0, 1)
    firing = rate >= hip.MIN_RATE
    # a regular spike train over T counts f T to within one spike, plus the bias of spike times
    # on the step grid (each interval lengthened by at most one step: f^2 dt T spikes)
    tolerance = 1 + rate**2 * DT * duration
    assert np.all(np.abs(counts[firing] - rate[firing] * duration) <= tolerance[firing])
    assert np.all(counts[~firing] == 0)  # output 0 and rates below MIN_RATE (0.8 spikes/s)
    # the drive is the inverse of the neuron's steady-rate curve
    neurons = hip.place_cell_neurons(outputs.size)
    steady = np.asarray(neurons.steady_rate(hip.place_cell_drive(neurons, outputs, peak)))
    np.testing.assert_allclose(steady[firing], rate[firing], rtol=1e-4)
    assert (neurons.tau_m, neurons.refractory) == (TAU_M, REFRACTORY)
    # another peak rate scales the counts
    faster = _count(outputs[-2:-1], 40.0, duration)
    assert abs(faster[0] - 40.0 * duration) <= 1 + 40.0**2 * DT * duration


def test_peak_rate_is_a_declared_hippocampal_parameter():
    assert hip.HippocampalParams().peak_rate == 20.0
    for bad in (0.0, -5.0, 250.0):
        with pytest.raises(ParameterError, match="peak_rate"):
            hip.HippocampalParams(peak_rate=bad)


def test_the_rate_rat_records_no_place_cell_spikes():
    assert "place_cells_spikes" not in default_plus_maze_schema().names("full")


def test_a_spiking_rat_counts_place_cell_spikes_and_a_silenced_hippocampus_none():
    exp = PlusMazeExperiment("kinematic", PlusMazeProtocol(20, 20, 20), parameters=LIF)
    ds = exp.run(5001)
    spikes = ds.place_cells_spikes
    assert spikes.dims == ("time", "cell") and spikes.attrs["units"] == "spikes"
    counts = spikes.values
    assert np.all(counts == np.round(counts)) and counts.min() >= 0
    # at most one spike per refractory period and step, at most 20 spikes/s over 50 ms (+1)
    assert counts.max() <= 0.05 * 20.0 + 1
    recruited = ds.place_recruited_at.values >= 0
    assert recruited.any() and counts[:, recruited].sum() > 0
    assert counts[:, ~recruited].sum() == 0  # an unrecruited slot is silent
    lesioned = exp.run(5001, "place_cells")
    assert lesioned.place_cells_spikes.values.sum() == 0
    assert np.isfinite(lesioned.x.values).all()


def test_rate_maps_cli_draws_spike_maps_in_spikes_per_second(tmp_path):
    rng = np.random.default_rng(5002)
    n = 4000
    t = np.arange(n) * 0.05
    x, y = rng.uniform(-0.5, 0.5, n), rng.uniform(-0.5, 0.5, n)
    field = 20.0 * np.exp(-((x - 0.1) ** 2 + y**2) / (2 * 0.1**2))
    counts = np.stack([rng.poisson(field * 0.05), np.zeros(n)], axis=1).astype(np.float32)
    ds = xr.Dataset(
        {
            "x": ("time", x),
            "y": ("time", y),
            "place_cells_spikes": (("time", "cell"), counts),
            "place_cells": (("time", "cell"), counts / 20.0),
            "place_recruited_at": ("cell", np.array([0, -1], np.int32)),
        },
        coords={"time": t},
    )
    ds.to_netcdf(tmp_path / "rat.nc")
    out = tmp_path / "maps.png"
    result = CliRunner().invoke(
        main,
        ["plot", str(tmp_path / "rat.nc"), "--kind", "rate-maps", "--population",
         "place_cells_spikes", "--out", str(out)],
    )  # fmt: skip
    assert result.exit_code == 0, result.output
    assert out.stat().st_size > 5_000
    from neurorat.cli import plot as cli_plot

    fig = cli_plot._rate_maps(ds, "place_cells_spikes", max_units=4)
    assert "spike rate maps (1 cells)" in fig._suptitle.get_text()  # the recruited cell only
    assert "spikes/s" in fig.axes[0].get_title()


@pytest.mark.slow
def test_a_spiking_rats_place_cell_spike_maps_peak_where_its_rate_maps_peak():
    # 450 control steps (about 60 s on 2 shared cores)
    exp = PlusMazeExperiment("kinematic", PlusMazeProtocol(150, 150, 150), parameters=LIF)
    ds = exp.run(5001)
    recruited = np.flatnonzero(ds.place_recruited_at.values >= 0)
    spikes = ds.place_cells_spikes.isel(cell=recruited)
    active = recruited[spikes.sum("time").values >= 20]  # enough spikes to place a peak
    assert active.size >= 2
    spike_maps = rate_map(ds.place_cells_spikes.isel(cell=active), ds.x, ds.y, spikes=True)
    rate_maps = rate_map(ds.place_cells.isel(cell=active), ds.x, ds.y)
    assert spike_maps.attrs["units"] == "spikes/s"
    for k in range(active.size):
        s, r = spike_maps.isel(cell=k), rate_maps.isel(cell=k)
        ps, pr = s.argmax(...), r.argmax(...)
        # the same bin, or a neighbour (the maps are smoothed over one bin)
        assert abs(int(ps["x"]) - int(pr["x"])) <= 1 and abs(int(ps["y"]) - int(pr["y"])) <= 1
