"""The replication table: the paper's measures per lesion condition, with 95% intervals.

:data:`REPLICATION_CONDITIONS` are the groups of ``neurorat replicate`` (sham and the six
lesions of ``docs/replication.md``); :func:`replication_table` turns a plus-maze study of them
(:func:`neurorat.studies.study`, or :func:`~neurorat.studies.load_study`) into one value per
condition and measure (:data:`MEASURES`) with its confidence interval, and, for every other
condition, its difference from sham with its interval. :func:`format_replication` writes it as
Markdown, :func:`replication_dict` as a JSON-able dict.

Intervals (each at ``confidence``, 95% by default):

* a **proportion** of rats (``k`` of ``n``): the Wilson score interval
  (``scipy.stats.binomtest(k, n).proportion_ci(method="wilson")``; Wilson 1927, JASA 22:209),
  which stays inside [0, 1] and keeps its coverage at 0/n and n/n;
* a **mean** over rats: the BCa bootstrap of :func:`neurorat.analysis.bootstrap_ci`;
* a **difference** from sham: for proportions Newcombe's hybrid score interval, built from the
  two Wilson intervals (Newcombe 1998, Stat. Med. 17:873, method 10); for means the BCa
  bootstrap of the difference in means, resampling each group on its own. Its Hedges' g and
  two-sided permutation p-value come from :func:`neurorat.analysis.compare_to_control`.
"""

from __future__ import annotations

import math
import warnings

import numpy as np
import scipy.stats
import xarray as xr

from neurorat._names import unknown_name_message
from neurorat.analysis.statistics import _mean_difference, bootstrap_ci, compare_to_control
from neurorat.constants import STAGES

PROPORTION, MEAN = "proportion", "mean"

PROJECTION = "place_cells->amygdala"
"""The place-value association: the plastic projection from the place cells to the amygdala."""


def replication_conditions(pretraining: int = 3000, training: int = 3500) -> dict[str, str]:
    """Group name -> lesion string of the replication, in order, for a protocol whose
    pre-training and training last ``pretraining`` and ``training`` control steps (the
    :class:`~neurorat.experiments.plus_maze.PlusMazeProtocol` fields).

    ``no_training_learning`` stops the association's learning during training only. Control
    step ``i`` (from 0) acts at ``t = (i + 1) dt``, the step numbers a window in ``steps``
    counts, so the training steps ``[pretraining, pretraining + training)`` are the window
    ``@pretraining+1 : pretraining+training+1 steps``."""
    start, stop = pretraining + 1, pretraining + training + 1
    return {
        "sham": "sham",
        "amygdala": "amygdala",
        "hippocampus": "place_cells",
        "place_value": PROJECTION,
        "no_training_learning": f"learning({PROJECTION})@{start}:{stop}steps",
        "ventral_stn": "ventral.stn",
        "dopamine_depleted": "dopamine=0.05",
    }


REPLICATION_CONDITIONS = replication_conditions()
"""The replication's groups for the paper's protocol (3000, 3500 and 3750 control steps)."""

MEASURES = {
    # name: (kind, meaning, units, chance)
    "recall_first_trial_complete": (PROPORTION, "first recall trial complete (4 visits)", "1",
                                    None),
    "recall_first_trial_descending": (PROPORTION, "first recall trial in descending order "
                                      "7, 5, 3, 1", "1", None),
    "stalled": (PROPORTION, "stalled (60 s or more without progress while a light was lit)",
                "1", None),
    "pretraining_first_trial_descending": (PROPORTION, "first pre-training trial in "
                                           "descending order 7, 5, 3, 1", "1", None),
    "pretraining_first_visit_7": (PROPORTION, "first pre-training visit is the 7-arm", "1",
                                  0.25),
    **{
        f"{group}_{stage}": (MEAN, f"{meaning} ({stage})", "1", None)
        for group, meaning in (("clean_selection", "steps with a clean selection"),
                               ("closely_fought", "steps with a closely fought selection"))
        for stage in (*STAGES, "overall")
    },
    "place_cells": (MEAN, "place cells recruited", "cells", None),
    "value_places": (MEAN, "place cells associated with a reward value", "cells", None),
}  # fmt: skip
"""Each measure of the table: its kind (a proportion of rats or a mean over rats), meaning,
units (``"1"``: a fraction, shown in percent) and chance level (or None)."""


