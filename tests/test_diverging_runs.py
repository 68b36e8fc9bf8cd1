"""Parameters in their declared ranges run; values outside them, or that do not fit together,
are refused before anything is written; a run whose state turns non-finite stops at the next
chunk with exit status 3 and one line naming the variable and the time, and in a study it is
a failed run with its reason, never numbers."""

from __future__ import annotations

import json

import jax.numpy as jnp
import numpy as np
import pytest
from click.testing import CliRunner

from neurorat.cli import main
from neurorat.models.rat.brain import BrainConfig, brain_parameters
from neurorat.parameters import ParameterError
from neurorat.recordings.netcdf import load
from neurorat.studies import store

EXIT_STATUS = 3  # neurorat.runtime.finite.EXIT_STATUS: a run whose state turned non-finite


def cli(*args, **kwargs):
    return CliRunner().invoke(main, [str(a) for a in args], **kwargs)


@pytest.mark.parametrize(
    "settings, message",
    [
        (["brain.control_dt=10"], "outside the allowed range [0.01, 0.2]"),
        (["brain.control_dt=1e6"], "outside the allowed range"),
        (["hippocampus.place_width=1e-30"], "outside the allowed range [0.001, 10]"),
        (["motor.turn_gain=1e38"], "outside the allowed range [0, 100]"),
        (["motor.forward=1e30"], "outside the allowed range [0, 0.6]"),
        (["hippocampus.recruit_threshold=0"], "outside the allowed range (0, 1]"),
        (["brain.neurons=lif", "brain.control_dt=0.05005"], "whole number of spiking steps"),
    ],
)
def test_values_the_model_cannot_run_are_refused_before_anything(tmp_path, settings, message):
    out = tmp_path / "run"
    sets = [x for s in settings for x in ("--set", s)]
    result = cli("run", "plus-maze", "--steps-per-stage", "20", *sets, "--out", out)
    assert result.exit_code == 2, result.output
    assert message in result.output and "Traceback" not in result.output
    assert not out.exists()


def test_control_dt_on_brax_is_a_whole_number_of_physics_steps(tmp_path):
    out = tmp_path / "run"
    result = cli("run", "plus-maze", "--physics", "brax", "--set", "brain.control_dt=0.051",
                 "--out", out)  # fmt: skip
    assert result.exit_code == 2 and "5 ms physics steps" in result.output, result.output
    assert not out.exists()
    from neurorat.models.rat.interactions import check_together

    check_together(BrainConfig(control_dt=0.05), "brax")
    check_together(BrainConfig(control_dt=0.0123), "kinematic")
    with pytest.raises(ParameterError, match="spiking steps"):
        check_together(BrainConfig(control_dt=0.01234, neurons="lif"))


def test_every_declared_range_is_bounded():
    """The ranges the fuzz suite samples: every number has finite bounds."""
    for path, spec in brain_parameters().items():
        if spec.kind in ("float", "int", "array"):
            assert np.isfinite(spec.high), path
            assert np.isfinite(spec.low) or spec.positive, path


def test_top_speed_is_the_robots():
    from neurorat.environments.maze import Robot
    from neurorat.models.rat.motor import TOP_SPEED

    assert TOP_SPEED == pytest.approx(Robot().wheel_radius * Robot().max_wheel_speed)


# ------------------------------------------------------------------- the watch, numerically
def test_the_watch_names_the_first_non_finite_variable_and_step():
    from neurorat.runtime.finite import FiniteWatch, NonFiniteError

    watch = FiniteWatch(3, 0.05, real=2, stop=False)
    x = np.zeros((3, 10, 2), np.float32)
    y = np.zeros((3, 10), np.float32)
    y[0, 6] = np.nan
    x[0, 4, 1] = np.inf  # lane 0: x first (step 4) though y is listed after it
    y[1, 2] = -np.inf  # lane 1: y at step 2
    watch(100, 110, {"brain": {"v": jnp.zeros((3, 4))}}, {"x": x, "y": y})
    first, second, third = watch.failures
    assert (first.variable, first.step, first.time) == ("x", 104, pytest.approx(5.25))
    assert "inf at t = 5.25 s (step 104)" in first.reason
    assert (second.variable, second.step) == ("y", 102) and "-inf" in second.reason
    assert third is None
    # state alone: named by its path, at the chunk's end
    watch = FiniteWatch(2, 0.05, roots=("environment", "brain"))
    state = ({"x": jnp.zeros(2)}, {"v": jnp.array([[0.0, 1.0], [np.nan, 2.0]])})
    with pytest.raises(NonFiniteError, match=r"brain\.v is nan by t = 5 s") as error:
        watch(0, 100, state, {"x": np.zeros((2, 100))})
    assert error.value.failures[0] is None and error.value.failures[1].variable == "brain.v"


