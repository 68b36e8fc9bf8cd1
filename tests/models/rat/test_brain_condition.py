"""A condition (lesion terms and parameter settings, whatever channel they came by) is resolved
once, at the API boundary, into the ResolvedLesion that everything downstream reads as it is;
the brain's circuit is built once per process. Both are counted here: every call of
``resolve_lesion`` (a pass-through one too) and every build of the brain's circuit."""

import functools
import sys

import numpy as np
import pytest

from neurorat.circuits import ResolvedLesion, resolution
from neurorat.experiments.plus_maze.experiment import PlusMazeExperiment, PlusMazeProtocol
from neurorat.lesion import Lesion, LesionError
from neurorat.models.rat import anatomy
from neurorat.models.rat.conditions import brain_condition
from neurorat.studies.protocols import PlusMazeStudy

CONDITION = "amygdala@0:10steps+motor.fap_duration=0.5"
SHORT = PlusMazeProtocol(20, 20, 20)


@pytest.fixture
def resolutions(monkeypatch):
    """The lesion of every call of ``resolve_lesion``, wherever it was imported from."""
    calls = []
    original = resolution.resolve_lesion

    def counting(lesion, *args, **kwargs):
        calls.append(str(lesion))
        return original(lesion, *args, **kwargs)

    for module in list(sys.modules.values()):
        if getattr(module, "__name__", "").startswith("neurorat") and (
            getattr(module, "resolve_lesion", None) is original
        ):
            monkeypatch.setattr(module, "resolve_lesion", counting)
    return calls


@pytest.fixture
def builds(monkeypatch):
    """Every build of the brain's circuit (the cache emptied first, as in a new process)."""
    calls = []
    cached = anatomy._build_circuit
    inner = cached.__wrapped__

    def counting(*args):
        calls.append(args)
        return inner(*args)

    monkeypatch.setattr(anatomy, "_build_circuit", functools.lru_cache(maxsize=32)(counting))
    return calls


def test_a_condition_is_resolved_once_for_params_provenance_and_gain_table(resolutions):
    exp = PlusMazeExperiment("kinematic", protocol=SHORT)
    resolutions.clear()
    condition = exp.check_lesion(CONDITION)
    assert isinstance(condition, ResolvedLesion) and str(condition) == CONDITION
    assert dict(condition.settings) == {"motor.fap_duration": 0.5}
    assert resolutions == [CONDITION]
    params = exp.brain.params(condition, entries=exp.brain.lesion_entries([condition]))
    values = exp.brain.parameter_values(condition)
    assert exp.check_lesion(condition) is not None
    assert resolutions == [CONDITION]  # nothing resolved again, nothing passed through
    assert float(params.motor.fap_duration) == 0.5 and values["motor.fap_duration"] == 0.5


def test_a_batch_resolves_each_condition_once_before_the_first_step(resolutions):
    exp = PlusMazeExperiment("kinematic", protocol=SHORT)
    resolutions.clear()
    ds = exp.run_batch([0, 1], ["sham", "amygdala", "dopamine=0.1+motor.forward=0.2"])
    assert sorted(resolutions) == sorted(["sham", "amygdala", "dopamine=0.1+motor.forward=0.2"])
    assert ds.sizes["condition"] == 3


def test_a_study_resolves_each_condition_once_for_its_life(resolutions):
    import neurorat as nr

    nr.study("plus_maze", ["sham", f"c:{CONDITION}"], 2, protocol_options=SHORT.__dict__)
    assert sorted(resolutions) == sorted(["sham", CONDITION])
    resolutions.clear()
    study = PlusMazeStudy("kinematic", {"pretraining": 20, "training": 20, "recall": 20})
    lesion = Lesion.parse(CONDITION)
    study.validate_lesion(lesion)
    study.settings(lesion)
    study.resolve(lesion)
    assert resolutions == [CONDITION]


def test_simulate_and_the_selection_experiment_resolve_each_condition_once(resolutions):
    import neurorat as nr
    from neurorat.experiments.selection import standard_experiment
    from neurorat.models import basal_ganglia

    conditions = ["sham", "stn=0.5@0.1:0.3", "dopamine=0.05"]
    nr.simulate(basal_ganglia(3), {"salience": [0.5, 0.2, 0.0]}, 0.001, duration=0.4,
                conditions=conditions)  # fmt: skip
    assert sorted(resolutions) == sorted(conditions)
    resolutions.clear()
    standard_experiment(conditions=conditions, phase_duration=0.1)
    assert sorted(resolutions) == sorted(conditions)


def test_the_brain_circuit_is_built_once_per_process(builds):
    PlusMazeExperiment("kinematic", protocol=SHORT).run_batch([0, 1], ["sham", "amygdala"])
    PlusMazeExperiment("kinematic", protocol=SHORT)
    PlusMazeStudy("kinematic", {"pretraining": 20, "training": 20, "recall": 20})
    brain_condition("amygdala")
    assert len(builds) == 1


def test_every_setting_channel_is_resolved_by_the_brains_one_parameter_space():
    # a lesion term, parameters= and the brain's own settings (--set) reach one resolver: the
    # same refusal, the same resolved paths
    exp = PlusMazeExperiment("kinematic", protocol=SHORT)
    with pytest.raises(LesionError, match="did you mean 'motor.fap_duration'"):
        exp.check_lesion("motor.fap_duraton=0.5")
    with pytest.raises(ValueError, match="did you mean 'motor.fap_duration'"):
        exp.brain.params(parameters={"motor.fap_duraton": 0.5})
    with pytest.raises(ValueError, match="did you mean 'motor.fap_duration'"):
        PlusMazeExperiment("kinematic", protocol=SHORT, parameters={"motor.fap_duraton": 0.5})
    for channel in (LesionError, ValueError):
        with pytest.raises(channel, match=r"outside the allowed range \[0, 1\]"):
            if channel is LesionError:
                exp.check_lesion("dopamine=7")
            else:
                exp.brain.params(parameters={"dopamine": 7.0})
    settings = exp.check_lesion("dopamine=0.1").settings
    assert settings == {"dorsal.dopamine": 0.1, "ventral.dopamine": 0.1}
    params = exp.brain.params(exp.check_lesion("dopamine=0.1"))
    np.testing.assert_allclose(float(params.circuit.parameters["ventral.dopamine"]), 0.1)


def test_a_resolved_condition_is_still_checked_against_the_run_length():
    condition = brain_condition("amygdala@100:200steps")
    with pytest.raises(LesionError, match="never"):
        brain_condition(condition, steps=60, what="the plus-maze protocol")
