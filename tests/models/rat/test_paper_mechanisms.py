"""The paper's forms of three mechanisms, each a parameter whose default keeps today's form: the
place code from the angles between the landmarks and the visual objects, the light value held
in the amygdala (an amygdala lesion removes it), and the override as a copy of the most salient
dorsal signal (a max-pooled projection)."""

from __future__ import annotations

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from neurorat.circuits import Circuit, CircuitError, compile_circuit
from neurorat.circuits.projection import full_matrix, project
from neurorat.environments import Observation
from neurorat.environments.vision import look
from neurorat.experiments.calibration import calibrated
from neurorat.experiments.plus_maze.experiment import maze_for_brain
from neurorat.models.rat import RatBrain
from neurorat.models.rat import amygdala as amy
from neurorat.models.rat import parahippocampus as php
from neurorat.models.rat.brain import BrainConfig, brain_circuit
from neurorat.populations import LeakyIntegrator, Ramp

MAZE = maze_for_brain()
LIT = jnp.ones(4, bool)


def vision_at(x, y, yaw):
    return look(MAZE, jnp.array([x, y, yaw]), LIT)


def turned(vision, angle):
    """The same view with every egocentric direction turned by ``angle`` (the rat's head turned
    the other way; nothing enters or leaves the field of view)."""
    wrap = lambda d: jnp.arctan2(jnp.sin(d + angle), jnp.cos(d + angle))  # noqa: E731
    return dataclasses.replace(
        vision,
        landmark_direction=wrap(vision.landmark_direction),
        panel_direction=wrap(vision.panel_direction),
        centre_direction=wrap(vision.centre_direction),
    )


# ------------------------------------------------------------------------------ place code
def test_the_object_code_holds_the_angles_between_landmarks_and_objects():
    params = php.ParahippocampalParams(object_gain=1.0)
    vision = vision_at(0.05, -0.1, 0.4)
    code, valid = php.place_code(params, vision, "objects")
    assert code.shape == (php.PLACE_CODES["objects"],) and bool(valid)
    # the lamp's block: cos and sin of (landmark direction - lamp direction), each landmark
    rel = np.asarray(vision.landmark_direction) - float(vision.centre_direction)
    np.testing.assert_allclose(np.asarray(code[:4]), [*np.cos(rel), *np.sin(rel)], atol=1e-6)
    # the panels' blocks: one per panel seen, as its stimulus code; the rest zeros
    seen = int(np.sum(vision.panel_visible))
    assert seen >= 2
    blocks = np.asarray(code[4:]).reshape(4, 4)
    np.testing.assert_array_equal(blocks[seen:], 0.0)
    stimulus, _ = php.stimulus_code(vision, vision.panel_direction, vision.panel_visible)
    expected = {
        tuple(np.round(r, 5)) for r in np.asarray(stimulus)[np.asarray(vision.panel_visible)]
    }
    assert {tuple(np.round(b, 5)) for b in blocks[:seen]} == expected
    # object_gain scales it; the landmarks form is today's 4 numbers
    scaled, _ = php.place_code(php.ParahippocampalParams(object_gain=0.3), vision, "objects")
    np.testing.assert_allclose(np.asarray(scaled), 0.3 * np.asarray(code), rtol=1e-6)
    assert php.place_code(params, vision)[0].shape == (4,)
    with pytest.raises(ValueError, match="expected one of"):
        php.place_code(params, vision, "object")


