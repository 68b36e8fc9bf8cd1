"""The brain's parameters set by dotted path: refused when bad, applied where they belong, one
basal ganglia's dopamine apart from the other's, and visible in what the rat does."""

from __future__ import annotations

import json

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import neurorat.experiments.calibration as calibration
import neurorat.models.rat.brain as brain_module
from neurorat.experiments.calibration import calibrated
from neurorat.experiments.plus_maze.experiment import PlusMazeExperiment, PlusMazeProtocol
from neurorat.lesion import Lesion, LesionError
from neurorat.models.rat import RatBrain, motor
from neurorat.models.rat.anatomy import RAT_AREAS, area_parameters
from neurorat.models.rat.conditions import BrainConfig, brain_parameters
from neurorat.models.rat.hippocampus import HippocampalParams
from neurorat.parameters import ParameterError
from neurorat.studies.protocols import _plus_maze_experiment

TINY = {"pretraining": 100, "training": 100, "recall": 100}
TINY_KEY = tuple(sorted({**TINY, "pretraining_rewards": False}.items()))


@pytest.fixture(scope="module")
def brain():
    return calibrated(RatBrain(parameters={"motor.fap_duration": 0.5, "ventral.dopamine": 0.1}))


def test_bad_names_and_values_are_refused_before_the_brain_is_built(monkeypatch):
    space = brain_parameters()  # built here: the check itself needs the circuit's description
    monkeypatch.setattr(brain_module, "brain_parameters", lambda *a, **k: space)
    monkeypatch.setattr(calibration, "resting_levels", pytest.fail)
    with pytest.raises(ParameterError, match="did you mean 'motor.fap_duration'"):
        RatBrain(parameters={"motor.fap_duraton": 0.5})
    with pytest.raises(ParameterError, match=r"outside the allowed range \[0.001, 10\]"):
        RatBrain(parameters={"hippocampus.place_width": -0.25})
    with pytest.raises(ParameterError, match="unknown brain area 'motr'; did you mean 'motor'"):
        RatBrain(motr=motor.MotorParams())
    with pytest.raises(ParameterError, match="motor= must be a MotorParams"):
        RatBrain(motor={"fap_duration": 0.5})
    with pytest.raises(ParameterError, match="hippocampus= has capacity 8"):
        RatBrain(hippocampus=HippocampalParams(capacity=8))
    with pytest.raises(ParameterError, match="parameters must map"):
        RatBrain(parameters=["motor.fap_duration=0.5"])


def test_parameters_reach_the_modules_and_one_basal_ganglia(brain):
    params = brain.params()
    assert params.motor.fap_duration == 0.5
    assert params.motor.forward == motor.MotorParams().forward
    circuit = params.circuit.parameters
    assert float(circuit["ventral.dopamine"]) == pytest.approx(0.1)
    assert float(circuit["dorsal.dopamine"]) == pytest.approx(0.2)
    # a run's own settings override the brain's, and may be given apart from the lesion
    run = brain.params("amygdala+motor.fap_duration=0.8+dopamine=0.3")
    assert run.motor.fap_duration == 0.8
    assert float(run.circuit.parameters["ventral.dopamine"]) == pytest.approx(0.3)
    assert brain.params(parameters={"amygdala.place_gain": 0.4}).amygdala.place_gain == 0.4
    with pytest.raises(ParameterError, match="set both by the lesion"):
        brain.params("motor.fap_duration=0.8", parameters={"motor.fap_duration": 0.9})
    with pytest.raises(ParameterError, match="'brain.capacity' is static"):
        brain.params(parameters={"brain.capacity": 16})
    with pytest.raises(LesionError, match="'brain.substeps' is static"):
        brain.params("brain.substeps=2")


def test_parameter_values_report_every_path_the_run_uses(brain):
    used = brain.parameter_values("stn+motor.fap_duration=0.8")
    assert list(used) == list(brain.parameter_space)
    assert used["motor.fap_duration"] == 0.8
    assert used["ventral.dopamine"] == pytest.approx(0.1) and used["dorsal.dopamine"] == 0.2
    assert used["brain.capacity"] == 128 and used["motor.restless_turn"] == [0.4, -0.2]
    assert json.loads(json.dumps(used)) == used
    assert brain.parameter_values()["motor.fap_duration"] == 0.5