def _samples(ds: xr.Dataset) -> dict[str, xr.DataArray]:
    """Each measure over (condition, seed), from the study's per-run metrics."""
    out = {
        "recall_first_trial_complete": ds["recall_first_trial_visits"] == 4,
        "recall_first_trial_descending": ds["recall_descending"],
        "stalled": ds["stalled"],
        "pretraining_first_trial_descending": ds["pretraining_descending"],
        "pretraining_first_visit_7": ds["pretraining_order"].isel(visit=0, drop=True) == 7,
    }
    for name, (kind, *_) in MEASURES.items():
        if kind == MEAN:
            out[name] = ds[name]
    return out


def _needed() -> list[str]:
    """The study variables the measures are computed from."""
    base = ["recall_first_trial_visits", "recall_descending", "stalled",
            "pretraining_descending", "pretraining_order"]  # fmt: skip
    return base + [m for m, (kind, *_) in MEASURES.items() if kind == MEAN]


def replication_table(
    ds: xr.Dataset,
    control: str = "sham",
    *,
    confidence: float = 0.95,
    n_resamples: int = 9999,
    seed: int = 0,
) -> xr.Dataset:
    """The replication measures of a plus-maze study, per condition, with intervals.

    Parameters
    ----------
    ds : a plus-maze study Dataset (dims ``condition``, ``seed``; the metrics of
        :data:`~neurorat.experiments.plus_maze_records.METRICS` and ``pretraining_order``).
    control : the condition the others are compared with (default ``"sham"``).
    confidence, n_resamples, seed : interval level, bootstrap and permutation resamples, and
        the seed of the resampling (the table is reproducible).

    Returns
    -------
    xarray.Dataset, dims (``condition``, ``measure``), measures in :data:`MEASURES` order.
        ``n`` (rats with a finite value), ``count`` (rats with the property; NaN for a mean),
        ``value`` (the proportion or the mean), ``ci_low``, ``ci_high``; against ``control``
        (NaN in its own row): ``difference`` (value minus the control's), ``difference_low``,
        ``difference_high``, ``effect_size`` (Hedges' g), ``p_value`` (two-sided permutation
        test of the difference in means); ``p_chance`` (two-sided binomial test against the
        measure's ``chance`` level, NaN without one). Coordinates on ``measure``: ``kind``,
        ``meaning``, ``units``, ``chance``; on ``condition``: ``lesion`` when ``ds`` has it.

    Raises
    ------
    ValueError
        When ``ds`` lacks the dims, a metric or the control condition (before any computing).
    """
    for dim in ("condition", "seed"):
        if dim not in ds.dims:
            raise ValueError(f"a study Dataset has dims condition and seed; found {tuple(ds.dims)}")
    missing = [name for name in _needed() if name not in ds.data_vars]
    if missing:
        raise ValueError(
            f"the study lacks the plus-maze metrics {', '.join(missing)} (is it a plus-maze study?)"
        )
    conditions = [str(c) for c in ds["condition"].values]
    if control not in conditions:
        raise ValueError(unknown_name_message("control condition", control, conditions))
    samples = {name: v.transpose("condition", "seed").values.astype(float)
               for name, v in _samples(ds).items()}  # fmt: skip
    fields = ("n", "count", "value", "ci_low", "ci_high", "difference", "difference_low",
              "difference_high", "effect_size", "p_value", "p_chance")  # fmt: skip
    table = {f: np.full((len(conditions), len(MEASURES)), np.nan) for f in fields}
    c0 = conditions.index(control)
    options = {"confidence": confidence, "n_resamples": n_resamples, "seed": seed}
    for j, (name, (kind, _, _, chance)) in enumerate(MEASURES.items()):
        control_values = _finite(samples[name][c0])
        for i in range(len(conditions)):
            values = _finite(samples[name][i])
            row = _estimate(values, kind, chance, confidence, n_resamples, seed)
            if i != c0:
                row.update(_difference(values, control_values, kind, **options))
            for field, value in row.items():
                table[field][i, j] = value
    dims = ("condition", "measure")
    coords = {
        "condition": conditions,
        "measure": list(MEASURES),
        "kind": ("measure", [m[0] for m in MEASURES.values()]),
        "meaning": ("measure", [m[1] for m in MEASURES.values()]),
        "units": ("measure", [m[2] for m in MEASURES.values()]),
        "chance": ("measure", [np.nan if m[3] is None else m[3] for m in MEASURES.values()]),
    }
    if "lesion" in ds.coords:
        coords["lesion"] = ("condition", [str(x) for x in ds["lesion"].values])
    out = xr.Dataset({f: (dims, v) for f, v in table.items()}, coords=coords)
    out["n"] = out["n"].astype(int)
    out.attrs = {
        "control": control,
        "confidence": confidence,
        "n_resamples": n_resamples,
        "seed": seed,
        "proportion_ci": "Wilson score",
        "mean_ci": "BCa bootstrap",
        "difference_ci": "proportions: Newcombe hybrid score (method 10); means: BCa bootstrap",
        "test": "two-sided permutation test, difference in means",
        "physics": str(ds.attrs.get("physics", "")),
        "seeds": _seed_text(ds["seed"].values),
    }
    return out


