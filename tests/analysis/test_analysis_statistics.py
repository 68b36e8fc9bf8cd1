"""Bootstrap intervals, effect sizes and tests on synthetic data with known answers."""

import csv
import math

import numpy as np
import pytest
import xarray as xr

from neurorat.analysis import (
    bootstrap_ci,
    compare_to_control,
    format_summary,
    summarize_groups,
    summary_to_csv,
)


def test_known_large_difference():
    rng = np.random.default_rng(0)
    control = rng.normal(0.0, 1.0, 20)
    lesion = rng.normal(3.0, 1.0, 20)
    for sample, true in ((control, 0.0), (lesion, 3.0)):
        ci = bootstrap_ci(sample)
        assert ci.ci_low < true < ci.ci_high
        assert ci.ci_low < ci.mean < ci.ci_high
        assert ci.n == 20 and ci.method == "BCa"
    cmp = compare_to_control(lesion, control)
    assert cmp.p_value < 0.01 and cmp.p_mannwhitney < 0.01
    assert cmp.hedges_g > 1.5 and cmp.cliffs_delta > 0.8
    assert 0 < cmp.hedges_g < cmp.cohens_d  # the small-sample correction shrinks d
    rev = compare_to_control(control, lesion)
    assert rev.hedges_g < 0 and rev.cliffs_delta < 0
    np.testing.assert_allclose(rev.mean_difference, -cmp.mean_difference)


def test_no_difference():
    rng = np.random.default_rng(0)
    a, b = rng.normal(5.0, 2.0, 15), rng.normal(5.0, 2.0, 15)
    cmp = compare_to_control(a, b)
    assert cmp.p_value > 0.05 and cmp.p_mannwhitney > 0.05
    assert abs(cmp.hedges_g) < 0.8
    for s in (a, b):
        ci = bootstrap_ci(s)
        assert ci.ci_low < 5.0 < ci.ci_high


def test_exact_permutation_and_effect_sizes():
    # C(6, 3) = 20 relabellings; only the observed and the mirrored split reach |diff| = 3
    cmp = compare_to_control([4.0, 5.0, 6.0], [1.0, 2.0, 3.0])
    assert math.isclose(cmp.p_value, 2 / 20)
    assert cmp.cliffs_delta == 1.0
    assert math.isclose(cmp.cohens_d, 3.0)  # pooled SD 1
    assert math.isclose(cmp.hedges_g, 3.0 * (1 - 3 / (4 * 6 - 9)))


def test_degenerate_samples_return_nan_with_reason():
    one = bootstrap_ci([1.0, np.nan])
    assert one.n == 1 and one.mean == 1.0 and math.isnan(one.ci_low) and "n < 2" in one.note
    flat = bootstrap_ci([2.0, 2.0, 2.0])
    assert flat.ci_low == flat.ci_high == 2.0 and "zero variance" in flat.note
    assert bootstrap_ci([np.nan]).n == 0
    same = compare_to_control([1.0, 1.0, 1.0], [1.0, 1.0])
    assert math.isnan(same.hedges_g) and same.p_value == 1.0 and "zero variance" in same.note
    few = compare_to_control([1.0], [1.0, 2.0])
    assert math.isnan(few.p_value) and "n < 2" in few.note
    with pytest.raises(ValueError, match="confidence"):
        bootstrap_ci([1.0, 2.0], confidence=95)


def _study(seed=3):
    rng = np.random.default_rng(seed)
    cond = ["sham", "amygdala", "hippocampus"]
    means = np.array([1.0, 1.0, 4.0])[:, None]
    time_to_goal = means + rng.normal(0, 0.5, (3, 12))
    time_to_goal[1, 0] = np.nan  # a failed run
    return xr.Dataset(
        {
            "time_to_goal": (("condition", "seed"), time_to_goal, {"units": "s"}),
            "success": (("condition", "seed"), np.ones((3, 12))),
            "trace": (("condition", "seed", "time"), np.zeros((3, 12, 4))),
        },
        coords={"condition": cond, "seed": np.arange(12)},
    )


def test_summarize_groups_table(tmp_path):
    ds = _study()
    s = summarize_groups(ds, n_resamples=2000)
    assert s["mean"].dims == ("condition", "metric")
    assert list(s.metric.values) == ["time_to_goal", "success"]
    assert "trace" in s.attrs["skipped"]
    ttg = s.sel(metric="time_to_goal")
    assert ttg["n"].values.tolist() == [12, 11, 12]
    assert np.isnan(ttg["p_value"].sel(condition="sham"))
    assert np.isnan(ttg["effect_size"].sel(condition="sham"))
    assert ttg["p_value"].sel(condition="hippocampus") < 0.01
    assert ttg["effect_size"].sel(condition="hippocampus") > 2
    assert ttg["p_value"].sel(condition="amygdala") > 0.05
    for c in ds.condition.values:
        row = ttg.sel(condition=c)
        assert row.ci_low <= row["mean"] <= row.ci_high
    suc = s.sel(metric="success", condition="amygdala")
    assert np.isnan(suc["effect_size"]) and "zero variance" in str(suc["note"].values)

    path = summary_to_csv(s, tmp_path / "summary.csv")
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    assert list(rows[0]) == [
        "condition", "metric", "n", "mean", "ci_low", "ci_high", "effect_size", "p_value",
    ]  # fmt: skip
    assert len(rows) == 6
    hip = next(r for r in rows if r["condition"] == "hippocampus" and r["metric"] == "time_to_goal")
    assert math.isclose(float(hip["mean"]), float(ttg["mean"].sel(condition="hippocampus")),
                        rel_tol=1e-5)  # fmt: skip
    assert rows[0]["p_value"] == "" and rows[0]["effect_size"] == ""  # the control row
    assert sorted(p.name for p in tmp_path.iterdir()) == ["summary.csv"]  # no temp file left
    text = format_summary(s)
    assert "hippocampus" in text and "95% CI" in text


def test_summarize_groups_errors():
    ds = _study()
    with pytest.raises(
        ValueError, match=r"'Sham' not found.*\['sham', 'amygdala', 'hippocampus'\]"
    ):
        summarize_groups(ds, control="Sham")
    with pytest.raises(ValueError, match="'seeds'.*did you mean 'seed'"):
        summarize_groups(ds, sample_dim="seeds")
    with pytest.raises(ValueError, match="no numeric variable"):
        summarize_groups(ds[["trace"]])
    with pytest.raises(ValueError, match="summarize_groups"):
        summary_to_csv(ds, "unused.csv")
