"""Firing rates of a spiking rat's pools in a lesion study, and their change against sham.

A spiking rat (``brain.neurons="lif"``) keeps, in every run, each pool's spike count over each
control step (``<pool>_spike_count``, accumulated inside the compiled loop; see
:func:`neurorat.experiments.plus_maze.records.spike_count_variables`), so a study's batch gets
the pools' mean firing rates without a full recording. Per run, :func:`mean_firing_rates` turns
them into ``firing_rate_<pool>`` (spikes/s per neuron over the run, or over one stage of the
protocol); per condition, :func:`firing_rate_table` gives each pool's mean rate over the seeds
and its difference from sham, with 95% intervals computed as the replication table's means
(:mod:`neurorat.studies.replication`: BCa bootstrap of the mean and of the difference in means,
Hedges' g and a two-sided permutation test from :func:`neurorat.analysis.compare_to_control`).

A spike counts where the pool's output gain is above 0 (the brain's ``<pool>_spikes``): a
silenced pool (``dorsal.stn``) fires at 0 spikes/s; a partially lesioned one (``stn=0.5``)
keeps its spikes and halves their effect downstream, so its own rate changes only through the
circuit. A rate-coded rat has no spikes: its study has no firing-rate metrics, and asking for
them is refused (:class:`~neurorat.studies.StudyError`), never answered with zeros.
"""

from __future__ import annotations

import math

import numpy as np
import xarray as xr

from neurorat._core.names import unknown_name_message
from neurorat.environments.constants import STAGES
from neurorat.recordings.schema import Schema, Variable

__all__ = [
    "FIRING_RATE_PREFIX",
    "firing_rate_metrics",
    "firing_rate_table",
    "format_firing_rates",
    "mean_firing_rates",
]

FIRING_RATE_PREFIX = "firing_rate_"
"""A study's firing-rate metrics are ``firing_rate_<pool>`` (``firing_rate_dorsal.gpi``)."""

SPIKE_COUNT_SUFFIX = "_spike_count"


def firing_rate_metrics(pools) -> Schema:
    """The declaration of a spiking study's firing-rate metrics, one float per run and pool.

    ``pools``: pool name -> number of neurons
    (:func:`neurorat.experiments.plus_maze.records.spiking_pools` of the brain's circuit); empty
    for a rate-coded brain, which gives an empty schema."""
    return Schema(
        "firing_rates",
        variables=tuple(
            Variable(
                f"{FIRING_RATE_PREFIX}{name}",
                (),
                "spikes/s",
                f"mean firing rate of the {n} neurons of {name} over the run (per neuron)",
                "float64",
            )
            for name, n in pools.items()
        ),
    )


def mean_firing_rates(
    ds, pools, *, stage: str | None = None, dt: float | None = None
) -> dict[str, float]:
    """Each pool's mean firing rate in one run: ``firing_rate_<pool>`` in spikes/s per neuron.

    Parameters
    ----------
    ds : xarray.Dataset or mapping
        One plus-maze run (a batch's or a full recording, dims ``time``, ...) holding
        ``<pool>_spike_count`` for every pool, the ``stage`` coordinate and attr ``dt``; or the
        same run as a mapping ``name -> array`` (a study's lane: its step records and
        ``stage``), with ``dt`` given.
    pools : mapping
        Pool name -> number of neurons (channels x neurons per channel).
    stage : str, optional
        Only the control steps of this stage of the protocol (``pretraining``, ``training``,
        ``recall``); default the whole run.
    dt : float, optional
        The control step in seconds; default the Dataset's attr ``dt`` (a mapping has none).

    Returns
    -------
    dict
        ``firing_rate_<pool>`` -> the pool's spikes over the steps, divided by its neurons and
        the steps' duration.
    """
    if not pools:
        raise ValueError("no spiking pools: a rate-coded brain has no firing rates")
    if stage is not None and stage not in STAGES:
        raise ValueError(unknown_name_message("stage", str(stage), STAGES))
    missing = [f"{p}{SPIKE_COUNT_SUFFIX}" for p in pools if f"{p}{SPIKE_COUNT_SUFFIX}" not in ds]
    if missing:
        raise KeyError(
            f"the run lacks {missing[0]!r}: is it a spiking rat's run (brain.neurons='lif')?"
        )
    if dt is None:
        if not isinstance(ds, xr.Dataset):
            raise ValueError("a run given as a mapping of arrays needs dt (the control step, s)")
        dt = ds.attrs["dt"]
    stage_of = np.asarray(ds["stage"])
    steps = np.ones(len(stage_of), bool) if stage is None else stage_of == stage
    seconds = float(steps.sum()) * float(dt)
    out = {}
    for name, neurons in pools.items():
        spikes = float(np.asarray(ds[f"{name}{SPIKE_COUNT_SUFFIX}"], float)[steps].sum())
        out[f"{FIRING_RATE_PREFIX}{name}"] = spikes / (int(neurons) * seconds)
    return out


def _pools_of(ds: xr.Dataset) -> list[str]:
    return [str(v)[len(FIRING_RATE_PREFIX) :] for v in ds.data_vars
            if str(v).startswith(FIRING_RATE_PREFIX)]  # fmt: skip


