"""`neurorat fit` on the command line: a tiny fit end to end, resumed by rerunning the same
command, and bad input refused with one line and exit 2 before anything runs; `--params FILE`
on run, lesion and replicate."""

from __future__ import annotations

import json

import numpy as np
import pytest
from click.testing import CliRunner

from neurorat.cli import main
from neurorat.fit.parameter_file import write_parameters
from neurorat.recordings.netcdf import load

TINY = ["--population", "4", "--generations", "1", "--seeds", "0-1", "--batch-size", "16",
        "--steps-per-stage", "40", "--quiet"]  # fmt: skip


def invoke(*args):
    return CliRunner().invoke(main, [str(a) for a in args])


def refused(result, *words):
    """Exit 2 with a one-line error naming ``words``, no traceback."""
    assert result.exit_code == 2, result.output
    assert result.exception is None or isinstance(result.exception, SystemExit)
    assert "Traceback" not in result.output
    errors = [line for line in result.output.splitlines() if line.startswith("Error:")]
    assert len(errors) == 1, result.output
    for word in words:
        assert word in errors[0], result.output


def test_fit_end_to_end_then_resumed_by_the_same_command(tmp_path):
    out = tmp_path / "fit"
    first = invoke("fit", *TINY, "--out", out)
    assert first.exit_code == 0, first.output
    assert "fit of 8 parameters to 13 targets" in first.output
    assert (
        "each generation: one study of 4 candidates x 2 groups (sham, amygdala) x 2 rats "
        "(development seeds 0-1) = 16 runs"
    ) in first.output
    assert "| clean_selection_pretraining | within | 94.5% |" in first.output  # the report
    assert "1 generations; wrote" in first.output
    for name in ("fit.nc", "best.toml", "convergence.png", "tradeoff.png", "report.md"):
        assert (out / name).stat().st_size > 0
    assert json.loads((out / "neurorat.json").read_text())["command"] == "fit"
    before = load(out / "fit.nc")
    again = invoke("fit", *TINY[:3], "2", *TINY[4:], "--out", out)  # --generations 2
    assert again.exit_code == 0, again.output
    assert "resuming" in again.output and "1 generations already done" in again.output
    after = load(out / "fit.nc")
    assert after.sizes["generation"] == 2
    np.testing.assert_array_equal(after["unit"].values[:1], before["unit"].values)


@pytest.mark.parametrize(
    ("args", "words"),
    [
        (["--seeds", "1000-1015"], ["seed 1000 is outside the development range 0-99"]),
        (["--free", "motor.disinhibiton=0.3:0.9"], ["did you mean 'motor.disinhibition'"]),
        (["--free", "motor.disinhibition=0.3:1.2"], ["outside the declared range [0, 1]"]),
        (["--free", "motor.disinhibition"], ["PATH=LOW:HIGH"]),
        (["--free", "brain.capacity=10:200"], ["brain.capacity", "static"]),
        (["--population", "3"], ["population must be at least 4"]),
        (["--sigma", "2"], ["sigma"]),
    ],
)
def test_bad_input_is_one_line_and_exit_2(tmp_path, no_run, args, words):
    result = invoke("fit", *TINY, *args, "--out", tmp_path / "fit")
    refused(result, *words)
    assert not (tmp_path / "fit").exists()


def test_bad_target_file_and_foreign_folder(tmp_path, no_run):
    bad = tmp_path / "t.toml"
    bad.write_text('[[targets]]\nmeasure = "clean_selection_recal"\ntarget = 1\n'
                   'tolerance = 0.1\nsource = "x"\n')  # fmt: skip
    refused(invoke("fit", *TINY, "--targets", bad, "--out", tmp_path / "a"),
            "unknown measure 'clean_selection_recal'", "did you mean 'clean_selection_recall'")  # fmt: skip
    refused(invoke("fit", *TINY, "--targets", tmp_path / "none.toml", "--out", tmp_path / "b"),
            "cannot read the target file")  # fmt: skip
    other = tmp_path / "other"
    other.mkdir()
    (other / "study.nc").write_text("not a fit")
    refused(invoke("fit", *TINY, "--out", other), "not empty and holds no fit")


