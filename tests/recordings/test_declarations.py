"""Every recorded variable and every constant is declared once, and what is produced agrees with
the declaration: the Datasets of a run, a batch, the selection experiment and a study, the
metrics, the docs' tables, the CLI's defaults."""

from __future__ import annotations

import inspect
import json
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from neurorat.environments.constants import (
    ARM_NAMES,
    DEFAULT_PHYSICS,
    DEFAULT_REWARDS,
    PHYSICS,
    STAGES,
    check_physics,
)
from neurorat.experiments.plus_maze import records as pm
from neurorat.models.rat.anatomy import brain_records
from neurorat.models.rat.modes import MODE_LABELS, MotorMode
from neurorat.recordings.schema import Attr, Dim, Schema, Variable, sync_markdown, variables_table

ROOT = Path(__file__).resolve().parents[2]
SHORT = (20, 20, 20)


@pytest.fixture(scope="module")
def experiment():
    from neurorat.experiments.plus_maze.experiment import (
        PlusMazeExperiment,
        PlusMazeProtocol,
    )

    return PlusMazeExperiment("kinematic", protocol=PlusMazeProtocol(*SHORT))


@pytest.fixture(scope="module")
def recording(experiment):
    return experiment.run(0)


# ---------------------------------------------------------------------------------- datasets
def test_a_full_run_holds_exactly_what_is_declared(experiment, recording):
    schema = experiment.schema
    assert schema.problems(recording) == []
    # the circuit declares its populations: each is in the recording, over its own unit dim
    for name, spec in experiment.brain.circuit.populations.items():
        assert recording[name].dims == ("time", spec.dim)
    # the declaration's meaning and units travel with each variable
    assert recording["wheels"].attrs == {"long_name": "wheel speed commands", "units": "rad/s"}
    assert recording["lit"].attrs["long_name"] == pm.RECORDING.variable("lit").meaning
    assert "units" not in recording["lit"].attrs  # a flag has none
    assert recording["time"].attrs["units"] == "s"
    assert json.loads(recording.attrs["mode_labels"]) == list(MODE_LABELS)
    assert set(np.unique(recording["mode"].values)) <= {int(m) for m in MotorMode}


def test_a_batch_without_full_recording_holds_the_every_run_variables(experiment):
    ds = experiment.run_batch([0, 1], ["sham", "amygdala"])
    assert experiment.schema.problems(ds, lead=("condition", "seed"), recorded="always") == []
    assert set(ds.data_vars) == set(pm.METRIC_INPUTS)
    assert set(pm.SELECTION_INPUTS) <= set(ds.data_vars)  # the read-outs' populations are kept


def test_problems_names_each_disagreement(experiment, recording):
    bad = recording.drop_vars("lit").rename({"yaw": "heading"})
    bad["x"] = bad["x"].astype("float64")
    bad.attrs["extra"] = 1
    problems = experiment.schema.problems(bad)
    assert "variable 'lit' is declared but missing" in problems
    assert "variable 'heading' is not declared" in problems
    assert "variable 'x' has dtype float64, declared float32" in problems
    assert "attr 'extra' is not declared" in problems
    relabelled = recording.assign_coords(arm=["a", "b", "c", "d"])
    assert any(p.startswith("dim 'arm' has coords") for p in experiment.schema.problems(relabelled))


def test_an_undeclared_brain_record_is_refused(experiment):
    with pytest.raises(KeyError, match="'weights_bogus'.*plus_maze/records.py"):
        experiment._check_record({"wheels": 0, "weights_bogus": 0})
    experiment._check_record({"wheels": 0, "dorsal.gpi": 0, "whiskers": 0})  # declared ones pass


def test_sources_are_read_by_attribute_key_and_dotted_key():
    from types import SimpleNamespace

    from neurorat.experiments.plus_maze.experiment import read_source

    obs = SimpleNamespace(vision=SimpleNamespace(panel_lit=[True]), gyro=0.5)
    sources = {"obs": obs, "brain": {"dorsal.gpi": 1, "wheels": 2}, "env": SimpleNamespace(
        metrics={"x": 3.0})}  # fmt: skip
    assert read_source(sources, "obs.vision.panel_lit") == [True]
    assert read_source(sources, "brain.dorsal.gpi") == 1
    assert read_source(sources, "env.metrics.x") == 3.0
    with pytest.raises(AttributeError):
        read_source(sources, "obs.vision.panel_lt")
    # every declared source names a sensed, task, protocol, environment or brain value: the
    # task's in RECORDING, the brain's in its areas
    heads = {v.source.split(".")[0] for v in pm.RECORDING.variables}
    assert heads == {"env", "task", "protocol", "obs"}
    brain = {v.source.split(".")[0] for v in brain_records()}
    assert brain == {"brain", "final"}