def firing_rate_table(
    ds: xr.Dataset,
    control: str = "sham",
    *,
    confidence: float = 0.95,
    n_resamples: int = 9999,
    seed: int = 0,
) -> xr.Dataset:
    """Each pool's mean firing rate per condition, and its change from ``control``, with
    intervals over the seeds.

    Parameters
    ----------
    ds : a spiking plus-maze study (dims ``condition``, ``seed``; the ``firing_rate_<pool>``
        metrics of a study run with ``neurons="lif"``).
    control : the condition the others are compared with (default ``"sham"``).
    confidence, n_resamples, seed : interval level, bootstrap and permutation resamples and the
        seed of the resampling (the table is reproducible).

    Returns
    -------
    xarray.Dataset, dims (``condition``, ``population``)
        ``n`` (seeds), ``value`` (mean rate over the seeds, spikes/s), ``ci_low``, ``ci_high``
        (BCa bootstrap); against ``control`` (NaN in its own row): ``difference``,
        ``difference_low``, ``difference_high`` (BCa bootstrap of the difference in means, each
        group resampled on its own), ``relative`` (the difference over the control's rate),
        ``effect_size`` (Hedges' g) and ``p_value`` (two-sided permutation test).

    Raises
    ------
    neurorat.studies.StudyError
        ``ds`` has no firing-rate metrics (a rate-coded rat's study), or lacks the dims or the
        control condition; before any computing.
    """
    from neurorat.errors import StudyError
    from neurorat.studies.replication import MEAN, _difference, _estimate, _finite, _seed_text

    for dim in ("condition", "seed"):
        if dim not in ds.dims:
            raise StudyError(f"a study Dataset has dims condition and seed; found {tuple(ds.dims)}")
    pools = _pools_of(ds)
    if not pools:
        raise StudyError(
            "the study has no firing-rate metrics (firing_rate_<pool>): its rats are rate-coded; "
            "firing rates need a spiking rat (neurorat lesion --neurons lif, or "
            "protocol_options={'neurons': 'lif'})"
        )
    conditions = [str(c) for c in ds["condition"].values]
    if control not in conditions:
        raise StudyError(unknown_name_message("control condition", control, conditions))
    fields = ("n", "value", "ci_low", "ci_high", "difference", "difference_low",
              "difference_high", "relative", "effect_size", "p_value")  # fmt: skip
    table = {f: np.full((len(conditions), len(pools)), np.nan) for f in fields}
    c0 = conditions.index(control)
    options = {"confidence": confidence, "n_resamples": n_resamples, "seed": seed}
    for j, pool in enumerate(pools):
        samples = ds[f"{FIRING_RATE_PREFIX}{pool}"].transpose("condition", "seed")
        samples = samples.values.astype(float)
        reference = _finite(samples[c0])
        for i in range(len(conditions)):
            values = _finite(samples[i])
            row = _estimate(values, MEAN, None, confidence, n_resamples, seed)
            if i != c0:
                row.update(_difference(values, reference, MEAN, **options))
                base = float(reference.mean()) if reference.size else math.nan
                row["relative"] = row["difference"] / base if base > 0 else math.nan
            for field, value in row.items():
                table[field][i, j] = value
    dims = ("condition", "population")
    coords = {"condition": conditions, "population": pools}
    if "lesion" in ds.coords:
        coords["lesion"] = ("condition", [str(x) for x in ds["lesion"].values])
    out = xr.Dataset({f: (dims, v) for f, v in table.items()}, coords=coords)
    out["n"] = out["n"].astype(int)
    for name in ("value", "ci_low", "ci_high", "difference", "difference_low", "difference_high"):
        out[name].attrs["units"] = "spikes/s"
    out.attrs = {
        "control": control,
        "confidence": confidence,
        "n_resamples": n_resamples,
        "seed": seed,
        "mean_ci": "BCa bootstrap",
        "difference_ci": "BCa bootstrap of the difference in means",
        "test": "two-sided permutation test, difference in means",
        "seeds": _seed_text(ds["seed"].values),
    }
    return out


def format_firing_rates(table: xr.Dataset) -> str:
    """The table of :func:`firing_rate_table` as Markdown: one row per pool; the control's
    rate ``value [low, high]``, then for each other condition its difference from the control
    in spikes/s with its interval, the relative change and the permutation p-value."""
    from neurorat.studies.replication import _cell

    conditions = [str(c) for c in table["condition"].values]
    control = table.attrs["control"]
    others = [c for c in conditions if c != control]
    conf = f"{table.attrs.get('confidence', 0.95):.0%}"
    n = int(table["n"].sel(condition=control).max())
    lines = [
        f"Mean firing rates (spikes/s per neuron over the run; seeds {table.attrs.get('seeds')}): "
        f"{control} [{conf} CI], and each condition minus {control} [{conf} CI] (BCa "
        "bootstrap), relative change, p: two-sided permutation test.",
        "",
        f"| population | {control} (n={n}) | "
        + " | ".join(f"{c} - {control}" for c in others)
        + " |",
        "|---|---|" + "---|" * len(others),
    ]
    for pool in table["population"].values:
        r = table.sel(condition=control, population=pool)
        cells = [_cell(float(r.value), float(r.ci_low), float(r.ci_high), False)]
        for c in others:
            r = table.sel(condition=c, population=pool)
            cell = _cell(float(r.difference), float(r.difference_low), float(r.difference_high),
                         False, signed=True)  # fmt: skip
            if math.isfinite(float(r.relative)):
                cell += f" ({100 * float(r.relative):+.0f}%)"
            if math.isfinite(float(r.p_value)):
                cell += f" p={float(r.p_value):.2g}"
            cells.append(cell)
        lines.append(f"| {pool} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"
