"""NWB export of recordings (``neurorat export``, ``neurorat.exchange.to_nwb``): every file
passes nwbinspector (no critical or best-practice-violation message) and reads back with pynwb
to the NetCDF's values."""

from __future__ import annotations

import json
import subprocess
import sys

import click
import numpy as np
import pynwb
import pytest
import xarray as xr
from click.testing import CliRunner
from nwbinspector import Importance, inspect_nwbfile

import neurorat as nr
import neurorat.cli
from neurorat.cli._output import prepare_output
from neurorat.cli.export import export
from neurorat.exchange import ExportError, export_nwb, to_nwb
from neurorat.exchange.nwb import file_names


@pytest.fixture(scope="module")
def maze_nc(tmp_path_factory):
    """A short kinematic plus-maze recording (200 steps per stage: touches and rewards)."""
    out = tmp_path_factory.mktemp("maze") / "pm"
    args = ["run", "plus-maze", "--physics", "kinematic", "--steps-per-stage", "200",
            "--out", str(out)]  # fmt: skip
    result = CliRunner().invoke(neurorat.cli.main, args)
    assert result.exit_code == 0, result.output
    return out / "recording.nc"


@pytest.fixture(scope="module")
def simulated():
    """``simulate`` output of the basal ganglia: 2 lesions x 2 seeds, salience recorded."""
    salience = np.zeros((300, 3), np.float32)
    salience[100:, 0], salience[200:, 1] = 0.4, 0.6
    return nr.simulate(nr.models.basal_ganglia(3), {"salience": salience}, 0.001,
                       conditions=["sham", "stn"], seed=[1, 2],
                       recording=["salience", "stn", "gpe", "gpi"])  # fmt: skip


@pytest.fixture
def cli(monkeypatch):
    """``neurorat ...`` through ``neurorat.cli.main`` with ``export`` registered."""
    monkeypatch.setitem(neurorat.cli.COMMANDS, "export", ("neurorat.cli.export", "export"))

    def invoke(*args):
        return CliRunner().invoke(neurorat.cli.main, [str(a) for a in args])

    return invoke


def assert_inspector_clean(path):
    """No nwbinspector message of best-practice-violation importance or above, except
    ``check_subject_exists`` in a file without a subject: a circuit simulated without an
    animal has none (DANDI, which nwbinspector's check serves, takes only rat recordings:
    ``neurorat export --dandi`` refuses the others)."""
    with pynwb.NWBHDF5IO(str(path), "r") as io:
        animal = io.read().subject is not None
    bad = [m for m in inspect_nwbfile(nwbfile_path=str(path))
           if m.importance.value >= Importance.BEST_PRACTICE_VIOLATION.value
           and (animal or m.check_function_name != "check_subject_exists")]  # fmt: skip
    assert not bad, [(m.importance.name, m.check_function_name, m.message) for m in bad]


def read(path):
    io = pynwb.NWBHDF5IO(str(path), "r")
    return io, io.read()


def covered(table, times, dt, **where) -> np.ndarray:
    """Which sample times (ends of steps) lie inside the table's intervals (rows matching
    ``where``)."""
    df = table.to_dataframe()
    for column, value in where.items():
        df = df[df[column] == value]
    mask = np.zeros(times.shape, bool)
    for start, stop in zip(df.start_time, df.stop_time, strict=True):
        mask |= (times > start + dt / 2) & (times < stop + dt / 2)
    return mask


