"""A spiking rat's spike times in NWB's ``Units`` table to the circuit step (0.1 ms), not the
control step (50 ms): ``brain.spike_record = "times"`` records each spike's circuit step
(``<pool>_spike_steps``), the export turns them into times, and neo's ``NWBIO`` and Elephant
read them as neurorat counted them. Each tool's test skips, naming it, without it."""

from __future__ import annotations

import numpy as np
import pytest
from click.testing import CliRunner

import neurorat as nr
import neurorat.cli
from neurorat.analysis import population_rate
from neurorat.experiments.plus_maze.experiment import PlusMazeExperiment, PlusMazeProtocol
from neurorat.models.rat.spike_times import NO_SPIKE, spike_slots
from neurorat.models.spiking_basal_ganglia import SPIKING_DT

pynwb = pytest.importorskip("pynwb")

LIF = {"brain.neurons": "lif", "brain.neurons_per_channel": 5}
PROTOCOL = PlusMazeProtocol(20, 20, 20)
REFRACTORY = 0.002  # s: the pools' refractory period (Nengo's default)
POOL = "ventral.gpi"


@pytest.fixture(scope="module")
def timed_nc(tmp_path_factory):
    """A spiking rat's short run that records its spikes' circuit steps."""
    exp = PlusMazeExperiment("kinematic", PROTOCOL,
                             parameters={**LIF, "brain.spike_record": "times"})  # fmt: skip
    ds = exp.run(0)
    assert exp.schema.problems(ds) == []
    path = tmp_path_factory.mktemp("timed") / "recording.nc"
    nr.save(ds, path)
    return path


def test_a_spiking_rat_records_no_spike_steps_unless_asked():
    counts = PlusMazeExperiment("kinematic", PROTOCOL, parameters=LIF)
    assert not [v for v in counts.schema.names("full") if v.endswith("_spike_steps")]
    timed = PlusMazeExperiment("kinematic", PROTOCOL,
                               parameters={**LIF, "brain.spike_record": "times"})  # fmt: skip
    assert f"{POOL}_spike_steps" in timed.schema.names("full")


def test_spike_times_of_a_brain_without_spikes_are_refused():
    from neurorat.errors import ParameterError

    with pytest.raises(ParameterError, match="brain.neurons = 'rate'.*set brain.neurons=lif"):
        PlusMazeExperiment("kinematic", PROTOCOL, parameters={"brain.spike_record": "times"})


def test_the_command_line_refuses_spike_times_without_spikes(tmp_path):
    args = ["run", "plus-maze", "--steps-per-stage", "5", "--set", "brain.spike_record=times",
            "--out", str(tmp_path / "run")]  # fmt: skip
    result = CliRunner().invoke(neurorat.cli.main, args)
    assert result.exit_code == 2, result.output
    assert "brain.spike_record" in result.output and "brain.neurons=lif" in result.output
    assert "Traceback" not in result.output and not (tmp_path / "run").exists()


def test_the_slots_hold_as_many_spikes_as_the_refractory_period_allows():
    # 500 steps of 0.1 ms, two spikes at least 20 steps apart (19 allowed for rounding)
    assert spike_slots(REFRACTORY, 500, SPIKING_DT) == 27
    assert spike_slots(0.0, 500, SPIKING_DT) == 500  # no refractory period: every step
    assert spike_slots(1.0, 500, SPIKING_DT) == 1


@pytest.mark.slow  # a spiking rat's run (~50 s with its compile)
def test_every_counted_spike_has_its_circuit_step(timed_nc):
    ds = nr.load(timed_nc)
    pools = [
        str(v)[: -len("_spike_steps")] for v in ds.data_vars if str(v).endswith("_spike_steps")
    ]
    assert len(pools) == 11  # five nuclei in each loop, and the place cells
    for pool in pools:
        steps, counts = ds[f"{pool}_spike_steps"].values, ds[f"{pool}_spikes"].values
        assert steps.dtype == np.int16 and steps.shape[:-1] == counts.shape
        spiked = steps != NO_SPIKE
        np.testing.assert_array_equal(spiked.sum(-1), counts)  # no spike lost or added
        # the slots fill from the first, in the order of the steps, within the control step
        assert np.all(spiked[..., :-1] | ~spiked[..., 1:])
        both = spiked[..., 1:] & spiked[..., :-1]
        gaps = np.diff(steps.astype(int), axis=-1)[both]
        assert np.all(gaps >= round(REFRACTORY / SPIKING_DT))  # the refractory period holds
        assert np.all((steps[spiked] >= 0) & (steps[spiked] <= 499))
    assert int(ds[f"{POOL}_spikes"].sum()) > 100


def _units(path):
    with pynwb.NWBHDF5IO(str(path), "r") as io:
        f = io.read()
        return f.units.resolution, f.units.to_dataframe()


