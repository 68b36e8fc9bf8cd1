"""`neurorat lesion` with bad or huge input, and interrupted: refused before any work (exit 2,
one line, no traceback), or stopped cleanly (exit 130 / 143) and resumed to the same study."""

from __future__ import annotations

import csv
import json
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
import xarray as xr
from click.testing import CliRunner

from neurorat.cli import main
from neurorat.cli._output import prepare_output
from neurorat.recordings.netcdf import load
from neurorat.studies import batch
from neurorat.studies import plan as plan_module

SELECTION = ["--protocol", "selection", "--steps-per-stage", "50", "--resamples", "199",
             "--quiet"]  # fmt: skip
HUGE = ["--protocol", "plus_maze", "--condition", "sham", "--condition", "amygdala",
        "--seeds", "100000000", "--steps-per-stage", "20"]  # fmt: skip


def run(*args):
    return CliRunner().invoke(main, ["lesion", *args])


def refused(result, *words):
    """Exit 2 with a one-line error naming ``words``, no traceback, and no plan printed."""
    assert result.exit_code == 2, result.output
    assert result.exception is None or isinstance(result.exception, SystemExit)
    assert "Traceback" not in result.output and "to run:" not in result.output
    errors = [line for line in result.output.splitlines() if line.startswith("Error:")]
    assert len(errors) == 1, result.output
    for word in words:
        assert word in errors[0], result.output
    return errors[0]


def no_batches(monkeypatch):
    monkeypatch.setattr(batch, "_run_batch", lambda *a, **k: pytest.fail("ran a batch"))


def test_a_huge_seed_count_is_refused_at_once_with_the_estimates(tmp_path, monkeypatch):
    # the command: it printed nothing and grew to 9 GB; now planning is lazy
    no_batches(monkeypatch)
    out = tmp_path / "X"
    error = refused(run(*HUGE, "--out", str(out)), "refusing the study", "100,000,000 seeds",
                    "200,000,000 runs", "about")  # fmt: skip
    assert "h of computing" in error  # ~150 h at the measured plus-maze rate
    assert not out.exists()
    # --yes accepts a long time, never too little memory
    monkeypatch.setattr(plan_module, "available_memory", lambda: 16 * 10**9)
    error = refused(run(*HUGE, "--yes", "--out", str(out)), "of memory", "(available: 16.0 GB)")
    assert "computing" not in error and not out.exists()


def test_too_little_disk_is_refused(tmp_path, monkeypatch):
    no_batches(monkeypatch)
    monkeypatch.setattr(plan_module, "free_disk", lambda path: 100)
    out = tmp_path / "small"
    refused(run(*SELECTION, "--condition", "sham", "--seeds", "2", "--out", str(out)),
            "of disk in", "(free: 100 B)")  # fmt: skip
    assert not out.exists()


def test_a_long_study_needs_yes_and_its_plan_comes_before_the_first_batch(tmp_path, monkeypatch):
    monkeypatch.setattr(plan_module, "available_memory", lambda: 10**20)
    monkeypatch.setattr(plan_module, "free_disk", lambda path: 10**20)
    out = tmp_path / "long"
    args = ["--protocol", "selection", "--condition", "sham", "--condition", "stn", "--seeds",
            "20000000", "--quiet", "--out", str(out)]  # fmt: skip
    refused(run(*args), "h of computing", "pass --yes")

    class FirstBatch(Exception):
        pass

    def first_batch(*args, **kwargs):
        raise FirstBatch

    monkeypatch.setattr(batch, "_run_batch", first_batch)
    result = run(*args, "--yes")
    assert isinstance(result.exception, FirstBatch), result.output
    assert "to run: 40,000,000 runs" in result.output and "seeds: 0..19999999" in result.output


@pytest.mark.parametrize("where", ["/proc/x", "FILE/sub"])
def test_an_unwritable_out_is_refused_before_the_plan(tmp_path, monkeypatch, where):
    no_batches(monkeypatch)
    (tmp_path / "FILE").write_text("not a folder")
    out = where.replace("FILE", str(tmp_path / "FILE"))
    refused(run(*SELECTION, "--condition", "sham", "--seeds", "2", "--out", out), "'--out'")


def test_lesion_into_a_run_folder_is_refused(tmp_path, monkeypatch):
    no_batches(monkeypatch)
    out = prepare_output(tmp_path / "run", "run", {"seed": 0})
    refused(run(*SELECTION, "--condition", "sham", "--seeds", "2", "--out", str(out)),
            "holds the results of 'neurorat run'")  # fmt: skip
    assert not (out / "batches").exists()


