"""Studies that vary parameters: vmapped with lesion conditions in one compile, equal to the
runs done one by one with the parameter set, recorded in the provenance, static ones refused."""

from __future__ import annotations

import json

import numpy as np
import pytest
from click.testing import CliRunner

from neurorat.cli import main
from neurorat.experiments.plus_maze.experiment import PlusMazeExperiment, PlusMazeProtocol
from neurorat.experiments.plus_maze.metrics import plus_maze_metrics
from neurorat.lesion import Lesion, LesionError
from neurorat.recordings.netcdf import load
from neurorat.runtime.loop import compiled
from neurorat.runtime.recording import Recording
from neurorat.studies import batch, plan_study, study
from neurorat.studies.protocols import _plus_maze_experiment, flatten_plus_maze_metrics

TINY = {"pretraining": 100, "training": 100, "recall": 100}
TINY_KEY = tuple(sorted({**TINY, "pretraining_rewards": False}.items()))
CONDITIONS = {
    "sham": "sham",
    "fap": "motor.fap_duration=1.0",
    "wide-no-amy": "hippocampus.place_width=0.25+amygdala",
    "low-ventral-da": {"ventral.dopamine": 0.05},
}
ALONE = {  # the same runs, each by an experiment built with its parameters
    "sham": ({}, "sham"),
    "fap": ({"motor.fap_duration": 1.0}, "sham"),
    "wide-no-amy": ({"hippocampus.place_width": 0.25}, "amygdala"),
    "low-ventral-da": ({"ventral.dopamine": 0.05}, "sham"),
}


def metrics_alone(exp, lesion: str, seed: int) -> dict:
    parsed = Lesion.parse(lesion)
    one = {k: v[0] for k, v in exp.run_pairs([(parsed, seed)]).items()}
    ds = exp.to_dataset(one, seeds=[seed], lesions=[parsed], batched=False)
    used = json.loads(ds.attrs["parameters"])
    return flatten_plus_maze_metrics(plus_maze_metrics(ds))[0], used


@pytest.fixture(scope="module")
def mixed(tmp_path_factory):
    out = tmp_path_factory.mktemp("mixed") / "study"
    exp = _plus_maze_experiment("kinematic", TINY_KEY)
    runner = compiled(exp.program(exp.recorded(Recording(variables="metrics"))))
    before = runner.cache_size()  # other tests may have compiled it already
    # 4 conditions x 2 seeds in batches of 3: every batch mixes parameter and lesion conditions
    ds = study("plus_maze", CONDITIONS, 2, protocol_options=TINY, batch_size=3,
               out=out)  # fmt: skip
    return ds, out, runner.cache_size() - before


def test_a_mixed_study_runs_vmapped_with_one_compile(mixed):
    ds, _, compiled = mixed
    assert list(ds.condition.values) == list(CONDITIONS)
    assert list(ds.lesion.values) == ["sham", "motor.fap_duration=1",
                                      "hippocampus.place_width=0.25+amygdala",
                                      "ventral.dopamine=0.05"]  # fmt: skip
    assert compiled <= 1, "the batches compiled more than one program"


def test_a_parameter_condition_equals_its_runs_done_one_by_one(mixed):
    ds, _, _ = mixed
    recorded = json.loads(ds.attrs["parameters"])
    for condition, (parameters, lesion) in ALONE.items():
        exp = PlusMazeExperiment("kinematic", PlusMazeProtocol(**TINY), parameters=parameters)
        for seed in (0, 1):  # each run alone, by an experiment built with the parameters
            alone, used = metrics_alone(exp, lesion, seed)
            assert recorded[condition] == used, condition
            for name, value in alone.items():
                got = ds[name].sel(condition=condition, seed=seed).item()
                assert got == value or (np.isnan(got) and np.isnan(value)), (condition, seed, name)


def test_the_study_records_the_parameters_each_condition_used(mixed):
    ds, out, _ = mixed
    used = json.loads(ds.attrs["parameters"])
    assert used["sham"]["motor.fap_duration"] == 0.4 and used["fap"]["motor.fap_duration"] == 1.0
    assert used["wide-no-amy"]["hippocampus.place_width"] == 0.25
    assert used["low-ventral-da"]["ventral.dopamine"] == pytest.approx(0.05)
    assert used["low-ventral-da"]["dorsal.dopamine"] == pytest.approx(0.2)
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["conditions"]["fap"]["parameters"] == {"motor.fap_duration": 1.0}
    assert manifest["conditions"]["sham"]["parameters"] == {}
    assert manifest["parameters"]["values"]["motor.fap_duration"] == 0.4
    assert set(manifest["parameters"]["values"]) == set(used["sham"])


@pytest.mark.parametrize(
    "condition, message",
    [
        ("big:brain.capacity=64", "'brain.capacity' is static"),
        ("big:hippocampus.capacity=64+amygdala", "'hippocampus.capacity' is static"),
        ("x:motor.fap_duraton=0.5", "condition 'x'.*did you mean 'motor.fap_duration'"),
        ("x:motor.fap_duration=-0.5", r"outside the allowed range \[0, 10\]"),
        ({"x": {"motor.fap_duration": "long"}}, "must be a number, got 'long'"),
        ({"x": {"motor.fap_duration": 0.5, "motor.fap_duratio": 0.5}}, "did you mean"),
    ],
)
def test_bad_parameter_conditions_fail_before_anything_is_built(condition, message,
                                                                monkeypatch):  # fmt: skip
    def boom(*args, **kwargs):
        raise AssertionError("an experiment was built despite a bad condition")

    monkeypatch.setattr("neurorat.studies.protocols._plus_maze_experiment", boom)
    monkeypatch.setattr(batch, "_run_batch", boom)
    conditions = condition if isinstance(condition, dict) else ["sham", condition]
    with pytest.raises(LesionError, match=message):
        plan_study("plus_maze", conditions, 2, protocol_options=TINY)


def test_the_command_line_runs_parameter_conditions_and_records_them(tmp_path):
    out = tmp_path / "study"
    result = CliRunner().invoke(main, [
        "lesion", "--condition", "sham", "--condition", "fap:motor.fap_duration=1.0",
        "--seeds", "2", "--steps-per-stage", "100", "--resamples", "199", "--quiet",
        "--out", str(out)])  # fmt: skip
    assert result.exit_code == 0, result.output
    assert "fap = motor.fap_duration=1" in result.output
    ds = load(out / "study.nc")
    assert json.loads(ds.attrs["parameters"])["fap"]["motor.fap_duration"] == 1.0


def test_run_set_changes_the_recorded_parameters(tmp_path):
    out = tmp_path / "run"
    result = CliRunner().invoke(main, [
        "run", "plus-maze", "--physics", "kinematic", "--steps-per-stage", "100",
        "--set", "motor.fap_duration=1.0", "--set", "dorsal.dopamine=0.15",
        "--lesion", "amygdala", "--out", str(out)])  # fmt: skip
    assert result.exit_code == 0, result.output
    assert "parameters motor.fap_duration=1.0 dorsal.dopamine=0.15" in result.output
    used = json.loads(load(out / "recording.nc").attrs["parameters"])
    assert used["motor.fap_duration"] == 1.0
    assert used["dorsal.dopamine"] == pytest.approx(0.15) and used["ventral.dopamine"] == 0.2
