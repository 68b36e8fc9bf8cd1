"""A condition (lesion terms and parameter settings) is resolved once, at the API boundary, into
a BrainCondition that everything downstream reads as it is (issue 11, item 2)."""

import pytest

import neurorat.models.rat.brain as brain_module
from neurorat.experiments.plus_maze.experiment import PlusMazeExperiment, PlusMazeProtocol
from neurorat.lesion import LesionError
from neurorat.models.rat.brain import BrainCondition, brain_condition
from neurorat.studies.protocols import PlusMazeStudy

CONDITION = "amygdala@0:10steps+motor.fap_duration=0.5"


@pytest.fixture
def resolutions(monkeypatch):
    """Every lesion the brain resolves from its text or terms (a resolved one reused is not
    counted)."""
    calls = []
    original = brain_module.resolve_lesion

    def counting(lesion, *args, **kwargs):
        if not isinstance(lesion, brain_module.ResolvedLesion):
            calls.append(str(lesion))
        return original(lesion, *args, **kwargs)

    monkeypatch.setattr(brain_module, "resolve_lesion", counting)
    return calls


def test_a_condition_is_resolved_once_for_params_provenance_and_gain_table(resolutions):
    exp = PlusMazeExperiment("kinematic", protocol=PlusMazeProtocol(20, 20, 20))
    condition = exp.check_lesion(CONDITION)
    assert isinstance(condition, BrainCondition) and str(condition) == CONDITION
    assert dict(condition.settings) == {"motor.fap_duration": 0.5}
    assert resolutions == ["amygdala@0:10steps"]
    params = exp.brain.params(condition, entries=exp.brain.lesion_entries([condition]))
    values = exp.brain.parameter_values(condition)
    assert exp.check_lesion(condition) is not None
    assert resolutions == ["amygdala@0:10steps"]  # nothing resolved again
    assert float(params.motor.fap_duration) == 0.5 and values["motor.fap_duration"] == 0.5


def test_a_study_resolves_each_condition_once_for_its_life(resolutions):
    from neurorat.lesion import Lesion

    study = PlusMazeStudy("kinematic", {"pretraining": 20, "training": 20, "recall": 20})
    lesion = Lesion.parse(CONDITION)
    study.validate_lesion(lesion)
    study.settings(lesion)
    study.resolve(lesion)
    assert resolutions == ["amygdala@0:10steps"]


def test_a_resolved_condition_is_still_checked_against_the_run_length():
    condition = brain_condition("amygdala@100:200steps")
    with pytest.raises(LesionError, match="never"):
        brain_condition(condition, steps=60, what="the plus-maze protocol")
