"""Spike trains to firing rates: the population rate of a pool of spiking neurons."""

from __future__ import annotations

import numpy as np
import xarray as xr

from ._validation import require_dataarray, require_dims, time_step

__all__ = ["population_rate"]


def population_rate(
    spikes: xr.DataArray,
    *,
    neuron_dim: str = "neuron",
    time_dim: str = "time",
    dt: float | None = None,
) -> xr.DataArray:
    """The mean firing rate (spikes/s) over the neurons of each pool, per time step.

    Parameters
    ----------
    spikes : xarray.DataArray, dims (``time``, ..., ``neuron``)
        Spike counts per time step: 0/1 spike trains, e.g. ``gpi_spikes`` of a spiking basal
        ganglia over (``time``, ``channel``, ``neuron``), or the counts per control step of a
        spiking rat's ``dorsal.gpi_spikes``. A value above 0 counts as at least one spike (a
        spike scaled by a partial lesion gain, 0.5, is one spike): ``ceil(value)`` spikes.
    neuron_dim : str
        The dim averaged over (the neurons of a pool).
    time_dim : str
        Name of the time dim (a coord in seconds).
    dt : float, optional
        Time step in seconds; default: the median step of the time coord.

    Returns
    -------
    xarray.DataArray
        ``count / (neurons * dt)`` over the remaining dims (units ``spikes/s``); bin it with
        :func:`~neurorat.analysis.peth` (``bin_size=``) or a rolling mean for a smooth rate.
    """
    require_dataarray(spikes, "spikes")
    require_dims(spikes, [time_dim, neuron_dim], "spikes")
    step = time_step(spikes, time_dim, "spikes", dt)
    counts = np.ceil(spikes.astype(float).fillna(0.0).clip(min=0.0))
    rate = counts.mean(neuron_dim) / step
    rate.attrs.update(units="spikes/s", long_name=f"population rate of {spikes.name or 'spikes'}")
    return rate.rename(f"{spikes.name}_rate" if spikes.name else "population_rate")
