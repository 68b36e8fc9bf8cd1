"""Bad input to the Python API (issue 10): refused before any compile, with a message that names
the bad part; or accepted and doing what it claims.

* lesion windows outside the run (simulate, the selection experiments, the plus maze, studies);
* provenance: ``parameters`` records what the run used;
* seeds that would wrap around at 2**32;
* case-insensitive name suggestions, repeated lesion terms, repeated ``record`` names and
  conditions.
"""

import importlib
import json
import re

import numpy as np
import pytest
from click.testing import CliRunner

import neurorat as nr
from neurorat import Lesion, LesionError
from neurorat._core.names import nearest
from neurorat._core.seeds import MAX_SEED, SeedError
from neurorat.circuits import Circuit, compile_circuit, resolve_lesion
from neurorat.experiments.selection import experiment as selection_module
from neurorat.lesion import check_windows
from neurorat.models.gpr import basal_ganglia
from neurorat.populations import LeakyIntegrator, Ramp
from neurorat.studies.conditions import normalise_seeds
from neurorat.studies.protocols import StudyError

simulate_module = importlib.import_module("neurorat.runtime.simulation")

DRIVE = {"drive": [0.6, 0.4]}
DURATION = 0.3  # 300 steps of 1 ms


def chain():
    """drive -> a -> b, with a parameter modulating a -> b; a and b form area ``area1``."""
    c = Circuit("chain")
    c.add_input("drive", 2)
    for name in ("a", "b"):
        c.add_population(name, LeakyIntegrator(2, tau=0.01, output=Ramp(0, 1)), area="area1")
    c.add_parameter("gain_mod", 0.0, low=-1, high=1, doc="test modulator")
    c.connect("drive", "a", 1.0)
    c.connect("a", "b", 0.8, modulation={"gain_mod": 1.0})
    return c


@pytest.fixture(scope="module")
def circuit():
    return chain()


def run(circuit, lesion=None, **kw):
    return nr.simulate(circuit, DRIVE, dt=0.001, duration=DURATION, lesion=lesion, **kw)


@pytest.fixture
def no_compile(monkeypatch):
    """Any attempt to compile a simulation (or a selection experiment's run) fails the test."""

    def boom(*args, **kwargs):
        raise AssertionError("a simulation was compiled or started")

    monkeypatch.setattr(simulate_module, "run", boom)
    monkeypatch.setattr(selection_module, "simulate", boom)


# ------------------------------------------------------------------ item 2: windows in the run
class TestCheckWindows:
    @pytest.mark.parametrize(
        "spec, where, hint",
        [
            ("stn@6:7", "starts at 6 s, at or after the end", "'stn@6:7steps'.*'stn@4:5'"),
            ("stn@-5:-1", "ends at -1 s, at or before the start", "'stn@0:4'"),
            ("stn@5:", "starts at 5 s", "'stn@5:steps'"),
            ("stn@7000:8000ms", "starts at 7 s", "'stn@4000:5000ms'"),
            ("stn@5000:6000steps", "starts at 5 s", "'stn@4000:5000steps'"),
            ("stn=0.5+gpe@-2:0", "ends at 0 s", "'gpe@0:2'"),
        ],
    )
    def test_a_window_outside_the_run_is_refused_with_the_run_length_and_a_hint(
        self, spec, where, hint
    ):
        with pytest.raises(LesionError) as info:
            check_windows(spec, 5.0, 0.001, what="the test run")
        message = str(info.value)
        assert where in message
        assert "the test run (5 s = 5000 steps of 0.001 s" in message
        assert "would never act" in message
        assert re.search("did you mean " + hint, message), message

    @pytest.mark.parametrize(
        "spec, hint",
        [
            ("stn@0.0101:0.0109", "'stn@0.01:0.011'"),
            ("stn@10.2:10.7steps", "'stn@10:11steps'"),
            ("stn@-1:0.0005", "'stn@0.001:0.002'"),
        ],
    )
    def test_a_window_between_two_steps_is_refused_with_the_nearest_step(self, spec, hint):
        with pytest.raises(LesionError, match="holds no step of the run") as info:
            check_windows(spec, 0.04, 0.001)
        assert f"did you mean {hint}" in str(info.value)

    def test_plus_maze_sized_runs(self):
        with pytest.raises(LesionError, match="did you mean 'hippocampus@10249:10250steps'"):
            check_windows("hippocampus@99999:100000steps", 512.5, 0.05)
        with pytest.raises(LesionError, match="did you mean 'stn@600:700steps'"):
            check_windows("stn@600:700", 512.5, 0.05)

    @pytest.mark.parametrize(
        "spec",
        ["stn@4:6", "stn@-1:0.5", "stn@:1", "stn@4.9995:", "stn@0.0005:0.0015", "stn", "sham"],
    )
    def test_a_window_that_overlaps_the_run_is_accepted(self, spec):
        assert check_windows(spec, 5.0, 0.001) == Lesion.parse(spec)


