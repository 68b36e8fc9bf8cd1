"""The paper's selection signature on unseen rats, before and after a fit: every target of
issue-level goal (docs/fit.md, the paper's targets) with its 95% confidence interval, from the
study.nc of ``neurorat replicate`` runs (the paper's read-out definitions throughout).

    python docs/scripts/fit_signature.py before=out/rep-default/study.nc \\
        after=out/rep-fitted/study.nc > table.md

Intervals: Wilson for proportions of rats; BCa bootstrap (9999 resamples, seed 0) for means
over rats and for a stage's change within rats (paired); percentile bootstrap for ratios of
means (the recall / pre-training indecision within rats, resampled in pairs; sham / amygdala
recall indecision, the two groups resampled independently).
"""

from __future__ import annotations

import sys

import numpy as np
import scipy.stats

from neurorat.recordings.netcdf import load

RESAMPLES = 9999
LESIONED = {"amygdala": "amygdala", "hippocampus": "hippocampus", "place_value": "place_value"}


def _finite(x):
    x = np.asarray(x, float)
    return x[np.isfinite(x)]


def mean_ci(x):
    x = _finite(x)
    if np.ptp(x) == 0:
        return float(x.mean()), float(x.mean()), float(x.mean())
    r = scipy.stats.bootstrap((x,), np.mean, n_resamples=RESAMPLES, method="BCa",
                              random_state=np.random.default_rng(0))  # fmt: skip
    return float(x.mean()), float(r.confidence_interval.low), float(r.confidence_interval.high)


def wilson(flags):
    flags = np.asarray(flags, bool)
    k, n = int(flags.sum()), flags.size
    ci = scipy.stats.binomtest(k, n).proportion_ci(method="wilson")
    return k / n, float(ci.low), float(ci.high)


def paired_ratio(a, b):
    """mean(a) / mean(b) over the same rats, percentile bootstrap of the rats."""
    keep = np.isfinite(a) & np.isfinite(b)
    a, b = np.asarray(a, float)[keep], np.asarray(b, float)[keep]
    r = scipy.stats.bootstrap((a, b), lambda x, y, axis=-1: x.mean(axis) / y.mean(axis),
                              paired=True, vectorized=True, n_resamples=RESAMPLES,
                              method="percentile", random_state=np.random.default_rng(0))  # fmt: skip
    return a.mean() / b.mean(), float(r.confidence_interval.low), float(r.confidence_interval.high)


def group_ratio(a, b):
    """mean(a) / mean(b) of two groups of rats, each resampled independently."""
    a, b = _finite(a), _finite(b)
    r = scipy.stats.bootstrap((a, b), lambda x, y, axis=-1: x.mean(axis) / y.mean(axis),
                              vectorized=True, n_resamples=RESAMPLES, method="percentile",
                              random_state=np.random.default_rng(0))  # fmt: skip
    return a.mean() / b.mean(), float(r.confidence_interval.low), float(r.confidence_interval.high)


def signature(path) -> dict[str, tuple]:
    """Each row's (value, low, high, units) from one replication study."""
    ds = load(path)
    conditions = [str(c) for c in ds.condition.values]

    def v(name, condition="sham"):
        return np.asarray(ds[name].sel(condition=condition).values, float)

    rows = {
        "clean selection, pre-training": (*mean_ci(v("clean_selection_pretraining")), "%"),
        "clean selection, recall": (*mean_ci(v("clean_selection_recall")), "%"),
        "clean selection, recall - pre-training (paired)": (
            *mean_ci(v("clean_selection_recall") - v("clean_selection_pretraining")), "pp"),
        "indecision, recall / pre-training": (
            *paired_ratio(v("indecision_recall"), v("indecision_pretraining")), "x"),
        "closely fought, pre-training": (*mean_ci(v("closely_fought_pretraining")), "%"),
        "closely fought, recall": (*mean_ci(v("closely_fought_recall")), "%"),
        "closely fought, pre-training - recall (paired)": (
            *mean_ci(v("closely_fought_pretraining") - v("closely_fought_recall")), "pp"),
        "steps with a landmark occluded": (*mean_ci(v("landmark_occluded_overall")), "%"),
        "of them with indecision": (*mean_ci(v("occluded_indecision_overall")), "%"),
        "of them under dorsal control": (*mean_ci(v("occluded_dorsal_control_overall")), "%"),
        "first recall trial complete": (*wilson(v("recall_first_trial_visits") == 4), "%"),
        "first recall trial descending": (*wilson(v("recall_descending") == 1), "%"),
        "stalled rats": (*wilson(v("stalled") == 1), "%"),
        "clean selection, recall (motor threshold, labelled)": (
            *mean_ci(v("clean_selection_motor_recall")), "%"),
    }  # fmt: skip
    if "amygdala" in conditions:
        rows["recall indecision, sham / amygdala-lesioned"] = (
            *group_ratio(v("indecision_recall"), v("indecision_recall", "amygdala")), "x")  # fmt: skip
    for name, condition in LESIONED.items():
        if condition in conditions:
            rows[f"first recall trial descending, {name} lesion"] = (
                *wilson(v("recall_descending", condition) == 1), "%")  # fmt: skip
    rows["rats (sham)"] = (float(ds.sizes["seed"]), np.nan, np.nan, "n")
    return rows


PAPER = {
    "clean selection, pre-training": "94.5% (target within 5 pp)",
    "clean selection, recall": "98.3% (within 5 pp)",
    "clean selection, recall - pre-training (paired)": "+3.8 pp (CI excludes 0)",
    "indecision, recall / pre-training": "0.30 (at most 0.5)",
    "closely fought, pre-training": "37% (within 10 pp)",
    "closely fought, recall": "22% (within 10 pp)",
    "closely fought, pre-training - recall (paired)": "+15 pp (falling)",
    "steps with a landmark occluded": "18.0%",
    "of them with indecision": "4.2% (at most 10%)",
    "of them under dorsal control": "27.1%",
    "first recall trial complete": "at least 97%",
    "first recall trial descending": "at least 90% (kinematic)",
    "stalled rats": "at most 2%",
    "clean selection, recall (motor threshold, labelled)": "-",
    "recall indecision, sham / amygdala-lesioned": "below 0.5 (CI below 1)",
    "first recall trial descending, amygdala lesion": "near the floor",
    "first recall trial descending, hippocampus lesion": "near the floor",
    "first recall trial descending, place_value lesion": "near the floor",
    "rats (sham)": "-",
}


def _text(value, low, high, units) -> str:
    if units == "n":
        return f"{value:.0f}"
    scale, suffix = {"%": (100, "%"), "pp": (100, " pp"), "x": (1, "")}[units]
    digits = 2 if units == "x" else 1
    sign = "+" if units == "pp" and value > 0 else ""
    return (f"{sign}{value * scale:.{digits}f}{suffix} "
            f"[{low * scale:.{digits}f}, {high * scale:.{digits}f}]")  # fmt: skip


def table(studies: dict[str, str]) -> str:
    """The Markdown table of the named studies' signatures beside the paper's."""
    computed = {name: signature(path) for name, path in studies.items()}
    lines = ["| sham rats unless named | the paper | " + " | ".join(computed) + " |",
             "|---|---|" + "---|" * len(computed)]  # fmt: skip
    for row, paper in PAPER.items():
        cells = [_text(*c[row]) if row in c else "-" for c in computed.values()]
        lines.append(f"| {row} | {paper} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


if __name__ == "__main__":
    pairs = dict(arg.split("=", 1) for arg in sys.argv[1:])
    if not pairs:
        raise SystemExit(__doc__)
    sys.stdout.write(table(pairs))
