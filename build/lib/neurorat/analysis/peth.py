"""Peri-event time histograms (PETH): the signal aligned on events and averaged over them."""

from __future__ import annotations

import numbers
import warnings

import numpy as np
import scipy.stats
import xarray as xr

from ._validation import require_dataarray, require_dims, time_step

__all__ = ["events_from_mask", "peth"]


def require_confidence(ci, what: str = "ci") -> float:
    """Return a confidence level as a float, or raise ``ValueError`` naming the bad value.

    A level is a real number strictly between 0 and 1 (0.95 for a 95% interval); booleans,
    strings, NaN, percentages such as 95 and the end points 0 and 1 are refused.
    """
    if isinstance(ci, bool) or not isinstance(ci, numbers.Real) or not 0 < float(ci) < 1:
        raise ValueError(
            f"{what} must be a confidence level strictly between 0 and 1 (e.g. 0.95 for a 95% "
            f"interval), got {ci!r}"
        )
    return float(ci)


def events_from_mask(mask: xr.DataArray, *, time_dim: str = "time") -> np.ndarray:
    """Onset times of a boolean event signal.

    Parameters
    ----------
    mask : xarray.DataArray, dims (``time``,), boolean or 0/1
        True while the event condition holds (e.g. "reward delivered", "light off"), with a
        ``time`` coord in seconds.
    time_dim : str
        Name of the time dim.

    Returns
    -------
    numpy.ndarray, shape (n_events,)
        Times (seconds) of the samples where ``mask`` turns from False to True; a mask that is
        True at the first sample counts as an onset there.
    """
    require_dataarray(mask, "mask")
    if mask.ndim != 1 or mask.dims[0] != time_dim:
        raise ValueError(f"mask must be 1-D over {time_dim!r}, found dims {mask.dims}")
    if time_dim not in mask.coords:
        raise ValueError(f"mask has no {time_dim!r} coordinate in seconds")
    m = np.asarray(mask.values)
    if m.dtype != bool:
        if not np.all(np.isin(m[np.isfinite(m.astype(float))], (0, 1))):
            raise ValueError("mask must be boolean or 0/1")
        m = np.nan_to_num(m.astype(float)) > 0.5
    onset = m & ~np.concatenate([[False], m[:-1]])
    return np.asarray(mask[time_dim].values, dtype=float)[onset]