@pytest.mark.parametrize(
    "text, message",
    [
        ("0", "seed count must be at least 1"),
        ("5-2", "runs backwards; did you mean '2-5'"),
        ("3,,5", "empty item"),
        ("3,5,3", "seed 3 is given twice"),
        ("abc", "cannot read seeds 'abc'"),
        ("4294967290-4294967300", "outside [0, 4294967295]"),
    ],
)
def test_bad_seed_text_is_a_usage_error(tmp_path, monkeypatch, text, message):
    no_batches(monkeypatch)
    out = tmp_path / "never"
    refused(run(*SELECTION, "--condition", "sham", "--seeds", text, "--out", str(out)),
            "'--seeds'", message)  # fmt: skip
    assert not out.exists()


@pytest.mark.parametrize(
    "text, seeds, stored",
    [
        ("2", [0, 1], {"start": 0, "stop": 2}),
        ("1000-1002", [1000, 1001, 1002], {"start": 1000, "stop": 1003}),
        ("3,5,8", [3, 5, 8], [3, 5, 8]),
    ],
)
def test_each_seed_form_gives_those_seeds(tmp_path, text, seeds, stored):
    out = tmp_path / "study"
    result = run(*SELECTION, "--condition", "sham", "--condition", "stn", "--seeds", text,
                 "--out", str(out))  # fmt: skip
    assert result.exit_code == 0, result.output
    ds = load(out / "study.nc")
    assert ds.seed.values.tolist() == seeds and json.loads(ds.attrs["seeds"]) == seeds
    assert json.loads((out / "manifest.json").read_text())["seeds"] == stored


def test_empty_condition_is_sham_and_its_summary_row_is_empty(tmp_path):
    out = tmp_path / "study"
    result = run(*SELECTION, "--condition", "", "--condition", "stn", "--seeds", "3",
                 "--out", str(out))  # fmt: skip
    assert result.exit_code == 0, result.output
    assert "against 'sham'" in result.output and "no sham condition" not in result.output
    assert load(out / "study.nc").condition.values.tolist() == ["sham", "stn"]
    with open(out / "summary.csv") as handle:
        rows = [r for r in csv.DictReader(handle) if r["metric"] == "efficiency_c1_phase2"]
    assert [r["condition"] for r in rows] == ["sham", "stn"]
    assert rows[0]["effect_size"] == "" and rows[0]["p_value"] == ""  # the control: empty
    assert rows[1]["p_value"] not in ("", "nan")


def test_a_resume_without_seeds_keeps_the_study_s_seeds(tmp_path, monkeypatch):
    out = tmp_path / "study"
    first = run(*SELECTION, "--condition", "sham", "--seeds", "3", "--out", str(out))
    assert first.exit_code == 0, first.output
    no_batches(monkeypatch)
    again = run(*SELECTION, "--condition", "sham", "--out", str(out))  # it grew to 20 before
    assert again.exit_code == 0, again.output
    assert "nothing to run" in again.output and "3 seeds" in again.output
    assert load(out / "study.nc").sizes["seed"] == 3
    monkeypatch.undo()
    grown = run(*SELECTION, "--condition", "sham", "--seeds", "5", "--out", str(out))
    assert grown.exit_code == 0 and "3 runs already done" in grown.output
    assert json.loads((out / "manifest.json").read_text())["seeds"] == {"start": 0, "stop": 5}
    assert load(out / "study.nc").seed.values.tolist() == [0, 1, 2, 3, 4]


# ------------------------------------------------------------------------------- interrupts
# The study runs in a subprocess whose n-th batch waits (a marker file says when) for the
# signal the test sends; with SWALLOW the interrupt is swallowed there, as in the XLA gc
# callback of the issue, and the study must still stop at the next batch.
WRAPPER = """
import os, sys, time
from pathlib import Path
from neurorat.studies import batch
real, calls = batch._run_batch, []
def waiting(*args, **kwargs):
    calls.append(1)
    if len(calls) == int(os.environ["WAIT_AT"]):
        Path(os.environ["MARKER"]).touch()
        try:
            time.sleep(600)
        except KeyboardInterrupt:
            if not os.environ.get("SWALLOW"):
                raise
    return real(*args, **kwargs)
batch._run_batch = waiting
from neurorat.cli import main
main(["lesion", *sys.argv[1:]])
"""
STUDY = [*SELECTION, "--condition", "sham", "--condition", "stn", "--seeds", "4",
         "--batch-size", "2"]  # fmt: skip