def _finite(values: np.ndarray) -> np.ndarray:
    return values[np.isfinite(values)]


def _wilson(k: int, n: int, confidence: float) -> tuple[float, float]:
    if n == 0:
        return math.nan, math.nan
    ci = scipy.stats.binomtest(k, n).proportion_ci(confidence_level=confidence, method="wilson")
    return float(ci.low), float(ci.high)


def _estimate(values, kind, chance, confidence, n_resamples, seed) -> dict:
    """The value of one condition and measure, and its interval."""
    n = int(values.size)
    if kind == PROPORTION:
        k = int(values.sum())
        low, high = _wilson(k, n, confidence)
        p_chance = math.nan
        if chance is not None and n:
            p_chance = float(scipy.stats.binomtest(k, n, chance).pvalue)
        value = k / n if n else math.nan
        return {"n": n, "count": k, "value": value, "ci_low": low, "ci_high": high,
                "p_chance": p_chance}  # fmt: skip
    ci = bootstrap_ci(values, confidence=confidence, n_resamples=n_resamples, seed=seed)
    return {"n": n, "value": ci.mean, "ci_low": ci.ci_low, "ci_high": ci.ci_high}


def _difference(values, control, kind, *, confidence, n_resamples, seed) -> dict:
    """One condition against the control: the difference, its interval, g and p."""
    cmp = compare_to_control(values, control, seed=seed, n_resamples=n_resamples)
    if kind == PROPORTION:
        low, high = _newcombe(values, control, confidence)
    else:
        low, high = _bootstrap_difference(values, control, confidence, n_resamples, seed)
    return {"difference": cmp.mean_difference, "difference_low": low, "difference_high": high,
            "effect_size": cmp.hedges_g, "p_value": cmp.p_value}  # fmt: skip


def _newcombe(x, y, confidence) -> tuple[float, float]:
    """Newcombe's hybrid score interval of ``mean(x) - mean(y)`` for 0/1 samples."""
    if not (x.size and y.size):
        return math.nan, math.nan
    p1, p2 = x.mean(), y.mean()
    l1, u1 = _wilson(int(x.sum()), x.size, confidence)
    l2, u2 = _wilson(int(y.sum()), y.size, confidence)
    d = p1 - p2
    return float(d - math.hypot(p1 - l1, u2 - p2)), float(d + math.hypot(u1 - p1, p2 - l2))


def _bootstrap_difference(x, y, confidence, n_resamples, seed) -> tuple[float, float]:
    """BCa bootstrap interval of ``mean(x) - mean(y)`` (percentile where BCa is undefined)."""
    if x.size < 2 or y.size < 2:
        return math.nan, math.nan
    if np.ptp(x) == 0 and np.ptp(y) == 0:
        d = float(x[0] - y[0])
        return d, d
    for method in ("BCa", "percentile"):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            res = scipy.stats.bootstrap(
                (x, y), _mean_difference, vectorized=True, confidence_level=confidence,
                n_resamples=n_resamples, method=method, rng=np.random.default_rng(seed),
            )  # fmt: skip
        low, high = res.confidence_interval
        if np.isfinite(low) and np.isfinite(high):
            break
    return float(low), float(high)


def _seed_text(seeds) -> str:
    seeds = [int(s) for s in seeds]
    if seeds and seeds == list(range(seeds[0], seeds[0] + len(seeds))):
        return f"{seeds[0]}-{seeds[-1]}" if len(seeds) > 1 else str(seeds[0])
    return ",".join(map(str, seeds))


# ---------------------------------------------------------------------------------- output
def _percent(table: xr.Dataset, measure: str) -> bool:
    return str(table["units"].sel(measure=measure).item()) == "1"


def _number(value: float, percent: bool, signed: bool = False) -> str:
    if not math.isfinite(value):
        return "n/a"
    sign = "+" if signed else ""
    return f"{100 * value:{sign}.1f}" if percent else f"{value:{sign}.3g}"


def _cell(value, low, high, percent, signed=False) -> str:
    unit = ("pp" if signed else "%") if percent else ""
    text = _number(value, percent, signed) + unit
    if math.isfinite(low) and math.isfinite(high):
        text += f" [{_number(low, percent, signed)}, {_number(high, percent, signed)}]"
    return text


