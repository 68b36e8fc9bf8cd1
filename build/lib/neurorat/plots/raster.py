"""Spike rasters of spiking populations."""

from __future__ import annotations

import numpy as np
import xarray as xr

from ..analysis._validation import require_dataarray, require_dims, unit_dim_of
from ._common import fig_ax, time_label

__all__ = ["raster"]


def raster(
    spikes: xr.DataArray,
    ax=None,
    *,
    unit_dim: str | None = None,
    time_dim: str = "time",
    color: str = "k",
    markersize: float = 4.0,
):
    """Raster plot: one tick per spike, units on y, time in seconds on x.

    Parameters
    ----------
    spikes : xarray.DataArray, dims (``time``, ``unit_dim``) or (``time``, group, ``neuron``)
        Boolean or 0/1 (any value > 0 counts as a spike) with a ``time`` coord in seconds. The
        spikes of pools (``gpi_spikes`` over (``time``, ``channel``, ``neuron``)) are drawn one
        row per neuron, grouped by pool, the groups labelled on the y axis.
    ax : matplotlib.axes.Axes, optional
        Axes to draw into; a new figure when omitted.
    unit_dim : str, optional
        Name of the unit dim; default the only non-time dim.
    time_dim : str
        Name of the time dim.
    color, markersize
        Style of the ticks.

    Returns
    -------
    (matplotlib.figure.Figure, matplotlib.axes.Axes)
        All spikes are drawn as a single ``Line2D`` (``ax.lines[0]``) of ``|`` markers.
    """
    require_dataarray(spikes, "spikes")
    require_dims(spikes, [time_dim], "spikes")
    groups = None
    if unit_dim is None and spikes.ndim == 3 and "neuron" in spikes.dims:
        group = next(d for d in spikes.dims if d not in (time_dim, "neuron"))
        labels = spikes[group].values if group in spikes.coords else range(spikes.sizes[group])
        groups = (group, list(labels), spikes.sizes["neuron"])
        spikes = spikes.transpose(time_dim, group, "neuron")
        rows = spikes.values.reshape(spikes.sizes[time_dim], -1)
        spikes = xr.DataArray(rows, dims=(time_dim, "neuron"),
                              coords={time_dim: spikes[time_dim].values})  # fmt: skip
    udim = unit_dim_of(spikes, unit_dim, time_dim, "spikes")
    if udim is None:
        spikes = spikes.expand_dims(unit=[0], axis=1)
        udim = "unit"
    da = spikes.transpose(time_dim, udim)
    vals = np.nan_to_num(np.asarray(da.values, dtype=float)) > 0
    if time_dim in da.coords:
        t = np.asarray(da[time_dim].values, dtype=float)
    else:
        t = np.arange(da.sizes[time_dim], dtype=float)
    ti, ui = np.nonzero(vals)
    fig, ax = fig_ax(ax, figsize=(8.0, 4.0))
    ax.plot(t[ti], ui, linestyle="none", marker="|", color=color, markersize=markersize)
    n_units = da.sizes[udim]
    ax.set_ylim(-0.5, n_units - 0.5)
    if t.size:
        ax.set_xlim(t[0], t[-1])
    ax.set_xlabel(time_label(da, time_dim))
    ax.set_ylabel(f"{udim} (index)")
    if groups is not None:
        group, labels, per_group = groups
        for k in range(1, len(labels)):
            ax.axhline(k * per_group - 0.5, color="0.7", linewidth=0.5)
        ax.set_yticks((np.arange(len(labels)) + 0.5) * per_group - 0.5, [str(v) for v in labels])
        ax.set_ylabel(f"{group} ({per_group} neurons each)")
    elif udim in da.coords and n_units <= 20:
        ax.set_yticks(np.arange(n_units), [str(v) for v in da[udim].values])
        ax.set_ylabel(udim)
    return fig, ax
