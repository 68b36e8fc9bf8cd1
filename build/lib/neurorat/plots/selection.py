"""Basal ganglia action selection: GPi inhibition per channel with the selected channel marked."""

from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np
import xarray as xr

from ..analysis._validation import require_dataarray, require_dims
from ._common import fig_ax, time_label, value_label

__all__ = ["selection"]


def _selected_mask(selected: xr.DataArray, gpi: xr.DataArray, channel_dim, time_dim):
    """Boolean (time, channel) array from the accepted ``selected`` forms."""
    require_dataarray(selected, "selected")
    require_dims(selected, [time_dim], "selected")
    n_time, n_ch = gpi.sizes[time_dim], gpi.sizes[channel_dim]
    if selected.sizes[time_dim] != n_time:
        raise ValueError(f"selected has {selected.sizes[time_dim]} time samples, gpi has {n_time}")
    if selected.ndim == 2:
        require_dims(selected, [channel_dim], "selected")
        if selected.sizes[channel_dim] != n_ch:
            raise ValueError(f"selected has {selected.sizes[channel_dim]} channels, gpi {n_ch}")
        v = np.asarray(selected.transpose(time_dim, channel_dim).values)
        return np.nan_to_num(v.astype(float)) > 0
    if selected.ndim != 1:
        raise ValueError(
            f"selected must be over ({time_dim!r},) or ({time_dim!r}, {channel_dim!r}), "
            f"found {selected.dims}"
        )
    v = np.asarray(selected.values)
    mask = np.zeros((n_time, n_ch), dtype=bool)
    if np.issubdtype(v.dtype, np.number) and not np.issubdtype(v.dtype, np.bool_):
        vf = v.astype(float)
        ok = np.isfinite(vf) & (vf >= 0)
        idx = np.where(ok, vf, 0).astype(int)
        if np.any(idx[ok] >= n_ch):
            raise ValueError(f"selected holds channel index {idx[ok].max()}, gpi has {n_ch}")
        mask[np.flatnonzero(ok), idx[ok]] = True
        return mask
    labels = [str(c) for c in gpi[channel_dim].values] if channel_dim in gpi.coords else []
    for t, lab in enumerate(v):
        if lab is None or str(lab) in ("", "none", "None"):
            continue
        if str(lab) not in labels:
            raise ValueError(f"selected holds channel {lab!r}, gpi channels are {labels}")
        mask[t, labels.index(str(lab))] = True
    return mask


def _runs(b: np.ndarray):
    """(start, stop) index pairs of the True runs of a 1-D boolean array."""
    d = np.diff(np.concatenate([[0], b.astype(np.int8), [0]]))
    return list(zip(np.flatnonzero(d == 1), np.flatnonzero(d == -1), strict=True))


def selection(
    gpi: xr.DataArray,
    selected: xr.DataArray | None = None,
    phases=None,
    ax=None,
    *,
    channel_dim: str = "channel",
    time_dim: str = "time",
):
    """GPi (basal ganglia output) inhibition per channel over time, selected channel marked.

    Low GPi output disinhibits its channel: the selected action is the channel whose GPi
    output falls below the rest. One line per channel; if ``selected`` is given, a band along the
    top of the axes shows, in each channel's colour, when that channel is selected.

    Parameters
    ----------
    gpi : xarray.DataArray, dims (``time``, ``channel``)
        GPi output with a ``time`` coord in seconds.
    selected : xarray.DataArray, optional
        Precomputed selection (e.g. from ``neurorat.circuits.selection.selected_channels``):
        dims (``time``,) holding a channel index (-1 / NaN: none) or a channel label
        ("" / None: none), or boolean dims (``time``, ``channel``).
    phases : sequence of (start, stop, label), optional
        Time windows in seconds to shade and annotate (e.g. task phases, stimulus on).
    ax : matplotlib.axes.Axes, optional
        Axes to draw into; a new figure when omitted.
    channel_dim, time_dim : str
        Names of the channel and time dims.

    Returns
    -------
    (matplotlib.figure.Figure, matplotlib.axes.Axes)
        ``ax.lines`` holds one line per channel; the selection band is one
        ``BrokenBarHCollection`` per selected channel in ``ax.collections``.
    """
    require_dataarray(gpi, "gpi")
    require_dims(gpi, [time_dim, channel_dim], "gpi")
    if gpi.ndim != 2:
        raise ValueError(f"gpi must have dims ({time_dim!r}, {channel_dim!r}), found {gpi.dims}")
    da = gpi.transpose(time_dim, channel_dim)
    n_time, n_ch = da.shape
    if time_dim in da.coords:
        t = np.asarray(da[time_dim].values, dtype=float)
    else:
        t = np.arange(n_time, dtype=float)
    dt = float(np.median(np.diff(t))) if n_time > 1 else 1.0
    labels = [str(c) for c in da[channel_dim].values] if channel_dim in da.coords else range(n_ch)
    colors = plt.get_cmap("tab10" if n_ch <= 10 else "tab20")(np.arange(n_ch) % 20)
    fig, ax = fig_ax(ax, figsize=(8.0, 4.0))
    if phases:
        for k, phase in enumerate(phases):
            if len(phase) != 3:
                raise ValueError(f"each phase must be (start, stop, label), got {phase!r}")
            start, stop, label = phase
            ax.axvspan(start, stop, color="0.5", alpha=0.12 if k % 2 == 0 else 0.05, lw=0)
            ax.text(
                0.5 * (start + stop),
                0.97,
                str(label),
                transform=ax.get_xaxis_transform(),
                ha="center",
                va="top",
                fontsize="small",
            )
    for c in range(n_ch):
        ax.plot(t, da.values[:, c], color=colors[c], label=f"{channel_dim} {labels[c]}")
    if selected is not None:
        mask = _selected_mask(selected, da, channel_dim, time_dim)
        band = ax.get_xaxis_transform()
        for c in range(n_ch):
            spans = [(t[a] - dt / 2, (b - a) * dt) for a, b in _runs(mask[:, c])]
            if spans:
                ax.broken_barh(spans, (1.01, 0.05), transform=band, color=colors[c], clip_on=False)
        ax.text(
            0.0, 1.035, "selected ", transform=ax.transAxes, ha="right", va="center",
            fontsize="small",
        )  # fmt: skip
    ax.set_xlim(t[0], t[-1])
    ax.set_xlabel(time_label(da, time_dim))
    ax.set_ylabel(value_label(gpi, default="GPi output"))
    ax.set_title("basal ganglia output (GPi) per channel", pad=22 if selected is not None else 6)
    ax.legend(fontsize="small", loc="center left", bbox_to_anchor=(1.0, 0.5))
    return fig, ax
