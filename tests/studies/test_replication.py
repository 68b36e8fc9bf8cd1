"""The replication table on a small study Dataset built by hand, checked another way."""

from __future__ import annotations

import json

import numpy as np
import pytest
import scipy.stats
import xarray as xr

from neurorat.experiments.plus_maze.experiment import PlusMazeProtocol
from neurorat.lesion import Lesion
from neurorat.models.rat.brain import BrainConfig, brain_condition
from neurorat.studies.replication import (
    MEAN,
    MEASURES,
    REPLICATION_CONDITIONS,
    format_replication,
    replication_conditions,
    replication_dict,
    replication_table,
)

RESAMPLES = 999
N = 12
CONDITIONS = ["sham", "amygdala"]


def study(n=N, conditions=CONDITIONS, **overrides) -> xr.Dataset:
    """A study of ``n`` rats per condition, its metrics random but fixed, some overridden."""
    rng = np.random.default_rng(5)
    shape = (len(conditions), n)
    data = {
        "recall_first_trial_visits": rng.integers(0, 5, shape),
        "recall_descending": rng.integers(0, 2, shape),
        "stalled": rng.integers(0, 2, shape),
        "pretraining_descending": rng.integers(0, 2, shape),
    }
    for name, (kind, *_) in MEASURES.items():
        if kind == MEAN:
            data[name] = rng.random(shape) * (40 if name in ("place_cells", "value_places") else 1)
    data.update(overrides)
    variables = {k: (("condition", "seed"), np.asarray(v)) for k, v in data.items()}
    variables["pretraining_order"] = (("condition", "seed", "visit"), PRE_ORDER[:, :n] if (
        n == N) else rng.choice([1, 3, 5, 7], (*shape, 4)))  # fmt: skip
    coords = {"condition": conditions, "seed": np.arange(1000, 1000 + n),
              "visit": [1, 2, 3, 4], "lesion": ("condition", list(conditions))}  # fmt: skip
    return xr.Dataset(variables, coords=coords, attrs={"physics": "kinematic"})


PRE_ORDER = np.random.default_rng(6).choice([1, 3, 5, 7], (2, N, 4))
PRE_ORDER[0, :, 0] = [7, 7, 7, 1, 1, 1, 3, 3, 3, 5, 5, 5]  # 3 of 12 sham rats start at the 7-arm
PATTERN = {
    # sham completes 9 first recall trials of 12 and amygdala 3
    "recall_first_trial_visits": [[4] * 9 + [2] * 3, [4] * 3 + [1] * 9],
    "recall_descending": [[1] * 6 + [0] * 6, [0] * 12],
    "stalled": [[0] * 12, [1] * 5 + [0] * 7],
}


@pytest.fixture(scope="module")
def table():
    return replication_table(study(**PATTERN), n_resamples=RESAMPLES)


def wilson(k, n):
    """The 95% Wilson score interval from its closed form."""
    z = scipy.stats.norm.ppf(0.975)
    p = k / n
    centre = (p + z**2 / (2 * n)) / (1 + z**2 / n)
    half = z / (1 + z**2 / n) * np.sqrt(p * (1 - p) / n + z**2 / (4 * n**2))
    return centre - half, centre + half


def test_proportions_and_their_wilson_intervals(table):
    complete = table.sel(measure="recall_first_trial_complete")
    assert complete["count"].values.tolist() == [9, 3]
    assert complete["n"].values.tolist() == [N, N]
    np.testing.assert_allclose(complete.value, [9 / 12, 3 / 12])
    for i, k in enumerate((9, 3)):
        np.testing.assert_allclose([complete.ci_low[i], complete.ci_high[i]], wilson(k, N))
    stalled = table.sel(measure="stalled", condition="sham")
    assert float(stalled.value) == 0 and float(stalled.ci_low) == 0  # 0/n: [0, 0.24]
    np.testing.assert_allclose(float(stalled.ci_high), wilson(0, N)[1])
    first7 = table.sel(measure="pretraining_first_visit_7", condition="sham")
    assert float(first7.value) == 0.25 and float(first7.chance) == 0.25
    assert float(first7.p_chance) == pytest.approx(1.0)  # 3 of 12 is exactly chance
    assert np.isnan(table.sel(measure="stalled").p_chance).all()  # no chance level


