"""The spiking basal ganglia: the rate circuit's structure with LIF pools for units."""

import matplotlib.pyplot as plt
import numpy as np
import pytest

from neurorat import simulate
from neurorat._core.seeds import SeedError
from neurorat.circuits import Circuit, CircuitDescription, plot_circuit
from neurorat.errors import CircuitError
from neurorat.experiments.selection.experiment import selection_schema
from neurorat.models.gpr import THRESHOLDS, VARIANTS, basal_ganglia
from neurorat.models.spiking_basal_ganglia import (
    decoding_error,
    error_bound,
    neurons_per_channel,
    spiking_circuit,
)
from neurorat.populations import LeakyIntegrator, LIFPool, Sigmoid

RECORD = ["stn", "gpi", "gpi_spikes"]


@pytest.fixture(scope="module")
def small():
    return basal_ganglia(neurons="lif", neurons_per_channel=8, seed=0)


def test_rate_default_is_unchanged():
    assert basal_ganglia(neurons="rate") == basal_ganglia()
    assert all(isinstance(s.population, LeakyIntegrator) for s in basal_ganglia().population_specs)


@pytest.mark.parametrize("variant", VARIANTS)
def test_same_structure_as_the_rate_circuit(variant):
    rate = basal_ganglia(4, variant=variant)
    lif = basal_ganglia(4, variant=variant, neurons="lif", neurons_per_channel=5, seed=2)
    assert lif.lesion_targets == rate.lesion_targets
    assert lif.areas == rate.areas and lif.parameters == rate.parameters
    for name, p in rate.projections.items():
        q = lif.projections[name]
        assert (q.source, q.target, q.pattern, q.modulation) == (
            p.source, p.target, p.pattern, p.modulation)  # fmt: skip
        np.testing.assert_array_equal(q.weight, p.weight)
    for name, spec in lif.populations.items():
        pool, unit = spec.population, rate.population(name)
        assert isinstance(pool, LIFPool) and (pool.n, pool.neurons) == (4, 5)
        assert spec.dim == rate.populations[name].dim
        assert pool.target.threshold == THRESHOLDS[name] == unit.output_function.threshold
        assert pool.tau_rate == unit.tau
    assert neurons_per_channel(lif) == 5 and neurons_per_channel(rate) is None


def test_tuning_is_drawn_from_the_seed(small):
    assert basal_ganglia(neurons="lif", neurons_per_channel=8, seed=0) == small
    other = basal_ganglia(neurons="lif", neurons_per_channel=8, seed=1)
    assert other != small
    gains = [np.asarray(s.population.gain) for s in small.population_specs]
    assert not np.allclose(gains[0], gains[1])  # populations draw their own neurons
    assert CircuitDescription.from_json(small.to_json()) == small


def test_recorded_by_simulate_with_the_rate_names(small):
    ds = simulate(small, {"salience": np.full(6, 0.3)}, 1e-4, duration=0.05, recording=RECORD)
    assert ds.gpi.dims == ("time", "channel") and ds.gpi.shape == (500, 6)
    assert ds.gpi_spikes.dims == ("time", "channel", "neuron")
    assert ds.gpi_spikes.shape == (500, 6, 8)
    assert set(np.unique(ds.gpi_spikes.values)) <= {0.0, 1.0}
    assert ds.gpi_spikes.values.sum() > 0
    ds["salience"] = (("time", "channel"), np.full((500, 6), 0.3, np.float32))
    ds = ds.assign_coords(phase=("time", np.ones(500, int)))
    problems = selection_schema(small).problems(ds, recorded="always")
    assert not [p for p in problems if "spikes" in p or "neuron" in p], problems
    assert simulate(small, duration=1e-3, dt=1e-4).gpi_spikes.dims[-1] == "neuron"  # default


def test_lesioned_like_the_rate_circuit(small):
    salience = {"salience": np.full(6, 0.3)}
    intact = simulate(small, salience, 1e-4, duration=0.05, recording=RECORD)
    lesioned = simulate(small, salience, 1e-4, duration=0.05, recording=RECORD, lesion="stn")
    assert np.all(lesioned.stn.values == 0) and intact.stn.values.max() > 0
    assert not np.allclose(intact.gpi.values, lesioned.gpi.values)


def test_drawn_like_the_rate_circuit(small):
    fig, ax = plot_circuit(small, lesion="stn")
    assert (
        fig is not None
        and ax.get_title() == plot_circuit(basal_ganglia(), lesion="stn")[1].get_title()
    )
    plt.close("all")
    assert "LIFPool" in small.describe(file=open("/dev/null", "w"))


def test_error_bound_counts_the_pools_reaching_gpi(small):
    k = 1 + 0.9 * 6 + 0.3 + 1
    assert error_bound(small) == pytest.approx(k * decoding_error(small), rel=1e-6)
    assert error_bound(small, "striatum_d1") == pytest.approx(decoding_error(small))
    rms = np.sqrt(1 + 0.81 * 6 + 0.09 + 1) * decoding_error(small)
    assert error_bound(small, independent=True) == pytest.approx(rms, rel=1e-6)
    larger = basal_ganglia(neurons="lif", neurons_per_channel=64, seed=0)
    assert decoding_error(larger) < decoding_error(small)


def test_bad_input_fails_before_building():
    with pytest.raises(ValueError, match="'lif'"):
        basal_ganglia(neurons="lf")
    with pytest.raises(ValueError, match="are for neurons='lif'"):
        basal_ganglia(neurons_per_channel=10)
    with pytest.raises(ValueError, match="neurons_per_channel must be an integer"):
        basal_ganglia(neurons="lif", neurons_per_channel=0)
    with pytest.raises(SeedError):
        basal_ganglia(neurons="lif", seed=-1)
    with pytest.raises(CircuitError, match="only leaky integrators with a Ramp output"):
        c = Circuit("sigmoid")
        c.add_population("a", LeakyIntegrator(2, output=Sigmoid()))
        spiking_circuit(c)
    with pytest.raises(CircuitError, match="'gpi'"):
        error_bound(basal_ganglia(neurons="lif", neurons_per_channel=2), "gpj")
