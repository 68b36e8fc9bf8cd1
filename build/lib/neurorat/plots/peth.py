"""Peri-event time histograms: the mean around events with its confidence band."""

from __future__ import annotations

import numpy as np
import xarray as xr

from .._names import unknown_name_message
from ..analysis._validation import require_var
from ._common import fig_ax

__all__ = ["peth"]

BANDS = ("ci", "sem")


def peth(result: xr.Dataset, ax=None, *, units=None, label: str = "event", band: str = "ci"):
    """Plot a PETH: the mean over lag for each unit with a band, the event marked at lag 0.

    Parameters
    ----------
    result : xarray.Dataset
        Output of :func:`neurorat.analysis.peth`: ``mean`` and ``ci_low``/``ci_high`` (or
        ``sem``) with dims (``lag``, [unit]).
    ax : matplotlib.axes.Axes, optional
        Axes to draw into; a new figure when omitted.
    units : sequence, optional
        Labels along the unit dim to plot (default all).
    label : str
        Name of the event, used for the marker's legend entry.
    band : {"ci", "sem"}
        The shaded band: ``"ci"`` (default) the confidence interval of the mean over events
        (``ci_low`` to ``ci_high``, at the level the result was computed with, 95% by default);
        ``"sem"`` mean +/- one standard error.

    Returns
    -------
    (matplotlib.figure.Figure, matplotlib.axes.Axes)
        One line per unit plus a vertical dashed line at lag 0; the band shaded, named in the
        title.
    """
    if band not in BANDS:
        raise ValueError(unknown_name_message("band", band, BANDS))
    if not isinstance(result, xr.Dataset):
        raise TypeError(f"result must be the Dataset returned by analysis.peth, got {type(result)}")
    mean = require_var(result, "mean", "result")
    if band == "ci":
        low = require_var(result, "ci_low", "result")
        high = require_var(result, "ci_high", "result")
    else:
        sem = require_var(result, "sem", "result")
        low, high = mean - sem, mean + sem
    if "lag" not in mean.dims:
        raise ValueError(f"result['mean'] needs a 'lag' dim, found {mean.dims}")
    others = [d for d in mean.dims if d != "lag"]
    if len(others) > 1:
        raise ValueError(f"result['mean'] must have dims ('lag', unit), found {mean.dims}")
    if not others:
        mean, low, high = (a.expand_dims(unit=[""]) for a in (mean, low, high))
        others = ["unit"]
    udim = others[0]
    if units is not None:
        mean, low, high = (a.sel({udim: list(units)}) for a in (mean, low, high))
    fig, ax = fig_ax(ax)
    lag = np.asarray(mean["lag"].values, dtype=float)
    labels = mean[udim].values if udim in mean.coords else range(mean.sizes[udim])
    for i, name in enumerate(labels):
        m = mean.isel({udim: i}).values
        lo, hi = (np.where(np.isfinite(a), a, m) for a in (low.isel({udim: i}).values,
                                                           high.isel({udim: i}).values))  # fmt: skip
        (line,) = ax.plot(lag, m, label=f"{udim} {name}".strip() if str(name) else None)
        ax.fill_between(lag, lo, hi, color=line.get_color(), alpha=0.25, linewidth=0)
    ax.axvline(0.0, color="k", linestyle="--", linewidth=1, label=label)
    ax.set_xlabel("time from event (s)")
    units_attr = result["mean"].attrs.get("units")
    name = result.attrs.get("signal") or "signal"
    ax.set_ylabel(f"{name} ({units_attr})" if units_attr else f"{name} (a.u.)")
    if band == "ci":
        level = result["ci_low"].attrs.get("confidence", result.attrs.get("ci"))
        what = f"mean and {level:.0%} CI" if level is not None else "mean and CI"
    else:
        what = "mean +/- sem"
    if "n_events" in result.coords:
        ax.set_title(f"PETH, {what}, n = {int(np.max(result['n_events'].values))} events")
    else:
        ax.set_title(f"PETH, {what}")
    if len(labels) <= 10:
        ax.legend(fontsize="small")
    return fig, ax
