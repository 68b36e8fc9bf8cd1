"""The spiking basal ganglia against the rate model (issue 15, item 2).

Every tolerance is derived from the pools before anything runs, never fitted to the results:
``B = error_bound(circuit)`` = ``K eps(n)``, the first-order bound on a GPi channel's error,
where ``eps(n)`` is the RMS static decoding error of the circuit's pools of ``n`` neurons (it
shrinks as they grow) and ``K = 1 + 0.9 N + 0.3 + 1`` counts the pool errors reaching one GPi
channel, all aligned (``docs/spiking.md``). Fixed tuning seeds; means over the last 200 ms.
"""

import numpy as np
import pytest

from neurorat.experiments.selection.experiment import efficiency_sweep, standard_experiment
from neurorat.experiments.selection.spiking import phase_means, spiking_experiment, spiking_sweep
from neurorat.models.gpr import basal_ganglia
from neurorat.models.spiking_basal_ganglia import error_bound

pytestmark = pytest.mark.slow

SEEDS = (0, 1, 2)


@pytest.fixture(scope="module")
def rate_table():
    return phase_means(standard_experiment())


@pytest.mark.parametrize("seed", SEEDS)
def test_selects_as_the_rate_model_in_every_phase(rate_table, seed):
    """The same winner in every phase (channel 1, then 2, a tie of 1 and 2 at 0.6/0.6, 2 again),
    the same dis-inhibited channels (so the same clean switch and the same partial selection of
    both equal channels), and every phase mean within the bound ``B``."""
    circuit = basal_ganglia(neurons="lif", neurons_per_channel=100, seed=seed)
    table = phase_means(spiking_experiment(circuit=circuit, seed=seed))
    np.testing.assert_array_equal(rate_table.selected.values, [-1, 1, 2, -1, 2])
    np.testing.assert_array_equal(table.selected.values, rate_table.selected.values)
    np.testing.assert_array_equal(table.disinhibited.values, rate_table.disinhibited.values)
    assert table.disinhibited.sel(phase=4, channel=[1, 2]).all()
    bound = error_bound(circuit)
    assert float(np.abs(table.gpi - rate_table.gpi).max()) <= bound


def test_sweep_efficiency_agrees_with_the_rate_model():
    """The 2-channel efficiency grid (11 x 11 saliences, 1 s holds, 100 neurons per channel)
    over three tuning seeds. With ``e = 1 - y / r`` (``r`` the resting GPi output), an error
    ``dy`` in y and ``dr`` in r changes ``e`` by at most ``(|dy| + |dr|) / r`` where ``e > 0``
    (there ``y < r``; the clip at 0 and 1 only shrinks differences), so:

    - GPi: ``max |dy| <= B``;
    - efficiency: ``max |de| <= 2 B / r``;
    - correlation of the two grids ``>= (s - b) / (s + b)``, ``s`` the standard deviation of
      the rate model's grid and ``b = 2 B_ind / r`` the RMS scale of ``de`` for independent
      pool errors (``error_bound(..., independent=True)``): for ``e' = e + d`` with
      ``rms(d) <= b``, ``corr(e, e') >= (s - b) / (s + b)`` (Cauchy-Schwarz).
    """
    rate = efficiency_sweep(step=0.1, duration=1.0)
    assert float(rate.drift.max()) < 1e-6  # the rate model has settled within the hold
    e_rate = rate.efficiency.sel(channel=[1, 2]).values.ravel()
    r = float(rate.resting_level.min())
    s = float(e_rate.std())
    for seed in SEEDS:
        circuit = basal_ganglia(neurons="lif", neurons_per_channel=100, seed=seed)
        grid = spiking_sweep(step=0.1, duration=1.0, circuit=circuit, seed=seed)
        bound = error_bound(circuit)
        b = 2 * error_bound(circuit, independent=True) / r
        e_spiking = grid.efficiency.sel(channel=[1, 2]).values.ravel()
        assert float(np.abs(grid.gpi - rate.gpi).max()) <= bound, seed
        assert float(np.abs(e_spiking - e_rate).max()) <= 2 * bound / r, seed
        assert np.corrcoef(e_rate, e_spiking)[0, 1] >= (s - b) / (s + b), seed


def test_gpi_converges_to_the_rate_model_as_the_pools_grow(rate_table):
    """The largest error of the GPi phase means (every phase and channel; mean over two
    seeds) falls as the pools grow from 25 to 100 to 400 neurons per channel, and from 100
    neurons on every seed lies within its bound ``B``, which shrinks with the pools."""
    errors, bounds = {}, {}
    for n in (25, 100, 400):
        errors[n], bounds[n] = [], []
        for seed in (0, 1):
            circuit = basal_ganglia(neurons="lif", neurons_per_channel=n, seed=seed)
            table = phase_means(spiking_experiment(circuit=circuit, seed=seed))
            errors[n].append(float(np.abs(table.gpi - rate_table.gpi).max()))
            bounds[n].append(error_bound(circuit))
    means = [np.mean(errors[n]) for n in (25, 100, 400)]
    assert means[0] > means[1] > means[2], means
    for n in (100, 400):
        assert all(e <= b for e, b in zip(errors[n], bounds[n], strict=True)), (n, errors[n])
    assert np.mean(bounds[400]) < np.mean(bounds[100]) < np.mean(bounds[25])