def test_the_object_code_does_not_depend_on_heading_or_panel_order():
    params = php.ParahippocampalParams()
    vision = vision_at(0.0, 0.0, 0.3)
    code, _ = php.place_code(params, vision, "objects")
    for angle in (0.5, -1.3, 2.9):
        other, _ = php.place_code(params, turned(vision, angle), "objects")
        np.testing.assert_allclose(np.asarray(other), np.asarray(code), atol=1e-5)
    # the panels are unlabeled: the order the eyes list them in does not matter
    order = jnp.array([2, 0, 3, 1])
    shuffled = dataclasses.replace(
        vision, **{f: getattr(vision, f)[order] for f in
                   ("panel_direction", "panel_size", "panel_visible", "panel_lit")},
    )  # fmt: skip
    np.testing.assert_allclose(
        np.asarray(php.place_code(params, shuffled, "objects")[0]), np.asarray(code), atol=1e-6
    )
    # but it changes with place, and a hidden landmark makes it invalid
    elsewhere, _ = php.place_code(params, vision_at(0.0, 0.6, 0.3), "objects")
    assert np.linalg.norm(np.asarray(elsewhere) - np.asarray(code)) > 0.1
    hidden = dataclasses.replace(vision, landmark_visible=jnp.array([True, False]))
    assert not bool(php.place_code(params, hidden, "objects")[1])


def test_the_place_code_form_sizes_the_place_cells_input():
    objects = brain_circuit(BrainConfig(place_code="objects"))
    assert objects.inputs["place_configuration"].size == 20
    assert objects.projections["parahippocampus->place_cells"].weight.shape == (128, 20)
    assert brain_circuit().inputs["place_configuration"].size == 4


# ------------------------------------------------------------------------------ brain steps
def observation(vision, whiskers=(0.0, 0.0, 0.0)):
    return Observation(vision=vision, whiskers=jnp.asarray(whiskers, jnp.float32),
                       odometry=jnp.zeros(2), gyro=jnp.zeros(()), battery=jnp.zeros(()),
                       centre_floor=jnp.zeros((), bool))  # fmt: skip


def one_step(brain, lesion, obs, steps=1):
    """The record of the last of ``steps`` control steps with the same observation."""
    state, step = brain.initial_state(jax.random.PRNGKey(0)), jax.jit(brain.step)
    params = brain.params(lesion)
    for _ in range(steps):
        state, _, record = step(params, state, obs)
    return record


@pytest.fixture(scope="module")
def lit_view():
    return observation(vision_at(0.0, 0.0, 0.3))


def test_a_light_value_held_in_the_amygdala_is_removed_by_an_amygdala_lesion(lit_view):
    innate = calibrated(RatBrain())
    paper = calibrated(RatBrain(parameters={"amygdala.preconditioned_light": 1.0}))
    orienting = slice(0, 8)
    for brain in (innate, paper):
        sham = one_step(brain, None, lit_view)
        assert float(jnp.max(sham["ventral_salience"][orienting])) > 0.2  # light seeking
    # today's form: light seeking is innate (vision), so an amygdala lesion leaves it
    lesioned = one_step(innate, "amygdala", lit_view)
    assert float(jnp.max(lesioned["ventral_salience"][orienting])) > 0.2
    # the paper's: the light value is the amygdala's, the sensory pathway carries none of it
    sham = one_step(paper, None, lit_view)
    assert float(jnp.max(sham["vision"])) == 0.0 and float(jnp.max(sham["amygdala"])) > 0.2
    lesioned = one_step(paper, "amygdala", lit_view)
    assert float(jnp.max(lesioned["ventral_salience"][orienting])) == 0.0


def test_the_light_split_keeps_the_total_and_defaults_to_the_innate_form():
    innate = jnp.array([0.45, 0.0, 0.3, 0.2, 0.5])
    kept, held = amy.preconditioned_light(amy.AmygdalaParams(), innate)
    assert np.array_equal(np.asarray(kept), np.asarray(innate)) and not np.any(np.asarray(held))
    kept, held = amy.preconditioned_light(amy.AmygdalaParams(preconditioned_light=0.25), innate)
    np.testing.assert_allclose(np.asarray(kept + held), np.asarray(innate), rtol=1e-6)
    np.testing.assert_allclose(np.asarray(held), 0.25 * np.asarray(innate), rtol=1e-6)


