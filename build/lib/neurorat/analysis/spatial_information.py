"""Skaggs spatial information of each cell's rate map."""

from __future__ import annotations

import numpy as np
import xarray as xr

from ._validation import require_dataarray, require_dims
from .rate_maps import rate_map

__all__ = ["spatial_information", "spatial_information_from_maps"]

_PER = {"spike": "bits/spike", "second": "bits/s"}


def spatial_information_from_maps(
    maps: xr.DataArray, occupancy: xr.DataArray | None = None, *, per: str = "spike"
) -> xr.DataArray:
    """Skaggs et al. (1993) spatial information of precomputed rate maps.

    With ``p_i`` the fraction of time spent in bin ``i``, ``lambda_i`` the rate in that bin and
    ``lambda = sum_i p_i lambda_i`` the mean rate:

    * bits per spike: ``I = sum_i p_i (lambda_i / lambda) log2(lambda_i / lambda)``
    * bits per second: ``I * lambda = sum_i p_i lambda_i log2(lambda_i / lambda)``

    Source: Skaggs, McNaughton, Gothard & Markus (1993), "An information-theoretic approach to
    deciphering the hippocampal code", Advances in Neural Information Processing Systems 5,
    pp. 1030-1037, eq. 1 (with ``0 log 0 = 0``). Bins that are NaN in the map (unvisited) are left
    out and ``p`` is renormalised over the rest.

    Parameters
    ----------
    maps : xarray.DataArray, dims (..., ``y``, ``x``)
        Rate maps, e.g. from :func:`rate_map`. Rates must be >= 0.
    occupancy : xarray.DataArray, dims (``y``, ``x``), optional
        Time in each bin; defaults to the ``occupancy`` coord that :func:`rate_map` attaches.
    per : {"spike", "second"}
        Return bits per spike (default) or bits per second.

    Returns
    -------
    xarray.DataArray, dims (...,) (e.g. (``cell``,))
        Spatial information; NaN (with ``attrs["note"]``) for cells that never fire. Coord
        ``mean_rate`` holds ``lambda``.
    """
    require_dataarray(maps, "maps")
    require_dims(maps, ["y", "x"], "maps")
    if per not in _PER:
        raise ValueError(f"per must be one of {sorted(_PER)}, got {per!r}")
    if occupancy is None:
        if "occupancy" not in maps.coords:
            raise ValueError(
                "maps has no 'occupancy' coord (rate_map attaches one); pass occupancy="
            )
        occupancy = maps.coords["occupancy"]
    require_dims(occupancy, ["y", "x"], "occupancy")
    lam = maps.reset_coords(drop=True)
    occ = occupancy.reset_coords(drop=True).fillna(0.0)
    if bool((lam < 0).any()):
        raise ValueError(
            "spatial information needs non-negative rates; maps has negative values "
            f"(min {float(lam.min()):.3g}); rectify or shift the activity first"
        )
    valid = lam.notnull() & (occ > 0)
    w = occ.where(valid, 0.0)
    p = w / w.sum(("y", "x"))
    lam0 = lam.where(valid, 0.0)
    mean_rate = (p * lam0).sum(("y", "x"))
    ratio = lam0 / mean_rate
    with np.errstate(divide="ignore", invalid="ignore"):
        log_term = xr.where(ratio > 0, np.log2(ratio.where(ratio > 0, 1.0)), 0.0)
    bits_per_spike = (p * ratio * log_term).sum(("y", "x"))
    silent = ~(mean_rate > 0)
    bits_per_spike = bits_per_spike.where(~silent)
    out = bits_per_spike if per == "spike" else bits_per_spike * mean_rate
    out = out.assign_coords(mean_rate=mean_rate)
    for name, c in maps.coords.items():
        if set(c.dims) <= set(out.dims) and name not in out.coords:
            out = out.assign_coords({name: c})
    out.name = "spatial_information"
    out.attrs = {
        "units": _PER[per],
        "long_name": "Skaggs spatial information",
        "reference": "Skaggs et al. (1993) NIPS 5:1030-1037",
    }
    if bool(silent.any()):
        out.attrs["note"] = "NaN where the mean rate is 0 (information undefined)"
    return out


def spatial_information(
    activity: xr.DataArray,
    x,
    y,
    *,
    per: str = "spike",
    bin_size: float = 0.05,
    sigma: float = 1.0,
    extent=None,
    min_occupancy: float = 0.0,
    unit_dim: str | None = "cell",
    dt: float | None = None,
    time_dim: str = "time",
) -> xr.DataArray:
    """Skaggs et al. (1993) spatial information of each unit, from activity and position.

    Builds rate maps with :func:`rate_map` (same parameters) and applies
    :func:`spatial_information_from_maps`:
    ``I = sum_i p_i (lambda_i / lambda) log2(lambda_i / lambda)`` bits per spike, where ``p_i`` is
    the occupancy probability of bin ``i``, ``lambda_i`` the rate there and ``lambda`` the mean
    rate (Skaggs, McNaughton, Gothard & Markus 1993, NIPS 5:1030-1037). ``per="second"`` returns
    ``I * lambda`` in bits/s. A cell firing at the same rate everywhere carries 0 bits.

    Parameters
    ----------
    activity : xarray.DataArray, dims (``time``, ``unit_dim``)
        Non-negative activity (a rate) of each unit.
    x, y : xarray.DataArray or array-like, dims (``time``,)
        Position in metres.
    per : {"spike", "second"}
        Bits per spike (default) or bits per second.
    bin_size, sigma, extent, min_occupancy, unit_dim, dt, time_dim
        As for :func:`rate_map`.

    Returns
    -------
    xarray.DataArray, dims (``unit_dim``,)
        Spatial information per unit, with coord ``mean_rate``.
    """
    maps = rate_map(
        activity,
        x,
        y,
        bin_size=bin_size,
        sigma=sigma,
        extent=extent,
        min_occupancy=min_occupancy,
        unit_dim=unit_dim,
        dt=dt,
        time_dim=time_dim,
    )
    return spatial_information_from_maps(maps, per=per)
