"""Typed, validated parameters: declarations, checks, dotted paths, and the command line's
``--set`` / ``--condition`` refusing bad names and values before anything is built."""

from __future__ import annotations

import math
import re
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from click.testing import CliRunner

import neurorat.experiments.plus_maze.experiment as plus_maze
import neurorat.studies.protocols as protocols
from neurorat.cli import main
from neurorat.lesion import Lesion, LesionError
from neurorat.models.rat import amygdala, hippocampus, motor, parahippocampus, sensory
from neurorat.models.rat.anatomy import RAT_AREAS, area_parameters
from neurorat.models.rat.conditions import BrainConfig, brain_parameters, check_condition
from neurorat.parameters import (
    ParameterError,
    ParameterSpace,
    ParameterSpec,
    field,
    parameter_set,
    specs,
    values,
)

ROOT = Path(__file__).resolve().parents[1]


@parameter_set
class Toy:
    """A parameter set for the tests."""

    width: float = field(0.5, positive=True, units="m", doc="a width", source="test")
    gain: float = field(1.0, low=0.0, high=2.0, doc="a gain", source="test")
    slots: int = field(4, low=1, static=True, doc="array size", source="test")
    kind: str = field("a", choices=("a", "b"), static=True, doc="a kind", source="test")
    table: jax.Array = field(((0.0, 1.0),), low=-1.0, high=1.0, doc="a table", source="test")


# ------------------------------------------------------------------ declarations and checks
def test_declarations_give_type_default_range_and_doc():
    declared = specs(Toy)
    assert list(declared) == ["width", "gain", "slots", "kind", "table"]
    assert [s.kind for s in declared.values()] == ["float", "float", "int", "str", "array"]
    assert declared["width"].range_text() == "(0, inf)"
    assert declared["gain"].range_text() == "[0, 2]"
    assert declared["slots"].static and not declared["gain"].static
    assert declared["table"].shape == (1, 2)
    assert declared["kind"].range_text() == "one of 'a', 'b'"


@pytest.mark.parametrize(
    "changes, message",
    [
        ({"width": 0.0}, r"Toy.width=0 is outside the allowed range \(0, inf\)"),
        ({"gain": 2.5}, r"Toy.gain=2.5 is outside the allowed range \[0, 2\] .*\(a gain\)"),
        ({"gain": math.nan}, "must be finite"),
        ({"gain": "1"}, "'Toy.gain' must be a number, got '1'"),
        ({"gain": True}, "must be a number, got True"),
        ({"slots": 2.5}, "'Toy.slots' must be an integer"),
        ({"slots": 0}, r"outside the allowed range \[1, inf\)"),
        ({"kind": "c"}, "unknown value 'c'"),
        ({"table": ((0.0, 1.0, 2.0),)}, r"must have shape \(1, 2\)"),
        ({"table": ((0.0, 3.0),)}, r"Toy.table=3 is outside the allowed range \[-1, 1\]"),
    ],
)
def test_a_bad_value_is_refused_naming_the_parameter_and_its_range(changes, message):
    with pytest.raises(ParameterError, match=message):
        Toy(**changes)


def test_values_are_converted_and_batches_and_tracers_pass():
    toy = Toy(gain=1, slots=np.int64(3), table=[[0.5, -0.5]])
    assert isinstance(toy.gain, float) and toy.gain == 1.0
    assert isinstance(toy.slots, int) and toy.slots == 3
    assert isinstance(toy.table, jax.Array) and toy.table.dtype == jnp.float32
    batch = Toy(gain=np.array([0.5, 1.5]))  # a batch of values, each in range
    assert batch.gain.shape == (2,)
    with pytest.raises(ParameterError, match="outside the allowed range"):
        Toy(gain=np.array([0.5, 2.5]))
    # built inside a transformation: traced values are not checked (nor can they be)
    widths = jax.vmap(lambda w: Toy(width=w).width)(jnp.array([1.0, 2.0]))
    np.testing.assert_array_equal(widths, [1.0, 2.0])


def test_jax_rebuilds_a_parameter_set_without_checking_it():
    toy = Toy()
    leaves, treedef = jax.tree_util.tree_flatten(toy)
    assert len(leaves) == 3  # width, gain, table; slots and kind are static
    zeros = jax.tree.map(jnp.zeros_like, toy)  # width 0 would be refused by the constructor
    assert float(zeros.width) == 0.0 and zeros.slots == 4
    assert jax.tree_util.tree_unflatten(treedef, leaves) == toy
    assert jax.jit(lambda t: t.width * t.slots)(toy) == 2.0
    paths = [jax.tree_util.keystr(p) for p, _ in jax.tree_util.tree_flatten_with_path(toy)[0]]
    assert paths == [".width", ".gain", ".table"]