def test_means_and_their_bootstrap_intervals(table):
    ds = study(**PATTERN)
    for name in ("clean_selection_recall", "closely_fought_pretraining", "place_cells"):
        values = ds[name].sel(condition="amygdala").values
        row = table.sel(measure=name, condition="amygdala")
        assert float(row.value) == pytest.approx(values.mean())
        direct = scipy.stats.bootstrap(
            (values,), np.mean, n_resamples=RESAMPLES, method="BCa", rng=np.random.default_rng(0)
        ).confidence_interval
        np.testing.assert_allclose([row.ci_low, row.ci_high], direct)
        assert np.isnan(float(row["count"]))


def test_differences_from_sham(table):
    sham = table.sel(condition="sham")
    assert np.isnan(sham.difference).all() and np.isnan(sham.p_value).all()
    complete = table.sel(measure="recall_first_trial_complete", condition="amygdala")
    assert float(complete.difference) == pytest.approx(3 / 12 - 9 / 12)
    assert float(complete.difference_low) < -0.5 < float(complete.difference_high) < 0
    # with equal groups, the permutation test of 0/1 samples is Fisher's exact test, two-sided
    # (here drawn from 999 permutations: within four standard errors of the exact p)
    fisher = scipy.stats.fisher_exact([[3, 9], [9, 3]]).pvalue
    assert float(complete.p_value) == pytest.approx(fisher, abs=0.025)

    ds = study(**PATTERN)
    x = ds["place_cells"].sel(condition="amygdala").values
    y = ds["place_cells"].sel(condition="sham").values
    row = table.sel(measure="place_cells", condition="amygdala")
    assert float(row.difference) == pytest.approx(x.mean() - y.mean())
    pooled = np.sqrt((x.var(ddof=1) + y.var(ddof=1)) / 2)  # equal group sizes
    g = (x.mean() - y.mean()) / pooled * (1 - 3 / (4 * 2 * N - 9))
    assert float(row.effect_size) == pytest.approx(g)
    direct = scipy.stats.bootstrap(
        (x, y), lambda a, b, axis: a.mean(axis) - b.mean(axis), vectorized=True,
        n_resamples=RESAMPLES, method="BCa", rng=np.random.default_rng(0),
    ).confidence_interval  # fmt: skip
    np.testing.assert_allclose([row.difference_low, row.difference_high], direct)


def test_newcombe_interval_matches_the_published_example():
    # Newcombe 1998 (Stat. Med. 17:873), Table II: 56/70 - 48/80, method 10: 0.0524 to 0.3339;
    # the group of 70 is padded to 80 with NaN (a missing value is dropped, not counted)
    descending = [[1] * 56 + [0] * 14 + [np.nan] * 10, [1] * 48 + [0] * 32]
    ds = study(80, ["amygdala", "sham"], recall_descending=descending)
    row = replication_table(ds, n_resamples=RESAMPLES).sel(
        measure="recall_first_trial_descending", condition="amygdala"
    )
    assert int(row.n) == 70 and int(row["count"]) == 56
    assert float(row.difference) == pytest.approx(0.2)
    np.testing.assert_allclose([row.difference_low, row.difference_high], [0.0524, 0.3339],
                               atol=5e-5)  # fmt: skip


def test_markdown_and_json_forms(table):
    text = format_replication(table)
    assert "| measure | paper | sham (n=12) | amygdala (n=12) |" in text
    assert "| recall_first_trial_complete | — | 75.0% [" in text  # the paper gives no figure
    assert "| occluded_indecision_overall | 4.2% (78 of 1841) | " in text
    assert "Difference from sham" in text and "| measure | amygdala |" in text
    assert "-50.0pp [" in text  # 25% - 75%
    record = replication_dict(table)
    json.dumps(record, allow_nan=False)  # NaN is written as null
    amy = record["conditions"]["amygdala"]
    assert amy["lesion"] == "amygdala"
    assert amy["measures"]["recall_first_trial_complete"]["count"] == 3
    assert amy["measures"]["stalled"]["difference"]["value"] == pytest.approx(5 / 12)
    assert "difference" not in record["conditions"]["sham"]["measures"]["stalled"]
    assert record["measures"]["pretraining_first_visit_7"]["chance"] == 0.25
    assert record["measures"]["clean_selection_recall"]["paper"].startswith("98.3%")
    assert "paper" not in record["measures"]["stalled"]
    sham_only = replication_table(study(**PATTERN).sel(condition=["sham"]), n_resamples=RESAMPLES)
    assert "Difference from" not in format_replication(sham_only)