def test_static_parameters_rebuild_the_brain():
    small = calibrated(
        RatBrain(parameters={"hippocampus.capacity": 16, "brain.override_gain": 5.0})
    )
    assert small.config == BrainConfig(capacity=16, override_gain=5.0)
    assert small.circuit.populations["place_cells"].n == 16
    assert small.params().hippocampus.capacity == 16
    assert small.initial_state(jax.random.PRNGKey(0)).place_value.shape == (16,)
    with pytest.raises(ParameterError, match="'brain.capacity' is set twice"):
        RatBrain(parameters={"hippocampus.capacity": 16, "brain.capacity": 32})


def test_the_dopamine_of_one_basal_ganglia_changes_only_that_one(brain):
    """Salience on both basal ganglia, 40 substeps: lowering the ventral dopamine changes the
    ventral GPi output and leaves the dorsal one bit for bit as it was."""
    step = brain.compiled.step
    inputs = {
        "whiskers": jnp.array([0.6, 0.1, 0.3]),
        "visual_salience": jnp.linspace(0.1, 0.8, 8),
    }

    def settle(params):
        def one(state, _):
            return step(params.circuit, state, inputs)

        state = brain.compiled.initial_state(jax.random.PRNGKey(0))
        _, out = jax.lax.scan(one, state, None, length=40)
        return np.asarray(out["dorsal.gpi"][-1]), np.asarray(out["ventral.gpi"][-1])

    dorsal, ventral = settle(brain.params())
    dorsal_low, ventral_low = settle(brain.params("ventral.dopamine=0.9"))
    np.testing.assert_array_equal(dorsal_low, dorsal)
    assert np.max(np.abs(ventral_low - ventral)) > 1e-3
    dorsal_both, _ = settle(brain.params("dopamine=0.9"))
    assert np.max(np.abs(dorsal_both - dorsal)) > 1e-3


def test_every_module_can_still_be_given_whole():
    given = motor.MotorParams(fap_duration=0.7)
    brain = calibrated(RatBrain(motor=given, parameters={"motor.forward": 0.2}))
    params = brain.params()
    assert params.motor.fap_duration == 0.7 and params.motor.forward == 0.2
    assert set(area_parameters(RAT_AREAS)) == {
        "sensory",
        "parahippocampus",
        "hippocampus",
        "amygdala",
        "motor",
    }


def fap_runs(ds) -> list[int]:
    """Lengths of the stretches of steps under a fixed action pattern."""
    fixed = json.loads(ds.attrs["mode_labels"]).index("fixed_action")
    lengths, n = [], 0
    for under in np.asarray(ds["mode"].values) == fixed:
        if under:
            n += 1
        elif n:
            lengths.append(n)
            n = 0
    return lengths + ([n] if n else [])


def test_fap_duration_sets_how_long_the_recorded_fixed_actions_last():
    exp = _plus_maze_experiment("kinematic", TINY_KEY)
    pairs = [(Lesion(), 0), (Lesion.parse("motor.fap_duration=1.0"), 0)]
    records = exp.run_pairs(pairs)
    dt = exp.env.control_dt
    for i, (lesion, _) in enumerate(pairs):
        one = {k: v[i] for k, v in records.items()}
        ds = exp.to_dataset(one, seeds=[0], lesions=[lesion], batched=False)
        duration = json.loads(ds.attrs["parameters"])["motor.fap_duration"]
        runs = fap_runs(ds)
        assert runs, "no fixed action pattern in the run"
        # elicited at one step, then it runs while time is left: duration / dt more steps
        assert runs[0] == round(duration / dt) + 1, (duration, runs)
    assert duration == 1.0


def test_an_experiment_built_with_parameters_equals_the_run_that_sets_them():
    alone = PlusMazeExperiment("kinematic", PlusMazeProtocol(**TINY),
                               parameters={"motor.fap_duration": 1.0})  # fmt: skip
    shared = _plus_maze_experiment("kinematic", TINY_KEY)
    a = alone.run_pairs([(Lesion(), 1)])
    b = shared.run_pairs([(Lesion.parse("motor.fap_duration=1.0"), 1)])
    for name in a:
        np.testing.assert_array_equal(a[name], b[name], err_msg=name)
    assert alone.brain.parameter_values() == shared.brain.parameter_values("motor.fap_duration=1.0")