def test_an_undeclared_field_is_refused_at_class_creation():
    with pytest.raises(TypeError, match="Bad.plain must be declared"):

        @parameter_set
        class Bad:
            plain: float = 1.0

    with pytest.raises(ParameterError, match="Wrong.x=-1"):  # a default outside its own range

        @parameter_set
        class Wrong:
            x: float = field(-1.0, low=0.0)


def test_values_are_plain_json():
    assert values(Toy()) == {"width": 0.5, "gain": 1.0, "slots": 4, "kind": "a",
                             "table": [[0.0, 1.0]]}  # fmt: skip
    assert values(motor.MotorParams())["fap_table"][0] == [-0.35, -0.05]


# ------------------------------------------------------------------ spaces and dotted paths
@pytest.fixture(scope="module")
def space():
    declared = {f"toy.{name}": spec for name, spec in specs(Toy).items()}
    declared["left.level"] = ParameterSpec("level", "float", 0.2, low=0.0, high=1.0)
    declared["right.level"] = ParameterSpec("level", "float", 0.2, low=0.0, high=1.0)
    aliases = {"level": ("left.level", "right.level")}
    return ParameterSpace(declared, aliases, namespaces=("toy",))


def test_a_space_resolves_paths_and_aliases_and_suggests_the_nearest(space):
    assert space.resolve("toy.gain") == ("toy.gain",)
    assert space.resolve("level") == ("left.level", "right.level")
    with pytest.raises(ParameterError, match="did you mean 'toy.gain'"):
        space.resolve("toy.gian")
    assert space.check({"toy.gain": 1, "left.level": 0.5}) == {"toy.gain": 1.0, "left.level": 0.5}
    with pytest.raises(ParameterError, match="'left.level' is set twice"):
        space.check({"level": 0.1, "left.level": 0.5})
    with pytest.raises(ParameterError, match="toy.gain=3 is outside the allowed range"):
        space.check({"toy.gain": 3})


def test_a_space_parses_command_line_settings(space):
    assert space.parse("toy.gain=1.5") == {"toy.gain": 1.5}
    assert space.parse("level = 0.3") == {"left.level": 0.3, "right.level": 0.3}
    table = space.parse("toy.table=0.1,-0.2")["toy.table"]
    np.testing.assert_array_equal(table, np.float32([[0.1, -0.2]]))
    assert space.parse("toy.kind=b") == {"toy.kind": "b"}
    for text, message in (
        ("toy.gain", "expected PATH=VALUE"),
        ("toy.gain=", "expected PATH=VALUE"),
        ("toy.gain=abc", "must be a number, got 'abc'"),
        ("toy.slots=2.5", "must be an integer, got '2.5'"),
        ("toy.table=1,2,3", r"must have shape \(1, 2\)"),
        ("toy.gian=1", "did you mean 'toy.gain'"),
    ):
        with pytest.raises(ParameterError, match=message):
            space.parse(text)
    with pytest.raises(ParameterError, match="set twice"):
        space.parse_all(["toy.gain=1", "toy.gain=2"])


def test_a_space_splits_parameter_settings_from_a_lesion(space):
    lesion, settings = space.split("toy.gain=0.5+stn+level=0.1")
    assert str(lesion) == "stn" and settings == {
        "toy.gain": 0.5, "left.level": 0.1, "right.level": 0.1}  # fmt: skip
    assert space.split("toy.slots=8")[1] == {"toy.slots": 8}
    for spec, message in (
        ("toy.gian=0.5", r"in 'toy.gian=0.5': unknown parameter .*did you mean 'toy.gain'"),
        ("toy.gain", "needs a level, e.g. 'toy.gain=1'"),
        ("toy.gain=0.5@1:2", "cannot have a time window"),
        ("level=0.1+left.level=0.2", "both set parameter 'left.level'"),
        ("toy.gain=5", r"outside the allowed range \[0, 2\]"),
    ):
        with pytest.raises(LesionError, match=message):
            space.split(spec)
    with pytest.raises(LesionError, match="'toy.slots' is static"):
        space.split("toy.slots=8", per_run=True)
    assert str(space.split("other.thing=0.5")[0]) == "other.thing=0.5"  # not a parameter


