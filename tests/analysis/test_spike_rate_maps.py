"""Rate maps of spike counts (``rate_map(..., spikes=True)``): spikes per bin over the time spent
there, checked on Poisson spikes from a known place field against an independent computation."""

import numpy as np
import pytest
import scipy.ndimage
import xarray as xr

from neurorat.analysis import rate_map

DT = 0.05  # s: the rat's control step
BIN = 0.05
PEAK = 20.0  # spikes/s at the field centre
CENTRE, WIDTH = (0.525, 0.325), 0.1  # the centre on a bin centre


def _field(x, y):
    return PEAK * np.exp(-((x - CENTRE[0]) ** 2 + (y - CENTRE[1]) ** 2) / (2 * WIDTH**2))


@pytest.fixture(scope="module")
def poisson_cell():
    """A random walk over the unit square (reflected at the walls) and the Poisson spike counts
    per sample of one cell with a Gaussian place field, and of a silent cell."""
    rng = np.random.default_rng(5001)
    n = 1_000_000
    steps = rng.normal(0.0, 0.02, (n, 2))
    walk = np.cumsum(steps, axis=0) + 0.5
    walk = np.abs((walk + 1.0) % 2.0 - 1.0)  # reflect into [0, 1]
    x, y = walk[:, 0], walk[:, 1]
    rate = _field(x, y)
    counts = rng.poisson(rate * DT).astype(np.float32)
    t = np.arange(n) * DT
    spikes = xr.DataArray(
        np.stack([counts, np.zeros_like(counts)], axis=1),
        dims=("time", "cell"),
        coords={"time": t, "cell": [7, 9]},
        name="place_cells_spikes",
    )
    track = {"time": t}
    return (spikes, xr.DataArray(x, dims="time", coords=track),
            xr.DataArray(y, dims="time", coords=track), rate)  # fmt: skip


def _histograms(x, y, weights=None):
    edges = np.arange(0.0, 1.0 + BIN / 2, BIN)
    h, _, _ = np.histogram2d(y, x, bins=[edges, edges], weights=weights)
    return h


def test_a_spike_map_is_spikes_per_bin_over_the_time_spent_there(poisson_cell):
    spikes, x, y, _ = poisson_cell
    maps = rate_map(spikes, x, y, bin_size=BIN, sigma=0, extent=(0, 1, 0, 1), spikes=True)
    assert maps.attrs["units"] == "spikes/s"
    assert maps.attrs["long_name"] == "spike rate map"
    occupancy = _histograms(x.values, y.values) * DT
    count = _histograms(x.values, y.values, spikes.sel(cell=7).values)
    expected = np.where(occupancy > 0, count / np.where(occupancy > 0, occupancy, 1), np.nan)
    np.testing.assert_allclose(maps.sel(cell=7).values, expected, rtol=1e-9, equal_nan=True)
    np.testing.assert_allclose(maps.occupancy.values, occupancy, rtol=1e-9)
    assert np.nanmax(maps.sel(cell=9).values) == 0.0
    # smoothing divides the smoothed histograms (as for rates)
    smooth = rate_map(spikes, x, y, bin_size=BIN, sigma=1.5, extent=(0, 1, 0, 1), spikes=True)
    g = [scipy.ndimage.gaussian_filter(h, 1.5, mode="constant") for h in (count, occupancy)]
    np.testing.assert_allclose(smooth.sel(cell=7).values, g[0] / g[1], rtol=1e-9)


def test_a_spike_map_peaks_at_the_field_centre_at_the_known_rate_within_poisson_error(
    poisson_cell,
):
    spikes, x, y, rate = poisson_cell
    maps = rate_map(spikes, x, y, bin_size=BIN, sigma=0, extent=(0, 1, 0, 1), spikes=True)
    cell = maps.sel(cell=7)
    peak = cell.argmax(...)
    assert abs(float(cell.x[peak["x"]]) - CENTRE[0]) < BIN / 2
    assert abs(float(cell.y[peak["y"]]) - CENTRE[1]) < BIN / 2
    # in every bin where the field is expected to give 10 spikes or more (there the count is
    # close to normal): the true mean rate over the samples in the bin, with the Poisson
    # standard error of the count, sqrt(expected count) / occupancy; 4.5 s.e. over the bins
    occupancy = _histograms(x.values, y.values) * DT
    expected_count = _histograms(x.values, y.values, rate * DT)
    visited = expected_count >= 10
    assert visited.sum() > 30
    true_rate = expected_count[visited] / occupancy[visited]
    se = np.sqrt(expected_count[visited]) / occupancy[visited]
    error = cell.values[visited] - true_rate
    assert np.all(np.abs(error) <= 4.5 * se + 1e-12), np.max(np.abs(error) / (se + 1e-12))
    # and the centre bin converges to the field's peak: the mean of the field over that bin
    # (within 2 % of PEAK for a 5 cm bin in a 10 cm field) plus the Poisson error
    centre = cell.sel(x=CENTRE[0], y=CENTRE[1], method="nearest")
    occ = float(centre.occupancy)
    assert occ > 100  # seconds: enough spikes for a tight bound
    assert abs(float(centre) - PEAK) <= 0.02 * PEAK + 4.5 * np.sqrt(PEAK * occ) / occ


def test_spikes_true_is_the_rate_map_of_counts_over_the_step(poisson_cell):
    spikes, x, y, _ = poisson_cell
    as_spikes = rate_map(spikes, x, y, bin_size=BIN, sigma=1.0, spikes=True)
    as_rate = rate_map(spikes / DT, x, y, bin_size=BIN, sigma=1.0)
    np.testing.assert_allclose(as_spikes.values, as_rate.values, rtol=1e-9, equal_nan=True)
    # min_occupancy and the cell coords work as for rates
    sparse = rate_map(spikes, x, y, bin_size=BIN, min_occupancy=200.0, spikes=True)
    assert np.isnan(sparse.values[:, sparse.occupancy.values <= 200.0]).all()
    assert sparse.cell.values.tolist() == [7, 9]


def test_spikes_true_refuses_negative_counts(poisson_cell):
    spikes, x, y, _ = poisson_cell
    bad = spikes.copy()
    bad[3, 1] = -1.0
    with pytest.raises(ValueError, match=r"spike counts \(>= 0\).*-1 at sample 3"):
        rate_map(bad, x, y, spikes=True)


def test_the_map_of_a_cell_that_never_fired_is_drawn_at_the_bottom_of_its_scale(poisson_cell):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from neurorat.plots import rate_maps

    spikes, x, y, _ = poisson_cell
    maps = rate_map(spikes, x, y, bin_size=BIN, spikes=True)
    fig, axes = rate_maps(maps)
    try:
        assert axes[0, 1].images[0].get_clim() == (0.0, 1.0)  # the silent cell: black
        assert axes[0, 0].images[0].get_clim()[1] == pytest.approx(float(maps.sel(cell=7).max()))
        assert "spikes/s" in axes[0, 0].get_title()
    finally:
        plt.close(fig)
