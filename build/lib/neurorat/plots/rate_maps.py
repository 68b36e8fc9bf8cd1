"""Grids of spatial rate maps."""

from __future__ import annotations

import math

import matplotlib.pyplot as plt
import numpy as np
import xarray as xr

from ..analysis._validation import require_dataarray, require_dims

__all__ = ["rate_maps"]


def _draw_maze(ax, maze):
    if maze is None:
        return
    if callable(maze):
        maze(ax)
        return
    for seg in maze:
        seg = np.asarray(seg, dtype=float)
        if seg.ndim != 2 or seg.shape[1] != 2:
            raise ValueError(
                "maze must be a callable(ax) or a sequence of polylines, each of shape (n, 2) "
                f"in metres; found an element of shape {seg.shape}"
            )
        ax.plot(seg[:, 0], seg[:, 1], color="w", linewidth=1.0)


def rate_maps(
    maps: xr.DataArray,
    cells=None,
    ncols: int = 4,
    maze=None,
    *,
    unit_dim: str | None = None,
    cmap: str = "inferno",
    panel_size: float = 2.5,
    colorbar: bool = True,
):
    """Grid of rate maps, one panel per cell, axes in metres, each with a colour bar.

    Parameters
    ----------
    maps : xarray.DataArray, dims (``cell``, ``y``, ``x``) or (``y``, ``x``)
        Rate maps, e.g. from :func:`neurorat.analysis.rate_map` (coords ``x``/``y`` are bin
        centres in metres). NaN bins (unvisited) are drawn blank.
    cells : sequence, optional
        Labels (along the unit dim) of the cells to show; default all.
    ncols : int
        Panels per row.
    maze : callable or sequence of (n, 2) arrays, optional
        Outline drawn over each map: ``maze(ax)`` or polylines in metres.
    unit_dim : str, optional
        Name of the unit dim; default the dim that is neither ``x`` nor ``y``.
    cmap : str
        Colour map.
    panel_size : float
        Size of each panel, inches.
    colorbar : bool
        Add a colour bar (labelled with the map units) to each panel.

    Returns
    -------
    (matplotlib.figure.Figure, numpy.ndarray of matplotlib.axes.Axes)
        The axes array has shape (nrows, ncols); unused panels are hidden.
    """
    require_dataarray(maps, "maps")
    require_dims(maps, ["y", "x"], "maps")
    others = [d for d in maps.dims if d not in ("x", "y")]
    if len(others) > 1:
        raise ValueError(f"maps must have dims (unit, 'y', 'x'), found {maps.dims}")
    if not others:
        maps = maps.expand_dims(cell=[maps.name or 0])
        others = ["cell"]
    udim = unit_dim or others[0]
    require_dims(maps, [udim], "maps")
    if cells is not None:
        maps = maps.sel({udim: list(cells)})
    if ncols < 1:
        raise ValueError(f"ncols must be >= 1, got {ncols}")
    n = maps.sizes[udim]
    ncols = min(ncols, n)
    nrows = math.ceil(n / ncols)
    fig, axes = plt.subplots(
        nrows,
        ncols,
        figsize=(panel_size * ncols * (1.25 if colorbar else 1.0), panel_size * nrows),
        squeeze=False,
        layout="constrained",
    )
    xs = np.asarray(maps["x"].values, dtype=float)
    ys = np.asarray(maps["y"].values, dtype=float)
    dx = xs[1] - xs[0] if xs.size > 1 else maps.attrs.get("bin_size", 1.0)
    dy = ys[1] - ys[0] if ys.size > 1 else maps.attrs.get("bin_size", 1.0)
    extent = (xs[0] - dx / 2, xs[-1] + dx / 2, ys[0] - dy / 2, ys[-1] + dy / 2)
    units = maps.attrs.get("units", "a.u.")
    labels = maps[udim].values if udim in maps.coords else range(n)
    for k, ax in enumerate(axes.flat):
        if k >= n:
            ax.set_visible(False)
            continue
        m = maps.isel({udim: k}).transpose("y", "x").values.astype(float)
        peak = np.nanmax(m) if np.isfinite(m).any() else math.nan
        # a flat map (a cell that never fired: all 0) is drawn at the bottom of a 0..1 scale,
        # not in the middle colour of an empty range
        flat = np.isfinite(peak) and np.nanmin(m) == peak
        scale = {"vmin": min(peak, 0.0), "vmax": max(peak, 0.0) or 1.0} if flat else {}
        im = ax.imshow(m, origin="lower", extent=extent, cmap=cmap, interpolation="nearest",
                       **scale)  # fmt: skip
        _draw_maze(ax, maze)
        ax.set_title(f"{udim} {labels[k]}  peak {peak:.3g} {units}", fontsize="small")
        ax.set_xlabel("x (m)")
        ax.set_ylabel("y (m)")
        ax.set_aspect("equal")
        if colorbar:
            fig.colorbar(im, ax=ax, label=f"rate ({units})", shrink=0.8)
    return fig, axes
