"""Shared helpers of the plotting functions."""

from __future__ import annotations

import matplotlib.pyplot as plt
import xarray as xr


def fig_ax(ax=None, figsize=(6.0, 4.0)):
    """Return ``(fig, ax)``: ``ax``'s figure, or a new figure with one axes."""
    if ax is None:
        fig, ax = plt.subplots(figsize=figsize, layout="constrained")
        return fig, ax
    return ax.figure, ax


def value_label(da: xr.DataArray, default: str = "activity") -> str:
    """Axis label from a DataArray's ``long_name``/name and ``units`` attrs."""
    name = da.attrs.get("long_name") or (str(da.name) if da.name is not None else default)
    units = da.attrs.get("units")
    return f"{name} ({units})" if units else f"{name} (a.u.)"


def time_label(da: xr.DataArray, time_dim: str) -> str:
    """Label of the time axis: seconds unless the coord says otherwise."""
    units = da[time_dim].attrs.get("units", "s") if time_dim in da.coords else "samples"
    return f"{time_dim} ({units})"