# ------------------------------------------------------------------ the rat's brain
def test_every_brain_parameter_is_declared_with_a_doc_and_a_source():
    space = brain_parameters()
    for module, cls in area_parameters(RAT_AREAS).items():
        for name in specs(cls):
            assert f"{module}.{name}" in space or f"{module}.{name}" in space.aliases
    for name in specs(BrainConfig):
        assert space[f"brain.{name}"].static
    assert {"dorsal.dopamine", "ventral.dopamine"} <= set(space)
    assert space.resolve("dopamine") == ("dorsal.dopamine", "ventral.dopamine")
    assert space.resolve("hippocampus.capacity") == ("brain.capacity",)
    for path, spec in space.items():
        assert spec.doc and spec.source, path
        assert spec.kind in ("float", "int", "str", "array"), path
    assert not space["motor.fap_duration"].static and not space["dorsal.dopamine"].static


def test_the_module_classes_check_their_values():
    with pytest.raises(ParameterError, match=r"MotorParams.fap_duration=-1 .*\[0, 10\]"):
        motor.MotorParams(fap_duration=-1.0)
    with pytest.raises(ParameterError, match="HippocampalParams.place_width"):
        hippocampus.HippocampalParams(place_width=0.0)
    with pytest.raises(ParameterError, match="SensoryParams.frontal_bias"):
        sensory.SensoryParams(frontal_bias=1.5)
    with pytest.raises(ParameterError, match="AmygdalaParams.reward_max"):
        amygdala.AmygdalaParams(reward_max=0.0)
    with pytest.raises(ParameterError, match="ParahippocampalParams.size_gain"):
        parahippocampus.ParahippocampalParams(size_gain="ten")
    with pytest.raises(ParameterError, match="BrainConfig.variant.*did you mean 'gpr2001'"):
        BrainConfig(variant="gpr2002")
    with pytest.raises(ParameterError, match=r"MotorParams.fap_table.*shape \(4, 2\)"):
        motor.MotorParams(fap_table=[[0.0, 0.0]])


def test_a_condition_mixes_lesion_terms_and_parameter_settings():
    lesion, settings = check_condition("hippocampus.place_width=0.25+amygdala")
    assert lesion == Lesion.parse("amygdala")
    assert settings == {"hippocampus.place_width": 0.25}
    _, both = check_condition("dopamine=0.05")
    assert both == {"dorsal.dopamine": 0.05, "ventral.dopamine": 0.05}
    _, one = check_condition("ventral.dopamine=0.05+stn")
    assert one == {"ventral.dopamine": 0.05}
    for spec, message in (
        ("motor.fap_duraton=0.5", "did you mean 'motor.fap_duration'"),
        ("hippocampus.width=0.25", "unknown parameter 'hippocampus.width'"),
        ("motor.fap_duration=-1", r"outside the allowed range \[0, 10\]"),
        ("brain.capacity=64", "'brain.capacity' is static"),
        ("hippocampus.capacity=64", "'hippocampus.capacity' is static"),
        ("dopamine=0.1+dorsal.dopamine=0.2", "both set parameter 'dorsal.dopamine'"),
        ("dorsal.dopamin=0.1", "did you mean 'dorsal.dopamine'"),
        ("amygdla", "did you mean 'amygdala'"),
    ):
        with pytest.raises(LesionError, match=message):
            check_condition(spec)


def test_the_docs_table_is_generated_from_the_declarations():
    text = (ROOT / "docs" / "brain.md").read_text()
    found = re.search(r"<!-- parameters:start -->\n(.*?)\n<!-- parameters:end -->", text, re.S)
    assert found, "docs/brain.md lost its parameter table markers"
    assert found.group(1) == brain_parameters().table(), (
        "docs/brain.md's parameter table differs from the declarations: regenerate it from "
        "neurorat.models.rat.brain.brain_parameters().table()"
    )


# ------------------------------------------------------------------ the command line
@pytest.fixture
def no_work(monkeypatch):
    """Building an experiment (a compile) fails the test."""

    def boom(*args, **kwargs):
        raise AssertionError("the command built an experiment despite bad input")

    monkeypatch.setattr(plus_maze, "PlusMazeExperiment", boom)
    monkeypatch.setattr(protocols, "_plus_maze_experiment", boom)