def peth(
    signal: xr.DataArray,
    event_times,
    window: tuple[float, float] = (-1.0, 2.0),
    bin_size: float | None = None,
    *,
    return_trials: bool = False,
    ci: float = 0.95,
    time_dim: str = "time",
    dt: float | None = None,
) -> xr.Dataset:
    """Peri-event time histogram / average of a signal around events.

    Each event ``e`` contributes a trial ``s(e + lag)`` for lags from ``window[0]`` to
    ``window[1]`` at the signal's sampling interval (nearest sample); the PETH is the mean over
    events, its standard error ``sem = std(ddof=1) / sqrt(n)`` and a confidence interval of the
    mean over events at level ``ci`` (95% by default), ``ci_low`` to ``ci_high``. With
    ``bin_size`` the lags are further averaged in bins of that width (the histogram form; for 0/1
    spikes, divide the mean by ``dt`` to get spikes/s). Parts of a window outside the recording are NaN and left out of the
    mean (``n_events`` counts the events behind each lag).

    The interval is Student's t over the events, at each lag and unit separately:
    ``mean +/- t_{(1 + ci) / 2, n - 1} sem`` with ``n`` the events behind that lag
    (``scipy.stats.t.interval``). Why t and not a bootstrap over events: a PETH often has few
    events (4 phase starts of a selection run, 9 rewards of a spiking rat), and with few samples
    the percentile bootstrap's interval is too narrow (it ignores that the spread itself is
    estimated: for normal trials a nominal 95% percentile interval covers about 78% of means with
    n = 4 events and 89% with n = 9, by simulation), while t is exact for normal trials; the
    trials' means of binned spike counts are close to normal for tens of spikes per bin and
    event, and t is robust to moderate skew. With one event at a lag, or no
    variance, the interval is NaN or collapses to the mean. The trials are taken as independent:
    events closer together than the window share samples, and the interval is then too narrow.

    Parameters
    ----------
    signal : xarray.DataArray, dims (``time``, ...)
        Signal with a ``time`` coord in seconds; any other dims (e.g. ``cell``, ``channel``) are
        kept.
    event_times : array-like of float or xarray.DataArray
        Event times in seconds, or a boolean DataArray over ``time`` whose onsets are the events
        (see :func:`events_from_mask`).
    window : (float, float)
        Lags before (negative) and after the event, seconds.
    bin_size : float, optional
        Width of lag bins in seconds; default: one sample.
    return_trials : bool
        Also return the per-event trials as variable ``trials``.
    ci : float
        Confidence level of the interval, strictly between 0 and 1 (default 0.95).
    time_dim : str
        Name of the time dim.
    dt : float, optional
        Sampling interval in seconds; default: median step of the time coord.

    Returns
    -------
    xarray.Dataset
        ``mean``, ``sem``, ``ci_low`` and ``ci_high`` (the bounds of the ``ci`` interval of the
        mean over events; attrs ``confidence`` and ``method``) with dims (``lag``, ...);
        ``trials`` with dims (``event``, ``lag``, ...) when asked; coords ``lag`` (seconds, event at 0), ``event`` (event times, s) and
        ``n_events`` (over ``lag``); attr ``ci`` (the level).
    """
    level = require_confidence(ci)
    require_dataarray(signal, "signal")
    require_dims(signal, [time_dim], "signal")
    step = time_step(signal, time_dim, "signal", dt)
    if isinstance(event_times, xr.DataArray) and event_times.dtype == bool:
        event_times = events_from_mask(event_times, time_dim=time_dim)
    events = np.atleast_1d(np.asarray(event_times, dtype=float))
    if events.ndim != 1:
        raise ValueError(f"event_times must be 1-D, found shape {events.shape}")
    events = events[np.isfinite(events)]
    if events.size == 0:
        raise ValueError("event_times holds no (finite) events")
    if len(window) != 2 or not window[0] < window[1]:
        raise ValueError(f"window must be (start, stop) seconds with start < stop, got {window!r}")
    if bin_size is not None and not bin_size > 0:
        raise ValueError(f"bin_size must be a positive number of seconds, got {bin_size!r}")

    t = np.asarray(signal[time_dim].values, dtype=float)
    k = np.arange(int(np.ceil(window[0] / step - 1e-9)), int(np.floor(window[1] / step + 1e-9)) + 1)
    lags = k * step
    centre = np.clip(np.searchsorted(t, events), 1, t.size - 1)
    centre = np.where(
        np.abs(t[centre - 1] - events) <= np.abs(t[centre] - events), centre - 1, centre
    )
    idx = centre[:, None] + k[None, :]
    outside = (idx < 0) | (idx >= t.size)
    ev_outside = (events < t[0] - step) | (events > t[-1] + step)
    if ev_outside.any():
        warnings.warn(
            f"{int(ev_outside.sum())} event(s) lie outside the recording "
            f"[{t[0]:.3g}, {t[-1]:.3g}] s and are dropped",
            stacklevel=2,
        )
        keep = ~ev_outside
        events, idx, outside = events[keep], idx[keep], outside[keep]
        if events.size == 0:
            raise ValueError("no event lies within the recording")

    others = [d for d in signal.dims if d != time_dim]
    vals = signal.transpose(time_dim, *others).values.astype(float)
    trials = vals[np.clip(idx, 0, t.size - 1)]  # (event, lag, ...)
    trials[outside] = np.nan
    coords = {"event": ("event", events, {"units": "s"}), "lag": ("lag", lags, {"units": "s"})}
    for name, c in signal.coords.items():
        if all(d in others for d in c.dims):
            coords[name] = c
    tr = xr.DataArray(trials, dims=("event", "lag", *others), coords=coords)
    if bin_size is not None:
        edges = np.arange(window[0], window[1] + bin_size * 0.5, bin_size)
        if edges[-1] < window[1] - 1e-9:
            edges = np.append(edges, edges[-1] + bin_size)
        which = np.clip(np.searchsorted(edges, lags + 1e-9, side="right") - 1, 0, len(edges) - 2)
        centres = 0.5 * (edges[:-1] + edges[1:])
        tr = tr.assign_coords(lag_bin=("lag", centres[which])).groupby("lag_bin").mean(skipna=True)
        tr = tr.rename(lag_bin="lag").transpose("event", "lag", *others)
        tr["lag"].attrs["units"] = "s"

    n = tr.notnull().sum("event")
    n_events = n.isel({d: 0 for d in others}) if others else n
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", category=RuntimeWarning)
        mean = tr.mean("event", skipna=True)
        sem = tr.std("event", ddof=1, skipna=True) / np.sqrt(n.where(n > 0))
        # n - 1 degrees of freedom; NaN where fewer than two events reach a lag
        t_crit = xr.apply_ufunc(
            lambda k: scipy.stats.t.ppf(0.5 + level / 2, np.where(k > 1, k - 1, np.nan)), n
        )
    half = t_crit * sem
    units = signal.attrs.get("units")
    attrs = {"units": units} if units else {}
    band = {**attrs, "confidence": level, "method": "Student t over events"}
    ds = xr.Dataset(
        {
            "mean": mean.assign_attrs(attrs),
            "sem": sem.assign_attrs(attrs),
            "ci_low": (mean - half).assign_attrs(band),
            "ci_high": (mean + half).assign_attrs(band),
        },
        attrs={
            "ci": level,
            "window": list(window),
            "bin_size": bin_size if bin_size is not None else step,
            "dt": step,
            "signal": str(signal.name) if signal.name is not None else "",
        },
    )
    ds = ds.assign_coords(n_events=("lag", n_events.values), event=tr["event"])
    if return_trials:
        ds["trials"] = tr.assign_attrs(attrs)
    return ds
