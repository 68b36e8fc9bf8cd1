"""Comparing lesion groups: per-seed points with the group mean and its confidence interval."""

from __future__ import annotations

import numpy as np
import xarray as xr

from ..analysis._validation import closest
from ..analysis.statistics import bootstrap_ci, compare_to_control
from ._common import fig_ax

__all__ = ["group_comparison"]


def _p_text(p: float) -> str:
    if not np.isfinite(p):
        return ""
    return "p < 0.001" if p < 0.001 else f"p = {p:.3f}"


def group_comparison(
    summary_or_metrics: xr.Dataset,
    metric: str,
    ax=None,
    *,
    control: str | None = "sham",
    group_dim: str = "condition",
    sample_dim: str = "seed",
    confidence: float = 0.95,
    n_resamples: int = 9999,
    seed: int = 0,
):
    """Compare condition groups on one metric: points per seed, mean and CI bar per group.

    Parameters
    ----------
    summary_or_metrics : xarray.Dataset
        Either study metrics with dims (``condition``, ``seed``) (points are drawn and the mean
        and BCa bootstrap CI computed here), or the output of
        :func:`neurorat.analysis.summarize_groups` with dims (``condition``, ``metric``) (mean
        and CI only).
    metric : str
        Name of the metric (a data variable of the metrics, or a ``metric`` label of the summary).
    ax : matplotlib.axes.Axes, optional
        Axes to draw into; a new figure when omitted.
    control : str, optional
        Control group; when present, the p-value of each other group vs control (two-sided
        permutation test) is written above it. ``None``: no annotation.
    group_dim, sample_dim : str
        Names of the group and sample dims.
    confidence, n_resamples, seed
        Bootstrap settings (metrics input only).

    Returns
    -------
    (matplotlib.figure.Figure, matplotlib.axes.Axes)
        One ``Line2D`` of points per group (metrics input) and one errorbar container
        (``ax.containers[0]``) holding the means and CIs.
    """
    ds = summary_or_metrics
    if not isinstance(ds, xr.Dataset):
        raise TypeError(f"expected an xarray.Dataset, got {type(ds).__name__}")
    is_summary = "metric" in ds.dims and "ci_low" in ds.data_vars
    if is_summary:
        group_dim = ds.attrs.get("group_dim", group_dim)
        names = [str(m) for m in ds["metric"].values]
        if metric not in names:
            raise KeyError(f"summary has no metric {metric!r}; metrics: {names}"
                           f"{closest(metric, names)}")  # fmt: skip
        row = ds.sel(metric=metric)
        groups = [str(g) for g in ds[group_dim].values]
        means = row["mean"].values.astype(float)
        lows, highs = row["ci_low"].values.astype(float), row["ci_high"].values.astype(float)
        pvals = row["p_value"].values.astype(float)
        samples = None
        units = ds.attrs.get(f"units_{metric}")
    else:
        if metric not in ds.data_vars:
            raise KeyError(
                f"metrics have no variable {metric!r}; variables: {sorted(map(str, ds.data_vars))}"
                f"{closest(metric, ds.data_vars)}"
            )
        var = ds[metric]
        if set(var.dims) != {group_dim, sample_dim}:
            raise ValueError(
                f"metric {metric!r} must have dims ({group_dim!r}, {sample_dim!r}), "
                f"found {var.dims}"
            )
        var = var.transpose(group_dim, sample_dim).astype(float)
        groups = [str(g) for g in var[group_dim].values]
        samples = var.values
        cis = [
            bootstrap_ci(s, confidence=confidence, n_resamples=n_resamples, seed=seed)
            for s in samples
        ]
        means = np.array([c.mean for c in cis])
        lows, highs = np.array([c.ci_low for c in cis]), np.array([c.ci_high for c in cis])
        pvals = np.full(len(groups), np.nan)
        if control in groups:
            ctrl = samples[groups.index(control)]
            for i, g in enumerate(groups):
                if g != control:
                    pvals[i] = compare_to_control(
                        samples[i], ctrl, seed=seed, n_resamples=n_resamples
                    ).p_value
        units = var.attrs.get("units")
    fig, ax = fig_ax(ax, figsize=(1.2 * len(groups) + 2.0, 4.0))
    xs = np.arange(len(groups), dtype=float)
    if samples is not None:
        rng = np.random.default_rng(0)
        for i, s in enumerate(samples):
            jitter = rng.uniform(-0.15, 0.15, size=s.size)
            ax.plot(xs[i] + jitter, s, linestyle="none", marker="o", alpha=0.5, markersize=4)
    err = np.vstack([np.nan_to_num(means - lows), np.nan_to_num(highs - means)])
    ax.errorbar(
        xs + (0.3 if samples is not None else 0.0),
        means,
        yerr=np.abs(err),
        fmt="s",
        color="k",
        capsize=4,
        label=f"mean and {confidence:.0%} CI" if samples is not None else "mean and CI",
    )
    if control is not None:
        for i, p in enumerate(pvals):
            text = _p_text(p)
            if text:
                ax.annotate(text, (xs[i], 1.0), xycoords=("data", "axes fraction"),
                            ha="center", va="bottom", fontsize="small")  # fmt: skip
    ax.set_xticks(xs, groups)
    ax.set_xlabel(group_dim)
    ax.set_ylabel(f"{metric} ({units})" if units else f"{metric} (a.u.)")
    ax.set_xlim(-0.6, len(groups) - 0.4)
    ax.legend(fontsize="small")
    return fig, ax
