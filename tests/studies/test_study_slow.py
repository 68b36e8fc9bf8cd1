"""Heavier study checks: a killed command loses no finished batch; recordings in a study."""

from __future__ import annotations

import signal
import subprocess
import sys
import time

import numpy as np
import pytest

import neurorat
from neurorat.studies import study
from neurorat.studies.protocols import _plus_maze_experiment

TINY = {"pretraining": 100, "training": 100, "recall": 100}

pytestmark = pytest.mark.slow


def test_a_killed_study_resumes_without_losing_finished_runs(tmp_path):
    out = tmp_path / "study"
    args = [sys.executable, "-c", "from neurorat.cli import main; main()", "lesion",
            "--condition", "sham", "--condition", "amygdala", "--seeds", "4",
            "--batch-size", "2", "--steps-per-stage", "400", "--resamples", "199", "--quiet",
            "--out", str(out)]  # fmt: skip
    proc = subprocess.Popen(args, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        deadline = time.time() + 300
        while not list((out / "batches").glob("batch-*.nc")) and time.time() < deadline:
            time.sleep(0.05)
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
    finished = sorted((out / "batches").glob("batch-*.nc"))
    assert 1 <= len(finished) < 4, "kill the study while it runs"
    assert not (out / "study.nc").exists()
    for path in finished:  # every file there is complete and readable
        assert neurorat.load(path).sizes["run"] == 2
    done = subprocess.run(args, capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr[-2000:]
    assert f"resuming {out}: {2 * len(finished)} runs already done" in done.stdout
    resumed = neurorat.load(out / "study.nc")
    fresh = study("plus_maze", ["sham", "amygdala"], 4, batch_size=2,
                  protocol_options=dict.fromkeys(TINY, 400))  # fmt: skip
    for name in ("clean_selection_overall", "place_cells", "recall_visits"):
        np.testing.assert_array_equal(resumed[name].values, fresh[name].values)
    assert not list(out.rglob("*.tmp"))


def test_plus_maze_study_recordings_equal_single_runs():
    ds = study("plus_maze", {"sham": "sham", "stn": "stn"}, [3, 5], record=True,
               protocol_options=TINY)  # fmt: skip
    assert ds.rec_x.dims == ("condition", "seed", "time")
    assert ds["rec_ventral.gpi"].dims == ("condition", "seed", "time", "ventral_channel")
    exp = _plus_maze_experiment("kinematic", tuple(sorted({**TINY, "pretraining_rewards": False}
                                                          .items())))  # fmt: skip
    alone = exp.run(5, "stn")
    np.testing.assert_array_equal(ds.rec_x.sel(condition="stn", seed=5).values, alone.x.values)
    np.testing.assert_array_equal(
        ds["rec_place_cells"].sel(condition="stn", seed=5).values, alone.place_cells.values
    )
    assert ds.place_cells.sel(condition="stn", seed=5) == int((alone.place_recruited_at >= 0).sum())