def assert_usage_error(result, *expected):
    assert result.exit_code == 2, (result.exit_code, result.output, result.exception)
    errors = [line for line in result.output.splitlines() if line.startswith("Error:")]
    assert len(errors) == 1 and "Traceback" not in result.output, result.output
    for text in expected:
        assert text in errors[0], result.output


@pytest.mark.parametrize(
    "options, expected",
    [
        (["--set", "motor.fap_duraton=0.5"], ["'--set'", "did you mean 'motor.fap_duration'"]),
        (["--set", "motor.fap_duration=-1"], ["outside the allowed range [0, 10]"]),
        (["--set", "motor.fap_duration=abc"], ["must be a number, got 'abc'"]),
        (["--set", "motor.fap_duration"], ["expected PATH=VALUE"]),
        (["--set", "brain.variant=gpr2002"], ["did you mean 'gpr2001'"]),
        (["--set", "motor.restless_turn=1,2,3"], ["shape (2,)"]),
        (["--set", "dopamine=0.1", "--set", "dorsal.dopamine=0.2"], ["set twice"]),
        (["--lesion", "brain.capacity=64"], ["'--lesion'", "is static"]),
        (["--lesion", "motor.fap_duration=0.6", "--set", "motor.fap_duration=0.5"],
         ["set by both --set and --lesion"]),
        (["--lesion", "hippocampus.place_width=0"], ["outside the allowed range [0.001, 10]"]),
    ],
)  # fmt: skip
def test_run_refuses_bad_parameters_before_any_work(options, expected, no_work, tmp_path):
    out = tmp_path / "never"
    result = CliRunner().invoke(main, ["run", "plus-maze", "--physics", "kinematic",
                                       "--out", str(out), *options])  # fmt: skip
    assert_usage_error(result, *expected)
    assert not out.exists()


@pytest.mark.parametrize(
    "condition, expected",
    [
        ("big:brain.capacity=64", ["'--condition'", "'brain.capacity' is static"]),
        ("x:motor.fap_duraton=0.5", ["did you mean 'motor.fap_duration'"]),
        ("x:hippocampus.place_width=-1+amygdala", ["outside the allowed range [0.001, 10]"]),
        ("x:motor.fap_duration=0.5@1:2", ["cannot have a time window"]),
    ],
)
def test_a_study_refuses_bad_parameter_conditions_before_any_work(condition, expected, no_work,
                                                                  tmp_path):  # fmt: skip
    out = tmp_path / "never"
    result = CliRunner().invoke(main, ["lesion", "--condition", "sham", "--condition", condition,
                                       "--seeds", "2", "--out", str(out)])  # fmt: skip
    assert_usage_error(result, *expected)
    assert not out.exists()


def test_the_help_says_which_parameters_a_study_refuses():
    run_help = CliRunner().invoke(main, ["run", "--help"]).output
    assert "--set PATH=VALUE" in run_help and "static" in run_help
    lesion_help = CliRunner().invoke(main, ["lesion", "--help"]).output
    assert "static" in lesion_help and "refused" in lesion_help


def test_an_included_circuit_may_keep_its_own_parameters():
    from neurorat.circuits import Circuit, compile_circuit, resolve_lesion
    from neurorat.circuits.resolution import parameter_names
    from neurorat.models.gpr import basal_ganglia

    def two(share):
        c = Circuit("two loops")
        c.add_input("drive", 3)
        for prefix in ("a", "b"):
            c.include(basal_ganglia(3), prefix, sources={"salience": "drive"},
                      share_parameters=share)  # fmt: skip
        return c

    assert list(two(True).parameters) == ["dopamine"]
    own = two(False)
    assert list(own.parameters) == ["a.dopamine", "b.dopamine"]
    description = own.build()
    assert parameter_names(description, "dopamine") == ("a.dopamine", "b.dopamine")
    assert dict(own.projections["drive->a.striatum_d1"].modulation) == {"a.dopamine": 1.0}
    values = resolve_lesion("b.dopamine=0.05", description).parameter_values()
    assert values == {"a.dopamine": 0.2, "b.dopamine": 0.05}
    values = resolve_lesion("dopamine=0.05", description).parameter_values()
    assert values == {"a.dopamine": 0.05, "b.dopamine": 0.05}
    levels = compile_circuit(description, 0.001).params(dopamine=0.1).parameters
    assert float(levels["a.dopamine"]) == float(levels["b.dopamine"]) == pytest.approx(0.1)
    with pytest.raises(LesionError, match="did you mean 'b.dopamine'"):
        resolve_lesion("b.dopamin=0.1", description)