# ------------------------------------------------------------- a run that turns non-finite
def poison(monkeypatch, variable, from_step, lanes=slice(None)):
    """Make the closed loop's recorded ``variable`` NaN from ``from_step`` on (in ``lanes``),
    as a diverging run would, where the runtime hands each chunk's records to the host; count
    the chunks run (their first steps)."""
    from neurorat.runtime import loop

    real = loop._Chunks.group
    calls = []

    def group(self, g, carry, xs):
        ks = np.asarray(xs["step"])
        carry, out = real(self, g, carry, xs)
        if variable in out:  # the closed loop's chunk (not the resting levels' calibration)
            if g == 0:
                calls.append(int(ks[0]))
            value = np.array(out[variable])
            mask = (ks >= from_step).reshape((1, -1) + (1,) * (value.ndim - 2))
            lane = np.zeros(value.shape[0], bool)
            lane[lanes] = True
            mask = mask & lane.reshape((-1,) + (1,) * (value.ndim - 1))
            out = dict(out, **{variable: np.where(mask, np.nan, value)})
        return carry, out

    monkeypatch.setattr(loop._Chunks, "group", group)
    return calls


def test_a_diverging_run_stops_at_the_next_chunk_with_exit_3(tmp_path, monkeypatch):
    calls = poison(monkeypatch, "place_cells", 300)
    out = tmp_path / "run"
    result = cli("run", "plus-maze", "--steps-per-stage", "700", "--out", out)
    assert result.exit_code == EXIT_STATUS, result.output
    errors = [line for line in result.output.splitlines() if line.startswith("Error:")]
    assert len(errors) == 1 and "Traceback" not in result.output, result.output
    assert "place_cells is nan at t = 15.05 s (step 300)" in errors[0]
    assert calls == [0]  # the first chunk (steps 0-1024) found it: the other two never ran
    assert not out.exists()  # nothing was written, not even the folder


def test_a_diverging_run_of_a_study_is_a_failed_run_never_numbers(tmp_path, monkeypatch):
    monkeypatch.setenv("NEURORAT_CORES", "1")  # one group of lanes: lane 0 is the sham rat
    poison(monkeypatch, "x", 50, lanes=slice(0, 1))
    out = tmp_path / "study"
    args = ["lesion", "--condition", "sham", "--condition", "stn", "--seeds", "1",
            "--batch-size", "2", "--steps-per-stage", "40", "--resamples", "99", "--quiet",
            "--out", out]  # fmt: skip
    result = cli(*args)
    assert result.exit_code == EXIT_STATUS, result.output
    assert "1 of 2 runs failed" in result.output and "sham / seed 0: x is nan" in result.output
    ds = load(out / "study.nc")
    assert str(ds.failure.sel(condition="sham", seed=0).item()).startswith("x is nan at t =")
    assert ds.failure.sel(condition="stn", seed=0).item() == ""
    for name in ("clean_selection_overall", "place_cells", "recall_visits"):
        assert np.isnan(float(ds[name].sel(condition="sham", seed=0))), name  # not a number
        assert np.isfinite(float(ds[name].sel(condition="stn", seed=0))), name
    summary = (out / "summary.csv").read_text()
    assert summary  # written, with the failed run left out of every statistic
    batch = load(store.batch_files(out)[0])
    assert list(batch.failure.values)[0] and not list(batch.failure.values)[1]
    # a failed run is done: resuming runs nothing, and reports it again
    from neurorat.runtime import loop

    monkeypatch.setattr(loop._Chunks, "group", lambda *a: pytest.fail("ran"))
    again = cli(*args)
    assert again.exit_code == EXIT_STATUS and "nothing to run" in again.output
    manifest = json.loads((out / "manifest.json").read_text())
    assert sorted(manifest["conditions"]) == ["sham", "stn"]


def test_the_exit_status_is_the_documented_one():
    from neurorat.runtime.finite import EXIT_STATUS as documented

    assert documented == EXIT_STATUS
