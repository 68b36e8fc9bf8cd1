"""Brain modules one by one: sensory pooling, path integration, parahippocampal invariance,
place-cell recruitment and drift correction, amygdala learning, motor selection logic."""

import dataclasses
import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from neurorat.environments import Maze, Robot
from neurorat.environments.vision import look
from neurorat.models.rat import amygdala as amy
from neurorat.models.rat import hippocampus as hip
from neurorat.models.rat import motor, sensory
from neurorat.models.rat import parahippocampus as php


def test_sectors_and_max_pooling():
    directions = jnp.array([0.0, 0.3, math.pi / 2, -math.pi / 2, math.pi - 0.1])
    assert list(np.asarray(sensory.sector_of(directions))) == [0, 0, 2, 6, 4]
    pooled = sensory.pool_sectors(directions, jnp.array([0.2, 0.7, 0.4, 0.1, 0.3]))
    np.testing.assert_allclose(pooled, [0.7, 0, 0.4, 0, 0.3, 0, 0.1, 0])  # max, not sum


def test_frontal_weight_and_innate_salience():
    p = sensory.SensoryParams()
    assert float(sensory.frontal_weight(p, jnp.array(0.0))) == 1.0
    assert float(sensory.frontal_weight(p, jnp.array(math.pi))) == pytest.approx(1 - p.frontal_bias)
    stim = sensory.Stimuli(
        direction=jnp.zeros(5),
        size=jnp.full(5, 0.5),
        visible=jnp.ones(5, bool),
        lit=jnp.array([True, False, True, True, True]),
    )
    innate = sensory.innate_salience(p, stim, on_centre=jnp.array(True))
    assert float(innate[1]) == 0.0  # unlit panel: no light-seeking
    assert float(innate[4]) == 0.0  # the centre lamp does not attract a rat already there
    assert float(innate[0]) == pytest.approx(p.panel_innate)


def test_path_integration_matches_true_motion_without_noise():
    p = sensory.SensoryParams(odometry_noise=0.0)
    robot = Robot()
    pi = sensory.start_path_integration()
    dt, wl, wr = 0.05, 10.0, 12.0
    speed = robot.wheel_radius * (wl + wr) / 2
    yaw_rate = robot.wheel_radius * (wr - wl) / robot.axle_length
    x = y = yaw = 0.0
    for _ in range(100):
        pi = sensory.integrate_path(
            p,
            pi,
            jnp.array([wl * dt, wr * dt]),
            jnp.array(yaw_rate),
            dt,
            robot.wheel_radius,
            jax.random.PRNGKey(0),
        )
        mid = yaw + yaw_rate * dt / 2
        x, y, yaw = (
            x + speed * dt * math.cos(mid),
            y + speed * dt * math.sin(mid),
            yaw + yaw_rate * dt,
        )
    # midpoint integration of a constant-curvature arc: error O(dt^2) per step, < 1 mm here
    np.testing.assert_allclose(np.asarray(pi.position), [x, y], atol=1e-3)


def test_zero_direction_is_the_landmark_bisector():
    maze = Maze()
    for yaw in (0.3, -2.0):
        vision = look(maze, jnp.array([0.0, 0.0, yaw]), jnp.ones(4, bool))
        pi = sensory.align_to_landmarks(sensory.start_path_integration(), vision)
        assert bool(pi.aligned)
        # heading + egocentric bisector = 0: the allocentric bearing of the bisector is 0
        d = np.asarray(vision.landmark_direction)
        bisector = math.atan2(np.sin(d).sum(), np.cos(d).sum())
        assert math.remainder(float(pi.heading) + bisector, 2 * math.pi) == pytest.approx(
            0, abs=1e-5
        )


def test_parahippocampal_codes_do_not_depend_on_orientation():
    maze = Maze()
    codes = []
    for yaw in (0.0, 0.2, 0.5):
        vision = look(maze, jnp.array([0.0, 0.0, yaw]), jnp.ones(4, bool))
        place, valid = php.place_code(php.ParahippocampalParams(), vision)
        assert bool(valid)
        codes.append(np.asarray(place))
    np.testing.assert_allclose(codes[0], codes[1], atol=0.05)
    np.testing.assert_allclose(codes[0], codes[2], atol=0.05)
    elsewhere = look(maze, jnp.array([0.0, 0.8, 0.0]), jnp.ones(4, bool))
    far, _ = php.place_code(php.ParahippocampalParams(), elsewhere)
    assert np.linalg.norm(np.asarray(far) - codes[0]) > 0.3  # but it changes with place


