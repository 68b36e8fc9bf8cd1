"""Peri-event time histograms recover a known response."""

import numpy as np
import pytest
import xarray as xr

from neurorat.analysis import events_from_mask, peth

DT = 0.01


def _step_signal(seed=0):
    rng = np.random.default_rng(seed)
    t = np.arange(0, 300, DT)
    events = np.sort(rng.choice(np.arange(5, 290, 4.0), size=40, replace=False))
    base = np.array([1.0, -0.5])
    amp = np.array([2.5, 1.0])
    after = np.zeros(t.size, dtype=bool)
    for e in events:
        after |= (t >= e) & (t < e + 1.5)
    values = base + amp * after[:, None] + rng.normal(0, 0.2, (t.size, 2))
    sig = xr.DataArray(
        values,
        dims=("time", "cell"),
        coords={"time": t, "cell": ["a", "b"]},
        attrs={"units": "Hz"},
        name="rate",
    )
    return sig, events, base, amp


def test_peth_recovers_step_response():
    sig, events, base, amp = _step_signal()
    res = peth(sig, events, window=(-1.0, 2.0))
    assert res["mean"].dims == ("lag", "cell")
    assert res.sizes["lag"] == 301
    np.testing.assert_allclose(res.lag.values[[0, 100, -1]], [-1.0, 0.0, 2.0], atol=1e-9)
    pre = res["mean"].sel(lag=slice(-1.0, -0.05)).mean("lag")
    during = res["mean"].sel(lag=slice(0.05, 1.4)).mean("lag")
    post = res["mean"].sel(lag=slice(1.6, 2.0)).mean("lag")
    np.testing.assert_allclose(pre, base, atol=0.02)
    np.testing.assert_allclose(during - pre, amp, atol=0.03)
    np.testing.assert_allclose(post, base, atol=0.03)
    # sem of white noise sd 0.2 over 40 events
    np.testing.assert_allclose(res["sem"].mean(), 0.2 / np.sqrt(40), rtol=0.15)
    assert (res.n_events == 40).all()
    assert res["mean"].attrs["units"] == "Hz"


def test_mask_events_and_binned_trials():
    sig, events, base, amp = _step_signal(1)
    t = sig.time.values
    mask = xr.DataArray(np.isin(np.round(t / DT), np.round(events / DT)), dims="time",
                        coords={"time": t})  # fmt: skip
    np.testing.assert_allclose(events_from_mask(mask), events)
    a = peth(sig, events, window=(-0.5, 1.0))
    b = peth(sig, mask, window=(-0.5, 1.0))
    np.testing.assert_allclose(a["mean"], b["mean"])
    binned = peth(sig, events, window=(-0.5, 1.0), bin_size=0.5, return_trials=True)
    np.testing.assert_allclose(binned.lag, [-0.25, 0.25, 0.75])
    assert binned["trials"].dims == ("event", "lag", "cell")
    assert binned.sizes["event"] == events.size
    np.testing.assert_allclose(binned["mean"].sel(cell="a"), [1.0, 3.5, 3.5], atol=0.05)


def test_events_near_edges_are_nan_padded():
    t = np.arange(0, 10, 0.1)
    sig = xr.DataArray(np.ones(t.size), dims="time", coords={"time": t})
    res = peth(sig, [0.2, 5.0], window=(-1.0, 1.0))
    assert res["mean"].dims == ("lag",)
    assert res.n_events.sel(lag=-1.0, method="nearest") == 1
    assert res.n_events.sel(lag=1.0, method="nearest") == 2
    np.testing.assert_allclose(res["mean"], 1.0)
    with pytest.warns(UserWarning, match="outside the recording"):
        peth(sig, [5.0, 50.0], window=(-1.0, 1.0))


def test_peth_bad_inputs():
    t = np.arange(0, 10, 0.1)
    sig = xr.DataArray(np.ones(t.size), dims="time", coords={"time": t})
    with pytest.raises(ValueError, match="window"):
        peth(sig, [5.0], window=(1.0, -1.0))
    with pytest.raises(ValueError, match="no \\(finite\\) events"):
        peth(sig, [])
    with pytest.raises(ValueError, match="'time'.*did you mean 'times'"):
        peth(sig.rename(time="times"), [5.0])
    with pytest.raises(ValueError, match="coordinate"):
        peth(sig.drop_vars("time"), [5.0])