@pytest.mark.slow  # a spiking rat's run (~50 s with its compile)
def test_units_hold_each_spike_at_its_circuit_step(timed_nc, tmp_path):
    out = tmp_path / "rat.nwb"
    result = CliRunner().invoke(neurorat.cli.main, ["export", str(timed_nc), "--out", str(out)])
    assert result.exit_code == 0, result.output
    ds = nr.load(timed_nc)
    control_dt = float(ds.attrs["dt"])
    resolution, units = _units(out)
    gpi = units[units.population == POOL]
    counts = ds[f"{POOL}_spikes"]
    assert len(gpi) == counts.sizes["ventral_channel"] * counts.sizes["neuron"]
    # every spike train is timed: both loops' pools and the place cells
    assert set(units.population) == {
        *(
            f"{loop}.{n}"
            for loop in ("dorsal", "ventral")
            for n in ("striatum_d1", "striatum_d2", "stn", "gpe", "gpi")
        ),
        "place_cells",
    }
    assert resolution == pytest.approx(SPIKING_DT)
    assert np.allclose(units.time_resolution, SPIKING_DT)
    edges = np.r_[ds.time.values[0] - control_dt, ds.time.values]
    within, intervals = [], []
    for _, row in gpi.iterrows():
        times = np.asarray(row.spike_times)
        train = counts.sel(ventral_channel=row.unit_label, neuron=row.neuron).values
        # each control step holds as many spikes as neurorat counted in it (a spike's time is
        # the end of its circuit step: half a step earlier is inside the control step)
        middle = times - SPIKING_DT / 2
        np.testing.assert_array_equal(np.histogram(middle, edges)[0], train)
        offset = (times - edges[np.searchsorted(edges, middle) - 1]) / SPIKING_DT
        within += list(offset)
        intervals += list(np.diff(times))
        np.testing.assert_allclose(offset, np.round(offset), atol=1e-3)  # on the circuit grid
    within, intervals = np.asarray(within), np.asarray(intervals)
    # spread over the control step, not all at its end (as a count per 50 ms would put them)
    assert np.mean(np.isclose(within, control_dt / SPIKING_DT)) < 0.1
    assert within.min() >= 1 - 1e-3 and within.max() <= control_dt / SPIKING_DT + 1e-3
    # no two spikes of a neuron closer than the refractory period, and many closer than 50 ms
    assert intervals.min() >= REFRACTORY - 1e-7
    assert np.mean(intervals < control_dt) > 0.5


@pytest.mark.slow  # a spiking rat's run (~50 s with its compile)
def test_neo_and_elephant_read_the_spike_times_as_neurorat_counts_them(timed_nc, tmp_path):
    nwbio = pytest.importorskip("neo.io", reason="neo is not installed").NWBIO
    statistics = pytest.importorskip("elephant.statistics", reason="Elephant is not installed")
    import quantities as pq

    out = tmp_path / "rat.nwb"
    result = CliRunner().invoke(neurorat.cli.main, ["export", str(timed_nc), "--out", str(out)])
    assert result.exit_code == 0, result.output
    ds = nr.load(timed_nc)
    control_dt = float(ds.attrs["dt"])
    counts = ds[f"{POOL}_spikes"]
    n = counts.sizes["ventral_channel"] * counts.sizes["neuron"]
    _, units = _units(out)
    first = int(np.flatnonzero(units.population.values == POOL)[0])
    (block,) = nwbio(str(out), mode="r").read_all_blocks()
    trains = block.segments[0].spiketrains[first : first + n]
    assert sum(len(t) for t in trains) == int(counts.sum()) > 100
    # Elephant's mean firing rate per channel against neurorat's population rate
    rates = np.array([float(statistics.mean_firing_rate(t).rescale("Hz")) for t in trains])
    per_channel = rates.reshape(counts.sizes["ventral_channel"], counts.sizes["neuron"]).mean(1)
    ours = population_rate(counts).mean("time").values
    np.testing.assert_allclose(per_channel, ours, rtol=1e-5)
    # Elephant's histogram in control-step bins: neurorat's counts, step by step (the bins
    # half a circuit step late, as a spike's time is the end of its circuit step and a bin
    # holds its start; so the last control step is left out: its bin would end after t_stop)
    t0, t1 = float(ds.time[0]) - control_dt, float(ds.time[-1])
    h = statistics.time_histogram(list(trains), bin_size=control_dt * pq.s,
                                  t_start=(t0 + SPIKING_DT / 2) * pq.s,
                                  t_stop=(t1 - control_dt + SPIKING_DT / 2) * pq.s,
                                  output="counts")  # fmt: skip
    per_step = counts.sum(("ventral_channel", "neuron")).values
    np.testing.assert_array_equal(np.asarray(h).ravel(), per_step[:-1])
    # and in 1 ms bins the spikes spread over the control step (a count per step would fill
    # one bin in 50)
    fine = statistics.time_histogram(list(trains), bin_size=0.001 * pq.s, t_start=t0 * pq.s,
                                     t_stop=t1 * pq.s, output="counts")  # fmt: skip
    assert np.mean(np.asarray(fine).ravel() > 0) > 0.1
