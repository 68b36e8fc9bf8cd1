"""Bad input to the command line is refused before any work: one line, exit status 2.

Unwritable outputs, folders holding another command's results, non-finite or out-of-range
numbers, misspelt commands; and every option has help text (issue 10, items 1, 5, 7 and 9).
"""

from __future__ import annotations

import os
import shutil
import subprocess

import click
import pytest
from click.testing import CliRunner

import neurorat.environments
import neurorat.experiments.plus_maze.experiment as plus_maze
import neurorat.experiments.selection.experiment as selection_experiments
from neurorat.cli import COMMANDS, main
from neurorat.cli._output import MANIFEST, prepare_output


@pytest.fixture
def no_work(monkeypatch):
    """Every command's computation fails the test if it is reached."""

    def boom(*args, **kwargs):
        raise AssertionError("the command started computing despite bad input")

    monkeypatch.setattr(plus_maze, "PlusMazeExperiment", boom)
    monkeypatch.setattr(selection_experiments, "standard_experiment", boom)
    monkeypatch.setattr(selection_experiments, "efficiency_sweep", boom)
    monkeypatch.setattr(neurorat.environments, "PlusMaze", boom)


def invoke(*args):
    return CliRunner().invoke(main, [str(a) for a in args])


def assert_usage_error(result, *expected):
    """Exit status 2, one error line (no traceback) containing every ``expected`` text."""
    assert result.exit_code == 2, (result.exit_code, result.output, result.exception)
    assert isinstance(result.exception, SystemExit)
    errors = [line for line in result.output.splitlines() if line.startswith("Error:")]
    assert len(errors) == 1, result.output
    assert "Traceback" not in result.output
    for text in expected:
        assert text in errors[0], result.output


FOLDER_COMMANDS = {
    "run": ["run", "plus-maze", "--physics", "kinematic"],
    "selection": ["selection"],
    "selection-sweep": ["selection-sweep"],
    "maze": ["maze"],
}


@pytest.fixture
def unwritable(tmp_path):
    """A folder nothing can be written into: immutable (root) or read-only (other users)."""
    folder = tmp_path / "locked"
    folder.mkdir()
    if os.geteuid() == 0:
        chattr = shutil.which("chattr")
        if chattr is None or subprocess.run([chattr, "+i", folder]).returncode != 0:
            pytest.skip("cannot make a folder immutable here (chattr +i failed)")
        yield folder
        subprocess.run([chattr, "-i", folder], check=True)
    else:
        folder.chmod(0o555)
        yield folder
        folder.chmod(0o755)


@pytest.mark.parametrize("command", FOLDER_COMMANDS)
def test_unwritable_out_folder_is_refused_before_any_work(command, tmp_path, unwritable, no_work):
    args = FOLDER_COMMANDS[command]
    a_file = tmp_path / "a_file"
    a_file.write_text("not a folder")
    cases = [
        ("/proc/neurorat-x", "cannot write into /proc/neurorat-x"),
        (a_file / "sub", "is a file, not a folder"),
        (a_file, "is a file"),
        (unwritable, "cannot write into"),
        (unwritable / "sub", "cannot write into"),
    ]
    for out, message in cases:
        assert_usage_error(invoke(*args, "--out", out), "'--out'", message)
    assert a_file.read_text() == "not a folder"
    assert list(unwritable.iterdir()) == []


@pytest.mark.parametrize("command", ["describe", "plot"])
def test_unwritable_out_file_is_refused_before_any_work(command, tmp_path, unwritable):
    recording = tmp_path / "r.nc"
    recording.write_text("never read: --out is checked first")
    args = ["describe"] if command == "describe" else ["plot", recording, "--kind", "heatmap"]
    a_file = tmp_path / "a_file"
    a_file.write_text("x")
    for out, message in [
        ("/proc/neurorat-x/d.png", "cannot write into /proc/neurorat-x"),
        (a_file / "d.png", "is a file, not a folder"),
        (unwritable / "d.png", "cannot write into"),
        (tmp_path / "d.xyz", "expected one of .png, .svg, .pdf"),
        (tmp_path / "d", "expected one of .png, .svg, .pdf"),
    ]:
        result = invoke(*args, "--out", out)
        assert_usage_error(result, "'--out'", message)
        assert "populations:" not in result.output  # describe printed nothing first
    assert not (tmp_path / "d.xyz").exists() and list(unwritable.iterdir()) == []


def test_selection_does_not_overwrite_a_plus_maze_run(tmp_path, no_work):
    legacy = tmp_path / "old_run"  # written before manifests existed: recognised by its files
    legacy.mkdir()
    (legacy / "recording.nc").write_bytes(b"run")
    (legacy / "selection.png").write_bytes(b"the run's figure")
    result = invoke("selection", "--out", legacy)
    assert_usage_error(result, "holds the results of 'neurorat run'")
    assert (legacy / "selection.png").read_bytes() == b"the run's figure"
    assert not (legacy / MANIFEST).exists()

    run_folder = prepare_output(tmp_path / "run", "run", {"seed": 0})
    assert_usage_error(invoke("selection", "--out", run_folder), "'neurorat run'")
    assert_usage_error(invoke("selection-sweep", "--out", run_folder), "'neurorat run'")
    assert_usage_error(invoke("maze", "--out", run_folder), "'neurorat run'")


