"""Load: four lesion studies at once, each in its own folder, sharing one JAX cache, beside two
studies contending for one folder. Every finished study equals the same study run alone, and
the contended folder's second writer is refused (exit 2, naming the first); nothing is lost."""

from __future__ import annotations

import os
import subprocess
import sys
import time

import pytest
import xarray as xr

from neurorat.recordings.netcdf import load

CLI = "import sys; from neurorat.cli import main; main(sys.argv[1:], prog_name='neurorat')"
TINY = ["--seeds", "2", "--batch-size", "2", "--steps-per-stage", "30", "--resamples", "99",
        "--quiet"]  # fmt: skip
STUDIES = {
    "amygdala": ["--condition", "sham", "--condition", "amygdala"],
    "stn": ["--condition", "sham", "--condition", "stn=0.5"],
    "learning": ["--condition", "sham", "--condition", "learning(place_cells->amygdala)"],
    "dopamine": ["--condition", "sham", "--condition", "ventral.dopamine=0.05"],
}
PROVENANCE = ("command_line", "neurorat_version")


def start(conditions, out, env):
    return subprocess.Popen([sys.executable, "-c", CLI, "lesion", *conditions, *TINY, "--out",
                             str(out)], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True, env=env)  # fmt: skip


def finish(process, timeout=900):
    out, err = process.communicate(timeout=timeout)
    return process.returncode, out, err


def same_study(got: xr.Dataset, reference: xr.Dataset) -> None:
    strip = {k: v for k, v in reference.attrs.items() if k not in PROVENANCE}
    xr.testing.assert_identical(got.drop_attrs(deep=False).assign_attrs(
        {k: v for k, v in got.attrs.items() if k not in PROVENANCE}),
        reference.drop_attrs(deep=False).assign_attrs(strip))  # fmt: skip


@pytest.mark.slow
def test_concurrent_studies_equal_their_serial_references_and_a_contended_one_is_refused(
    tmp_path,
):
    env = {**os.environ, "MPLBACKEND": "Agg", "NEURORAT_JAX_CACHE": str(tmp_path / "cache")}
    references = {}
    for name, conditions in STUDIES.items():  # one at a time: the references
        status, out, err = finish(start(conditions, tmp_path / "serial" / name, env))
        assert status == 0, err
        references[name] = load(tmp_path / "serial" / name / "study.nc")

    contended = tmp_path / "contended"
    first = start(STUDIES["amygdala"], contended, env)
    deadline = time.monotonic() + 300
    while not (contended / ".neurorat.lock").exists():  # the first writer holds the folder
        assert first.poll() is None and time.monotonic() < deadline, first.communicate()
        time.sleep(0.01)
    running = {name: start(conditions, tmp_path / "concurrent" / name, env)
               for name, conditions in STUDIES.items()}  # fmt: skip
    second = start(STUDIES["amygdala"], contended, env)

    status, _, err = finish(second)
    assert status == 2, err
    assert "is in use by" in err and f"pid {first.pid}" in err, err
    for name, process in running.items():
        status, _, err = finish(process)
        assert status == 0, (name, err)
        assert "Traceback" not in err, err
        same_study(load(tmp_path / "concurrent" / name / "study.nc"), references[name])
    status, _, err = finish(first)
    assert status == 0, err
    same_study(load(contended / "study.nc"), references["amygdala"])
    assert len(list((contended / "batches").glob("batch-*.nc"))) == 2  # none overwritten
    assert not (contended / ".neurorat.lock").exists()
