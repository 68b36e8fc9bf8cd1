"""What a fit measures of a candidate: statistics over its rats, by name.

A measure is computed from the per-run metrics of a plus-maze study
(:data:`~neurorat.experiments.plus_maze.records.METRICS`) of one candidate's rats, which may be
in several groups: the intact rats (``sham``) and, where a measure needs them, lesioned rats
with the same parameters (``amygdala``, ``hippocampus``, ``place_value``). A measure's name is

* a per-run metric of the study (``clean_selection_recall``, ``closely_fought_pretraining``,
  ``occluded_indecision_overall``, ``stalled``, ...): its mean over the rats (NaN-free runs);
* one of the named measures of :data:`MEASURES` (proportions of rats, differences, ratios);

either followed by ``@GROUP`` for another group than ``sham``
(``recall_first_trial_descending@amygdala``). Every measure but the cross-group ones reads one
group; :func:`groups_of` says which groups a set of measures needs, so that the fit runs only
those.

Means over rats of per-rat fractions of control steps equal the pooled fractions where every
rat has the same number of steps in a stage (the selection statistics); the occlusion fractions
are means of each rat's fraction, as in the replication table (``docs/replication.md``).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Mapping

import numpy as np

from neurorat._core.names import unknown_name_message
from neurorat.errors import FitError
from neurorat.experiments.plus_maze.records import METRICS

GROUPS = {
    "sham": "sham",
    "amygdala": "amygdala",
    "hippocampus": "place_cells",
    "place_value": "place_cells->amygdala",
}
"""The groups a measure may read: name -> the lesion its rats carry (besides the candidate's
parameters). The names are those of the replication table (``neurorat replicate``)."""

CONTROL = "sham"

Samples = Mapping[str, Mapping[str, np.ndarray]]
"""group -> metric -> values over the group's rats."""


def _mean(values: np.ndarray) -> float:
    values = np.asarray(values, float)
    values = values[np.isfinite(values)]
    return float(values.mean()) if values.size else math.nan


def _ratio(a: float, b: float) -> float:
    """``a / b`` of two non-negative means; ``inf`` when only ``b`` is zero, NaN when both."""
    if not (math.isfinite(a) and math.isfinite(b)):
        return math.nan
    if b == 0:
        return math.nan if a == 0 else math.inf
    return a / b


@dataclasses.dataclass(frozen=True)
class Measure:
    """A named statistic: ``compute(samples, group)`` -> a float; ``groups``: the groups it reads
    besides ``group`` (the cross-group ones); ``meaning`` and ``units`` (``"1"``: a fraction)."""

    name: str
    meaning: str
    compute: Callable[[Samples, str], float]
    units: str = "1"
    cross_group: tuple[str, ...] = ()
    metrics: tuple[str, ...] = ()


def _proportion(metric: str, test: Callable[[np.ndarray], np.ndarray]):
    def compute(samples: Samples, group: str) -> float:
        values = np.asarray(samples[group][metric], float)
        return float(np.mean(test(values))) if values.size else math.nan

    return compute


def _difference(a: str, b: str):
    def compute(samples: Samples, group: str) -> float:
        return _mean(samples[group][a]) - _mean(samples[group][b])

    return compute


def _within_ratio(a: str, b: str):
    def compute(samples: Samples, group: str) -> float:
        return _ratio(_mean(samples[group][a]), _mean(samples[group][b]))

    return compute


def _across_ratio(metric: str, other: str):
    def compute(samples: Samples, group: str) -> float:
        return _ratio(_mean(samples[group][metric]), _mean(samples[other][metric]))

    return compute