@pytest.mark.parametrize(
    "spec", ["a@0.3:0.4", "a@1:2", "a@-1:-0.5", "a@300:400steps", "a@:0", "a@0.0101:0.0109"]
)
def test_simulate_refuses_a_window_outside_the_run_before_compiling(circuit, spec, no_compile):
    with pytest.raises(LesionError, match=r"the simulation \(0.3 s = 300 steps of 0.001 s"):
        run(circuit, spec)
    with pytest.raises(LesionError, match="would never act"):  # also as one of several
        run(circuit, conditions=["sham", spec])


def test_a_window_around_one_step_acts_on_that_step(circuit):
    sham, ds = run(circuit), run(circuit, "a@0.0095:0.0105")  # holds t = 0.01 s only
    changed = np.flatnonzero(np.any(ds.a.values != sham.a.values, axis=1))
    np.testing.assert_allclose(ds.time.values[changed], [0.01])
    assert np.all(ds.a.values[changed] == 0)


@pytest.mark.parametrize("spec", ["a@0.25:1", "a@-1:0.05", "a@250:1000steps"])
def test_a_window_that_partly_overlaps_the_run_acts_where_it_overlaps(circuit, spec):
    sham, ds = run(circuit), run(circuit, spec)
    start, stop = Lesion.parse(spec).terms[0].window_seconds(0.001)
    t = ds.time.values
    inside = (t > start + 5e-4) & (t < stop - 5e-4)  # half a step from the window's edges
    assert inside.any() and not inside.all()
    assert np.all(ds.a.values[inside] == 0)
    assert not np.allclose(ds.b.values, sham.b.values)


@pytest.mark.parametrize("spec", ["stn@6:7", "stn@-5:-1", "stn@6000:7000steps"])
def test_the_selection_experiment_refuses_a_window_outside_its_five_seconds(spec, no_compile):
    with pytest.raises(LesionError, match=r"the selection experiment \(5 s = 5000 steps"):
        selection_module.standard_experiment(lesion=spec)
    with pytest.raises(LesionError, match="would never act"):
        selection_module.standard_experiment(conditions={"sham": "sham", "late": spec})


def test_the_sweep_refuses_a_window_outside_each_run(no_compile):
    with pytest.raises(LesionError, match=r"each run of the sweep \(4.5 s = 4500 steps"):
        selection_module.efficiency_sweep(0.5, lesion="stn@6:7")


def test_a_partly_overlapping_window_changes_the_selection_experiment():
    short = {"phase_duration": 0.05}  # 250 steps of 1 ms
    sham = selection_module.standard_experiment(**short)
    late = selection_module.standard_experiment(lesion="stn@0.2:1", **short)
    before = late.time.values < 0.2 - 1e-9
    np.testing.assert_allclose(late.gpi.values[before], sham.gpi.values[before], atol=1e-7)
    assert not np.allclose(late.gpi.values[~before], sham.gpi.values[~before])


def test_the_cli_refuses_a_selection_window_outside_the_run(tmp_path):
    from neurorat.cli import main

    for spec in ("stn@6:7", "stn@-5:-1"):
        result = CliRunner().invoke(main, ["selection", "--lesion", spec, "--out", str(tmp_path)])
        assert result.exit_code == 2, result.output
        assert "would never act" in result.output
        assert not (tmp_path / "selection.nc").exists()


# ------------------------------------------------------------------ the plus maze (no run)
@pytest.fixture(scope="module")
def maze():
    from neurorat.experiments.plus_maze.experiment import PlusMazeExperiment, PlusMazeProtocol

    return PlusMazeExperiment("kinematic", protocol=PlusMazeProtocol(20, 20, 20))


@pytest.fixture
def no_maze_run(maze, monkeypatch):
    def boom(*args, **kwargs):
        raise AssertionError("a plus-maze run was compiled or started")

    from neurorat.experiments.plus_maze import experiment

    monkeypatch.setattr(maze, "program", boom)
    monkeypatch.setattr(experiment, "run_program", boom)


@pytest.mark.parametrize(
    "spec, message",
    [
        ("hippocampus@99999:100000steps", "did you mean 'hippocampus@59:60steps'"),
        ("stn@600:700", r"plus-maze protocol \(3 s = 60 steps of 0.05 s"),
        ("amygdala@-5:-1", "at or before the start"),
        ("STN", "did you mean 'stn'"),
        ("stn+dorsal.stn", "both act on 'dorsal.stn'"),
    ],
)
def test_the_plus_maze_refuses_bad_lesions_before_running(maze, no_maze_run, spec, message):
    with pytest.raises(LesionError, match=message):
        maze.run(0, spec)
    with pytest.raises(LesionError, match=message):
        maze.run_batch([0, 1], ["sham", spec])
    with pytest.raises(LesionError, match=message):
        maze.run_pairs([("sham", 0), (spec, 1)])


