"""Damaged files are refused, naming the file and the variable, never read as data: every
NetCDF variable neurorat writes carries HDF5's Fletcher-32 checksum and a digest of its values,
and every reader (``neurorat.load``, ``plot``, ``export``, a study's batch files on resume)
checks them."""

from __future__ import annotations

import json

import h5py
import netCDF4
import numpy as np
import pytest
import xarray as xr
from click.testing import CliRunner

from neurorat.cli import main
from neurorat.errors import StudyError
from neurorat.recordings import netcdf as records_module
from neurorat.recordings.netcdf import load, save
from neurorat.studies import batch, store


def cli(*args):
    return CliRunner().invoke(main, [str(a) for a in args], catch_exceptions=False)


def one_line(result) -> str:
    lines = [line for line in result.output.strip().splitlines() if line.strip()]
    assert "Traceback" not in result.output, result.output
    return lines[-1]


def overwrite_chunk(path, variable, byte=0xFF, length=None):
    """Overwrite the first stored chunk of ``variable`` (or its first ``length`` bytes) with
    ``byte`` (0xFF over zeros is a blind spot of Fletcher-32: it works modulo 65535)."""
    with h5py.File(path, "r") as handle:
        info = handle[variable].id.get_chunk_info(0)
    size = info.size if length is None else min(length, info.size)
    with open(path, "r+b") as handle:
        handle.seek(info.byte_offset)
        handle.write(bytes([byte]) * size)


def sample() -> xr.Dataset:
    rng = np.random.default_rng(0)
    cells = rng.random((200, 16)).astype(np.float32)
    cells[:, 8:] = 0.0  # unrecruited cells: zeros
    return xr.Dataset(
        {
            "place_cells": (("time", "cell"), cells, {"units": "1"}),
            "stage": (("time",), np.array(["pretraining"] * 100 + ["recall"] * 100)),
            "reward": (("time",), rng.integers(0, 3, 200)),
            "total": ((), 2.5),
        },
        coords={"time": np.arange(1, 201) * 0.05},
        attrs={"dt": 0.05, "parameters": json.dumps({"motor.forward": 0.25})},
    )


def test_every_variable_is_written_with_checksums(tmp_path):
    path = save(sample(), tmp_path / "r.nc")
    with netCDF4.Dataset(path) as handle:
        for name, var in handle.variables.items():
            if var.ndim:
                assert var.filters()["fletcher32"], name
        assert set(handle.groups["neurorat_checksums"].ncattrs()) >= {"place_cells", "stage",
                                                                       "total", "time"}  # fmt: skip
    assert load(path).identical(sample())  # the checks add nothing to what is read


@pytest.mark.parametrize(
    "variable, byte",
    [("place_cells", 0xFF), ("place_cells", 0x00), ("reward", 0x7F), ("time", 0x00)],
)
def test_a_damaged_variable_is_refused_by_name(tmp_path, variable, byte):
    path = save(sample(), tmp_path / "r.nc")
    # place_cells' second half is zeros: 0xFF written over it passes Fletcher-32 alone
    overwrite_chunk(path, variable, byte, length=None if variable != "place_cells" else 4096)
    with pytest.raises(
        getattr(records_module, "DamagedFileError", ()), match=rf"r\.nc.*{variable!r}"
    ) as error:
        load(path)
    assert error.value.variable == variable


def overwrite_bytes(path, variable, offset, data):
    with h5py.File(path, "r") as handle:
        start = handle[variable].id.get_chunk_info(0).byte_offset
    with open(path, "r+b") as handle:
        handle.seek(start + offset)
        handle.write(data)


