"""Population activity as a unit x time heat map."""

from __future__ import annotations

import numpy as np
import xarray as xr

from ..analysis._validation import require_dataarray, require_dims, unit_dim_of
from ._common import fig_ax, time_label, value_label

__all__ = ["heatmap"]


def heatmap(
    activity: xr.DataArray,
    unit_dim: str | None = None,
    ax=None,
    *,
    time_dim: str = "time",
    cmap: str = "viridis",
    vmin: float | None = None,
    vmax: float | None = None,
    colorbar: bool = True,
):
    """Heat map of population activity, one row per unit, time in seconds on x.

    Parameters
    ----------
    activity : xarray.DataArray, dims (``time``, ``unit_dim``)
        Activity with a ``time`` coord in seconds (sample index if absent).
    unit_dim : str, optional
        Name of the unit dim; default the only non-time dim.
    ax : matplotlib.axes.Axes, optional
        Axes to draw into; a new figure when omitted.
    time_dim : str
        Name of the time dim.
    cmap, vmin, vmax
        Colour map and its limits (``imshow``).
    colorbar : bool
        Draw a colour bar labelled with the activity units.

    Returns
    -------
    (matplotlib.figure.Figure, matplotlib.axes.Axes)
    """
    require_dataarray(activity, "activity")
    require_dims(activity, [time_dim], "activity")
    udim = unit_dim_of(activity, unit_dim, time_dim, "activity")
    if udim is None:
        activity = activity.expand_dims(unit=[0], axis=1)
        udim = "unit"
    fig, ax = fig_ax(ax, figsize=(8.0, 4.0))
    da = activity.transpose(udim, time_dim)
    n_units, n_time = da.shape
    if time_dim in da.coords:
        t = np.asarray(da[time_dim].values, dtype=float)
    else:
        t = np.arange(n_time, dtype=float)
    half = 0.5 * (t[1] - t[0]) if n_time > 1 else 0.5
    im = ax.imshow(
        da.values.astype(float),
        aspect="auto",
        origin="lower",
        interpolation="nearest",
        extent=(t[0] - half, t[-1] + half, -0.5, n_units - 0.5),
        cmap=cmap,
        vmin=vmin,
        vmax=vmax,
    )
    ax.set_xlabel(time_label(da, time_dim))
    ax.set_ylabel(f"{udim} (index)")
    if udim in da.coords and n_units <= 20:
        ax.set_yticks(np.arange(n_units), [str(v) for v in da[udim].values])
        ax.set_ylabel(udim)
    if colorbar:
        fig.colorbar(im, ax=ax, label=value_label(activity))
    return fig, ax
