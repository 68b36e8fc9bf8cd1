"""Group statistics for lesion studies: bootstrap intervals, effect sizes and tests vs control.

Choices (so the numbers in a summary table mean one thing):

* Confidence interval of the mean: bias-corrected and accelerated (BCa) bootstrap,
  ``scipy.stats.bootstrap(method="BCa")`` (Efron 1987, JASA 82:171), which corrects the percentile
  interval for bias and skew; if BCa is undefined for a sample it falls back to the percentile
  interval and says so in the note.
* Effect size: Hedges' g, Cohen's d with the small-sample correction
  ``J = 1 - 3 / (4 (n1 + n2) - 9)`` (Hedges 1981, J. Educ. Stat. 6:107), using the pooled SD.
  Robust companion: Cliff's delta ``P(X > Y) - P(X < Y)``, equal to the rank-biserial correlation
  of the Mann-Whitney U test, ``2 U / (n1 n2) - 1`` (Cliff 1993, Psychol. Bull. 114:494).
* p-value: two-sided permutation test of the difference in means,
  ``scipy.stats.permutation_test`` (exact when the number of distinct relabellings is at most
  ``n_resamples``), plus the two-sided Mann-Whitney U test ``scipy.stats.mannwhitneyu``.

All functions drop NaN samples and report ``n``; degenerate samples (n < 2, zero variance) give
NaN with the reason in ``note`` rather than an exception.
"""

from __future__ import annotations

import csv
import math
import os
import warnings
from typing import NamedTuple

import numpy as np
import scipy.stats
import xarray as xr

from neurorat._atomic import atomic_path

from ._validation import closest

__all__ = [
    "BootstrapResult",
    "Comparison",
    "bootstrap_ci",
    "compare_to_control",
    "format_summary",
    "summarize_groups",
    "summary_to_csv",
]

CSV_COLUMNS = ("condition", "metric", "n", "mean", "ci_low", "ci_high", "effect_size", "p_value")


class BootstrapResult(NamedTuple):
    """Mean of a sample and its bootstrap confidence interval."""

    mean: float
    ci_low: float
    ci_high: float
    n: int
    method: str
    note: str


class Comparison(NamedTuple):
    """A group compared with its control (``values`` minus ``control``)."""

    mean_difference: float
    hedges_g: float
    cohens_d: float
    cliffs_delta: float
    p_value: float
    p_mannwhitney: float
    n: int
    n_control: int
    note: str


def _clean(values, what: str) -> np.ndarray:
    arr = np.asarray(values, dtype=float)
    if arr.ndim > 1:
        arr = arr.squeeze()
    if arr.ndim > 1:
        raise ValueError(f"{what} must be 1-D (one value per sample), found shape {arr.shape}")
    arr = np.atleast_1d(arr)
    return arr[np.isfinite(arr)]


def bootstrap_ci(
    values,
    *,
    confidence: float = 0.95,
    n_resamples: int = 9999,
    seed: int = 0,
    method: str = "BCa",
) -> BootstrapResult:
    """Bootstrap confidence interval of the mean.

    Parameters
    ----------
    values : array-like, shape (n,)
        Samples (e.g. one metric over seeds). NaNs are dropped.
    confidence : float
        Confidence level in (0, 1).
    n_resamples : int
        Number of bootstrap resamples.
    seed : int
        Seed of the resampling generator (results are reproducible).
    method : {"BCa", "percentile", "basic"}
        Interval method passed to ``scipy.stats.bootstrap``; default BCa (bias-corrected and
        accelerated, Efron 1987).

    Returns
    -------
    BootstrapResult
        ``(mean, ci_low, ci_high, n, method, note)``. With n < 2 the interval is NaN; with zero
        variance it collapses to the mean; ``note`` says why.
    """
    if not 0 < confidence < 1:
        raise ValueError(f"confidence must be in (0, 1), got {confidence!r}")
    if method not in ("BCa", "percentile", "basic"):
        raise ValueError(f"method must be 'BCa', 'percentile' or 'basic', got {method!r}")
    x = _clean(values, "values")
    n = int(x.size)
    if n == 0:
        return BootstrapResult(math.nan, math.nan, math.nan, 0, method, "no finite samples")
    mean = float(x.mean())
    if n < 2:
        return BootstrapResult(mean, math.nan, math.nan, n, method, "n < 2: no interval")
    if np.ptp(x) == 0:
        return BootstrapResult(mean, mean, mean, n, method, "zero variance: interval is the mean")
    used, note = method, ""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        res = scipy.stats.bootstrap(
            (x,),
            np.mean,
            confidence_level=confidence,
            n_resamples=n_resamples,
            method=method,
            rng=np.random.default_rng(seed),
        )
        low, high = res.confidence_interval
        if method == "BCa" and not (np.isfinite(low) and np.isfinite(high)):
            used, note = "percentile", "BCa undefined for this sample: percentile interval"
            res = scipy.stats.bootstrap(
                (x,),
                np.mean,
                confidence_level=confidence,
                n_resamples=n_resamples,
                method="percentile",
                rng=np.random.default_rng(seed),
            )
            low, high = res.confidence_interval
    return BootstrapResult(mean, float(low), float(high), n, used, note)


