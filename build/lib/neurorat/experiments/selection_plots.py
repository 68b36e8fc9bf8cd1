"""Figures of the selection experiments: GPi output over the five phases, efficiency heat maps.

Both functions follow the RatInABox convention: they take an optional axis and return
``(fig, ax)``. Matplotlib is imported lazily (use the Agg backend on a headless machine).
"""

from __future__ import annotations

import numpy as np
import xarray as xr


def plot_selection(ds: xr.Dataset, ax=None, *, condition=None, population: str = "gpi"):
    """GPi output of every channel over time, phases shaded and labelled, resting level dashed.

    ``ds`` is a :func:`~neurorat.experiments.selection.standard_experiment` recording; with a
    ``condition`` dim pick one with ``condition=`` (default: the first).
    """
    import matplotlib.pyplot as plt

    da = ds[population]
    if "condition" in da.dims:
        da = da.sel(condition=condition) if condition is not None else da.isel(condition=0)
    extra = [d for d in da.dims if d not in ("time", "channel")]
    if extra:
        raise ValueError(f"plot_selection needs (time, channel) data; select {extra} first")
    fig, ax = (ax.figure, ax) if ax is not None else plt.subplots(figsize=(8, 4))
    time = da.time.values
    if "phase" in da.coords:
        phase = np.asarray(da.phase.values)
        labels = _phase_labels(ds)
        for i, p in enumerate(np.unique(phase)):
            t = time[phase == p]
            start = t[0] - (time[1] - time[0] if time.size > 1 else 0.0)
            if i % 2:
                ax.axvspan(start, t[-1], color="0.92", zorder=0)
            label = labels[i] if i < len(labels) else f"phase {p}"
            ax.text(
                (start + t[-1]) / 2,
                1.01,
                f"{p}: {label}",
                transform=ax.get_xaxis_transform(),
                ha="center",
                va="bottom",
                fontsize=8,
            )
        rest = da.isel(time=int(np.flatnonzero(phase == phase[0])[-1]))
        ax.axhline(float(rest.mean()), color="k", ls="--", lw=0.8, label="rest")
    for channel in da.channel.values:
        ax.plot(time, da.sel(channel=channel).values, label=f"channel {channel}", lw=1.2)
    ax.set_xlabel("time (s)")
    ax.set_ylabel(f"{population.upper()} output")
    title = ds.attrs.get("variant", "")
    lesion = ds.attrs.get("lesion", "sham") if condition is None else str(condition)
    ax.set_title(f"{title} (lesion: {lesion})", pad=16)
    ax.legend(fontsize=7, ncol=2, loc="upper left")
    return fig, ax


def plot_sweep(grid: xr.Dataset, axes=None, *, channels=(1, 2)):
    """Heat maps of selection efficiency of ``channels`` over ``(salience_1, salience_2)``
    (an :func:`~neurorat.experiments.selection.efficiency_sweep` result)."""
    import matplotlib.pyplot as plt

    eff = grid["efficiency"] if isinstance(grid, xr.Dataset) else grid
    if axes is None:
        fig, axes = plt.subplots(1, len(channels), figsize=(4.2 * len(channels), 3.8))
    else:
        fig = np.ravel(axes)[0].figure
    axes = np.atleast_1d(axes)
    s1, s2 = eff.salience_1.values, eff.salience_2.values
    for ax, channel in zip(axes, channels, strict=True):
        image = ax.pcolormesh(
            s2,
            s1,
            eff.sel(channel=channel).values,
            vmin=0,
            vmax=1,
            cmap="viridis",
            shading="nearest",
        )
        ax.set_xlabel("salience of channel 2")
        ax.set_ylabel("salience of channel 1")
        ax.set_title(f"efficiency of channel {channel}")
        ax.set_aspect("equal")
        fig.colorbar(image, ax=ax, shrink=0.85)
    variant = grid.attrs.get("variant", "") if isinstance(grid, xr.Dataset) else ""
    if variant:
        fig.suptitle(f"{variant} (lesion: {grid.attrs.get('lesion', 'sham')})")
    return fig, axes


def _phase_labels(ds) -> list[str]:
    import json

    try:
        return list(json.loads(ds.attrs.get("phases", "[]")))
    except (TypeError, ValueError):
        return []
