"""The spiking rat (``BrainConfig(neurons="lif")``): both basal ganglia as LIF pools, the brain
circuit stepping at 0.1 ms; and the rate rat unchanged by the option."""

import numpy as np
import pytest

from neurorat.experiments.calibration import resting_levels
from neurorat.experiments.plus_maze.experiment import PlusMazeExperiment, PlusMazeProtocol
from neurorat.models.rat import BrainConfig
from neurorat.models.rat.anatomy import brain_circuit
from neurorat.models.rat.basal_ganglia import TUNING_SEEDS, loop_circuit
from neurorat.models.rat.config import circuit_substeps
from neurorat.models.spiking_basal_ganglia import SPIKING_DT, error_bound
from neurorat.parameters import ParameterError
from neurorat.populations import LeakyIntegrator, LIFPool

TINY = PlusMazeProtocol(20, 20, 20)
LIF = {"brain.neurons": "lif", "brain.neurons_per_channel": 5}


def test_the_default_brain_is_rate_coded_and_steps_at_its_substeps():
    config = BrainConfig()
    assert config.neurons == "rate"
    assert circuit_substeps(config) == config.substeps == 5
    circuit = brain_circuit(config)
    for loop in TUNING_SEEDS:
        assert isinstance(circuit.populations[f"{loop}.gpi"].population, LeakyIntegrator)
    # neurons_per_channel belongs to the spiking form: the rate circuit ignores it
    assert brain_circuit(BrainConfig(neurons_per_channel=7)) == circuit


def test_the_rate_rat_moves_as_before_the_spiking_option():
    # x, y at the last step and the summed mode of a 300-step run, from the commit before
    # BrainConfig.neurons existed (21447ba): the rate path is the code it was
    exp = PlusMazeExperiment("kinematic", PlusMazeProtocol(100, 100, 100))
    ds = exp.run_batch([0, 1], [None, "amygdala"])
    np.testing.assert_allclose(
        ds.x.values[..., -1], [[0.4314617, -0.0065249], [0.3932971, -0.0068155]], atol=2e-7
    )
    np.testing.assert_allclose(
        ds.y.values[..., -1], [[0.0064177, 0.3959813], [0.006946, 0.3935846]], atol=2e-7
    )
    assert ds["mode"].values.sum(-1).tolist() == [[343, 342], [347, 347]]


def test_a_spiking_brain_builds_both_loops_as_lif_pools_at_the_spiking_step():
    config = BrainConfig(neurons="lif", neurons_per_channel=5)
    assert circuit_substeps(config) == round(config.control_dt / SPIKING_DT) == 500
    circuit = brain_circuit(config)
    for loop, n in (("dorsal", 4), ("ventral", 9)):
        pool = circuit.populations[f"{loop}.stn"].population
        assert isinstance(pool, LIFPool) and (pool.n, pool.neurons) == (n, 5)
    # the loops draw different neurons
    d, v = (np.asarray(circuit.populations[f"{x}.gpi"].population.gain) for x in TUNING_SEEDS)
    assert not np.allclose(d, v[:4])
    # relays stay rate units
    assert isinstance(circuit.populations["amygdala"].population, LeakyIntegrator)


def test_a_spiking_brain_refuses_a_control_step_off_the_spiking_grid():
    with pytest.raises(ParameterError, match="0.05005"):
        circuit_substeps(BrainConfig(neurons="lif", control_dt=0.05005))
    with pytest.raises(ValueError, match="lif"):
        BrainConfig(neurons="spiking")
    with pytest.raises(ValueError, match="loop"):
        loop_circuit(BrainConfig(), "dorsel")


def test_a_spiking_rat_steps_through_a_tiny_protocol_and_counts_spikes():
    exp = PlusMazeExperiment("kinematic", TINY, parameters=LIF)
    assert exp.brain.dt == pytest.approx(SPIKING_DT)
    ds = exp.run(0)
    spikes = ds["ventral.gpi_spikes"]
    assert spikes.dims == ("time", "ventral_channel", "neuron")
    assert spikes.shape == (TINY.total, 9, 5)
    counts = spikes.values
    # counts per control step: whole numbers, at most one spike per refractory period + step
    assert np.all(counts == np.round(counts)) and counts.min() >= 0
    assert counts.max() <= 0.05 / (0.002 + SPIKING_DT) + 1
    assert counts.sum() > 0  # GPi is tonically active
    assert np.all(np.isfinite(ds["dorsal.gpi"].values))
    assert np.isfinite(ds.x.values).all()


@pytest.mark.slow
def test_spiking_resting_levels_lie_within_the_pools_error_bound_of_the_rate_ones():
    rate = resting_levels(BrainConfig())
    config = BrainConfig(neurons="lif", neurons_per_channel=100)
    spiking = resting_levels(config)
    rate, spiking = (rate.dorsal, rate.ventral), (spiking.dorsal, spiking.ventral)
    for loop, r, s in zip(TUNING_SEEDS, rate, spiking, strict=True):
        bound = error_bound(loop_circuit(config, loop))
        assert s.shape == r.shape
        assert np.max(np.abs(s - r)) <= bound, (loop, s, r, bound)


@pytest.mark.slow
def test_a_spiking_rat_runs_a_short_protocol_and_records_spike_counts():
    protocol = PlusMazeProtocol(150, 150, 150)
    exp = PlusMazeExperiment("kinematic", protocol,
                             parameters={**LIF, "brain.neurons_per_channel": 20})  # fmt: skip
    ds = exp.run(3)
    for loop, n in (("dorsal", 4), ("ventral", 9)):
        counts = ds[f"{loop}.gpi_spikes"]
        assert counts.shape == (protocol.total, n, 20)
        # the decoded GPi output is a filtered sum of these spikes: where a channel's pool
        # never fires, its output is exactly zero
        silent = counts.sum(("time", "neuron")).values == 0
        assert np.all(ds[f"{loop}.gpi"].values[:, silent] == 0)
        assert counts.values.sum() > 0
    # the rat moves: the spiking selection drives the wheels
    path = np.hypot(np.diff(ds.x.values), np.diff(ds.y.values)).sum()
    assert path > 0.5
