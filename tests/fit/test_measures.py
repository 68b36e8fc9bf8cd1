"""A candidate's measures from its rats' per-run metrics, against hand-computed values."""

from __future__ import annotations

import math

import numpy as np
import pytest

from neurorat.errors import FitError
from neurorat.fit import measures


def samples():
    return {
        "sham": {
            "indecision_recall": np.array([0.02, 0.04, np.nan]),
            "indecision_pretraining": np.array([0.06, 0.10, 0.08]),
            "clean_selection_recall": np.array([0.98, 0.96, 0.97]),
            "clean_selection_pretraining": np.array([0.94, 0.90, 0.92]),
            "recall_first_trial_visits": np.array([4, 4, 3]),
            "recall_descending": np.array([1, 0, 1]),
            "stalled": np.array([0, 0, 1]),
        },
        "amygdala": {
            "indecision_recall": np.array([0.09, 0.03, 0.06]),
            "recall_descending": np.array([0, 0, 1]),
        },
    }


@pytest.mark.parametrize(
    ("name", "value"),
    [
        ("indecision_recall", 0.03),  # NaN runs are left out of a mean
        ("clean_selection_gain", 0.97 - 0.92),
        ("indecision_ratio", 0.03 / 0.08),
        ("amygdala_indecision_ratio", 0.03 / 0.06),
        ("recall_first_trial_complete", 2 / 3),
        ("recall_first_trial_descending", 2 / 3),
        ("recall_first_trial_descending@amygdala", 1 / 3),
        ("stalled_rats", 1 / 3),
        ("indecision_recall@amygdala", 0.06),
    ],
)
def test_measures_by_hand(name, value):
    assert measures.compute(name, samples()) == pytest.approx(value)


def test_ratios_of_zero():
    s = {"sham": {"indecision_recall": np.zeros(2), "indecision_pretraining": np.zeros(2)}}
    assert math.isnan(measures.compute("indecision_ratio", s))
    s["sham"]["indecision_recall"] = np.ones(2)
    assert measures.compute("indecision_ratio", s) == math.inf


def test_groups_and_metrics_a_set_of_measures_needs():
    names = ["clean_selection_recall", "amygdala_indecision_ratio", "stalled_rats@hippocampus"]
    assert measures.groups_of(names) == ["sham", "amygdala", "hippocampus"]
    assert measures.metrics_of(names) == ["clean_selection_recall", "indecision_recall", "stalled"]
    for name in measures.STANDARD:
        measures.parse(name)  # every standard measure is known
        assert measures.meaning(name)[0]


def test_unknown_measure_suggests_the_nearest():
    with pytest.raises(FitError, match="did you mean 'stalled_rats'"):
        measures.parse("staled_rats")
