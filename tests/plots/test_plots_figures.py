"""Every plot returns (fig, ax), draws what it should and saves to PNG."""

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402
import xarray as xr  # noqa: E402

from neurorat import plots  # noqa: E402
from neurorat.analysis import peth, rate_map, summarize_groups  # noqa: E402

T = np.arange(0, 5, 0.01)


@pytest.fixture(autouse=True)
def _close_figures():
    yield
    plt.close("all")


def _save(fig, tmp_path, name):
    path = tmp_path / f"{name}.png"
    fig.savefig(path)
    assert path.stat().st_size > 1000


def test_heatmap(tmp_path):
    act = xr.DataArray(np.random.default_rng(0).random((T.size, 7)), dims=("time", "cell"),
                       coords={"time": T}, attrs={"units": "Hz"})  # fmt: skip
    fig, ax = plots.heatmap(act)
    assert len(ax.images) == 1
    assert ax.images[0].get_array().shape == (7, T.size)
    assert ax.get_xlabel() == "time (s)"
    left, right, _, _ = ax.images[0].get_extent()
    assert left < 0 < 4.99 < right
    _save(fig, tmp_path, "heatmap")


def test_raster(tmp_path):
    spikes = np.zeros((T.size, 4), dtype=bool)
    spikes[::50, 0] = True
    spikes[10, 3] = True
    da = xr.DataArray(spikes, dims=("time", "neuron"), coords={"time": T})
    fig, ax = plots.raster(da)
    assert len(ax.lines) == 1
    xs, ys = ax.lines[0].get_data()
    assert len(xs) == spikes.sum()
    assert set(np.asarray(ys).tolist()) == {0, 3}
    assert "(s)" in ax.get_xlabel()
    _save(fig, tmp_path, "raster")


def test_rate_maps(tmp_path):
    rng = np.random.default_rng(0)
    n = 5000
    x, y = rng.uniform(0, 1, n), rng.uniform(0, 1, n)
    act = xr.DataArray(
        rng.random((n, 5)), dims=("time", "cell"), coords={"time": np.arange(n) * 0.02}
    )
    maps = rate_map(act, x, y, bin_size=0.1, extent=(0, 1, 0, 1))
    maze = [np.array([[0, 0], [1, 0], [1, 1], [0, 1], [0, 0]])]
    fig, axes = plots.rate_maps(maps, ncols=3, maze=maze)
    assert axes.shape == (2, 3)
    visible = [a for a in axes.flat if a.get_visible()]
    assert len(visible) == 5
    assert all(len(a.images) == 1 and len(a.lines) == 1 for a in visible)
    assert visible[0].get_xlabel() == "x (m)"
    np.testing.assert_allclose(visible[0].images[0].get_extent(), [0, 1, 0, 1], atol=1e-9)
    _save(fig, tmp_path, "rate_maps")
    fig, axes = plots.rate_maps(maps, cells=[1, 3])
    assert sum(a.get_visible() for a in axes.flat) == 2


def test_peth_plot(tmp_path):
    sig = xr.DataArray(np.random.default_rng(0).random((T.size, 3)), dims=("time", "cell"),
                       coords={"time": T, "cell": ["a", "b", "c"]})  # fmt: skip
    res = peth(sig, [1.0, 2.0, 3.0], window=(-0.5, 1.0))
    fig, ax = plots.peth(res)
    assert len(ax.lines) == 3 + 1  # one per cell + the event marker
    assert ax.lines[-1].get_xdata()[0] == 0.0
    assert len(ax.collections) == 3  # sem bands
    assert ax.get_xlabel() == "time from event (s)"
    _save(fig, tmp_path, "peth")


def test_selection_plot(tmp_path):
    gpi = np.full((T.size, 3), 0.8)
    gpi[(T > 1) & (T < 2), 1] = 0.1
    gpi[T > 3, 2] = 0.05
    da = xr.DataArray(gpi, dims=("time", "channel"), coords={"time": T, "channel": [0, 1, 2]})
    chosen = np.full(T.size, -1)
    chosen[(T > 1) & (T < 2)] = 1
    chosen[T > 3] = 2
    sel = xr.DataArray(chosen, dims="time", coords={"time": T})
    phases = [(0.0, 1.0, "rest"), (1.0, 2.0, "cue B"), (3.0, 5.0, "cue C")]
    fig, ax = plots.selection(da, selected=sel, phases=phases)
    assert len(ax.lines) == 3
    assert len(ax.collections) == 2  # bands for channels 1 and 2 only
    assert len(ax.patches) == 3  # phase shading
    assert {t.get_text() for t in ax.texts} >= {"rest", "cue B", "cue C"}
    _save(fig, tmp_path, "selection")
    mask = xr.DataArray(gpi < 0.5, dims=("time", "channel"), coords={"time": T})
    _, ax2 = plots.selection(da, selected=mask)
    assert len(ax2.collections) == 2
    with pytest.raises(ValueError, match="channel index 5"):
        plots.selection(da, selected=sel.where(sel < 2, 5))


def test_group_comparison(tmp_path):
    rng = np.random.default_rng(0)
    ds = xr.Dataset(
        {"time_to_goal": (("condition", "seed"), rng.normal([[1.0], [3.0]], 0.3, (2, 8)))},
        coords={"condition": ["sham", "hippocampus"]},
    )
    fig, ax = plots.group_comparison(ds, "time_to_goal", control="sham")
    assert len(ax.lines) >= 2 and len(ax.lines[0].get_xdata()) == 8
    assert len(ax.containers) == 1
    assert [t.get_text() for t in ax.get_xticklabels()] == ["sham", "hippocampus"]
    assert any(t.get_text().startswith("p") for t in ax.texts)
    _save(fig, tmp_path, "groups")
    summary = summarize_groups(ds, n_resamples=999)
    fig, ax = plots.group_comparison(summary, "time_to_goal")
    assert len(ax.containers) == 1
    with pytest.raises(KeyError, match="did you mean 'time_to_goal'"):
        plots.group_comparison(ds, "time_to_gaol")