def test_the_selection_recording_holds_what_is_declared():
    from neurorat.experiments.selection.experiment import (
        selection_schema,
        standard_experiment,
    )

    ds = standard_experiment(phase_duration=0.01)
    from neurorat.models.gpr import basal_ganglia

    schema = selection_schema(basal_ganglia(), steps=50)
    assert schema.problems(ds) == []
    assert ds["salience"].attrs["units"] == "1"
    batch = standard_experiment(conditions=["sham", "stn"], phase_duration=0.01)
    assert schema.problems(batch, lead=("condition",)) == []  # salience is shared by the batch
    assert schema.problems(ds.rename({"gpi": "gp_i"}))  # and a renamed nucleus is caught


def test_study_metrics_and_recordings_carry_their_declaration(tmp_path):
    from neurorat.studies import study
    from neurorat.studies.protocols import SELECTION_METRICS, SelectionStudy

    ds = study("selection", ["sham"], 1, record=True,
               protocol_options={"phase_duration": 0.02})  # fmt: skip
    for v in SELECTION_METRICS.variables:
        assert ds[v.name].attrs["long_name"] == v.meaning
    assert ds["rec_salience"].attrs["long_name"].startswith("the input schedule")
    assert SelectionStudy.metric_docs == {v.name: (v.meaning, v.units) for v in
                                          SELECTION_METRICS.variables}  # fmt: skip


# ---------------------------------------------------------------------------------- metrics
def test_metrics_are_the_declared_ones_and_read_only_every_run_variables(experiment, recording):
    from neurorat.experiments.plus_maze.metrics import plus_maze_metrics
    from neurorat.studies.protocols import PlusMazeStudy, flatten_plus_maze_metrics

    trace = recording[list(pm.METRIC_INPUTS)]  # what a run without full recording keeps
    scalars, arrays = flatten_plus_maze_metrics(plus_maze_metrics(trace))
    assert list(scalars) == list(pm.METRICS.names())
    for name, value in scalars.items():
        assert np.asarray(value).dtype == np.dtype(pm.METRICS.variable(name).dtype), name
    for name, (dims, value) in arrays.items():
        assert dims == pm.RUN_ARRAYS.variable(name).dims and value.dtype == np.int64
    assert PlusMazeStudy.metric_docs == pm.metric_docs(pm.METRICS)
    assert PlusMazeStudy.extra_values == 12
    assert PlusMazeStudy.coords == {"visit": [1, 2, 3, 4], "arm": list(ARM_NAMES)}


def test_metrics_refuse_a_recording_without_their_inputs(recording):
    from neurorat.experiments.plus_maze.metrics import plus_maze_metrics

    with pytest.raises(KeyError, match="'clean_selection'.*did you mean 'clean_selections'"):
        plus_maze_metrics(recording.rename({"clean_selection": "clean_selections"}))
    with pytest.raises(TypeError, match="plus-maze Dataset"):
        plus_maze_metrics(recording["x"])


