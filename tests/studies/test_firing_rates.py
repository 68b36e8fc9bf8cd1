"""Firing rates of a spiking rat's pools in a lesion study, and their change against sham."""

from __future__ import annotations

import csv

import numpy as np
import pytest
import xarray as xr
from click.testing import CliRunner

from neurorat.cli import main
from neurorat.recordings.netcdf import load
from neurorat.studies import StudyError
from neurorat.studies.firing_rates import (
    firing_rate_metrics,
    firing_rate_table,
    format_firing_rates,
    mean_firing_rates,
)
from neurorat.studies.protocols import make_protocol
from neurorat.studies.replication import _bootstrap_difference

DT = 0.05


def _run(counts_a, counts_b):
    """A hand-built run of 6 control steps: two stages of 3, two pools."""
    return xr.Dataset(
        {"a.gpi_spike_count": ("time", np.asarray(counts_a, float)),
         "b.stn_spike_count": ("time", np.asarray(counts_b, float))},
        coords={"time": (np.arange(6) + 1) * DT,
                "stage": ("time", ["pretraining"] * 3 + ["training"] * 3)},
        attrs={"dt": DT},
    )  # fmt: skip


def test_mean_rates_are_spikes_per_neuron_and_second():
    ds = _run([1, 2, 3, 0, 0, 6], [0, 0, 0, 0, 0, 0])
    pools = {"a.gpi": 4, "b.stn": 2}
    rates = mean_firing_rates(ds, pools)
    assert list(rates) == ["firing_rate_a.gpi", "firing_rate_b.stn"]
    assert rates["firing_rate_a.gpi"] == pytest.approx(12 / (4 * 6 * DT))  # 10 spikes/s
    assert rates["firing_rate_b.stn"] == 0.0
    pre = mean_firing_rates(ds, pools, stage="pretraining")
    assert pre["firing_rate_a.gpi"] == pytest.approx(6 / (4 * 3 * DT))
    with pytest.raises(ValueError, match="unknown stage 'recal'; did you mean 'recall'"):
        mean_firing_rates(ds, pools, stage="recal")
    with pytest.raises(KeyError, match="'c.gpe_spike_count'.*spiking rat"):
        mean_firing_rates(ds, {"c.gpe": 3})
    with pytest.raises(ValueError, match="rate-coded brain has no firing rates"):
        mean_firing_rates(ds, {})


def _study(sham, lesion):
    sham, lesion = np.asarray(sham, float), np.asarray(lesion, float)
    return xr.Dataset(
        {"firing_rate_a.gpi": (("condition", "seed"), np.stack([sham, lesion])),
         "firing_rate_a.stn": (("condition", "seed"), np.stack([sham / 2, 0 * lesion])),
         "recall_descending": (("condition", "seed"), np.ones((2, sham.size)))},
        coords={"condition": ["sham", "stn"], "seed": 4000 + np.arange(sham.size),
                "lesion": ("condition", ["sham", "a.stn"])},
    )  # fmt: skip


def test_table_gives_the_difference_from_sham_with_the_replications_interval():
    sham, lesion = [10.0, 12.0, 11.0, 13.0, 9.0], [6.0, 7.5, 5.0, 8.0, 6.5]
    table = firing_rate_table(_study(sham, lesion), n_resamples=999)
    assert table["value"].dims == ("condition", "population")
    assert list(table.population.values) == ["a.gpi", "a.stn"]  # behaviour metrics left out
    gpi = table.sel(population="a.gpi")
    assert float(gpi.value.sel(condition="sham")) == pytest.approx(11.0)
    assert float(gpi.difference.sel(condition="stn")) == pytest.approx(6.6 - 11.0)
    assert float(gpi.relative.sel(condition="stn")) == pytest.approx((6.6 - 11.0) / 11.0)
    low, high = _bootstrap_difference(np.array(lesion), np.array(sham), 0.95, 999, 0)
    assert float(gpi.difference_low.sel(condition="stn")) == pytest.approx(low)
    assert float(gpi.difference_high.sel(condition="stn")) == pytest.approx(high)
    assert high < 0  # a clear fall
    assert np.isnan(float(gpi.difference.sel(condition="sham")))
    silenced = table.sel(population="a.stn", condition="stn")
    assert float(silenced.value) == 0.0 and float(silenced.relative) == pytest.approx(-1.0)
    text = format_firing_rates(table)
    assert "| a.gpi | 11 [" in text and "stn - sham" in text and "(-40%)" in text