def test_run_into_a_selection_folder_is_refused(tmp_path, no_work):
    out = prepare_output(tmp_path / "sel", "selection", {})
    result = invoke("run", "plus-maze", "--physics", "kinematic", "--out", out)
    assert_usage_error(result, "holds the results of 'neurorat selection'")
    out = prepare_output(tmp_path / "study", "lesion", {})
    assert_usage_error(invoke("run", "plus-maze", "--out", out), "'neurorat lesion'")


def test_rerunning_the_same_command_into_its_folder_works(tmp_path):
    out = tmp_path / "sweep"
    for _ in range(2):
        result = invoke("selection-sweep", "--step", "0.5", "--duration", "0.1", "--out", out)
        assert result.exit_code == 0, result.output
    assert sorted(p.name for p in out.iterdir()) == [MANIFEST, "sweep.nc", "sweep.png"]
    assert '"command": "selection-sweep"' in (out / MANIFEST).read_text()


@pytest.mark.parametrize(
    "args, message",
    [
        (["selection", "--dt", "nan"], "'nan' is not a finite number"),
        (["selection", "--dt", "inf"], "'inf' is not a finite number"),
        (["selection", "--dt", "-inf"], "'-inf' is not a finite number"),
        (["selection", "--dt", "2"], "2.0 is not in the range 1e-05<=x<=0.01"),
        (["selection", "--dt", "0"], "not in the range"),
        (["selection", "--dopamine", "nan"], "'nan' is not a finite number"),
        (["selection", "--channels", "1000000"], "not in the range"),
        (["selection-sweep", "--dt", "nan"], "'nan' is not a finite number"),
        (["selection-sweep", "--duration", "nan"], "'nan' is not a finite number"),
        (["selection-sweep", "--duration", "inf"], "'inf' is not a finite number"),
        (["selection-sweep", "--duration", "0"], "not in the range"),
        (["selection-sweep", "--duration", "0.0001"], "shorter than one time step"),
        (["selection-sweep", "--step", "nan"], "'nan' is not a finite number"),
        (["selection-sweep", "--step", "0"], "not in the range"),
        (["run", "plus-maze", "--steps-per-stage", "0"], "0 is not in the range x>=1"),
        (["run", "plus-maze", "--seed", "99999999999"], "seed 99999999999 is outside"),
        (["run", "plus-maze", "--seed", "-1"], "seed -1 is outside"),
        (["maze", "--seed", str(2**32)], "is outside"),
        (["maze", "--steps", "0"], "not in the range"),
    ],
)
def test_bad_numbers_are_usage_errors(args, message, tmp_path, no_work):
    out = tmp_path / "out"
    assert_usage_error(invoke(*args, "--out", out), message)
    assert not out.exists()


def test_bad_plot_numbers_are_usage_errors(tmp_path):
    recording = tmp_path / "r.nc"
    recording.write_text("never read")
    for option in (["--window", "nan", "1"], ["--time", "0", "inf"]):
        result = invoke("plot", recording, "--kind", "peth", *option, "--out", tmp_path / "p.png")
        assert_usage_error(result, "is not a finite number")


def test_a_misspelt_command_gets_a_suggestion():
    assert_usage_error(
        invoke("selectoin"), "unknown command 'selectoin'", "did you mean 'selection'?"
    )
    assert_usage_error(invoke("selection_sweep", "--help"), "did you mean 'selection-sweep'?")


def test_run_accepts_plus_maze_with_an_underscore(tmp_path, monkeypatch):
    class Reached(Exception):
        pass

    def reached(*args, **kwargs):
        raise Reached

    monkeypatch.setattr(plus_maze, "PlusMazeExperiment", reached)
    result = invoke("run", "plus_maze", "--physics", "kinematic", "--out", tmp_path / "r")
    assert isinstance(result.exception, Reached), result.output
    assert '"protocol": "plus-maze"' in (tmp_path / "r" / MANIFEST).read_text()


def test_every_option_of_every_command_has_help_text():
    ctx = click.Context(main)
    missing = [f"neurorat {p.opts[0]}" for p in main.get_params(ctx) if not p.help]
    for name in COMMANDS:
        command = main.get_command(ctx, name)
        with click.Context(command, info_name=name, parent=ctx) as sub:
            params = command.get_params(sub)
        missing += [
            f"neurorat {name} {p.opts[0]}"
            for p in params
            if isinstance(p, click.Option) and not (p.help or "").strip()
        ]
    assert not missing, "options without help text: " + ", ".join(missing)


@pytest.mark.parametrize(
    "args",
    [
        ["run", "plus-maze", "--physics", "kinematic", "--lesion", "stn@600:700"],
        ["run", "plus-maze", "--lesion", "hippocampus@99999:100000steps"],
        ["selection", "--lesion", "stn@6:7"],
        ["selection", "--lesion", "stn@-5:-1"],
        ["selection-sweep", "--duration", "1", "--lesion", "stn@2:3"],
    ],
)
def test_a_lesion_window_outside_the_run_is_refused_first(args, tmp_path, no_work):
    out = tmp_path / "out"
    assert_usage_error(invoke(*args, "--out", out), "'--lesion'", "would never act")
    assert not out.exists()


def test_a_bad_core_count_in_the_environment_is_refused(no_work, monkeypatch, tmp_path):
    monkeypatch.setenv("NEURORAT_CORES", "0")
    out = tmp_path / "study"
    result = invoke("lesion", "--protocol", "plus-maze", "--condition", "sham", "--seeds", "0-3",
                    "--out", out)  # fmt: skip
    assert result.exit_code == 2
    assert "NEURORAT_CORES='0': expected a whole number of cores" in result.output
    assert "Traceback" not in result.output and not out.exists()