# ------------------------------------------------------------------ --params FILE elsewhere
def params_file(tmp_path, **values):
    values = values or {"motor.disinhibition": 0.6, "sensory.frontal_bias": 0.04}
    return write_parameters(tmp_path / "best.toml", values, source="a test")


def test_run_takes_a_parameter_file_and_it_changes_the_rat(tmp_path):
    common = ["run", "plus-maze", "--physics", "kinematic", "--steps-per-stage", "150",
              "--seed", "3"]  # fmt: skip
    plain = invoke(*common, "--out", tmp_path / "plain")
    assert plain.exit_code == 0, plain.output
    fitted = invoke(*common, "--params", params_file(tmp_path), "--out", tmp_path / "fitted")
    assert fitted.exit_code == 0, fitted.output
    assert "parameter file" in fitted.output
    a = load(tmp_path / "plain" / "recording.nc")
    b = load(tmp_path / "fitted" / "recording.nc")
    position = next(v for v in ("x", "position", "pos") if v in a)
    assert not np.allclose(a[position].values, b[position].values)


def test_run_refuses_a_parameter_set_twice_or_a_bad_file(tmp_path, no_run):
    path = params_file(tmp_path)
    common = ["run", "plus-maze", "--physics", "kinematic", "--steps-per-stage", "20"]
    refused(invoke(*common, "--params", path, "--set", "motor.disinhibition=0.5",
                   "--out", tmp_path / "o"), "set by both --set and --params")  # fmt: skip
    bad = tmp_path / "bad.toml"
    bad.write_text('[parameters]\n"motor.disinhibiton" = 0.5\n')
    refused(invoke(*common, "--params", bad, "--out", tmp_path / "o2"),
            "did you mean 'motor.disinhibition'")  # fmt: skip


def test_lesion_and_replicate_add_the_file_to_every_condition(tmp_path):
    path = params_file(tmp_path, **{"motor.disinhibition": 0.6})
    study = invoke("lesion", "--protocol", "plus-maze", "--condition", "sham", "--condition",
                   "amygdala", "--seeds", "1", "--steps-per-stage", "40", "--resamples", "199",
                   "--quiet", "--params", path, "--out", tmp_path / "study")  # fmt: skip
    assert study.exit_code == 0, study.output
    ds = load(tmp_path / "study" / "study.nc")
    assert list(ds.condition.values) == ["sham", "amygdala"]
    lesions = [str(v) for v in ds["lesion"].values]
    assert all("motor.disinhibition=0.6" in text for text in lesions), lesions
    # the sham group, which sets only what every group sets, is still the sham control
    assert "against 'sham'" in study.output and "no sham condition" not in study.output
    assert ds.attrs["control_is_sham"] == 1
    rep = invoke("replicate", "--physics", "kinematic", "--sham-only", "--seeds", "1",
                 "--steps-per-stage", "40", "--resamples", "199", "--quiet", "--params", path,
                 "--out", tmp_path / "rep")  # fmt: skip
    assert rep.exit_code == 0, rep.output
    manifest = json.loads((tmp_path / "rep" / "neurorat.json").read_text())
    assert manifest["options"]["params"] == str(path)
    ds = load(tmp_path / "rep" / "study.nc")
    assert "motor.disinhibition=0.6" in str(ds["lesion"].values[0])


def test_a_study_refuses_a_static_parameter_in_the_file(tmp_path, no_run):
    path = tmp_path / "static.toml"
    path.write_text('[parameters]\n"brain.capacity" = 64\n')
    refused(invoke("lesion", "--protocol", "plus-maze", "--condition", "sham", "--seeds", "1",
                   "--params", path, "--out", tmp_path / "s"), "brain.capacity is static")  # fmt: skip