def _mean_difference(x, y, axis):
    return np.mean(x, axis=axis) - np.mean(y, axis=axis)


def compare_to_control(values, control, *, seed: int = 0, n_resamples: int = 9999) -> Comparison:
    """Effect size and p-values of ``values`` against ``control``.

    Parameters
    ----------
    values, control : array-like, shape (n,) and (m,)
        The two independent samples (e.g. a metric over seeds for a lesion group and for sham).
        NaNs are dropped.
    seed : int
        Seed of the permutation test.
    n_resamples : int
        Permutations drawn when the exact test would need more.

    Returns
    -------
    Comparison
        ``mean_difference`` (values - control); ``hedges_g`` (bias-corrected Cohen's d, pooled
        SD); ``cohens_d``; ``cliffs_delta`` (= rank-biserial r of Mann-Whitney U, in [-1, 1]);
        ``p_value`` (two-sided permutation test, difference in means); ``p_mannwhitney``
        (two-sided Mann-Whitney U); ``n``, ``n_control``; ``note`` explaining any NaN. Positive
        effect sizes mean ``values`` is larger than ``control``.
    """
    x = _clean(values, "values")
    y = _clean(control, "control")
    n1, n2 = int(x.size), int(y.size)
    nan = math.nan
    if n1 < 2 or n2 < 2:
        return Comparison(
            float(x.mean() - y.mean()) if n1 and n2 else nan,
            nan, nan, nan, nan, nan, n1, n2,
            f"n < 2 (n={n1}, n_control={n2}): no test",
        )  # fmt: skip
    notes = []
    diff = float(x.mean() - y.mean())
    pooled = math.sqrt(((n1 - 1) * x.var(ddof=1) + (n2 - 1) * y.var(ddof=1)) / (n1 + n2 - 2))
    if pooled > 0:
        d = diff / pooled
        g = d * (1.0 - 3.0 / (4.0 * (n1 + n2) - 9.0))
    else:
        d = g = nan
        notes.append("zero variance in both groups: Cohen's d / Hedges' g undefined")
    u = scipy.stats.mannwhitneyu(x, y, alternative="two-sided")
    delta = 2.0 * float(u.statistic) / (n1 * n2) - 1.0
    p_mw = float(u.pvalue)
    if np.ptp(np.concatenate([x, y])) == 0:
        p_perm, p_mw = 1.0, 1.0
        notes.append("all samples equal: p = 1")
    else:
        perm = scipy.stats.permutation_test(
            (x, y),
            _mean_difference,
            permutation_type="independent",
            alternative="two-sided",
            n_resamples=n_resamples,
            vectorized=True,
            rng=np.random.default_rng(seed),
        )
        p_perm = float(perm.pvalue)
    return Comparison(diff, g, d, delta, p_perm, p_mw, n1, n2, "; ".join(notes))


