"""Input checks shared by the analysis and plotting functions.

Errors name what was expected, what was found and, where a name is close, the nearest one.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence

import numpy as np
import xarray as xr

from neurorat._names import nearest


def closest(name: str, candidates: Iterable[str]) -> str:
    """Return a ``" (did you mean 'x'?)"`` hint, or ``""`` when nothing is close (the nearest
    name by :func:`neurorat._names.nearest`)."""
    match = nearest(str(name), [str(c) for c in candidates])
    return f" (did you mean {match!r}?)" if match else ""


def require_dataarray(obj, what: str) -> xr.DataArray:
    """Raise ``TypeError`` unless ``obj`` is an ``xarray.DataArray``."""
    if not isinstance(obj, xr.DataArray):
        raise TypeError(f"{what} must be an xarray.DataArray, got {type(obj).__name__}")
    return obj


def require_dims(da: xr.DataArray, dims: Sequence[str], what: str) -> None:
    """Raise ``ValueError`` naming the missing dims of ``da`` and the dims it has."""
    for dim in dims:
        if dim not in da.dims:
            raise ValueError(
                f"{what} needs a {dim!r} dim, found dims {tuple(da.dims)}{closest(dim, da.dims)}"
            )


def require_var(ds: xr.Dataset, name: str, what: str) -> xr.DataArray:
    """Return ``ds[name]`` or raise ``KeyError`` naming the variables present."""
    if name not in ds.data_vars:
        raise KeyError(
            f"{what} has no variable {name!r}; variables present: {sorted(map(str, ds.data_vars))}"
            f"{closest(name, ds.data_vars)}"
        )
    return ds[name]


def unit_dim_of(da: xr.DataArray, unit_dim: str | None, time_dim: str, what: str) -> str | None:
    """Resolve the unit dim of a (time, unit) array.

    ``unit_dim=None`` picks the only dim other than ``time_dim`` (or ``None`` for a 1-D signal).
    """
    others = [d for d in da.dims if d != time_dim]
    if unit_dim is None:
        if len(others) > 1:
            raise ValueError(
                f"{what} has dims {tuple(da.dims)}: pass unit_dim= to say which of {others} "
                "holds the units"
            )
        return others[0] if others else None
    require_dims(da, [unit_dim], what)
    if len(others) > 1:
        extra = [d for d in others if d != unit_dim]
        raise ValueError(
            f"{what} must have dims ({time_dim!r}, {unit_dim!r}); found extra dims {extra} "
            "(select or stack them first)"
        )
    return unit_dim


def time_step(da: xr.DataArray, time_dim: str, what: str, dt: float | None = None) -> float:
    """Sampling interval in seconds: ``dt`` if given, else the median step of the time coord."""
    if dt is not None:
        if not np.isfinite(dt) or dt <= 0:
            raise ValueError(f"dt must be a positive number of seconds, got {dt!r}")
        return float(dt)
    if time_dim not in da.coords:
        raise ValueError(
            f"{what} has no {time_dim!r} coordinate in seconds; assign one "
            f"(da.assign_coords({time_dim}=...)) or pass dt="
        )
    t = np.asarray(da[time_dim].values, dtype=float)
    if t.size < 2:
        raise ValueError(f"{what} needs at least 2 time samples to infer dt; pass dt=")
    steps = np.diff(t)
    if np.any(steps <= 0):
        raise ValueError(f"{what}: the {time_dim!r} coordinate must be strictly increasing")
    return float(np.median(steps))