def format_replication(table: xr.Dataset) -> str:
    """The table of :func:`replication_table` as Markdown: one row per measure, one column per
    condition, each cell ``value [low, high]`` (fractions in percent) and the number of rats
    ``n`` in the header (and in a cell whose ``n`` differs); then, when there are lesion
    conditions, their differences from the control (``pp``: percentage points) with the
    permutation test's p-value."""
    conditions = [str(c) for c in table["condition"].values]
    control = table.attrs["control"]
    conf = f"{table.attrs.get('confidence', 0.95):.0%}"
    n_rats = {c: int(table["n"].sel(condition=c).max()) for c in conditions}
    where = ", ".join(x for x in (f"{table.attrs.get('physics')} physics",
                                  f"seeds {table.attrs.get('seeds')}") if x)  # fmt: skip
    lines = [
        f"Replication measures ({where}): value [{conf} CI]; proportions of rats with Wilson "
        "intervals, means over rats with BCa bootstrap intervals.",
        "",
        "| measure | " + " | ".join(f"{c} (n={n_rats[c]})" for c in conditions) + " |",
        "|---|" + "---|" * len(conditions),
    ]
    for measure in table["measure"].values:
        percent = _percent(table, measure)
        cells = []
        for c in conditions:
            r = table.sel(condition=c, measure=measure)
            cell = _cell(float(r.value), float(r.ci_low), float(r.ci_high), percent)
            if int(r.n) != n_rats[c]:
                cell += f" (n={int(r.n)})"
            cells.append(cell)
        lines.append(f"| {measure} | " + " | ".join(cells) + " |")
    lesions = [c for c in conditions if c != control]
    if lesions:
        lines += [
            "",
            f"Difference from {control}: condition minus {control} [{conf} CI] (pp: "
            "percentage points; proportions with Newcombe's interval, means with a BCa "
            "bootstrap); p: two-sided permutation test.",
            "",
            "| measure | " + " | ".join(lesions) + " |",
            "|---|" + "---|" * len(lesions),
        ]
        for measure in table["measure"].values:
            percent = _percent(table, measure)
            cells = []
            for c in lesions:
                r = table.sel(condition=c, measure=measure)
                cell = _cell(float(r.difference), float(r.difference_low),
                             float(r.difference_high), percent, signed=True)  # fmt: skip
                if math.isfinite(float(r.p_value)):
                    cell += f" p={float(r.p_value):.2g}"
                cells.append(cell)
            lines.append(f"| {measure} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def _json_number(value):
    value = float(value)
    return value if math.isfinite(value) else None


def replication_dict(table: xr.Dataset) -> dict:
    """The table of :func:`replication_table` as a JSON-able dict (NaN as ``null``)::

    {"control", "confidence", "physics", "seeds", "intervals": {...},
     "measures": {measure: {"kind", "meaning", "units", "chance"}},
     "conditions": {condition: {"lesion", "measures": {measure: {"n", "value", "ci",
         "count" (proportions), "p_chance" (with a chance level), "difference": {"value",
         "ci", "effect_size", "p_value"} (not for the control)}}}}}
    """
    control = table.attrs["control"]
    measures = {}
    for m in table["measure"].values:
        r = table.sel(measure=m)
        measures[str(m)] = {"kind": str(r.kind.item()), "meaning": str(r.meaning.item()),
                            "units": str(r.units.item()),
                            "chance": _json_number(r.chance.item())}  # fmt: skip
    conditions = {}
    for c in table["condition"].values:
        entry = {"lesion": str(table["lesion"].sel(condition=c).item())} if (
            "lesion" in table.coords) else {}  # fmt: skip
        values = {}
        for m in table["measure"].values:
            r = table.sel(condition=c, measure=m)
            item = {"n": int(r.n), "value": _json_number(r.value),
                    "ci": [_json_number(r.ci_low), _json_number(r.ci_high)]}  # fmt: skip
            if measures[str(m)]["kind"] == PROPORTION:
                item["count"] = int(r["count"])
            if measures[str(m)]["chance"] is not None:
                item["p_chance"] = _json_number(r.p_chance)
            if str(c) != control:
                item["difference"] = {
                    "value": _json_number(r.difference),
                    "ci": [_json_number(r.difference_low), _json_number(r.difference_high)],
                    "effect_size": _json_number(r.effect_size),
                    "p_value": _json_number(r.p_value),
                }
            values[str(m)] = item
        entry["measures"] = values
        conditions[str(c)] = entry
    keys = ("control", "confidence", "physics", "seeds")
    intervals = {k: table.attrs[k] for k in ("proportion_ci", "mean_ci", "difference_ci", "test")}
    return {**{k: table.attrs.get(k) for k in keys}, "intervals": intervals,
            "measures": measures, "conditions": conditions}  # fmt: skip