def summarize_groups(
    ds: xr.Dataset,
    control: str = "sham",
    group_dim: str = "condition",
    sample_dim: str = "seed",
    *,
    confidence: float = 0.95,
    n_resamples: int = 9999,
    seed: int = 0,
) -> xr.Dataset:
    """Per-condition summary of every metric in a study Dataset, each compared with control.

    Parameters
    ----------
    ds : xarray.Dataset
        Metrics with dims (``group_dim``, ``sample_dim``), e.g. (``condition``, ``seed``). Data
        variables with other dims or non-numeric dtypes are skipped (listed in
        ``attrs["skipped"]``).
    control : str
        Label of the control group along ``group_dim`` (default ``"sham"``).
    group_dim, sample_dim : str
        Names of the group and sample dims.
    confidence, n_resamples, seed
        Passed to :func:`bootstrap_ci` and :func:`compare_to_control`.

    Returns
    -------
    xarray.Dataset, dims (``group_dim``, ``metric``)
        Variables ``n``, ``mean``, ``ci_low``, ``ci_high`` (BCa bootstrap of the mean),
        ``effect_size`` (Hedges' g vs control), ``cliffs_delta``, ``p_value`` (two-sided
        permutation test of the mean difference vs control), ``p_mannwhitney`` and ``note``
        (why a value is NaN, "" otherwise). Effect sizes and p-values are NaN in the control row.

    Raises
    ------
    ValueError
        If ``ds`` lacks the dims or the control group, or has no usable metric.
    """
    if not isinstance(ds, xr.Dataset):
        raise TypeError(f"ds must be an xarray.Dataset, got {type(ds).__name__}")
    for dim in (group_dim, sample_dim):
        if dim not in ds.dims:
            raise ValueError(
                f"ds needs a {dim!r} dim, found dims {tuple(ds.dims)}{closest(dim, ds.dims)}"
            )
    if group_dim not in ds.coords:
        raise ValueError(f"ds needs a {group_dim!r} coordinate with the group labels")
    groups = [str(g) for g in ds[group_dim].values]
    if control not in groups:
        raise ValueError(
            f"control group {control!r} not found along {group_dim!r}; groups present: {groups}"
            f"{closest(control, groups)}"
        )
    metrics, skipped = [], []
    for name, var in ds.data_vars.items():
        if set(var.dims) == {group_dim, sample_dim} and np.issubdtype(var.dtype, np.number):
            metrics.append(str(name))
        else:
            skipped.append(str(name))
    if not metrics:
        raise ValueError(
            f"ds has no numeric variable with dims ({group_dim!r}, {sample_dim!r}); "
            f"variables: {[str(v) for v in ds.data_vars]}"
        )
    fields = ("n", "mean", "ci_low", "ci_high", "effect_size", "cliffs_delta", "p_value")
    table = {f: np.full((len(groups), len(metrics)), np.nan) for f in fields + ("p_mannwhitney",)}
    notes = np.full((len(groups), len(metrics)), "", dtype=object)
    ci_method = "BCa"
    for j, metric in enumerate(metrics):
        var = ds[metric].astype(float).transpose(group_dim, sample_dim)
        ctrl = var.values[groups.index(control)]
        for i, group in enumerate(groups):
            vals = var.values[i]
            ci = bootstrap_ci(vals, confidence=confidence, n_resamples=n_resamples, seed=seed)
            table["n"][i, j] = ci.n
            table["mean"][i, j] = ci.mean
            table["ci_low"][i, j] = ci.ci_low
            table["ci_high"][i, j] = ci.ci_high
            note = [ci.note] if ci.note else []
            if group != control:
                cmp = compare_to_control(vals, ctrl, seed=seed, n_resamples=n_resamples)
                table["effect_size"][i, j] = cmp.hedges_g
                table["cliffs_delta"][i, j] = cmp.cliffs_delta
                table["p_value"][i, j] = cmp.p_value
                table["p_mannwhitney"][i, j] = cmp.p_mannwhitney
                if cmp.note:
                    note.append(cmp.note)
            notes[i, j] = "; ".join(note)
    coords = {group_dim: ds[group_dim].values, "metric": metrics}
    dims = (group_dim, "metric")
    out = xr.Dataset({f: (dims, v) for f, v in table.items()}, coords=coords)
    out["n"] = out["n"].astype(int)
    out["note"] = (dims, notes.astype(str))
    long = {
        "mean": "mean over samples",
        "ci_low": f"{confidence:.0%} BCa bootstrap CI of the mean, lower bound",
        "ci_high": f"{confidence:.0%} BCa bootstrap CI of the mean, upper bound",
        "effect_size": "Hedges' g vs control (bias-corrected Cohen's d)",
        "cliffs_delta": "Cliff's delta vs control (= rank-biserial r)",
        "p_value": "two-sided permutation test, difference in means vs control",
        "p_mannwhitney": "two-sided Mann-Whitney U test vs control",
    }
    for f, text in long.items():
        out[f].attrs["long_name"] = text
    for m in metrics:
        if "units" in ds[m].attrs:
            out.attrs[f"units_{m}"] = ds[m].attrs["units"]
    out.attrs.update(
        control=control,
        group_dim=group_dim,
        sample_dim=sample_dim,
        confidence=confidence,
        n_resamples=n_resamples,
        seed=seed,
        ci_method=ci_method,
        effect_size="hedges_g",
        test="permutation (difference in means, two-sided)",
        skipped=", ".join(skipped),
    )
    return out


