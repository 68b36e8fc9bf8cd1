"""The `selection` and `selection-sweep` commands, run through click's test runner."""

import json

import click
import numpy as np
import pytest
from click.testing import CliRunner

import neurorat.experiments.selection.experiment as experiments
from neurorat.cli.selection import selection, selection_sweep
from neurorat.recordings.netcdf import load


@pytest.fixture(scope="module")
def cli():
    group = click.Group("neurorat")
    group.add_command(selection)
    group.add_command(selection_sweep)
    return group


def run(cli, *args):
    return CliRunner().invoke(cli, list(args), catch_exceptions=False)


def test_selection_writes_files_and_prints_the_table(cli, tmp_path):
    result = run(cli, "selection", "--out", str(tmp_path / "a"))
    assert result.exit_code == 0, result.output
    assert (tmp_path / "a" / "selection.png").stat().st_size > 10_000
    ds = load(tmp_path / "a" / "selection.nc")
    assert ds.gpi.dims == ("time", "channel") and ds.sizes["time"] == 5000
    assert {"stn", "gpe", "striatum_d1", "striatum_d2", "salience"} <= set(ds.data_vars)
    assert "phase" in ds.coords
    lines = result.output.splitlines()
    assert any(line.startswith("2: c1=0.4") and line.endswith("channel 1") for line in lines)
    assert any(line.startswith("3: c1=0.4 c2=0.6") and line.endswith("channel 2") for line in lines)


def test_lesion_through_the_cli_changes_the_output(cli, tmp_path):
    result = run(
        cli,
        "selection",
        "--lesion",
        "stn=0.5",
        "--lesion",
        "dopamine=0.05",
        "--out",
        str(tmp_path / "b"),
    )
    assert result.exit_code == 0, result.output
    assert "stn=0.5+dopamine=0.05" in result.output
    lesioned = load(tmp_path / "b" / "selection.nc")
    assert lesioned.attrs["lesion"] == "stn=0.5+dopamine=0.05"
    run(cli, "selection", "--out", str(tmp_path / "c"))
    intact = load(tmp_path / "c" / "selection.nc")
    assert np.max(np.abs(lesioned.gpi.values - intact.gpi.values)) > 0.05


def test_bad_lesion_fails_before_simulating(cli, tmp_path, monkeypatch):
    def boom(*args, **kwargs):
        raise AssertionError("simulated despite a bad lesion")

    monkeypatch.setattr(experiments, "standard_experiment", boom)
    result = CliRunner().invoke(cli, ["selection", "--lesion", "stm", "--out", str(tmp_path)])
    assert result.exit_code == 2
    assert "did you mean 'stn'" in result.output and "--lesion" in result.output
    result = CliRunner().invoke(cli, ["selection", "--lesion", "stn=2", "--out", str(tmp_path)])
    assert result.exit_code == 2 and "outside [0, 1]" in result.output
    result = CliRunner().invoke(cli, ["selection", "--variant", "gpr", "--out", str(tmp_path)])
    assert result.exit_code == 2 and "did you mean 'gpr2001'" in result.output
    assert not (tmp_path / "selection.nc").exists()


def test_selection_sweep(cli, tmp_path):
    result = run(
        cli, "selection-sweep", "--step", "0.25", "--duration", "1.0", "--out", str(tmp_path)
    )
    assert result.exit_code == 0, result.output
    grid = load(tmp_path / "sweep.nc")
    assert grid.efficiency.dims == ("salience_1", "salience_2", "channel")
    assert grid.sizes["salience_1"] == 5
    assert (tmp_path / "sweep.png").exists()


def test_the_dopamine_printed_is_the_one_used(cli, tmp_path):
    result = run(cli, "selection", "--dopamine", "0.3", "--out", str(tmp_path / "a"))
    assert result.exit_code == 0, result.output
    assert "dopamine 0.3," in result.output
    result = run(cli, "selection", "--dopamine", "0.3", "--lesion", "dopamine=0.05", "--out",
                 str(tmp_path / "b"))  # fmt: skip
    assert result.exit_code == 0, result.output
    assert "dopamine 0.05," in result.output and "dopamine 0.3," not in result.output
    ds = load(tmp_path / "b" / "selection.nc")
    assert json.loads(ds.attrs["parameters"])["dopamine"] == pytest.approx(0.05)


def test_the_output_folder_is_checked_before_simulating(cli, tmp_path, monkeypatch):
    def boom(*args, **kwargs):
        raise AssertionError("simulated despite an unwritable --out")

    monkeypatch.setattr(experiments, "standard_experiment", boom)
    monkeypatch.setattr(experiments, "efficiency_sweep", boom)
    (tmp_path / "file").write_text("x")
    for command in ("selection", "selection-sweep"):
        result = CliRunner().invoke(cli, [command, "--out", str(tmp_path / "file" / "sub")])
        assert result.exit_code == 2 and "is a file, not a folder" in result.output
