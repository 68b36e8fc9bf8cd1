"""Spatial rate maps: occupancy-normalised, Gaussian-smoothed firing as a function of position.

The map of a cell is the time-weighted mean of its activity in each spatial bin. Both the
activity-weighted position histogram and the occupancy histogram are smoothed with the same
Gaussian kernel before dividing (the "smooth then divide" estimator, e.g. Leutgeb et al. 2007,
Science 315:961), so sparse coverage does not create spurious peaks.

The activity may be a rate (the map has its units) or, with ``spikes=True``, spike counts per
sample (a spiking rat's ``place_cells_spikes``): the map is then the number of spikes in each
bin over the time spent there, in spikes/s.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import scipy.ndimage
import scipy.sparse
import xarray as xr

from ._validation import require_dataarray, require_dims, time_step, unit_dim_of

__all__ = ["occupancy", "rate_map"]

Extent = tuple[float, float, float, float]


def _as_track(v, n_time: int, name: str, activity: xr.DataArray | None, time_dim: str):
    """Position component ``v`` as a float array of length ``n_time``."""
    if isinstance(v, xr.DataArray):
        if v.ndim != 1 or v.dims[0] != time_dim:
            raise ValueError(
                f"{name} must be a 1-D DataArray over {time_dim!r}, found dims {v.dims}"
            )
        if (
            activity is not None
            and time_dim in v.coords
            and time_dim in activity.coords
            and (
                v.sizes[time_dim] != activity.sizes[time_dim]
                or not np.allclose(v[time_dim].values, activity[time_dim].values)
            )
        ):
            raise ValueError(
                f"{name} and activity have different {time_dim!r} coordinates; "
                "interpolate one onto the other first (e.g. x.interp(time=activity.time))"
            )
    arr = np.asarray(v, dtype=float)
    if arr.ndim != 1 or arr.size != n_time:
        raise ValueError(
            f"{name} must have one value per time sample ({n_time}), found shape {arr.shape}"
        )
    return arr


def _edges(lo: float, hi: float, bin_size: float) -> np.ndarray:
    n = max(1, int(np.ceil((hi - lo) / bin_size - 1e-9)))
    return lo + np.arange(n + 1) * bin_size


def _grid(x: np.ndarray, y: np.ndarray, bin_size: float, extent: Extent | None):
    if not np.isfinite(bin_size) or bin_size <= 0:
        raise ValueError(f"bin_size must be a positive length in metres, got {bin_size!r}")
    if extent is None:
        finite = np.isfinite(x) & np.isfinite(y)
        if not finite.any():
            raise ValueError("x and y contain no finite positions")
        extent = (x[finite].min(), x[finite].max(), y[finite].min(), y[finite].max())
    if len(extent) != 4:
        raise ValueError(f"extent must be (xmin, xmax, ymin, ymax) in metres, got {extent!r}")
    xmin, xmax, ymin, ymax = map(float, extent)
    if not (xmax >= xmin and ymax >= ymin):
        raise ValueError(f"extent must be (xmin, xmax, ymin, ymax) with min <= max, got {extent!r}")
    return _edges(xmin, xmax, bin_size), _edges(ymin, ymax, bin_size), (xmin, xmax, ymin, ymax)


def _bin_index(x, y, x_edges, y_edges):
    """Flat bin index per sample (row-major over (y, x)) and a mask of samples inside the grid."""
    nx, ny = len(x_edges) - 1, len(y_edges) - 1
    ix = np.floor((x - x_edges[0]) / (x_edges[1] - x_edges[0])).astype(np.int64, copy=False)
    iy = np.floor((y - y_edges[0]) / (y_edges[1] - y_edges[0])).astype(np.int64, copy=False)
    # The far edge belongs to the last bin (as in numpy.histogram).
    ix = np.where(np.isclose(x, x_edges[-1]), nx - 1, ix)
    iy = np.where(np.isclose(y, y_edges[-1]), ny - 1, iy)
    inside = np.isfinite(x) & np.isfinite(y) & (ix >= 0) & (ix < nx) & (iy >= 0) & (iy < ny)
    return iy * nx + ix, inside


def _smooth(a: np.ndarray, sigma: float) -> np.ndarray:
    if sigma < 0:
        raise ValueError(f"sigma must be >= 0 bins, got {sigma!r}")
    if sigma == 0:
        return a
    sig = (0,) * (a.ndim - 2) + (sigma, sigma)
    return scipy.ndimage.gaussian_filter(a, sigma=sig, mode="constant", cval=0.0)


def _centres(edges: np.ndarray) -> np.ndarray:
    return 0.5 * (edges[:-1] + edges[1:])


def _spatial_coords(x_edges, y_edges):
    return {
        "y": ("y", _centres(y_edges), {"units": "m", "long_name": "y position (bin centre)"}),
        "x": ("x", _centres(x_edges), {"units": "m", "long_name": "x position (bin centre)"}),
    }


def occupancy(
    x,
    y,
    *,
    bin_size: float = 0.05,
    extent: Extent | None = None,
    sigma: float = 0.0,
    dt: float | None = None,
    time_dim: str = "time",
) -> xr.DataArray:
    """Time spent in each spatial bin.

    Parameters
    ----------
    x, y : xarray.DataArray or array-like, dims (``time``,)
        Position of the animal in metres, one value per time sample. Non-finite samples and
        samples outside ``extent`` are ignored.
    bin_size : float
        Side of the square spatial bins, metres.
    extent : (xmin, xmax, ymin, ymax), optional
        Area covered by the grid, metres. Defaults to the range of the positions.
    sigma : float
        Width of the Gaussian smoothing kernel in bins (0: no smoothing, the default).
    dt : float, optional
        Sampling interval in seconds. Defaults to the median step of ``x``'s ``time`` coordinate,
        or 1 (occupancy then counts samples) when ``x`` has none.
    time_dim : str
        Name of the time dim.

    Returns
    -------
    xarray.DataArray, dims (``y``, ``x``)
        Occupancy in seconds; coords ``x`` and ``y`` are the bin centres in metres.
    """
    xa = _as_track(x, np.size(x), "x", None, time_dim)
    ya = _as_track(y, xa.size, "y", None, time_dim)
    if dt is None:
        has_time = isinstance(x, xr.DataArray) and time_dim in x.coords and x.sizes[time_dim] > 1
        dt = time_step(x, time_dim, "x") if has_time else 1.0
    x_edges, y_edges, ext = _grid(xa, ya, bin_size, extent)
    flat, inside = _bin_index(xa, ya, x_edges, y_edges)
    shape = (len(y_edges) - 1, len(x_edges) - 1)
    occ = np.bincount(flat[inside], minlength=shape[0] * shape[1]).reshape(shape) * float(dt)
    occ = _smooth(occ.astype(float), sigma)
    return xr.DataArray(
        occ,
        dims=("y", "x"),
        coords=_spatial_coords(x_edges, y_edges),
        name="occupancy",
        attrs={"units": "s", "bin_size": bin_size, "sigma_bins": sigma, "extent": list(ext)},
    )


def rate_map(
    activity: xr.DataArray,
    x,
    y,
    *,
    bin_size: float = 0.05,
    sigma: float = 1.0,
    extent: Extent | None = None,
    min_occupancy: float = 0.0,
    unit_dim: str | None = "cell",
    dt: float | None = None,
    time_dim: str = "time",
    spikes: bool = False,
) -> xr.DataArray:
    """Occupancy-normalised, Gaussian-smoothed spatial rate map of each unit.

    For bin ``i`` with occupancy histogram ``o_i`` (seconds) and activity-weighted histogram
    ``h_i = sum_t a(t) dt`` over the samples in the bin, the map is
    ``G * h / G * o`` where ``G *`` is a Gaussian filter of width ``sigma`` bins
    (``scipy.ndimage.gaussian_filter``, zero padding). The map has the units of ``activity``
    (a rate in, a rate out). With ``spikes=True`` the activity is a spike count per sample and
    ``h_i`` the number of spikes in the bin, so the map is in spikes/s (unsmoothed: spikes over
    seconds spent in the bin).

    Parameters
    ----------
    activity : xarray.DataArray, dims (``time``, ``unit_dim``) or (``time``,)
        Activity of each unit at each sample. Samples where any unit or the position is
        non-finite are dropped.
    x, y : xarray.DataArray or array-like, dims (``time``,)
        Position in metres. If they carry a ``time`` coord it must equal ``activity``'s.
    bin_size : float
        Side of the square spatial bins, metres (default 5 cm).
    sigma : float
        Gaussian smoothing width in bins (default 1; 0 disables smoothing).
    extent : (xmin, xmax, ymin, ymax), optional
        Area covered by the grid, metres; defaults to the range of the positions.
    min_occupancy : float
        Bins whose raw (unsmoothed) occupancy is ``<= min_occupancy`` seconds are NaN; the default
        0 makes exactly the unvisited bins NaN.
    unit_dim : str or None
        Name of the unit dim (default ``"cell"``); ``None`` picks the only non-time dim.
    dt : float, optional
        Sampling interval in seconds; default: median step of ``activity``'s time coord, or 1
        when it has none (occupancy then counts samples).
    time_dim : str
        Name of the time dim.
    spikes : bool
        ``activity`` is spike counts per sample (non-negative; e.g. ``place_cells_spikes``, a
        spiking rat's counts per control step): the map is in spikes/s (attr ``units``).

    Returns
    -------
    xarray.DataArray, dims (``unit_dim``, ``y``, ``x``) (or (``y``, ``x``) for 1-D activity)
        Rate maps. Coords: ``x``/``y`` bin centres in metres, the unit coord of ``activity`` and
        ``occupancy`` (dims (``y``, ``x``), raw seconds). Attrs record ``bin_size``,
        ``sigma_bins``, ``extent`` and ``min_occupancy``.

    Examples
    --------
    >>> maps = rate_map(rec["place_cells"], rec["x"], rec["y"], bin_size=0.05)  # doctest: +SKIP
    >>> maps.sel(cell=3).plot()  # doctest: +SKIP
    >>> counts = rate_map(rec["place_cells_spikes"], rec["x"], rec["y"], spikes=True)  # doctest: +SKIP
    """
    require_dataarray(activity, "activity")
    require_dims(activity, [time_dim], "activity")
    if unit_dim is not None and unit_dim not in activity.dims and activity.ndim > 1:
        require_dims(activity, [unit_dim], "activity")
    udim = unit_dim_of(activity, unit_dim if activity.ndim > 1 else None, time_dim, "activity")
    n_time = activity.sizes[time_dim]
    xa = _as_track(x, n_time, "x", activity, time_dim)
    ya = _as_track(y, n_time, "y", activity, time_dim)
    if dt is None:
        dt = time_step(activity, time_dim, "activity") if time_dim in activity.coords else 1.0
    else:
        dt = time_step(activity, time_dim, "activity", dt)

    act = activity.transpose(time_dim, *([udim] if udim else [])).values.astype(float)
    act = act.reshape(n_time, -1)
    keep = np.isfinite(act).all(axis=1)
    if spikes:
        negative = keep & (act < 0).any(axis=1)
        if negative.any():
            raise ValueError(
                f"spikes=True needs spike counts (>= 0), but {activity.name or 'activity'!r} has "
                f"{act[negative].min():g} at sample {int(np.flatnonzero(negative)[0])}; pass a "
                "rate with spikes=False"
            )
        act = act / dt  # counts per sample as a rate: h_i = sum(count / dt) dt, the spikes

    x_edges, y_edges, ext = _grid(xa, ya, bin_size, extent)
    flat, inside = _bin_index(xa, ya, x_edges, y_edges)
    keep &= inside
    ny, nx = len(y_edges) - 1, len(x_edges) - 1
    idx = np.flatnonzero(keep)
    onehot = scipy.sparse.csr_matrix(
        (np.full(idx.size, float(dt)), (idx, flat[idx])), shape=(n_time, ny * nx)
    )
    occ = np.asarray(onehot.sum(axis=0)).reshape(ny, nx)
    hist = np.asarray((onehot.T @ np.nan_to_num(act)).T).reshape(-1, ny, nx)

    occ_s = _smooth(occ, sigma)
    hist_s = _smooth(hist, sigma)
    with np.errstate(invalid="ignore", divide="ignore"):
        maps = hist_s / occ_s
    maps[:, (occ <= min_occupancy) | (occ_s <= 0)] = np.nan

    coords = _spatial_coords(x_edges, y_edges)
    coords["occupancy"] = (("y", "x"), occ, {"units": "s", "long_name": "raw occupancy"})
    dims: Sequence[str] = ("y", "x")
    if udim is None:
        maps = maps[0]
    else:
        dims = (udim, "y", "x")
        for name, c in activity.coords.items():
            if c.dims == (udim,):
                coords[name] = c
    attrs = {
        "long_name": "spike rate map" if spikes else "rate map",
        "bin_size": bin_size,
        "sigma_bins": sigma,
        "extent": list(ext),
        "min_occupancy": min_occupancy,
    }
    if spikes:
        attrs["units"] = "spikes/s"
    elif "units" in activity.attrs:
        attrs["units"] = activity.attrs["units"]
    return xr.DataArray(
        maps, dims=dims, coords=coords, name=activity.name or "rate_map", attrs=attrs
    )