def _fmt(v) -> str:
    if v is None:  # not applicable: the control against itself
        return ""
    if isinstance(v, str):
        return v
    if isinstance(v, (int, np.integer)):
        return str(int(v))
    v = float(v)
    return "nan" if not math.isfinite(v) else f"{v:.6g}"


def _rows(summary: xr.Dataset):
    group_dim = summary.attrs.get("group_dim", "condition")
    if group_dim not in summary.dims or "metric" not in summary.dims:
        raise ValueError(
            f"summary must have dims ({group_dim!r}, 'metric') as returned by summarize_groups, "
            f"found {tuple(summary.dims)}"
        )
    missing = [c for c in CSV_COLUMNS[2:] if c not in summary.data_vars]
    if missing:
        raise ValueError(f"summary lacks variables {missing}; pass the output of summarize_groups")
    control = summary.attrs.get("control")
    for metric in summary["metric"].values:
        for group in summary[group_dim].values:
            row = summary.sel({group_dim: group, "metric": metric})
            values = [row[c].item() for c in CSV_COLUMNS[2:]]
            if str(group) == control:  # no effect size or test of the control against itself
                values[-2:] = [None, None]
            yield [str(group), str(metric), *values]


def summary_to_csv(summary: xr.Dataset, path) -> str:
    """Write a summary as a tidy CSV, atomically.

    Columns: ``condition, metric, n, mean, ci_low, ci_high, effect_size, p_value``; one row per
    (condition, metric); NaN written as ``nan``; ``effect_size`` and ``p_value`` are empty in
    the control's rows (a comparison of the control with itself does not exist). The file is written to a temporary file in the
    same folder and moved into place with ``os.replace``, so readers never see a partial file.

    Parameters
    ----------
    summary : xarray.Dataset, dims (``condition``, ``metric``)
        Output of :func:`summarize_groups`.
    path : str or os.PathLike
        Destination file.

    Returns
    -------
    str
        The path written.
    """
    path = os.fspath(path)
    rows = list(_rows(summary))
    with atomic_path(path) as tmp, open(tmp, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(CSV_COLUMNS)
        for row in rows:
            w.writerow([_fmt(v) for v in row])
    return path


def format_summary(summary: xr.Dataset) -> str:
    """A plain-text table of a summary (for printing), one row per (metric, condition).

    Parameters
    ----------
    summary : xarray.Dataset, dims (``condition``, ``metric``)
        Output of :func:`summarize_groups`.

    Returns
    -------
    str
        Aligned columns ``condition, metric, n, mean, CI, effect_size, p_value``.
    """
    conf = summary.attrs.get("confidence", 0.95)
    header = ["condition", "metric", "n", "mean", f"{conf:.0%} CI", "g", "p"]
    lines = [header]
    for group, metric, n, mean, lo, hi, g, p in _rows(summary):
        lines.append(
            [group, metric, _fmt(n), _fmt(mean), f"[{_fmt(lo)}, {_fmt(hi)}]", _fmt(g), _fmt(p)]
        )
    widths = [max(len(r[i]) for r in lines) for i in range(len(header))]
    return "\n".join("  ".join(c.ljust(w) for c, w in zip(r, widths, strict=True)) for r in lines)
