"""`neurorat replicate`: the replication study end to end on very short stages, resume,
interrupt, and bad input (exit 2, one line, before any run)."""

from __future__ import annotations

import json

import pytest
from click.testing import CliRunner

from neurorat.cli import main
from neurorat.cli._output import prepare_output
from neurorat.recordings.netcdf import load
from neurorat.studies import batch
from neurorat.studies.replication import MEASURES, REPLICATION_CONDITIONS

TINY = ["--seeds", "2", "--steps-per-stage", "20", "--resamples", "199", "--quiet"]


def run(*args):
    return CliRunner().invoke(main, ["replicate", *[str(a) for a in args]])


def refused(result, *words):
    """Exit 2 with a one-line error naming ``words``, no traceback, nothing planned or run."""
    assert result.exit_code == 2, result.output
    assert result.exception is None or isinstance(result.exception, SystemExit)
    assert "Traceback" not in result.output and "to run:" not in result.output
    errors = [line for line in result.output.splitlines() if line.startswith("Error:")]
    assert len(errors) == 1, result.output
    for word in words:
        assert word in errors[0], result.output


def check_outputs(out, conditions, printed):
    ds = load(out / "study.nc")
    assert list(ds.condition.values) == conditions and ds.sizes["seed"] == 2
    text = (out / "replication.md").read_text()
    assert text in printed  # the table printed is the table written
    assert "| measure | paper | " + " | ".join(f"{c} (n=2)" for c in conditions) + " |" in text
    assert "| clean_selection_recall | 98.3% (62 of 3750 unclean) | " in text  # the paper's
    for measure in MEASURES:
        assert f"| {measure} | " in text
    record = json.loads((out / "replication.json").read_text())
    assert list(record["conditions"]) == conditions and record["physics"] == "kinematic"
    assert record["seeds"] == "0-1"
    stalled = record["conditions"]["sham"]["measures"]["stalled"]
    assert stalled["n"] == 2 and stalled["count"] in (0, 1, 2) and len(stalled["ci"]) == 2
    assert json.loads((out / "neurorat.json").read_text())["command"] == "replicate"
    return ds, text, record


def test_sham_only_end_to_end_interrupted_then_resumed(tmp_path, monkeypatch):
    out = tmp_path / "rep"
    real_batch = batch._run_batch

    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(batch, "_run_batch", interrupted)
    monkeypatch.chdir(tmp_path)
    stopped = run(*TINY, "--sham-only")  # into the default --out, out/replication-kinematic
    assert stopped.exit_code == 130, stopped.output
    assert "interrupted: no batch had finished" in stopped.output
    default = tmp_path / "out" / "replication-kinematic"
    assert (default / "neurorat.json").exists() and not (default / "replication.md").exists()

    monkeypatch.setattr(batch, "_run_batch", real_batch)
    result = run(*TINY, "--sham-only", "--out", out)
    assert result.exit_code == 0, result.output
    assert "1 conditions x 2 seeds" in result.output
    _, text, _ = check_outputs(out, ["sham"], result.output)
    assert "Difference from" not in text

    monkeypatch.setattr(batch, "_run_batch", lambda *a, **k: pytest.fail("ran a batch"))
    again = run(*TINY, "--sham-only", "--out", out)
    assert again.exit_code == 0 and "nothing to run" in again.output, again.output


@pytest.mark.slow
def test_all_conditions_on_two_seeds(tmp_path):
    out = tmp_path / "rep"
    result = run(*TINY, "--out", out)
    assert result.exit_code == 0, result.output
    conditions = list(REPLICATION_CONDITIONS)
    ds, text, record = check_outputs(out, conditions, result.output)
    assert ds.lesion.sel(condition="no_training_learning").item() == (
        "learning(place_cells->amygdala)@21:41steps"  # the training stage of 20-step stages
    )
    assert "Difference from sham" in text and "| measure | amygdala | hippocampus |" in text
    difference = record["conditions"]["amygdala"]["measures"]["stalled"]["difference"]
    assert set(difference) == {"value", "ci", "effect_size", "p_value"}


@pytest.mark.parametrize(
    "seeds, message",
    [("0", "at least 1"), ("5-3", "5-3"), ("abc", "abc"), (f"3,{2**32}", str(2**32))],
)
def test_bad_seeds_are_refused_before_any_run(tmp_path, no_run, seeds, message):
    out = tmp_path / "never"
    refused(run("--seeds", seeds, "--out", out), "'--seeds'", message)
    assert not out.exists()


def test_bad_physics_and_batch_size_are_refused(tmp_path, no_run):
    out = tmp_path / "never"
    refused(run("--physics", "bracks", "--out", out), "'--physics'", "bracks", "kinematic")
    refused(run(*TINY, "--batch-size", "0", "--out", out), "batch_size")
    assert not out.exists()


def test_unwritable_or_foreign_out_is_refused(tmp_path, no_run):
    a_file = tmp_path / "a_file"
    a_file.write_text("not a folder")
    refused(run(*TINY, "--out", a_file), "'--out'", "is a file")
    refused(run(*TINY, "--out", a_file / "sub"), "'--out'", "is a file, not a folder")
    refused(run(*TINY, "--out", "/proc/neurorat-x"), "'--out'", "cannot write into")
    foreign = prepare_output(tmp_path / "a_run", "run")
    refused(run(*TINY, "--out", foreign), "'--out'", "neurorat run")
    assert a_file.read_text() == "not a folder"


def test_a_study_too_big_is_refused(tmp_path, monkeypatch):
    monkeypatch.setattr(batch, "_run_batch", lambda *a, **k: pytest.fail("ran a batch"))
    out = tmp_path / "never"
    result = run("--seeds", "100000000", "--steps-per-stage", "20", "--out", out)
    refused(result, "refusing the study")
    assert not out.exists()
