"""The PETH's confidence band: Student t over events, its coverage, and bad levels refused."""

import numpy as np
import pytest
import scipy.stats
import xarray as xr

from neurorat.analysis import peth, population_rate
from neurorat.analysis.peth import require_confidence


def _hand_built():
    """Three events of a two-cell signal at 0.5 s sampling: the trials are written out."""
    t = np.arange(0.0, 10.0, 0.5)
    values = np.zeros((t.size, 2))
    trials = {2.0: [1.0, 2.0, 4.0], 5.0: [2.0, 5.0, 3.0], 8.0: [6.0, 1.0, 2.0]}
    for e, tr in trials.items():
        i = int(e / 0.5)
        values[i : i + 3, 0] = tr
        values[i : i + 3, 1] = np.multiply(tr, -2.0) + 1.0
    sig = xr.DataArray(values, dims=("time", "cell"), coords={"time": t, "cell": ["a", "b"]})
    return sig, list(trials), np.array(list(trials.values()))  # (event, lag)


@pytest.mark.parametrize("level", [0.95, 0.8, 0.99])
def test_interval_is_scipys_t_interval(level):
    sig, events, trials = _hand_built()
    res = peth(sig, events, window=(0.0, 1.0), ci=level)
    assert set(res.data_vars) >= {"mean", "sem", "ci_low", "ci_high"}
    assert res.ci == level and res["ci_low"].attrs["confidence"] == level
    for cell, tr in (("a", trials), ("b", -2.0 * trials + 1.0)):
        mean = tr.mean(axis=0)
        sem = scipy.stats.sem(tr, axis=0)
        low, high = scipy.stats.t.interval(level, df=tr.shape[0] - 1, loc=mean, scale=sem)
        np.testing.assert_allclose(res["ci_low"].sel(cell=cell), low, rtol=1e-12)
        np.testing.assert_allclose(res["ci_high"].sel(cell=cell), high, rtol=1e-12)
        np.testing.assert_allclose(res["sem"].sel(cell=cell), sem, rtol=1e-12)


def test_one_event_gives_no_interval_and_a_constant_signal_a_point():
    t = np.arange(0.0, 10.0, 0.1)
    sig = xr.DataArray(np.ones(t.size), dims="time", coords={"time": t})
    res = peth(sig, [0.2, 5.0], window=(-1.0, 1.0))
    early = res.lag < -0.25  # only the event at 5 s reaches these lags
    assert (res.n_events.where(early, drop=True) == 1).all()
    assert np.isnan(res["ci_low"].where(early, drop=True)).all()
    late = res.where(~early, drop=True)
    np.testing.assert_allclose(late["ci_low"], 1.0)
    np.testing.assert_allclose(late["ci_high"], 1.0)


def test_covers_the_true_rate_of_poisson_trains_in_95_percent():
    """400 repetitions x 10 lag bins of 12 events each: 4000 independent intervals (Poisson
    counts in disjoint bins are independent), each covering the true rate with probability
    about 0.95; the acceptance region is the binomial's central 99.9%."""
    rng = np.random.default_rng(4000)
    reps, neurons, rate, dt, n_events, gap = 400, 10, 40.0, 1e-3, 12, 0.3
    steps = int(round((n_events + 1) * gap / dt))
    counts = rng.poisson(rate * dt, (steps, reps, neurons)).astype(np.int8)
    spikes = xr.DataArray(counts, dims=("time", "repetition", "neuron"),
                          coords={"time": np.arange(steps) * dt}, name="pool_spikes")  # fmt: skip
    events = gap * np.arange(1, n_events + 1)
    res = peth(population_rate(spikes), events, window=(-0.1, 0.0999), bin_size=0.02)
    assert res.sizes["lag"] == 10 and (res.n_events == n_events).all()
    covered = ((res["ci_low"] <= rate) & (rate <= res["ci_high"])).values
    low, high = scipy.stats.binom.interval(0.999, covered.size, 0.95)
    assert low <= covered.sum() <= high, (covered.sum(), covered.size, low, high)
    # the test discriminates: mean +/- one sem (about 68%) falls far outside the region
    by_sem = ((res["mean"] - res["sem"] <= rate) & (rate <= res["mean"] + res["sem"])).values
    assert by_sem.sum() < low
    # and so does a 90% interval
    res90 = peth(population_rate(spikes), events, window=(-0.1, 0.0999), bin_size=0.02, ci=0.9)
    assert (((res90["ci_low"] <= rate) & (rate <= res90["ci_high"])).values.sum()) < low


@pytest.mark.parametrize("bad", [0, 1, 95, -0.5, 1.5, float("nan"), "0.95", True, None])
def test_bad_levels_are_refused_before_any_work(bad):
    with pytest.raises(ValueError, match=r"ci must be a confidence level strictly between 0 and 1"):
        peth("not even a signal", [1.0], ci=bad)
    with pytest.raises(ValueError, match=repr(bad).replace("(", r"\(").replace(")", r"\)")):
        require_confidence(bad)


def test_require_confidence_passes_a_level_through():
    assert require_confidence(np.float32(0.5)) == 0.5
    assert require_confidence(0.95) == 0.95


def test_the_plot_shades_the_interval_by_default_and_the_sem_when_asked():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from neurorat import plots

    sig, events, _ = _hand_built()
    res = peth(sig, events, window=(0.0, 1.0))
    for band, low, high in (("ci", res["ci_low"], res["ci_high"]),
                            ("sem", res["mean"] - res["sem"], res["mean"] + res["sem"])):  # fmt: skip
        fig, ax = plots.peth(res, band=band)
        shaded = ax.collections[0].get_paths()[0].vertices[:, 1]
        np.testing.assert_allclose(shaded.min(), low.sel(cell="a").min())
        np.testing.assert_allclose(shaded.max(), high.sel(cell="a").max())
        assert ("95% CI" in ax.get_title()) == (band == "ci")
        plt.close(fig)
    with pytest.raises(ValueError, match="unknown band 'cis'; did you mean 'ci'"):
        plots.peth(res, band="cis")