def test_maze_recording_round_trips(maze_nc, cli, tmp_path):
    ds = nr.load(maze_nc)
    assert ds.touching.any() and (ds.reward > 0).any() and ds.centre_entered.any()
    out = tmp_path / "rec.nwb"
    result = cli("export", maze_nc, "--format", "nwb", "--out", out)
    assert result.exit_code == 0, result.output
    assert_inspector_clean(out)
    times, dt = ds.time.values, float(ds.attrs["dt"])
    io, f = read(out)
    with io:
        brain = f.acquisition
        for name, area in (("ventral.gpi", "ventral_basal_ganglia"), ("place_cells", "hippocampus"),
                           ("amygdala", "amygdala"), ("dorsal.stn", "dorsal_basal_ganglia")):  # fmt: skip
            ts = brain[name]
            np.testing.assert_array_equal(ts.data[:], ds[name].values)
            np.testing.assert_allclose(ts.get_timestamps(), times, atol=1e-9)
            assert f"area {area}" in ts.description and ts.unit == "dimensionless rate"
        assert "forward-left" in brain["ventral.gpi"].comments
        assert "dorsal_override" in brain["ventral.gpi"].comments
        behavior = f.acquisition  # simulated signals; derived read-outs in processing
        assert "brain" not in f.processing
        derived = f.processing["behavior"]
        for name in ("clean_selection", "mode", "learnt_place_value", "pi_position"):
            assert name in derived.data_interfaces and name not in f.acquisition, name
        np.testing.assert_array_equal(derived["mode"].data[:], ds["mode"].values)
        for name in ("lit", "reward", "sensor_whiskers", "ventral.gpi"):
            assert name in f.acquisition, name
        position = behavior["position"]
        np.testing.assert_array_equal(position.data[:], np.stack([ds.x, ds.y], axis=1))
        assert position.unit == "meters" and "maze centre" in position.reference_frame
        np.testing.assert_array_equal(behavior["heading"].data[:], ds.yaw)
        np.testing.assert_array_equal(derived["wheels"].data[:], ds.wheels.values)
        np.testing.assert_array_equal(behavior["reward"].data[:], ds.reward.values)
        # stages as epochs, lights and touches as intervals, rewards and centre entries as events
        epochs = f.epochs.to_dataframe()
        assert list(epochs.stage) == ["pretraining", "training", "recall"]
        for stage in epochs.stage:
            np.testing.assert_array_equal(
                covered(f.epochs, times, dt, stage=stage), ds.stage.values == stage
            )
        for table, var in (("lights", "lit"), ("touches", "touching")):
            for arm in ds.arm.values:
                np.testing.assert_array_equal(
                    covered(f.intervals[table], times, dt, arm=arm), ds[var].sel(arm=arm).values
                )
        rewards = f.events["rewards"].to_dataframe()
        given = ds.reward.values > 0
        np.testing.assert_allclose(rewards.timestamp, times[given])
        np.testing.assert_array_equal(rewards.amount, ds.reward.values[given])
        centre = f.events["centre_entries"].to_dataframe()
        np.testing.assert_allclose(centre.timestamp, times[ds.centre_entered.values])
        cells = f.analysis["cell"].to_dataframe()
        np.testing.assert_array_equal(cells.place_recruited_at, ds.place_recruited_at.values)
        # lesion, seed, parameters and provenance
        notes = json.loads(f.notes)
        assert notes["lesion"] == "sham" and notes["seed"] == 0 and f.surgery.endswith("sham")
        assert notes["source_attrs"]["brain"] == json.loads(ds.attrs["brain"])
        assert notes["source_attrs"]["protocol"]["training"] == 200
        assert notes["source_attrs"]["command_line"] == ds.attrs["command_line"]
        assert f.session_id == "plus-maze_sham_seed0" and f.source_script.startswith("neurorat ")
        assert f.subject.subject_id == "rat-sham-seed0"
        assert f.subject.species == "Rattus norvegicus"