def test_a_rate_rats_study_has_no_firing_rates_and_asking_is_refused():
    rate = make_protocol("plus_maze", "kinematic")
    assert rate.pools == {} and not any(m.startswith("firing_rate_") for m in rate.metric_docs)
    ds = _study([1.0, 2.0], [1.0, 2.0]).drop_vars(["firing_rate_a.gpi", "firing_rate_a.stn"])
    with pytest.raises(StudyError, match="no firing-rate metrics.*rate-coded.*--neurons lif"):
        firing_rate_table(ds)
    with pytest.raises(StudyError, match="unknown control condition 'shma'; did you mean 'sham'"):
        firing_rate_table(_study([1.0, 2.0], [1.0, 2.0]), control="shma")


def test_a_spiking_protocol_declares_a_rate_per_pool():
    spiking = make_protocol("plus_maze", "kinematic", {"neurons": "lif", "neurons_per_channel": 5})
    assert spiking.pools["dorsal.gpi"] == 4 * 5 and spiking.pools["ventral.stn"] == 9 * 5
    assert len(spiking.pools) == 10  # 5 nuclei x 2 loops
    assert {f"firing_rate_{p}" for p in spiking.pools} <= set(spiking.metric_docs)
    assert spiking.metric_docs["firing_rate_dorsal.gpi"][1] == "spikes/s"
    assert spiking.cost_factor > 1 and spiking.parameters()["brain"]["neurons"] == "lif"
    assert spiking.parameters()["protocol"]["neurons"] == "lif"
    assert make_protocol("plus_maze", "kinematic").parameters()["protocol"].keys() == {
        "pretraining", "training", "recall", "pretraining_rewards"}  # fmt: skip
    assert firing_rate_metrics({}).variables == ()
    with pytest.raises(StudyError, match="unknown value 'lfi'; did you mean 'lif'"):
        make_protocol("plus_maze", "kinematic", {"neurons": "lfi"})
    with pytest.raises(StudyError, match="neurons_per_channel"):
        make_protocol("plus_maze", "kinematic", {"neurons": "lif", "neurons_per_channel": 0})


def _lesion(*args):
    return CliRunner().invoke(main, ["lesion", *args], catch_exceptions=False)


def test_the_cli_refuses_a_pool_size_without_lif_and_lif_for_selection(tmp_path):
    result = _lesion("--condition", "sham", "--neurons-per-channel", "5", "--out", tmp_path / "a")
    assert result.exit_code == 2 and "--neurons-per-channel needs --neurons lif" in result.output
    result = _lesion("--protocol", "selection", "--condition", "sham", "--neurons", "lif",
                     "--out", tmp_path / "b")  # fmt: skip
    assert result.exit_code == 2 and "plus-maze protocol" in result.output
    assert not (tmp_path / "a").exists() and not (tmp_path / "b").exists()


@pytest.mark.slow
def test_silencing_the_dorsal_stn_silences_it_and_lowers_dorsal_gpi_and_gpe(tmp_path):
    """A short spiking study (5 neurons per channel, 3 x 15 control steps, 3 seeds): the
    silenced pool fires at 0, and the GPR model's STN excites GPi and GPe, so without it both
    fire less, in every seed; the rate-coded pools' spikes reach the study without a full
    recording."""
    out = tmp_path / "study"
    result = _lesion("--condition", "sham", "--condition", "stn:dorsal.stn", "--seeds",
                     "4000-4002", "--neurons", "lif", "--neurons-per-channel", "5",
                     "--steps-per-stage", "15", "--resamples", "199", "--quiet", "--out", out)  # fmt: skip
    assert result.exit_code == 0, result.output
    assert "| dorsal.gpi |" in result.output
    ds = load(out / "study.nc")
    assert "rec_dorsal.gpi_spikes" not in ds  # no recording: the batch kept the counts only
    stn = ds["firing_rate_dorsal.stn"]
    assert (stn.sel(condition="stn") == 0).all() and (stn.sel(condition="sham") > 0).all()
    for pool in ("dorsal.gpi", "dorsal.gpe"):
        rate = ds[f"firing_rate_{pool}"]
        assert (rate.sel(condition="stn") < rate.sel(condition="sham")).all(), pool
    table = firing_rate_table(ds, n_resamples=199)
    np.testing.assert_allclose(table.value.sel(condition="sham", population="dorsal.gpi"),
                               ds["firing_rate_dorsal.gpi"].sel(condition="sham").mean())  # fmt: skip
    assert float(table.difference_high.sel(condition="stn", population="dorsal.gpi")) < 0
    assert (out / "firing_rates.md").read_text() == format_firing_rates(
        firing_rate_table(ds, n_resamples=199)
    )
    with open(out / "summary.csv") as handle:
        metrics = {row["metric"] for row in csv.DictReader(handle)}
    assert "firing_rate_ventral.gpi" in metrics and "clean_selection_overall" in metrics