def test_the_override_copies_the_most_salient_dorsal_signal():
    # two whiskers touched at 0.15 each: their sum (0.3) saturates the copy, their largest
    # (0.15) is half-way up its ramp (threshold 0.1, slope 10)
    obs = observation(vision_at(0.0, 0.0, 0.3), whiskers=(0.15, 0.15, 0.0))
    summed = one_step(
        calibrated(RatBrain()), None, obs, steps=3
    )  # settled: 3 x 50 ms of 5-10 ms relays
    largest = one_step(calibrated(RatBrain(BrainConfig(override_copy="max"))), None, obs, steps=3)
    np.testing.assert_array_equal(summed["dorsal_salience"], largest["dorsal_salience"])
    assert float(summed["dorsal_copy"][0]) == 1.0
    peak = float(jnp.max(largest["dorsal_salience"]))
    assert 0.1 < peak < 0.2
    assert float(largest["dorsal_copy"][0]) == pytest.approx((peak - 0.1) * 10, abs=0.01)
    circuit = brain_circuit(BrainConfig(override_copy="max"))
    assert circuit.projections["dorsal_salience->dorsal_copy"].pattern == "max"
    assert brain_circuit().projections["dorsal_salience->dorsal_copy"].pattern == "all_to_all"


# ------------------------------------------------------------------------------ the max pattern
def test_a_max_pooled_projection_gives_every_target_the_largest_source_output():
    x = jnp.array([0.2, 0.7, 0.1])
    np.testing.assert_allclose(np.asarray(project("max", jnp.float32(2.0), x, 2)), [1.4, 1.4])
    c = Circuit("max")
    c.add_input("x", 3)
    c.add_population("y", LeakyIntegrator(1, tau=0.01, output=Ramp(0.0, 1.0)))
    c.connect("x", "y", 1.0, "max")
    compiled = compile_circuit(c.build(), 0.001)
    params, state = compiled.params(None), compiled.initial_state(jax.random.PRNGKey(0))
    for _ in range(200):  # 20 time constants: settled at the input's maximum
        state, out = compiled.step(params, state, {"x": x})
    assert float(out["y"][0]) == pytest.approx(0.7, abs=1e-6)
    with pytest.raises(ValueError, match="not linear"):
        full_matrix("max", np.float32(1.0), 1, 3)
    with pytest.raises(CircuitError, match="did you mean 'max'"):
        Circuit("bad").add_input("x", 3).add_population("y", LeakyIntegrator(1, tau=0.01)).connect(
            "x", "y", 1.0, "maxx"
        )


def test_exports_refuse_a_max_pooled_projection_by_name(tmp_path):
    from neurorat.exchange.neuroml import NeuroMLError, to_neuroml

    c = Circuit("max")
    c.add_input("x", 3)
    c.add_population("y", LeakyIntegrator(1, tau=0.01, output=Ramp(0.0, 1.0)))
    c.connect("x", "y", 1.0, "max")
    with pytest.raises(NeuroMLError, match="'x->y' reads the largest"):
        to_neuroml(c.build(), tmp_path / "max.nml")


def test_a_study_takes_the_static_forms_as_protocol_options():
    from neurorat.studies.protocols import StudyError, make_protocol

    protocol = make_protocol("plus_maze", "kinematic", {"place_code": "objects",
                                                        "override_copy": "max"})  # fmt: skip
    assert protocol.config.place_code == "objects" and protocol.config.override_copy == "max"
    assert protocol.brain_options == {"place_code": "objects", "override_copy": "max"}
    assert protocol.circuit.inputs["place_configuration"].size == 20
    with pytest.raises(StudyError, match="did you mean 'objects'"):
        make_protocol("plus_maze", "kinematic", {"place_code": "object"})
    # the light value is a parameter: conditions of one study may differ in it
    condition = protocol.condition("amygdala+amygdala.preconditioned_light=1")
    assert condition.settings == {"amygdala.preconditioned_light": 1.0}
