"""Brain areas registered for their type (neurorat.models.rat.area): an area added in one file
(examples/exploration_area.py) is built, stepped, recorded, parameterised and lesioned like the
rat's own; a gate names real circuit elements; and every lesion target of the rat's brain
changes what the rat does, so no area reads the circuit past a lesion."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

import numpy as np
import pytest

from neurorat.errors import CircuitError
from neurorat.experiments.plus_maze.experiment import PlusMazeExperiment, PlusMazeProtocol
from neurorat.models.rat.anatomy import RAT_AREAS, brain_circuit
from neurorat.models.rat.area import Area, Gate
from neurorat.runtime.recording import Recording

SHORT = PlusMazeProtocol(100, 100, 100)
EXAMPLE = Path(__file__).resolve().parents[3] / "examples" / "exploration_area.py"


@pytest.fixture(scope="module")
def example():
    spec = importlib.util.spec_from_file_location("exploration_area", EXAMPLE)
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # dataclasses resolve its annotations through it
    spec.loader.exec_module(module)
    return module


def test_an_area_added_in_one_file_is_built_stepped_recorded_and_lesioned(example):
    exp = PlusMazeExperiment("kinematic", SHORT, areas=example.AREAS)
    assert "exploration" in exp.brain.circuit.populations
    assert "exploration.gain" in exp.brain.parameter_space  # its parameters, by path
    ds = exp.run_batch([0, 1], ["sham", "exploration", "exploration.gain=0"],
                       recording=Recording())  # fmt: skip
    assert ds["exploration"].sizes["novelty_unit"] == 1
    sham, lesioned, off = (
        ds.sel(condition=c) for c in ("sham", "exploration", "exploration.gain=0")
    )
    assert float(sham.exploration.max()) > 0  # the drive acts
    assert float(lesioned.exploration.max()) == 0.0  # silenced by name
    # the lesion and the parameter both change what the rat does
    for other in (lesioned, off):
        assert not np.array_equal(sham.x.values, other.x.values)
    # without the area the rat is the rat of RAT_AREAS: its drive-lesioned form still differs
    # (the area's population is gone, but its input is not read), so compare with the plain rat
    plain = PlusMazeExperiment("kinematic", SHORT).run_batch([0, 1], ["sham"])
    assert not np.array_equal(plain.x.values[0], sham.x.values)
    assert "novelty" in exp.schema.names("full") and "novelty" not in PlusMazeExperiment(
        "kinematic", SHORT).schema.names("full")  # fmt: skip


def test_an_area_needs_a_registered_step_and_gates_that_name_real_elements():
    @__import__("dataclasses").dataclass(frozen=True)
    class Unregistered(Area):
        name: str = "unregistered"

    with pytest.raises(CircuitError, match="no step is registered.*@register\\(Unregistered\\)"):
        brain_circuit(areas=(*RAT_AREAS, Unregistered()))
    motor = RAT_AREAS[-1]
    bad = type(motor)(gates=(Gate("in", "stimuli", "plaec_cells"),))
    with pytest.raises(CircuitError, match="did you mean 'place_cells'"):
        brain_circuit(areas=(*RAT_AREAS[:-1], bad))
    with pytest.raises(CircuitError, match="used twice"):
        brain_circuit(areas=(*RAT_AREAS, RAT_AREAS[0]))


READ_OUTS = ("place_reward",)
"""Populations that only report (nothing in the brain reads them): the value of the place the
rat is at, which the paper's figures show."""


@pytest.mark.slow
def test_every_lesion_target_of_the_brain_changes_what_the_rat_does():
    # every population, input, projection and learning target silenced in turn (one vmapped
    # batch, rewarded from the start): each changes the recording, and each but a pure
    # read-out changes the rat's path, so nothing an area reads escapes its lesion
    exp = PlusMazeExperiment("kinematic", PlusMazeProtocol(300, 300, 300, pretraining_rewards=True))
    conditions = ["sham", *exp.brain.circuit.lesion_targets]
    ds = exp.run_batch([3], conditions, recording=Recording())
    sham = ds.sel(condition="sham")

    def same(condition, names):
        return all(np.array_equal(ds[n].sel(condition=condition).values, sham[n].values)
                   for n in names)  # fmt: skip

    recorded = [n for n in ds.data_vars if "seed" in ds[n].dims]
    assert [c for c in conditions[1:] if same(c, recorded)] == []
    path = ["x", "y", "yaw", "wheels"]
    assert [c for c in conditions[1:] if same(c, path)] == list(READ_OUTS)
    assert set(READ_OUTS) <= set(exp.brain.circuit.populations)
