"""`neurorat lesion`: a study end to end on a tiny protocol, resume, and bad input (exit 2)."""

from __future__ import annotations

import csv

import pytest
from click.testing import CliRunner

from neurorat.cli import main
from neurorat.recordings.netcdf import load
from neurorat.studies import batch

TINY = ["--steps-per-stage", "100", "--resamples", "199", "--quiet", "--batch-size", "2"]


def run(*args):
    return CliRunner().invoke(main, ["lesion", *args], catch_exceptions=False)


def test_plus_maze_study_end_to_end_and_resume(tmp_path, monkeypatch):
    out = tmp_path / "study"
    args = ["--protocol", "plus-maze", "--condition", "sham", "--condition", "no-amy:amygdala",
            "--condition", "stn=0.5", "--seeds", "2", *TINY, "--out", str(out)]  # fmt: skip
    result = run(*args)
    assert result.exit_code == 0, result.output
    text = result.output
    assert "3 conditions x 2 seeds = 6 runs of 300 steps" in text
    assert "3 batches of 2" in text and "rat-steps" in text and "about" in text
    assert "against 'sham'" in text and "clean_selection_overall" in text
    ds = load(out / "study.nc")
    assert list(ds.condition.values) == ["sham", "no-amy", "stn=0.5"]
    assert list(ds.lesion.values) == ["sham", "amygdala", "stn=0.5"]
    assert ds.clean_selection_overall.dims == ("condition", "seed")
    with open(out / "summary.csv") as handle:
        rows = list(csv.DictReader(handle))
    assert set(rows[0]) >= {"condition", "metric", "n", "mean", "ci_low", "ci_high",
                            "effect_size", "p_value"}  # fmt: skip
    overall = [r for r in rows if r["metric"] == "clean_selection_overall"]
    assert [r["condition"] for r in overall] == ["sham", "no-amy", "stn=0.5"]
    assert overall[0]["p_value"] in ("", "nan") and overall[1]["p_value"] not in ("", "nan")
    assert (out / "study.png").stat().st_size > 20_000
    assert len(list((out / "batches").glob("batch-*.nc"))) == 3

    # the same command again: nothing is simulated, the result is rewritten
    monkeypatch.setattr(batch, "_run_batch", lambda *a, **k: pytest.fail("ran a batch"))
    again = run(*args)
    assert again.exit_code == 0 and "nothing to run" in again.output
    # a different protocol length in the same folder is refused (usage error)
    changed = run(*[a if a != "100" else "120" for a in args])
    assert changed.exit_code == 2 and "holds a different study" in changed.output


@pytest.mark.parametrize(
    "condition, message",
    [
        ("amygdla", "did you mean 'amygdala'"),
        ("stn@1:x", "malformed time window"),
        ("stn=1.5", "outside [0, 1]"),
        ("name:", "both parts"),
    ],
)
def test_bad_condition_is_a_usage_error_before_anything_runs(tmp_path, monkeypatch, condition,
                                                             message):  # fmt: skip
    monkeypatch.setattr(batch, "_run_batch", lambda *a, **k: pytest.fail("ran a batch"))
    out = tmp_path / "never"
    result = run("--condition", "sham", "--condition", condition, *TINY, "--out", str(out))
    assert result.exit_code == 2, result.output
    assert message in result.output
    assert not out.exists()


def test_zero_seeds_and_bad_batch_size_are_usage_errors(tmp_path):
    out = tmp_path / "never"
    zero = run("--condition", "sham", "--seeds", "0", *TINY, "--out", str(out))
    assert zero.exit_code == 2 and "seed count must be at least 1" in zero.output
    bad_size = run("--condition", "sham", "--seeds", "2", "--steps-per-stage", "100",
                "--batch-size", "0", "--out", str(out))  # fmt: skip
    assert bad_size.exit_code == 2 and "batch_size" in bad_size.output
    assert not out.exists()


def test_selection_study_without_sham_compares_against_the_first(tmp_path):
    out = tmp_path / "sel"
    result = run("--protocol", "selection", "--condition", "stn=0.5", "--condition", "stn",
                 "--seeds", "2", *TINY, "--out", str(out))  # fmt: skip
    assert result.exit_code == 0, result.output
    assert "no sham condition" in result.output and "against 'stn=0.5'" in result.output
    ds = load(out / "study.nc")
    assert ds.attrs["control"] == "stn=0.5" and ds.sizes["seed"] == 2
    assert (out / "summary.csv").exists() and (out / "study.png").exists()
