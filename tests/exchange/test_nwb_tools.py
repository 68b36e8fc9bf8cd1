"""The NWB export in the tools that read NWB: ``dandi validate`` on ``neurorat export --dandi``,
neo's ``NWBIO`` and Elephant on the exported spikes (agreeing with neurorat's own firing-rate
and PETH functions). Each test skips, naming the tool, without it."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

import neurorat as nr
import neurorat.cli
from neurorat.analysis import peth, population_rate
from neurorat.experiments.selection.spiking import spiking_experiment
from neurorat.models.gpr import basal_ganglia

pytest.importorskip("pynwb")


@pytest.fixture(scope="module")
def maze_nc(tmp_path_factory):
    """Two short kinematic plus-maze runs (sham and amygdala lesion), each a recording."""
    out = tmp_path_factory.mktemp("maze")
    paths = []
    for lesion in ("sham", "amygdala"):
        args = ["run", "plus-maze", "--steps-per-stage", "100", "--out", str(out / lesion)]
        if lesion != "sham":
            args += ["--lesion", lesion]
        result = CliRunner().invoke(neurorat.cli.main, args)
        assert result.exit_code == 0, result.output
        paths.append(out / lesion / "recording.nc")
    return paths


@pytest.fixture(scope="module")
def spiking_nc(tmp_path_factory):
    """The five-phase experiment with a small spiking basal ganglia, GPi spikes recorded."""
    circuit = basal_ganglia(6, neurons="lif", neurons_per_channel=8, seed=3)
    ds = spiking_experiment(circuit=circuit, seed=3, spikes=("gpi",))
    path = tmp_path_factory.mktemp("spiking") / "selection.nc"
    nr.save(ds, path)
    return path


def export(*args):
    result = CliRunner().invoke(neurorat.cli.main, ["export", *map(str, args)])
    assert result.exit_code == 0, result.output
    return result.output


def test_dandi_validate_passes_the_exported_dandiset(maze_nc, tmp_path):
    pytest.importorskip("dandi", reason="the DANDI client (pip install dandi) is not installed")
    dandiset = tmp_path / "dandiset"
    for path in maze_nc:
        output = export(path, "--dandi", dandiset)
        assert "wrote" in output
    files = sorted(p.relative_to(dandiset).as_posix() for p in dandiset.rglob("*.nwb"))
    assert files == [
        "sub-rat-amygdala-seed0/sub-rat-amygdala-seed0_behavior.nwb",
        "sub-rat-sham-seed0/sub-rat-sham-seed0_behavior.nwb",
    ], files
    assert (dandiset / "dandiset.yaml").exists()
    result = subprocess.run(
        [str(Path(sys.executable).with_name("dandi")), "validate", str(dandiset)],
        capture_output=True, text=True, timeout=300,
    )  # fmt: skip
    assert result.returncode == 0 and "No errors found" in result.stdout, (
        result.stdout + result.stderr
    )


def test_dandi_refuses_a_circuit_experiment_before_writing(spiking_nc, tmp_path):
    pytest.importorskip("dandi", reason="the DANDI client (pip install dandi) is not installed")
    result = CliRunner().invoke(
        neurorat.cli.main, ["export", str(spiking_nc), "--dandi", str(tmp_path / "d")]
    )
    assert result.exit_code == 2 and "no subject" in result.output, result.output
    assert not (tmp_path / "d").exists()


def test_neo_reads_the_simulated_signals(maze_nc, tmp_path):
    nwbio = pytest.importorskip("neo.io", reason="neo is not installed").NWBIO
    out = tmp_path / "rec.nwb"
    export(maze_nc[0], "--out", out)
    ds = nr.load(maze_nc[0])
    (block,) = nwbio(str(out), mode="r").read_all_blocks()
    (segment,) = block.segments
    signals = {s.name: s for s in segment.analogsignals}
    for name in ("ventral.gpi", "place_cells", "sensor_whiskers", "position"):
        assert name in signals, sorted(signals)
    np.testing.assert_allclose(np.asarray(signals["ventral.gpi"]), ds["ventral.gpi"].values)
    gpi = signals["ventral.gpi"]
    assert float(gpi.sampling_rate.rescale("Hz")) == pytest.approx(1 / float(ds.attrs["dt"]))
    assert "mode" not in signals and "wheels" not in signals  # the brain's: processing


def test_neo_and_elephant_read_the_spikes_as_neurorat_does(spiking_nc, tmp_path):
    """Elephant's ``mean_firing_rate`` per neuron and ``time_histogram`` around the phase
    starts, on the spikes neo reads from the exported ``Units``, against neurorat's
    ``population_rate`` and ``peth`` on the NetCDF."""
    nwbio = pytest.importorskip("neo.io", reason="neo is not installed").NWBIO
    statistics = pytest.importorskip("elephant.statistics", reason="Elephant is not installed")
    import quantities as pq

    out = tmp_path / "spikes.nwb"
    export(spiking_nc, "--out", out)
    ds = nr.load(spiking_nc)
    spikes = ds.gpi_spikes  # (time, channel, neuron), 0/1 per 0.1 ms step
    (block,) = nwbio(str(out), mode="r").read_all_blocks()
    trains = block.segments[0].spiketrains
    assert len(trains) == spikes.sizes["channel"] * spikes.sizes["neuron"]
    assert sum(len(t) for t in trains) == int(spikes.sum()) > 100
    dt, duration = float(ds.attrs["dt"]), float(ds.time[-1] - ds.time[0]) + float(ds.attrs["dt"])
    # mean firing rate per channel: Elephant's mean over the channel's neurons against
    # neurorat's population rate averaged over time
    rates = np.array([float(statistics.mean_firing_rate(t).rescale("Hz")) for t in trains])
    per_channel = rates.reshape(spikes.sizes["channel"], spikes.sizes["neuron"]).mean(1)
    ours = population_rate(spikes).mean("time").values
    np.testing.assert_allclose(per_channel, ours, rtol=1e-6)
    assert float(trains[0].t_stop - trains[0].t_start) == pytest.approx(duration)
    # a PETH of channel 2's pool around the four phase starts, 20 ms bins
    phase = ds.phase.values
    starts = ds.time.values[np.flatnonzero(np.diff(phase)) + 1] - dt  # the steps' starts
    window, width = (-0.1, 0.3), 0.02
    channel = [t for t in trains if t.annotations.get("unit_label") in ("2", 2)]
    if not channel:  # neo keeps the units' columns as array annotations of each train
        channel = trains[spikes.sizes["neuron"] : 2 * spikes.sizes["neuron"]]
    assert len(channel) == spikes.sizes["neuron"]
    histograms = []
    for start in starts:
        window_trains = [t.time_slice((start + window[0]) * pq.s, (start + window[1]) * pq.s)
                         for t in channel]  # fmt: skip
        h = statistics.time_histogram(window_trains, bin_size=width * pq.s, output="rate",
                                      t_start=(start + window[0]) * pq.s,
                                      t_stop=(start + window[1]) * pq.s)  # fmt: skip
        histograms.append(np.asarray(h.rescale("Hz")).ravel())
    theirs = np.mean(histograms, axis=0)
    rate = population_rate(spikes.sel(channel=2))
    ours = peth(rate, starts + dt, window=(window[0] + dt / 2, window[1] - dt / 2),
                bin_size=width)["mean"].values  # fmt: skip
    assert theirs.shape == ours.shape, (theirs.shape, ours.shape)
    np.testing.assert_allclose(theirs, ours, rtol=1e-6, atol=1e-6)
    assert theirs.max() > 0


def test_units_hold_every_spike_at_its_step(spiking_nc, tmp_path):
    import pynwb

    out = tmp_path / "spikes.nwb"
    export(spiking_nc, "--out", out)
    ds = nr.load(spiking_nc)
    with pynwb.NWBHDF5IO(str(out), "r") as io:
        f = io.read()
        units = f.units.to_dataframe()
        assert f.units.resolution == pytest.approx(float(ds.attrs["dt"]))
        assert set(units.population) == {"gpi"} and len(units) == 6 * 8
        for k in (0, 17, 47):
            row = units.iloc[k]
            train = ds.gpi_spikes.sel(channel=int(row.unit_label), neuron=row.neuron).values
            np.testing.assert_allclose(row.spike_times, ds.time.values[train > 0])
        assert f.subject is None
    assert Path(out).stat().st_size > 0