def test_simulate_output_one_file_per_condition_and_seed(simulated, tmp_path):
    paths = to_nwb(simulated, tmp_path / "nwb", stem="bg")
    names = sorted(p.name for p in paths)
    assert names == ["bg_sham_seed1.nwb", "bg_sham_seed2.nwb", "bg_stn_seed1.nwb",
                     "bg_stn_seed2.nwb"]  # fmt: skip
    for path in paths:
        assert_inspector_clean(path)
        condition, seed = path.stem.split("_")[1], int(path.stem.split("seed")[1])
        run = simulated.sel(condition=condition, seed=seed)
        io, f = read(path)
        with io:
            for name in ("stn", "gpe", "gpi"):
                ts = f.acquisition[name]
                np.testing.assert_array_equal(ts.data[:], run[name].values)
                assert "area basal_ganglia" in ts.description
                assert "columns along axis 1 (channel): 1, 2, 3" in ts.comments
            np.testing.assert_array_equal(f.stimulus["salience"].data[:], run.salience.values)
            np.testing.assert_allclose(f.stimulus["salience"].get_timestamps(), run.time.values)
            notes = json.loads(f.notes)
            assert notes["lesion"] == condition and notes["seed"] == seed
            assert notes["parameters"] == {"dopamine": 0.2}
            assert f.surgery == f"simulated lesion: {condition}"
            assert f.subject is None  # a circuit without an animal has no subject
            assert f.session_id == f"simulation_{condition}_seed{seed}"


def test_recorded_study_one_file_per_condition_and_seed(cli, tmp_path):
    ds = nr.studies.study("selection", {"sham": "sham", "no-stn": "stn"}, [3, 7], record=True,
                          protocol_options={"phase_duration": 0.2})  # fmt: skip
    nr.save(ds, tmp_path / "study.nc")
    result = cli("export", tmp_path / "study.nc", "--out", tmp_path / "nwb")
    assert result.exit_code == 0, result.output
    files = sorted(p.name for p in (tmp_path / "nwb").glob("*.nwb"))
    assert files == ["study_no-stn_seed3.nwb", "study_no-stn_seed7.nwb", "study_sham_seed3.nwb",
                     "study_sham_seed7.nwb"]  # fmt: skip
    for condition, lesion in (("sham", "sham"), ("no-stn", "stn")):
        for seed in (3, 7):
            path = tmp_path / "nwb" / f"study_{condition}_seed{seed}.nwb"
            assert_inspector_clean(path)
            run = ds.sel(condition=condition, seed=seed)
            io, f = read(path)
            with io:
                gpi = f.acquisition["gpi"]
                np.testing.assert_array_equal(gpi.data[:], run.rec_gpi.values)
                assert "area basal_ganglia" in gpi.description
                assert list(f.epochs.to_dataframe().phase) == [1, 2, 3, 4, 5]
                metrics = f.analysis["metrics"].to_dataframe()
                assert metrics.clean_switch[0] == int(run.clean_switch)
                notes = json.loads(f.notes)
                assert (notes["condition"], notes["lesion"], notes["seed"]) == (
                    condition, lesion, seed)  # fmt: skip
    # one run of the study into one file
    one = tmp_path / "one.nwb"
    result = cli("export", tmp_path / "study.nc", "--out", one, "--condition", "no-stn",
                 "--seed", "7")  # fmt: skip
    assert result.exit_code == 0, result.output
    io, f = read(one)
    with io:
        np.testing.assert_array_equal(
            f.acquisition["stn"].data[:], ds.rec_stn.sel(condition="no-stn", seed=7)
        )


