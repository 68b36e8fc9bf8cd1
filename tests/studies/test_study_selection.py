"""The basal ganglia selection protocol through ``study``."""

from __future__ import annotations

import json

import numpy as np
import pytest
import xarray as xr

from neurorat.studies import StudyError, batch, study


@pytest.fixture(scope="module")
def ds():
    return study("selection", ["sham", "stn", "dopamine=0.05"], 3, batch_size=4,
                 protocol_options={"phase_duration": 0.5})  # fmt: skip


def test_selection_study_metrics(ds):
    assert ds.attrs["study_protocol"] == "selection" and ds.attrs["physics"] == "none"
    assert list(ds.condition.values) == ["sham", "stn", "dopamine=0.05"]
    sham = ds.sel(condition="sham")
    # the reference result: channel 1 selected in phase 2, channel 2 takes over in phase 3
    assert (sham.selected_phase2 == 1).all() and (sham.selected_phase3 == 2).all()
    assert (sham.clean_switch == 1).all()
    # an STN lesion breaks the clean switch: both channels dis-inhibited in phase 3
    stn = ds.sel(condition="stn")
    assert (stn.clean_switch == 0).all()
    assert float(stn.efficiency_c1_phase3.mean()) > float(sham.efficiency_c1_phase3.mean()) + 0.5
    # deterministic model: seeds only replicate
    for name in ("efficiency_c1_phase2", "resting_level"):
        values = ds[name].values
        assert np.all(values == values[:, :1])


def test_selection_study_records_and_validates(tmp_path):
    rec = study("selection", {"sham": "sham", "no-stn": "stn"}, 2, record=True,
                protocol_options={"phase_duration": 0.2}, out=tmp_path / "s")  # fmt: skip
    assert rec["rec_gpi"].dims == ("condition", "seed", "time", "channel")
    assert rec.sizes["time"] == 1000 and (tmp_path / "s" / "study.nc").exists()
    last = rec["rec_gpi"].isel(time=-1)
    assert not np.allclose(last.sel(condition="sham"), last.sel(condition="no-stn"))
    with pytest.raises(StudyError, match="did you mean 'dopamine'"):
        study("selection", ["sham"], 1, protocol_options={"dopamin": 0.3})
    with pytest.raises(StudyError, match="unknown physics"):
        study("selection", ["sham"], 1, physics="mujoco")


def test_seed_text_and_resuming_without_seeds(tmp_path, monkeypatch):
    out = tmp_path / "s"
    options = {"phase_duration": 0.05}
    ds = study("selection", ["sham", "stn"], "1000-1002", out=out,
               protocol_options=options)  # fmt: skip
    assert ds.seed.values.tolist() == [1000, 1001, 1002]
    assert json.loads((out / "manifest.json").read_text())["seeds"] == {"start": 1000,
                                                                         "stop": 1003}  # fmt: skip
    # an older version's manifest (format 2, without a digest) lists its seeds; a resume
    # without seeds takes them
    manifest = json.loads((out / "manifest.json").read_text())
    del manifest["digest"]
    older = {**manifest, "format": "neurorat-study/2", "seeds": [1000, 1001, 1002]}
    (out / "manifest.json").write_text(json.dumps(older))
    monkeypatch.setattr(batch, "_run_batch", lambda *a, **k: pytest.fail("ran a batch"))
    again = study("selection", ["sham", "stn"], out=out, protocol_options=options)
    xr.testing.assert_identical(again.drop_attrs(), ds.drop_attrs())
    with pytest.raises(StudyError, match="given twice"):
        study("selection", ["sham"], "3,5,3", protocol_options=options)