MEASURES = {
    m.name: m
    for m in (
        Measure(
            "recall_first_trial_complete",
            "fraction of rats whose first recall trial reached all four arms",
            _proportion("recall_first_trial_visits", lambda v: v == 4),
            metrics=("recall_first_trial_visits",),
        ),
        Measure(
            "recall_first_trial_descending",
            "fraction of rats whose first recall trial visited 7, 5, 3, 1",
            _proportion("recall_descending", lambda v: v == 1),
            metrics=("recall_descending",),
        ),
        Measure(
            "stalled_rats",
            "fraction of rats that stalled (60 s or more without progress while a light was lit)",
            _proportion("stalled", lambda v: v == 1),
            metrics=("stalled",),
        ),
        Measure(
            "clean_selection_gain",
            "clean selection in recall minus in pre-training (the paper's definitions)",
            _difference("clean_selection_recall", "clean_selection_pretraining"),
            metrics=("clean_selection_recall", "clean_selection_pretraining"),
        ),
        Measure(
            "indecision_ratio",
            "indecision in recall over indecision in pre-training (means over rats)",
            _within_ratio("indecision_recall", "indecision_pretraining"),
            units="ratio",
            metrics=("indecision_recall", "indecision_pretraining"),
        ),
        Measure(
            "closely_fought_fall",
            "closely fought decisions in pre-training minus in recall",
            _difference("closely_fought_pretraining", "closely_fought_recall"),
            metrics=("closely_fought_pretraining", "closely_fought_recall"),
        ),
        Measure(
            "amygdala_indecision_ratio",
            "recall indecision of the rats over that of amygdala-lesioned rats with the same "
            "parameters (means over rats)",
            _across_ratio("indecision_recall", "amygdala"),
            units="ratio",
            cross_group=("amygdala",),
            metrics=("indecision_recall",),
        ),
    )
}
"""The named measures besides the plain means of a metric."""

STANDARD = (
    "clean_selection_pretraining",
    "clean_selection_training",
    "clean_selection_recall",
    "indecision_pretraining",
    "indecision_recall",
    "closely_fought_pretraining",
    "closely_fought_recall",
    "landmark_occluded_overall",
    "occluded_indecision_overall",
    "occluded_dorsal_control_overall",
    "clean_selection_motor_pretraining",
    "clean_selection_motor_recall",
    "recall_first_trial_complete",
    "recall_first_trial_descending",
    "stalled_rats",
    "place_cells",
    "value_places",
)
"""Measures every fit records of every candidate, besides its targets' (``fit.nc``)."""


def _metric_names() -> list[str]:
    return list(METRICS.names())


def parse(name: str) -> tuple[str, str]:
    """``"measure@group"`` -> ``(measure, group)`` (group ``sham`` when not given), checked:
    an unknown measure or group names the nearest valid one (:class:`~neurorat.errors.FitError`)."""
    if not isinstance(name, str) or not name.strip():
        raise FitError(f"a measure is a name such as 'clean_selection_recall', got {name!r}")
    base, sep, group = name.strip().partition("@")
    base, group = base.strip(), (group.strip() if sep else CONTROL)
    known = [*MEASURES, *_metric_names()]
    if base not in known:
        raise FitError(unknown_name_message("measure", base, known))
    if group not in GROUPS:
        raise FitError(f"measure {name!r}: " + unknown_name_message("group", group, GROUPS))
    measure = MEASURES.get(base)
    if measure is not None and measure.cross_group and sep:
        raise FitError(
            f"measure {base!r} compares groups itself ({CONTROL} against "
            f"{', '.join(measure.cross_group)}); it takes no '@{group}'"
        )
    return base, group


def groups_of(names) -> list[str]:
    """The groups the measures ``names`` read, ``sham`` first, in :data:`GROUPS` order."""
    needed = {CONTROL}
    for name in names:
        base, group = parse(name)
        needed.add(group)
        measure = MEASURES.get(base)
        if measure is not None:
            needed.update(measure.cross_group)
    return [g for g in GROUPS if g in needed]


def metrics_of(names) -> list[str]:
    """The per-run metrics the measures ``names`` read."""
    out = []
    for name in names:
        base, _ = parse(name)
        measure = MEASURES.get(base)
        for metric in measure.metrics if measure is not None else (base,):
            if metric not in out:
                out.append(metric)
    return out


def compute(name: str, samples: Samples) -> float:
    """The measure ``name`` of one candidate from its rats' metrics ``samples``
    (group -> metric -> values over rats)."""
    base, group = parse(name)
    measure = MEASURES.get(base)
    if measure is None:
        return _mean(samples[group][base])
    return float(measure.compute(samples, group))


def meaning(name: str) -> tuple[str, str]:
    """``(meaning, units)`` of a measure, for outputs and plots."""
    base, group = parse(name)
    measure = MEASURES.get(base)
    if measure is not None:
        text, units = measure.meaning, measure.units
    else:
        doc = {v.name: v for v in METRICS.variables}[base]
        text, units = f"{doc.meaning}, mean over rats", doc.units
    if group != CONTROL:
        text += f" ({group}-lesioned rats)"
    return text, units