def test_place_cells_recruit_then_match_then_correct_drift():
    from neurorat.circuits.projection import gaussian_match

    p = hip.HippocampalParams(capacity=8)
    rule = hip.recruitment_rule(p)
    state = hip.empty_map(p)
    code = jnp.array([1.0, 0.0, 1.0, 1.0])
    empty = jnp.zeros((8, 4))
    assert float(gaussian_match(empty, code, p.place_width).max()) == 0.0
    stored, _ = rule.update(empty, code, None, None, 0.01, None)
    state, pos, recruited, corrected = hip.map_place(
        p, state, stored, jnp.array(True), jnp.zeros(8), jnp.array([0.5, 0.5]), 3
    )
    assert bool(recruited) and not bool(corrected) and int(state.recruited.sum()) == 1
    assert int(state.recruited_at[0]) == 3
    # same configuration again: a good match, no new cell
    activity = gaussian_match(stored, code, p.place_width)
    assert float(activity[0]) == pytest.approx(1.0)
    again, _ = rule.update(stored, code, None, None, 0.01, None)
    np.testing.assert_array_equal(np.asarray(again), np.asarray(stored))
    drifted = jnp.array([0.9, 0.5])  # path integration 0.4 m off the stored place
    state2, pos, recruited, corrected = hip.map_place(
        p, state, again, jnp.array(True), activity, drifted, 4
    )
    assert not bool(recruited) and bool(corrected)
    np.testing.assert_allclose(np.asarray(pos), [0.5, 0.5])
    # a silenced place-cell output corrects nothing
    _, pos, _, corrected = hip.map_place(
        p, state, again, jnp.array(True), 0.0 * activity, drifted, 4
    )
    assert not bool(corrected)
    np.testing.assert_allclose(np.asarray(pos), np.asarray(drifted))
    # without both landmarks in view (an all-zero configuration), nothing is recruited
    hidden, _ = rule.update(stored, jnp.zeros(4), None, None, 0.01, None)
    _, _, recruited, _ = hip.map_place(p, state, hidden, jnp.array(False), jnp.zeros(8), drifted, 5)
    assert not bool(recruited)


def test_amygdala_associates_reward_size_with_active_places():
    p = amy.AmygdalaParams()
    rule = amy.association_rule()

    def learn(weights, reward, cells):
        m = amy.reward_strength(p, jnp.asarray(reward))[None]
        return rule.update(weights, cells, None, m, 0.01, ())[0]

    weights = jnp.zeros((1, 4))
    cells = jnp.array([1.0, 0.6, 0.2, 0.0])
    weights = learn(weights, 0.0, cells)
    assert float(weights.sum()) == 0.0  # no reward, no learning
    weights = learn(weights, 3.5, cells)
    np.testing.assert_allclose(weights[0], [0.5, 0.3, 0.0, 0.0], atol=1e-6)
    weights = learn(weights, 7.0, jnp.array([0.0, 0.0, 0.0, 1.0]))
    assert float(weights[0, 3]) == pytest.approx(1.0)
    np.testing.assert_allclose(weights[0, :2], [0.5, 0.3], atol=1e-6)  # the max is kept
    # a silenced amygdala senses no reward (the brain's gate scales it by the amygdala's gain,
    # tests/models/rat/test_areas.py): it learns nothing
    assert float(learn(jnp.zeros((1, 4)), 7.0, cells).sum()) > 0
    m = amy.reward_strength(p, 0.0 * jnp.asarray(7.0))[None]
    assert float(rule.update(jnp.zeros((1, 4)), cells, None, m, 0.01, ())[0].sum()) == 0.0
    state = weights[0]
    # a lit stimulus recognised at place 3 gets the largest value; an unlit one none
    stim = sensory.Stimuli(
        jnp.zeros(5), jnp.ones(5), jnp.ones(5, bool), jnp.array([True, True, False, False, True])
    )
    recognition = jnp.zeros((5, 4)).at[0, 3].set(1.0).at[1, 0].set(1.0).at[2, 3].set(1.0)
    values = amy.stimulus_values(p, state, stim, recognition)
    assert float(values[0]) > float(values[1]) > 0 and float(values[2]) == 0.0
    # a silenced hippocampus: the place cells' gain (0) scales place_gain, light only
    silenced = amy.stimulus_values(dataclasses.replace(p, place_gain=0.0), state, stim, recognition)
    assert float(silenced[0]) == pytest.approx(p.lit_value)


def test_motor_clean_selection_rules():
    p = motor.MotorParams()
    key = jax.random.PRNGKey(0)
    none4, none8 = jnp.zeros(4, bool), jnp.zeros(8, bool)
    orienting = jnp.array([5.0, 6.0])
    # one orienting sector: orient
    cmd, state, clean, mode = motor.act(
        p, motor.calm(), none4, none8.at[0].set(True), orienting, 0.05, key, 20.0
    )
    assert bool(clean) and int(mode) == 1
    np.testing.assert_allclose(np.asarray(cmd), [5.0, 6.0])
    # one dorsal pattern: its look-up table entry, held for fap_duration
    cmd, state, clean, mode = motor.act(
        p, motor.calm(), none4.at[1].set(True), none8, orienting, 0.05, key, 20.0
    )
    assert int(mode) == 0
    np.testing.assert_allclose(np.asarray(cmd), 20.0 * np.asarray(p.fap_table[1]))
    cmd, state, clean, mode = motor.act(
        p, state, none4, none8.at[0].set(True), orienting, 0.05, key, 20.0
    )
    assert int(mode) == 0  # the pattern runs on, uninfluenced by the new input
    # indecision: stop, restlessness builds to a random turn
    state = motor.calm()
    two = none8.at[0].set(True).at[3].set(True)
    modes = []
    for _ in range(30):
        cmd, state, clean, mode = motor.act(p, state, none4, two, orienting, 0.05, key, 20.0)
        modes.append(int(mode))
    assert modes[0] == 2 and 3 in modes
    first_turn = modes.index(3)
    assert first_turn == pytest.approx(p.restlessness_threshold / 0.05 - 1, abs=1)