def test_fletcher32_alone_misses_some_damage_the_digest_catches(tmp_path):
    """Why the digests exist: Fletcher-32 sums 16-bit words modulo 65535, so 0xFFFF written
    over a 0x0000 word (the high bytes of small integers) changes nothing it checks."""
    ds = xr.Dataset({"x": (("t",), np.arange(4096, dtype=np.int64) % 5)})
    plain = tmp_path / "plain.nc"
    ds.to_netcdf(plain, encoding={"x": {"fletcher32": True}})
    overwrite_bytes(plain, "x", 4, b"\xff" * 4)
    with xr.open_dataset(plain) as read:  # HDF5 reads it without an error: wrong data
        assert read.x.values[0] != 0
    ours = save(ds, tmp_path / "ours.nc")
    overwrite_bytes(ours, "x", 4, b"\xff" * 4)
    with pytest.raises(
        getattr(records_module, "DamagedFileError", ()),
        match="variable 'x' does not match its checksum",
    ):
        load(ours)


@pytest.fixture(scope="module")
def recording(tmp_path_factory):
    out = tmp_path_factory.mktemp("run") / "run"
    result = cli("run", "plus-maze", "--steps-per-stage", "20", "--out", out)
    assert result.exit_code == 0, result.output
    return out / "recording.nc"


@pytest.mark.parametrize("command", ["plot", "export"])
def test_cli_readers_refuse_a_damaged_recording(recording, tmp_path, command):
    damaged = tmp_path / "recording.nc"
    damaged.write_bytes(recording.read_bytes())
    overwrite_chunk(damaged, "place_cells", 0xFF)
    if command == "plot":
        result = cli("plot", damaged, "--kind", "heatmap", "--out", tmp_path / "f.png")
    else:
        result = cli("export", damaged, "--out", tmp_path / "nwb")
    assert result.exit_code == 2, result.output
    line = one_line(result)
    assert str(damaged) in line and "'place_cells'" in line and "damaged" in line
    assert not (tmp_path / "f.png").exists() and not list((tmp_path).glob("nwb/*.nwb"))


def test_a_damaged_batch_is_refused_on_resume_before_any_work(tmp_path, monkeypatch):
    out = tmp_path / "study"
    args = ["lesion", "--protocol", "selection", "--condition", "sham", "--condition", "stn",
            "--seeds", "2", "--steps-per-stage", "50", "--resamples", "99", "--quiet",
            "--out", out]  # fmt: skip
    first = cli(*args)
    assert first.exit_code == 0, first.output
    damaged = store.batch_files(out)[0]
    overwrite_chunk(damaged, "clean_switch", 0xFF)
    monkeypatch.setattr(batch, "_run_batch", lambda *a, **k: pytest.fail("ran a batch"))
    again = cli(*args, "--condition", "gpe")
    assert again.exit_code == 2, again.output
    line = one_line(again)
    assert str(damaged) in line and "'clean_switch'" in line and "delete it" in line


def test_a_manifest_changed_by_one_character_is_refused_on_resume(tmp_path, monkeypatch):
    from neurorat.studies import study

    out = tmp_path / "study"
    study("selection", ["sham", "stn"], 2, out=out, protocol_options={"phase_duration": 0.05})
    path = out / store.MANIFEST
    text = path.read_text()
    assert '"digest": "sha256:' in text
    # still valid JSON and schema, but not what was written: a key and a value each
    for old, new in (
        ('"dopamine"', '"dopamin "'),
        ('"phase_duration": 0.05', '"phase_duration": 0.06'),
    ):
        assert old in text
        path.write_text(text.replace(old, new, 1))
        monkeypatch.setattr(batch, "_run_batch", lambda *a, **k: pytest.fail("ran a batch"))
        with pytest.raises(StudyError, match="damaged or was edited by hand"):
            store.read_manifest(out)
        result = cli("lesion", "--protocol", "selection", "--condition", "sham", "--seeds", "2",
                     "--steps-per-stage", "50", "--quiet", "--out", out)  # fmt: skip
        assert result.exit_code == 2 and "digest does not match" in one_line(result)
    path.write_text(text)  # restored: read as written
    assert store.read_manifest(out)["parameters"]["dopamine"] == 0.2