@pytest.mark.parametrize("seed", [2**32, MAX_SEED + 5, -1, 1.5, True, "3"])
def test_the_plus_maze_refuses_seeds_that_would_wrap(maze, no_maze_run, seed):
    with pytest.raises(SeedError, match="seed"):
        maze.run(seed)
    with pytest.raises(SeedError, match="seed"):
        maze.run_batch([0, seed], ["sham"])


def test_the_plus_maze_refuses_repeated_seeds_and_conditions(maze, no_maze_run):
    with pytest.raises(SeedError, match="seed 1 is given twice"):
        maze.run_batch([1, 1], ["sham"])
    with pytest.raises(ValueError, match="'sham' is given twice"):
        maze.run_batch([0], ["sham", "intact"])


def test_the_plus_maze_brain_reports_the_parameters_a_lesion_sets(maze):
    # each basal ganglia has its own dopamine level; 'dopamine' sets both (as 'stn' lesions both)
    circuit = maze.brain.circuit
    values = resolve_lesion(None, circuit).parameter_values()
    assert values == {"dorsal.dopamine": 0.2, "ventral.dopamine": 0.2}
    both = {"dorsal.dopamine": 0.05, "ventral.dopamine": 0.05}
    assert resolve_lesion("stn+dopamine=0.05", circuit).parameter_values() == both
    one = {"dorsal.dopamine": 0.2, "ventral.dopamine": 0.05}
    assert resolve_lesion("stn+ventral.dopamine=0.05", circuit).parameter_values() == one


# ------------------------------------------------------------------ item 3: provenance
def test_simulate_records_the_parameters_it_used(circuit):
    assert json.loads(run(circuit).attrs["parameters"]) == {"gain_mod": 0.0}
    ds = run(circuit, "a=0.5+gain_mod=-0.5")
    assert json.loads(ds.attrs["parameters"]) == {"gain_mod": -0.5}
    both = run(circuit, conditions={"sham": "sham", "low": "gain_mod=-0.5"})
    assert json.loads(both.attrs["parameters"]) == {"sham": {"gain_mod": 0.0},
                                                    "low": {"gain_mod": -0.5}}  # fmt: skip
    given = run(circuit, params=compile_circuit(circuit, 0.001).params(gain_mod=0.25))
    assert json.loads(given.attrs["parameters"]) == {"gain_mod": 0.25}


def test_simulate_refuses_params_together_with_a_lesion(circuit, no_compile):
    with pytest.raises(ValueError, match="either params= or lesion="):
        run(circuit, "a", params=compile_circuit(circuit, 0.001).params())


def test_a_dopamine_lesion_overrides_the_dopamine_argument_and_is_recorded():
    short = {"phase_duration": 0.05}
    lesioned = selection_module.standard_experiment(dopamine=0.3, lesion="dopamine=0.05", **short)
    plain = selection_module.standard_experiment(dopamine=0.05, **short)
    assert json.loads(lesioned.attrs["parameters"]) == {"dopamine": 0.05}
    assert json.loads(plain.attrs["parameters"]) == {"dopamine": 0.05}
    np.testing.assert_array_equal(lesioned.gpi.values, plain.gpi.values)
    other = selection_module.standard_experiment(dopamine=0.3, **short)
    assert json.loads(other.attrs["parameters"]) == {"dopamine": 0.3}
    assert not np.array_equal(other.gpi.values, plain.gpi.values)


def test_the_sweep_records_the_effective_dopamine():
    grid = selection_module.efficiency_sweep(
        0.5, 0.05, dopamine=0.3, lesion="dopamine=0.05", rest_duration=0.05
    )
    assert json.loads(grid.attrs["parameters"]) == {"dopamine": 0.05}


# ------------------------------------------------------------------ item 6: seeds never wrap
@pytest.mark.parametrize("seed", [1.5, True, 2**32, -1, "3", [0, 2**32], [1, 1], [0.5], [[0]]])
def test_simulate_refuses_seeds_that_are_not_distinct_32_bit_integers(circuit, seed, no_compile):
    with pytest.raises(SeedError, match="seed"):
        run(circuit, seed=seed)


def test_simulate_accepts_the_largest_seed_and_numpy_integers(circuit):
    ds = run(circuit, seed=np.int64(MAX_SEED), recording=["a"])
    assert ds.attrs["seed"] == MAX_SEED
    many = run(circuit, seed=np.array([0, MAX_SEED]), recording=["a"])
    assert list(many.seed.values) == [0, MAX_SEED]