def test_the_cli_summary_reads_the_papers_figures(monkeypatch):
    from neurorat.cli.run import _summary
    from neurorat.experiments.plus_maze import metrics as plus_maze_metrics

    stages = {s: 0.5 for s in (*STAGES, "overall")}
    none = {s: float("nan") for s in (*STAGES, "overall")}
    m = {"pretraining_order": [], "recall_order": [], "recall_trials": [], "place_cells": 0,
         "value_places": 0, "clean_selection": stages, "closely_fought": stages,
         "indecision": stages, "clean_selection_motor": stages,
         "closely_fought_loosened": stages, "landmark_occluded": stages,
         "occluded_indecision": none, "occluded_dorsal_control": none,
         "read_out": {"selected": 0.1, "closely_fought": 0.5},
         "landmark_occluded_steps": {"total": 0, "with_indecision": 0, "with_dorsal_control": 0},
         "stall": {"stalled": True, "longest_idle_s": 75.0, "longest_idle_start_s": 400.0,
                   "stall_threshold_s": 60.0}}  # fmt: skip
    text = _summary(m)
    assert "stall: stalled" in text and "75 s from t = 400 s" in text
    assert "(paper: 94.5%, 98.3%, 96.2%)" in text and "(paper: 37%, 22%)" in text
    assert "(paper: 5.5%, 1.7%)" in text  # indecision: 164 of 3000, 62 of 3750
    assert "paper 18%" in text and "paper 4.2%" in text and "paper 27.1%" in text
    assert "GPi at most 0.1 x rest" in text and "below 0.5 x rest" in text
    assert "(n/a; paper 4.2%)" in text  # no occluded step: no fraction of them
    paper = json.loads(json.dumps(plus_maze_metrics.PAPER))
    paper["closely_fought"]["recall"] = 0.5
    monkeypatch.setattr(plus_maze_metrics, "PAPER", paper)
    assert "(paper: 37%, 50%)" in _summary(m)


