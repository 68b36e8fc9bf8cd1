"""Rate maps, occupancy and Skaggs spatial information on synthetic data with known answers."""

import numpy as np
import pytest
import xarray as xr

from neurorat.analysis import (
    occupancy,
    rate_map,
    spatial_information,
    spatial_information_from_maps,
)

DT = 0.02
BIN = 0.05


def _track(x, y):
    t = np.arange(x.size) * DT
    coords = {"time": ("time", t, {"units": "s"})}
    return xr.DataArray(x, dims="time", coords=coords), xr.DataArray(y, dims="time", coords=coords)


def _activity(values, names):
    t = np.arange(values.shape[0]) * DT
    return xr.DataArray(values, dims=("time", "cell"), coords={"time": t, "cell": names})


@pytest.fixture(scope="module")
def uniform_walk():
    rng = np.random.default_rng(1)
    n = 40_000
    return _track(rng.uniform(0, 1, n), rng.uniform(0, 1, n))


def test_place_field_centre_recovered(uniform_walk):
    x, y = uniform_walk
    centre, width = (0.32, 0.61), 0.08
    field = np.exp(-((x.values - centre[0]) ** 2 + (y.values - centre[1]) ** 2) / (2 * width**2))
    act = _activity(np.stack([10 * field, np.full(x.size, 3.0)], axis=1), ["place", "flat"])
    maps = rate_map(act, x, y, bin_size=BIN, sigma=1.0, extent=(0, 1, 0, 1))
    assert maps.dims == ("cell", "y", "x")
    assert maps.shape == (2, 20, 20)
    np.testing.assert_allclose(maps.x.values[:3], [0.025, 0.075, 0.125])
    peak = maps.sel(cell="place").argmax(...)
    assert abs(float(maps.x[peak["x"]]) - centre[0]) <= BIN
    assert abs(float(maps.y[peak["y"]]) - centre[1]) <= BIN
    # the peak rate is close to the field's maximum (smoothing lowers it a little)
    assert 6.0 < float(maps.sel(cell="place").max()) <= 10.0
    np.testing.assert_allclose(maps.sel(cell="flat").values, 3.0, rtol=1e-9)


def test_flat_map_despite_nonuniform_occupancy():
    rng = np.random.default_rng(2)
    n = 60_000
    x, y = _track(rng.beta(2, 5, n), rng.beta(5, 2, n))
    spikes = rng.poisson(10.0 * DT, size=(n, 1)) / DT  # 10 Hz Poisson, as a rate
    act = _activity(spikes, ["c0"])
    maps = rate_map(act, x, y, bin_size=BIN, sigma=1.0, extent=(0, 1, 0, 1))
    occ = maps.occupancy.values
    well = occ > np.median(occ[occ > 0])
    assert occ[well].std() / occ[well].mean() > 0.3  # occupancy really is uneven
    m = maps.sel(cell="c0").values[well]
    assert abs(m.mean() - 10.0) < 0.5
    assert m.std() / m.mean() < 0.1
    # without normalisation the activity histogram would follow the occupancy instead
    assert np.isnan(maps.values[0][occ == 0]).all()


def test_unsmoothed_map_equals_binned_mean(uniform_walk):
    x, y = uniform_walk
    act = _activity(x.values[:, None] + 2 * y.values[:, None], ["lin"])
    maps = rate_map(act, x, y, bin_size=0.25, sigma=0, extent=(0, 1, 0, 1))
    edges = np.linspace(0, 1, 5)
    s, _, _ = np.histogram2d(y.values, x.values, bins=[edges, edges], weights=act.values[:, 0])
    c, _, _ = np.histogram2d(y.values, x.values, bins=[edges, edges])
    np.testing.assert_allclose(maps.sel(cell="lin").values, s / c, rtol=1e-10)
    np.testing.assert_allclose(maps.occupancy.values, c * DT)


def test_occupancy_seconds_and_unvisited_nan():
    x, y = _track(np.array([0.1, 0.1, 0.1, 0.1, 0.9]), np.array([0.1, 0.1, 0.1, 0.1, 0.9]))
    occ = occupancy(x, y, bin_size=0.5, extent=(0, 1, 0, 1))
    assert occ.dims == ("y", "x")
    np.testing.assert_allclose(occ.values, [[4 * DT, 0], [0, DT]])
    act = _activity(np.ones((5, 1)), ["a"])
    maps = rate_map(act, x, y, bin_size=0.5, sigma=0, extent=(0, 1, 0, 1))
    assert np.isnan(maps.values[0, 0, 1]) and np.isnan(maps.values[0, 1, 0])
    assert maps.values[0, 0, 0] == 1.0


def test_spatial_information_place_vs_uniform(uniform_walk):
    x, y = uniform_walk
    field = np.exp(-((x.values - 0.5) ** 2 + (y.values - 0.5) ** 2) / (2 * 0.08**2))
    act = _activity(np.stack([field, np.full(x.size, 1.0)], axis=1), ["place", "flat"])
    info = spatial_information(act, x, y, bin_size=BIN, extent=(0, 1, 0, 1))
    assert info.dims == ("cell",)
    assert info.attrs["units"] == "bits/spike"
    assert info.sel(cell="place") > 1.0
    assert abs(float(info.sel(cell="flat"))) < 1e-9
    per_s = spatial_information(act, x, y, per="second", bin_size=BIN, extent=(0, 1, 0, 1))
    np.testing.assert_allclose(per_s.values, info.values * info.mean_rate.values)


def test_spatial_information_known_values():
    # half the arena at rate 2, half silent, equal occupancy: 1 bit/spike; a quarter: 2 bits
    maps = xr.DataArray(
        np.array([[[2.0, 2.0], [0.0, 0.0]], [[4.0, 0.0], [0.0, 0.0]], [[0.0, 0.0], [0.0, 0.0]]]),
        dims=("cell", "y", "x"),
    )
    occ = xr.DataArray(np.ones((2, 2)), dims=("y", "x"))
    info = spatial_information_from_maps(maps, occ)
    np.testing.assert_allclose(info.values[:2], [1.0, 2.0])
    assert np.isnan(info.values[2]) and "NaN" in info.attrs["note"]
    np.testing.assert_allclose(spatial_information_from_maps(maps, occ, per="second")[:2], [1, 2])


def test_bad_inputs_name_the_problem(uniform_walk):
    x, y = uniform_walk
    act = xr.DataArray(np.ones((x.size, 2)), dims=("time", "cells"))
    with pytest.raises(ValueError, match="'cell'.*did you mean 'cells'"):
        rate_map(act, x, y)
    good = act.rename(cells="cell")
    with pytest.raises(ValueError, match="one value per time sample"):
        rate_map(good, x.values[:10], y)
    with pytest.raises(ValueError, match="bin_size"):
        rate_map(good, x, y, bin_size=0)
    with pytest.raises(ValueError, match="non-negative"):
        spatial_information(good - 2.0, x, y)
    with pytest.raises(TypeError, match="DataArray"):
        rate_map(np.ones((3, 2)), x, y)