def test_study_seeds_are_checked_and_ranges_stay_lazy():
    assert normalise_seeds(5) == range(5)
    huge = range(100_000_000)
    assert normalise_seeds(huge) is huge
    assert normalise_seeds([3, 5, 8]) == [3, 5, 8]
    assert normalise_seeds(np.array([2, 4])) == [2, 4]
    for bad, message in [
        ([0, 2**32], "outside"),
        (2**32 + 1, "outside"),
        (range(2**32 - 1, 2**32 + 1), "outside"),
        ([-1], "outside"),
        ([1.5], "integer"),
        (0, "at least one seed"),
        (range(0), "at least one seed"),
        ([4, 4], "given twice"),
        (True, "count or a list"),
    ]:
        with pytest.raises(StudyError, match=message):
            normalise_seeds(bad)


# ------------------------------------------------------------------ item 9: small things
def test_suggestions_ignore_case():
    assert nearest("STN", ["stn", "gpe", "gpi"]) == "stn"
    assert nearest("Dorsal.GPI", ["dorsal.gpi", "ventral.gpi", "dorsal.gpe"]) == "dorsal.gpi"
    with pytest.raises(LesionError, match="did you mean 'stn'"):
        resolve_lesion("STN", basal_ganglia())


@pytest.mark.parametrize(
    "spec",
    [
        "stn=0.5+stn=0.5",
        "stn+stn",
        "dopamine=0.3+dopamine=0.05",
        "stn@1:2+stn@1.5:3",
        "stn+stn@1:2",
        "stn@1000:2000ms+stn@1.5:3",
    ],
)
def test_a_target_named_twice_at_overlapping_times_is_refused(spec):
    with pytest.raises(LesionError, match="twice at overlapping times"):
        Lesion.parse(spec)
    first, second = spec.split("+")
    with pytest.raises(LesionError, match="twice at overlapping times"):
        Lesion.parse(first) + second  # repeated --lesion options are combined with '+'


def test_a_target_twice_in_separate_windows_is_accepted(circuit):
    lesion = Lesion.parse("a@0.05:0.1+a@0.2:0.25")
    ds = run(circuit, lesion)
    t = ds.time.values
    inside = ((t > 0.0505) & (t < 0.0995)) | ((t > 0.2005) & (t < 0.2495))
    assert np.all(ds.a.values[inside] == 0)
    assert np.all(ds.a.values[(t > 0.11) & (t < 0.19)] > 0)


@pytest.mark.parametrize(
    "spec, message",
    [
        ("area1+a", "'area1' and 'a' both act on 'a'"),
        ("a@0:0.15+a@100:200steps", "both act on 'a'"),  # 0.1-0.2 s overlaps 0-0.15 s
    ],
)
def test_different_names_reaching_one_population_at_once_are_refused(circuit, spec, message,
                                                                     no_compile):  # fmt: skip
    with pytest.raises(LesionError, match=message):
        run(circuit, spec)


def test_a_window_in_steps_after_one_in_seconds_is_accepted(circuit):
    ds = run(circuit, "a@0:0.1+a@100:200steps")  # 0-0.1 s then 0.1-0.2 s
    t = ds.time.values
    assert np.all(ds.a.values[t < 0.2 - 1e-9] == 0)


def test_repeated_lesion_options_on_the_command_line_are_a_usage_error(tmp_path):
    from neurorat.cli import main

    args = ["selection", "--lesion", "stn=0.5", "--lesion", "stn=0.5", "--out", str(tmp_path)]
    result = CliRunner().invoke(main, args)
    assert result.exit_code == 2, result.output
    assert "twice at overlapping times" in result.output
    assert "Traceback" not in result.output


def test_record_names_each_population_once(circuit, no_compile):
    with pytest.raises(ValueError, match="names 'a' twice"):
        run(circuit, recording=["a", "a"])


def test_two_conditions_that_are_the_same_lesion_are_refused(circuit, no_compile):
    with pytest.raises(ValueError, match="'sham' and 'intact'.*same lesion 'sham'"):
        run(circuit, conditions=["sham", "intact"])
    with pytest.raises(ValueError, match="same lesion 'a=0.5'"):
        run(circuit, conditions=["a=0.5", "a = 0.5"])


def test_a_dict_labels_repeated_conditions(circuit):
    ds = run(circuit, conditions={"sham": "sham", "intact": "intact"}, recording=["a"])
    assert list(ds.condition.values) == ["sham", "intact"]
    np.testing.assert_array_equal(ds.a.values[0], ds.a.values[1])