def test_bad_study_is_refused_before_computing():
    with pytest.raises(ValueError, match="lacks the plus-maze metrics stalled"):
        replication_table(study().drop_vars("stalled"))
    with pytest.raises(ValueError, match="did you mean 'sham'"):
        replication_table(study(), control="shm")


def test_every_condition_resolves_against_the_brain():
    config = BrainConfig()
    for protocol in (PlusMazeProtocol(), PlusMazeProtocol(20, 20, 20)):
        groups = replication_conditions(protocol.pretraining, protocol.training)
        assert list(groups) == list(REPLICATION_CONDITIONS)
        for name, spec in groups.items():
            condition = brain_condition(spec, config, steps=protocol.total, what=name)
            acts = bool(condition.terms or condition.settings)
            assert acts == (name != "sham"), name


@pytest.mark.parametrize("protocol", [PlusMazeProtocol(), PlusMazeProtocol(20, 30, 40)])
def test_no_training_learning_window_is_exactly_the_training_stage(protocol):
    spec = replication_conditions(protocol.pretraining, protocol.training)["no_training_learning"]
    (term,) = Lesion.parse(spec).terms
    assert term.learning and term.target == "place_cells->amygdala"
    dt = BrainConfig().control_dt
    start, stop = term.window_seconds(dt)
    steps = np.arange(protocol.total)
    times = (steps + 1).astype(np.float32) * np.float32(dt)  # control step i acts at (i + 1) dt
    inside = (times >= np.float32(start)) & (times < np.float32(stop))
    np.testing.assert_array_equal(inside, protocol.stage_of(steps) == 1)


def test_the_replication_api_loads_lazily_from_neurorat_studies(table):
    # importing neurorat.studies does not load the replication module; its names, loaded on
    # first use, compute the same table and conditions as the module's own
    import subprocess
    import sys

    probe = "import sys, neurorat.studies; print('neurorat.studies.replication' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"
    import neurorat.studies as studies

    again = studies.replication_table(study(**PATTERN), n_resamples=RESAMPLES)
    for field in ("value", "ci_low", "ci_high", "difference", "p_value"):
        np.testing.assert_allclose(again[field].values, table[field].values, equal_nan=True)
    assert studies.REPLICATION_CONDITIONS == replication_conditions()
    with pytest.raises(AttributeError, match="no attribute 'replicate_table'"):
        studies.replicate_table  # noqa: B018


def test_the_papers_figures_are_its_fractions_and_come_first():
    from neurorat.experiments.plus_maze.metrics import PAPER, PAPER_FRACTIONS
    from neurorat.studies.replication import PAPER_FIGURES, SELECTION_GROUPS

    for measure, text in PAPER_FIGURES.items():
        assert measure in MEASURES, measure
        group, stage = measure.rsplit("_", 1)
        printed = float(text.split("%")[0]) / 100
        assert printed == pytest.approx(PAPER_FRACTIONS[group][stage], abs=5e-4), measure
    # the figures the paper prints (sec. 5) are the counts it gives, to its rounding
    for group in ("clean_selection", "closely_fought"):
        for stage, value in PAPER[group].items():
            assert PAPER_FRACTIONS[group][stage] == pytest.approx(value, abs=0.005)
    # the paper's definitions come before the motor's (labelled) in the table
    order = list(MEASURES)
    groups = list(SELECTION_GROUPS)
    assert groups.index("clean_selection_motor") > groups.index("occluded_dorsal_control")
    assert order.index("clean_selection_overall") < order.index("clean_selection_motor_pretraining")