# ---------------------------------------------------------------------------------- docs
def _tables():
    """docs/scripts/recording_tables.py, the generator of the docs' tables, as a module."""
    import importlib.util

    path = ROOT / "docs" / "scripts" / "recording_tables.py"
    spec = importlib.util.spec_from_file_location("recording_tables", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_docs_recordings_tables_are_the_declarations():
    recording_tables = _tables().recording_tables

    doc = ROOT / "docs" / "recordings.md"
    text = doc.read_text()
    assert sync_markdown(text, recording_tables()) == text, (
        "docs/recordings.md disagrees with the declarations: run "
        "`python docs/scripts/recording_tables.py docs/recordings.md`"
    )


def test_sync_markdown_replaces_blocks_and_refuses_unknown_keys():
    text = "a\n<!-- generated: t.one -->\nold\n<!-- end generated -->\nb\n"
    assert sync_markdown(text, {"t.one": "new"}) == text.replace("old", "new")
    with pytest.raises(ValueError, match="did you mean 't.one'"):
        sync_markdown(text.replace("t.one", "t.on"), {"t.one": "new"})
    with pytest.raises(ValueError, match=r"\['t.two'\]"):
        sync_markdown(text, {"t.one": "x", "t.two": "y"})


def test_declarations_main_checks_and_rewrites(tmp_path, capsys):
    declarations = _tables()

    page = tmp_path / "page.md"
    page.write_text((ROOT / "docs" / "recordings.md").read_text().replace("| `x` |", "| `xx` |"))
    assert declarations.main(["--check", str(page)]) == 1
    assert "out of date" in capsys.readouterr().out
    assert declarations.main([str(page)]) == 0
    assert page.read_text() == (ROOT / "docs" / "recordings.md").read_text()


# ---------------------------------------------------------------------------------- records
def test_schema_refuses_undeclared_dims_and_twice_declared_names():
    with pytest.raises(ValueError, match="uses unknown dim 'chanel'.*did you mean 'channel'"):
        Schema("s", dims=(Dim("channel", "c"),), variables=(Variable("v", ("chanel",), "", "v"),))
    with pytest.raises(ValueError, match=r"variables \['v'\] declared twice"):
        Schema("s", variables=(Variable("v", (), "", "a"), Variable("v", (), "", "b")))
    with pytest.raises(ValueError, match="did you mean 'always'"):
        Variable("v", (), "", "v", recorded="alway")
    with pytest.raises(TypeError):
        Variable("v", (), "", "v", dtype="float33")
    with pytest.raises(ValueError, match="2 coords for size 3"):
        Dim("d", "d", ("a", "b"), size=3)
    with pytest.raises(KeyError, match="did you mean 'place_cells'"):
        pm.RECORDING.with_circuit(_FakeCircuit()).variable("place_cell")


def test_extended_and_with_circuit_fill_declared_dims():
    dims = (Dim("time", "steps"), Dim("cell", "place-cell slots"))
    schema = Schema("s", dims=dims, attrs=(Attr("dt", "s"),))
    filled = schema.with_circuit(_FakeCircuit())
    cell = filled.dim("cell")
    assert (cell.meaning, cell.size, cell.coords) == ("place-cell slots", 3, None)
    assert filled.dim("arm_dim").coords == ("a", "b") and filled.dim("arm_dim").size == 2
    assert filled.variable("place_cells").dims == ("time", "cell")
    assert filled.names() == ("place_cells", "arms")
    assert "| `place_cells` | time, cell | float32 |" in variables_table(filled)


class _Spec:
    def __init__(self, n, dim, coords=None):
        self.n, self.dim, self.coords, self.area, self.spiking = (
            n,
            dim,
            coords,
            "hippocampus",
            False,
        )


class _FakeCircuit:
    populations = {"place_cells": _Spec(3, "cell"), "arms": _Spec(2, "arm_dim", ("a", "b"))}


# ---------------------------------------------------------------------------------- constants
def test_motor_modes_are_named_and_labelled():
    assert [int(m) for m in MotorMode] == [0, 1, 2, 3]
    assert MODE_LABELS == ("fixed_action", "orienting", "stopped", "random_turn")
    assert MotorMode.RANDOM_TURN.label == "random_turn"


def test_one_default_physics_everywhere():
    from neurorat.cli.lesion import lesion
    from neurorat.cli.maze import maze
    from neurorat.cli.run import run
    from neurorat.environments import PlusMaze
    from neurorat.experiments.plus_maze.experiment import PlusMazeExperiment
    from neurorat.studies import plan_study, study

    assert DEFAULT_PHYSICS in PHYSICS and check_physics("brax") == "brax"
    for command in (run, maze, lesion):
        option = next(p for p in command.params if p.name == "physics")
        assert option.default == DEFAULT_PHYSICS and tuple(option.type.choices) == PHYSICS
    for fn in (PlusMaze.__init__, PlusMazeExperiment.__init__, study, plan_study):
        assert inspect.signature(fn).parameters["physics"].default == DEFAULT_PHYSICS
    with pytest.raises(ValueError, match="unknown physics 'mjx'"):
        check_physics("mjx")
    makefile = (ROOT / "Makefile").read_text()
    assert "run plus-maze --physics brax" in makefile  # `make run` stays on Brax


def _sources():
    for path in sorted((ROOT / "neurorat").rglob("*.py")):
        yield path.relative_to(ROOT).as_posix(), path.read_text()


@pytest.mark.parametrize(
    "pattern, home",
    [
        (r"difflib", "neurorat/_core/names.py"),
        (
            r"\(\s*\"east\",\s*\"north\",\s*\"west\",\s*\"south\"\s*\)",
            "neurorat/environments/constants.py",
        ),
        (r"\(7\.0, 5\.0, 3\.0, 1\.0\)|\[7, 5, 3, 1\]", "neurorat/environments/constants.py"),
        (
            r"\(\s*\"(brax|kinematic)\",\s*\"(brax|kinematic)\"\s*\)",
            "neurorat/environments/constants.py",
        ),
        (r"\"pretraining\",\s*\"training\",\s*\"recall\"", "neurorat/environments/constants.py"),
        (r"\"fixed_action\"", "neurorat/models/rat/modes.py"),
        (r"\"(pretraining|recall)\"", "neurorat/environments/constants.py"),
    ],
)
def test_each_constant_and_the_nearest_name_helper_are_defined_once(pattern, home):
    found = [name for name, text in _sources() if re.search(pattern, text)]
    assert set(found) <= {home}, f"{pattern} found in {found}; define it once, in {home}"


def test_the_declarations_are_light_and_the_constants_consistent():
    probe = (
        "import sys, neurorat.environments.constants, neurorat.recordings.schema, neurorat.experiments.plus_maze.records;"
        "print('jax' in sys.modules)"
    )
    out = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False", "the declarations must import without JAX"
    assert len(DEFAULT_REWARDS) == len(ARM_NAMES) == 4
    assert sorted(DEFAULT_REWARDS, reverse=True) == [7.0, 5.0, 3.0, 1.0]
    assert STAGES == ("pretraining", "training", "recall")
    from neurorat.environments import ARM_NAMES as env_arms
    from neurorat.environments import PHYSICS as env_physics
    from neurorat.exchange.nwb import task_variables

    assert env_arms is ARM_NAMES and env_physics is PHYSICS
    schema = pm.default_plus_maze_schema()
    assert task_variables()["mode"] == ("", schema.variable("mode").meaning)
