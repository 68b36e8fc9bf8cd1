"""A recorded plus-maze run streamed to disk chunk by chunk (``PlusMazeExperiment.run(out=...)``)
writes the same NetCDF file as saving the in-memory recording, and holds no chunk itself."""

import numpy as np
import pytest

from neurorat.experiments.plus_maze.experiment import PlusMazeExperiment, PlusMazeProtocol
from neurorat.recordings.netcdf import load, save
from neurorat.runtime.chunks import scan_in_chunks
from neurorat.runtime.recording import Recording


@pytest.fixture(scope="module")
def experiment():
    return PlusMazeExperiment("kinematic", protocol=PlusMazeProtocol(20, 20, 20))


def test_a_streamed_recording_is_the_saved_recording(experiment, tmp_path):
    in_memory = experiment.run(
        3, "amygdala", recording=Recording(chunk_steps=25)
    )  # 3 chunks: 25, 25, 10 steps
    save(in_memory, tmp_path / "saved.nc")
    streamed = experiment.run(
        3, "amygdala", recording=Recording(chunk_steps=25, file=tmp_path / "streamed.nc")
    )
    try:
        assert streamed.identical(load(tmp_path / "saved.nc"))
        assert load(tmp_path / "streamed.nc").identical(load(tmp_path / "saved.nc"))
        for name in in_memory.variables:
            np.testing.assert_array_equal(streamed[name].values, in_memory[name].values)
            assert streamed[name].dtype == in_memory[name].dtype, name
    finally:
        streamed.close()
    # the chunks' temporary folder is gone
    assert sorted(p.name for p in tmp_path.iterdir()) == ["saved.nc", "streamed.nc"]


def test_the_chunk_folder_is_removed_when_a_run_fails(experiment, tmp_path, monkeypatch):
    def fail(*args, **kwargs):
        raise RuntimeError("disk full")

    monkeypatch.setattr("neurorat.recordings.netcdf.save", fail)
    with pytest.raises(RuntimeError, match="disk full"):
        experiment.run(0, recording=Recording(chunk_steps=30, file=tmp_path / "recording.nc"))
    assert list(tmp_path.iterdir()) == []


def test_scan_in_chunks_keeps_what_keep_returns():
    seen = []

    def run_chunk(carry, begin, stop):
        return carry + (stop - begin), {"steps": np.arange(begin, stop)}

    def keep(begin, stop, out):
        seen.append(out["steps"].tolist())
        return (begin, stop)

    carry, pieces = scan_in_chunks(run_chunk, 0, 7, 3, keep=keep)
    assert carry == 7 and pieces == [(0, 3), (3, 6), (6, 7)]
    assert seen == [[0, 1, 2], [3, 4, 5], [6]]


def test_a_streamed_recording_reads_lazily(experiment, tmp_path):
    ds = experiment.run(1, recording=Recording(chunk_steps=25, file=tmp_path / "recording.nc"))
    with ds:
        assert not isinstance(ds["x"].variable._data, np.ndarray)  # not loaded yet
        assert ds.sizes["time"] == 60 and float(ds["x"].isel(time=-1)) == float(ds["x"][-1])