def test_refusals_are_usage_errors_before_writing(maze_nc, simulated, cli, tmp_path):
    nr.save(simulated, tmp_path / "sim.nc")
    (tmp_path / "notes.nc").write_text("not a recording\n")
    xr.Dataset({"a": ("x", [1.0, 2.0])}).to_netcdf(tmp_path / "foreign.nc")
    bare = nr.studies.study("selection", ["sham"], 1,
                            protocol_options={"phase_duration": 0.2})  # fmt: skip
    nr.save(bare, tmp_path / "bare.nc")
    out = tmp_path / "out"
    cases = [
        ((maze_nc, "--format", "nbw", "--out", out / "a.nwb"), "did you mean 'nwb'"),
        ((tmp_path / "missing.nc", "--out", out / "a.nwb"), "does not exist"),
        ((tmp_path / "notes.nc", "--out", out / "a.nwb"), "is not a NetCDF file"),
        ((tmp_path / "foreign.nc", "--out", out / "a.nwb"), "not a neurorat recording"),
        ((tmp_path / "bare.nc", "--out", out / "a.nwb"), "without record=True"),
        ((tmp_path / "sim.nc", "--out", out / "a.nwb"), "holds 4 runs"),
        ((tmp_path / "sim.nc", "--out", out, "--condition", "stm"), "did you mean 'stn'"),
        ((tmp_path / "sim.nc", "--out", out, "--seed", "5"), "unknown seed '5'"),
        ((maze_nc, "--out", out / "a.nc"), "expected a .nwb file, or a folder"),
        ((maze_nc, "--out", maze_nc.parent), "holds the results of 'neurorat run'"),
    ]
    for args, message in cases:
        result = cli("export", *args)
        assert result.exit_code == 2, (args, result.output)
        assert message in result.output, (args, result.output)
        assert "Traceback" not in result.output
        assert not out.exists(), args
    assert not list(maze_nc.parent.glob("*.nwb"))
    with pytest.raises(ExportError, match="not a neurorat recording"):
        export_nwb(tmp_path / "foreign.nc", tmp_path / "x.nwb")
    with pytest.raises(FileNotFoundError, match="missing.nc"):
        export_nwb(tmp_path / "missing.nc", tmp_path / "x.nwb")
    assert not (tmp_path / "x.nwb").exists()


def test_command_object_and_folder_manifest(simulated, tmp_path):
    nr.save(simulated, tmp_path / "sim.nc")
    out = tmp_path / "nwb"
    result = CliRunner().invoke(export, [str(tmp_path / "sim.nc"), "--out", str(out),
                                         "--condition", "stn"])  # fmt: skip
    assert result.exit_code == 0, result.output
    assert sorted(p.name for p in out.glob("*.nwb")) == ["sim_stn_seed1.nwb", "sim_stn_seed2.nwb"]
    manifest = json.loads((out / "neurorat.json").read_text())
    assert manifest["command"] == "export" and manifest["options"]["condition"] == "stn"
    assert not list(out.glob(".*.tmp")), "a temporary file was left behind"
    # exporting again into the same folder adds to it (the same command's results)
    assert CliRunner().invoke(export, [str(tmp_path / "sim.nc"), "--out", str(out)]).exit_code == 0
    assert len(list(out.glob("*.nwb"))) == 4
    with pytest.raises(click.BadParameter, match="holds the results of 'neurorat export'"):
        prepare_output(out, "run", {})


def test_file_names_are_safe_and_unique():
    runs = [{"labels": {"condition": c, "seed": 0}, "condition": c, "seed": 0, "lesion": c}
            for c in ("gpe->stn", "gpe<-stn", "sham")]  # fmt: skip
    names = file_names(runs, "rec")
    assert names[2] == "rec_sham_seed0.nwb"
    assert len(set(names)) == 3 and all("/" not in n and ">" not in n for n in names)


def test_missing_pynwb_is_a_clear_error(simulated, monkeypatch, tmp_path):
    monkeypatch.setitem(sys.modules, "pynwb", None)
    with pytest.raises(ImportError, match=r"neurorat\[exchange\]"):
        to_nwb(simulated, tmp_path / "x")
    nr.save(simulated, tmp_path / "sim.nc")
    result = CliRunner().invoke(export, [str(tmp_path / "sim.nc"), "--out", str(tmp_path / "o")])
    assert result.exit_code == 1 and "neurorat[exchange]" in result.output
    assert not (tmp_path / "x").exists() and not (tmp_path / "o").exists()


def test_exchange_imports_without_loading_pynwb():
    code = "import sys, neurorat.exchange as e; e.to_nwb; print('pynwb' in sys.modules)"
    found = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                           check=True)  # fmt: skip
    assert found.stdout.strip() == "False"