def interrupted(out, marker, signum, wait_at, swallow=False):
    env = {**os.environ, "WAIT_AT": str(wait_at), "MARKER": str(marker), "PYTHONUNBUFFERED": "1"}
    if swallow:
        env["SWALLOW"] = "1"
    marker.unlink(missing_ok=True)
    command = [sys.executable, "-c", WRAPPER, *STUDY, "--out", str(out)]
    proc = subprocess.Popen(command, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True)  # fmt: skip
    try:
        deadline = time.monotonic() + 300
        while not marker.exists() and proc.poll() is None and time.monotonic() < deadline:
            time.sleep(0.05)
        assert marker.exists(), proc.communicate(timeout=60)
        proc.send_signal(signum)
        stdout, stderr = proc.communicate(timeout=300)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert "Traceback" not in stderr and "Exception ignored" not in stderr, stderr
    return proc.returncode, stdout, stderr


def test_a_signal_stops_the_study_cleanly_and_a_rerun_resumes_it(tmp_path):
    out, marker = tmp_path / "study", tmp_path / "waiting"
    batches = out / "batches"
    # SIGINT before any batch finished: nothing kept, and the message does not name batches/
    code, stdout, stderr = interrupted(out, marker, signal.SIGINT, wait_at=1)
    assert code == 130 and "to run: 8 runs in 4 batches" in stdout
    assert "interrupted: no batch had finished, so nothing was kept" in stderr
    assert not batches.exists() and not (out / "study.nc").exists()
    # SIGTERM while the second batch runs: the first is kept
    code, _, stderr = interrupted(out, marker, signal.SIGTERM, wait_at=2)
    assert code == 143, stderr
    assert f"interrupted: the finished batches are kept in {batches}; rerun" in stderr
    assert len(list(batches.glob("batch-*.nc"))) == 1
    # a SIGINT swallowed inside a batch still stops the study at the batch's next chunk; the
    # unfinished batch is not kept (it runs again on resume)
    code, stdout, stderr = interrupted(out, marker, signal.SIGINT, wait_at=1, swallow=True)
    assert code == 130 and "resuming" in stdout and "2 runs already done" in stdout, stderr
    assert len(list(batches.glob("batch-*.nc"))) == 1 and not (out / "study.nc").exists()
    assert stderr.strip().splitlines()[-1].startswith("interrupted: the finished batches")
    # the rerun runs only what is left and gives what an uninterrupted study gives
    result = run(*STUDY, "--out", str(out))
    assert result.exit_code == 0 and "2 runs already done" in result.output, result.output
    assert len(list(batches.glob("batch-*.nc"))) == 4
    resumed = load(out / "study.nc")
    fresh = run(*STUDY, "--out", str(tmp_path / "fresh"))
    assert fresh.exit_code == 0, fresh.output
    reference = load(tmp_path / "fresh" / "study.nc")
    xr.testing.assert_identical(resumed.drop_attrs(), reference.drop_attrs())
    assert not np.array_equal(resumed.resting_level.sel(condition="sham"),
                              resumed.resting_level.sel(condition="stn"))  # fmt: skip


@pytest.mark.slow
def test_sigterm_mid_plus_maze_study_keeps_its_batches_and_resumes(tmp_path):
    out = tmp_path / "study"
    args = ["--condition", "sham", "--condition", "amygdala", "--seeds", "10", "--batch-size",
            "2", "--steps-per-stage", "20", "--resamples", "199", "--quiet"]  # fmt: skip
    command = [sys.executable, "-c", "from neurorat.cli import main; main()", "lesion", *args,
               "--out", str(out)]  # fmt: skip
    proc = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 300
        while not list(out.glob("batches/batch-*.nc")) and time.monotonic() < deadline:
            time.sleep(0.02)
        proc.send_signal(signal.SIGTERM)  # the first batch is done, nine to go
        _, stderr = proc.communicate(timeout=300)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 143 and "Traceback" not in stderr, stderr
    assert stderr.strip().endswith("are kept in " + str(out / "batches") + "; rerun the same "
                                   "command to resume")  # fmt: skip
    kept = len(list(out.glob("batches/batch-*.nc")))
    assert 1 <= kept < 10 and not (out / "study.nc").exists()
    result = run(*args, "--out", str(out))
    assert result.exit_code == 0 and f"{2 * kept} runs already done" in result.output
    fresh = run(*args, "--out", str(tmp_path / "fresh"))
    assert fresh.exit_code == 0, fresh.output
    xr.testing.assert_identical(load(out / "study.nc").drop_attrs(),
                                load(tmp_path / "fresh" / "study.nc").drop_attrs())  # fmt: skip
