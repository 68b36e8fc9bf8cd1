"""Peri-event time histograms: mean +/- sem around events."""

from __future__ import annotations

import numpy as np
import xarray as xr

from ..analysis._validation import require_var
from ._common import fig_ax

__all__ = ["peth"]


def peth(result: xr.Dataset, ax=None, *, units=None, label: str = "event"):
    """Plot a PETH: mean +/- sem over lag for each unit, with the event marked at lag 0.

    Parameters
    ----------
    result : xarray.Dataset
        Output of :func:`neurorat.analysis.peth`: ``mean`` and ``sem`` with dims
        (``lag``, [unit]).
    ax : matplotlib.axes.Axes, optional
        Axes to draw into; a new figure when omitted.
    units : sequence, optional
        Labels along the unit dim to plot (default all).
    label : str
        Name of the event, used for the marker's legend entry.

    Returns
    -------
    (matplotlib.figure.Figure, matplotlib.axes.Axes)
        One line per unit plus a vertical dashed line at lag 0; sem as shaded bands.
    """
    if not isinstance(result, xr.Dataset):
        raise TypeError(f"result must be the Dataset returned by analysis.peth, got {type(result)}")
    mean = require_var(result, "mean", "result")
    sem = require_var(result, "sem", "result")
    if "lag" not in mean.dims:
        raise ValueError(f"result['mean'] needs a 'lag' dim, found {mean.dims}")
    others = [d for d in mean.dims if d != "lag"]
    if len(others) > 1:
        raise ValueError(f"result['mean'] must have dims ('lag', unit), found {mean.dims}")
    if not others:
        mean, sem = mean.expand_dims(unit=[""]), sem.expand_dims(unit=[""])
        others = ["unit"]
    udim = others[0]
    if units is not None:
        mean, sem = mean.sel({udim: list(units)}), sem.sel({udim: list(units)})
    fig, ax = fig_ax(ax)
    lag = np.asarray(mean["lag"].values, dtype=float)
    labels = mean[udim].values if udim in mean.coords else range(mean.sizes[udim])
    for i, name in enumerate(labels):
        m = mean.isel({udim: i}).values
        s = np.nan_to_num(sem.isel({udim: i}).values)
        (line,) = ax.plot(lag, m, label=f"{udim} {name}".strip() if str(name) else None)
        ax.fill_between(lag, m - s, m + s, color=line.get_color(), alpha=0.25, linewidth=0)
    ax.axvline(0.0, color="k", linestyle="--", linewidth=1, label=label)
    ax.set_xlabel("time from event (s)")
    units_attr = result["mean"].attrs.get("units")
    name = result.attrs.get("signal") or "signal"
    ax.set_ylabel(f"{name} ({units_attr})" if units_attr else f"{name} (a.u.)")
    if "n_events" in result.coords:
        ax.set_title(f"PETH, n = {int(np.max(result['n_events'].values))} events")
    if len(labels) <= 10:
        ax.legend(fontsize="small")
    return fig, ax
