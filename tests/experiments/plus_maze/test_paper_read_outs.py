"""The paper's selection read-outs: a synthetic GPi trace with answers worked out by hand, their
invariants on random traces, and, on a real run, that a read-out parameter changes a statistic
without a new run (and reproduces the motor's own judgement at the motor's threshold)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from neurorat.experiments.plus_maze.selection import (
    N_ACTIONS,
    READ_OUT,
    ReadOutParams,
    read_out_parameters,
    read_out_params,
    resting_levels,
    selection_fractions,
    selection_steps,
    stage_fractions,
)
from neurorat.parameters import ParameterError
from neurorat.runtime.recording import Recording

REST_D = np.full(4, 0.2, np.float32)
REST_V = np.full(9, 0.1, np.float32)
REST = (REST_D, REST_V)


def trace():
    """Six control steps over the 4 dorsal and 9 ventral channels (the last: the override).

    step 0: nothing below rest (no salience)                -> none selected
    step 1: orienting sector 0 at 0 (not active)            -> clean, winner 4
    step 2: sector 0 at 0.005 (0.05 rest), sector 1 at 0.04 (0.4 rest; the runner-up)
                                                            -> clean, closely fought
    step 3: sectors 0 and 1 both at 0.008                   -> indecision (two selected)
    step 4: a fixed action pattern (dorsal 2) at 0.01 (0.05 rest), the override channel at 0
            (no action), sector 3 second most salient at 0.06 (0.6 rest)
                                                            -> clean, dorsal control, not fought
    step 5: sector 0 at 0.015 (0.15 rest: partly released, not selected at 0.1)
                                                            -> none selected
    """
    gd = np.tile(REST_D, (6, 1))
    gv = np.tile(REST_V, (6, 1))
    sd, sv = np.zeros((6, 4)), np.zeros((6, 9))
    gv[1, 0], sv[1, 0] = 0.0, 0.8
    gv[2, 0], gv[2, 1], sv[2, 0], sv[2, 1] = 0.005, 0.04, 0.8, 0.7
    gv[3, 0], gv[3, 1], sv[3, 0], sv[3, 1] = 0.008, 0.008, 0.7, 0.7
    gd[4, 2], sd[4, 2], gv[4, 8], sv[4, 8] = 0.01, 0.9, 0.0, 1.0
    gv[4, 3], sv[4, 3] = 0.06, 0.3
    gv[5, 0], sv[5, 0], sv[5, 5] = 0.015, 0.5, 0.2
    return {
        "dorsal.gpi": gd.astype(np.float32),
        "ventral.gpi": gv.astype(np.float32),
        "dorsal_salience": sd.astype(np.float32),
        "ventral_salience": sv.astype(np.float32),
        "stage": np.array(["pretraining"] * 3 + ["recall"] * 3),
        "landmark_occluded": np.array([True, False, False, True, True, False]),
    }


def test_the_read_outs_of_a_hand_built_trace():
    s = selection_steps(trace(), REST)
    np.testing.assert_array_equal(s["n_selected"], [0, 1, 1, 2, 1, 0])
    np.testing.assert_array_equal(s["clean"], [False, True, True, False, True, False])
    np.testing.assert_array_equal(s["indecision"], ~s["clean"])
    np.testing.assert_array_equal(s["winner"], [-1, 4, 4, -1, 2, -1])  # actions: 4 FAPs first
    np.testing.assert_array_equal(s["dorsal_control"], [False, False, False, False, True, False])
    # runner-up: none without a second salient action; step 3's tie goes to the lower index;
    # step 4's second most salient action is sector 3 (the override is no action)
    np.testing.assert_array_equal(s["runner_up"], [-1, -1, 5, 5, 7, 9])
    np.testing.assert_array_equal(s["closely_fought"], [False, False, True, True, False, False])
    f = selection_fractions(trace(), REST)
    clean = f["clean_selection"]
    assert clean["pretraining"] == 2 / 3 and clean["recall"] == 1 / 3 and clean["overall"] == 0.5
    assert np.isnan(clean["training"])  # no training step in the trace
    assert f["closely_fought"]["pretraining"] == 1 / 3 and f["closely_fought"]["recall"] == 1 / 3
    # the occluded steps 0, 3, 4: indecision on 0 and 3, dorsal control on 4
    assert f["landmark_occluded"]["overall"] == 0.5
    assert f["occluded_indecision"]["overall"] == 2 / 3
    assert f["occluded_dorsal_control"]["overall"] == 1 / 3
    assert (
        f["occluded_indecision"]["recall"] == 0.5 and f["occluded_indecision"]["pretraining"] == 1
    )


def test_the_definitions_are_parameters_of_the_read_out():
    # a looser 'selected' counts step 5's partly released sector (0.15 rest) and step 2's
    # runner-up (0.4 rest): step 2 is then indecision, step 5 clean
    loose = selection_steps(trace(), REST, {"selected": 0.5})
    np.testing.assert_array_equal(loose["n_selected"], [0, 1, 2, 2, 1, 1])
    # the literal reading (selected = 0: output at zero) keeps only step 1's sector
    literal = selection_steps(trace(), REST, ReadOutParams(selected=0.0))
    np.testing.assert_array_equal(literal["clean"], [False, True, False, False, False, False])
    # closely fought below 0.7 x rest also counts step 4's runner-up (0.6 rest)
    wide = selection_steps(trace(), REST, {"read_out.closely_fought": 0.7})
    np.testing.assert_array_equal(wide["closely_fought"], [False, False, True, True, True, False])
    assert read_out_params() is READ_OUT and READ_OUT.selected == 0.1
    assert READ_OUT.closely_fought == 0.5  # the paper's half the resting level


def test_bad_read_out_parameters_are_refused_with_the_range_or_nearest_name():
    with pytest.raises(ParameterError, match=r"outside the allowed range \[0, 1\]"):
        read_out_params({"selected": 1.5})
    with pytest.raises(ParameterError, match="did you mean 'read_out.selected'"):
        read_out_params({"selcted": 0.1})
    with pytest.raises(TypeError, match="ReadOutParams or a mapping"):
        read_out_params(0.1)
    space = read_out_parameters()
    assert list(space) == ["read_out.selected", "read_out.closely_fought"]
    assert space["read_out.selected"].range_text() == "[0, 1]"
    with pytest.raises(KeyError, match="give rest="):
        selection_steps({k: v for k, v in trace().items()})
    with pytest.raises(ValueError, match="shapes"):
        resting_levels(None, (REST_D, REST_V[:8]))
    with pytest.raises(KeyError, match="'ventral_salience'"):
        selection_steps({k: v for k, v in trace().items() if k != "ventral_salience"}, REST)


@st.composite
def random_trace(draw):
    steps = draw(st.integers(1, 40))
    rng = np.random.default_rng(draw(st.integers(0, 2**31)))
    ratio = np.where(rng.random((steps, 13)) < 0.2, 0.0, rng.uniform(0, 1.6, (steps, 13)))
    salience = np.where(rng.random((steps, 13)) < 0.5, 0.0, rng.random((steps, 13)))
    salience[rng.random(steps) < 0.1] = 0.3  # ties of every channel
    return {
        "dorsal.gpi": (ratio[:, :4] * REST_D).astype(np.float32),
        "ventral.gpi": (ratio[:, 4:] * REST_V).astype(np.float32),
        "dorsal_salience": salience[:, :4].astype(np.float32),
        "ventral_salience": salience[:, 4:].astype(np.float32),
        "stage": rng.choice(["pretraining", "training", "recall"], steps),
        "landmark_occluded": rng.random(steps) < 0.3,
    }


@settings(max_examples=60, deadline=None)
@given(run=random_trace(), a=st.floats(0, 1), b=st.floats(0, 1), f=st.floats(0, 1))
def test_invariants_of_the_read_outs(run, a, b, f):
    lo, hi = min(a, b), max(a, b)
    s = selection_steps(run, REST, {"selected": hi, "closely_fought": f})
    strict = selection_steps(run, REST, {"selected": lo, "closely_fought": min(f, lo)})
    assert np.all(s["clean"] ^ s["indecision"])  # clean + indecision = 1 on every step
    assert np.array_equal(s["n_selected"], s["selected"].sum(-1))
    assert np.all((s["winner"] >= 0) == s["clean"]) and np.all(s["winner"] < N_ACTIONS)
    assert np.all(s["selected"][s["clean"], s["winner"][s["clean"]]])  # the winner is selected
    assert not np.any(s["dorsal_control"] & ~s["clean"])
    assert not np.any(s["closely_fought"] & (s["runner_up"] < 0))  # fought: a runner-up exists
    assert np.all(s["runner_up"] < N_ACTIONS)
    # a stricter criterion selects a subset, and finds fewer or as many closely fought steps
    assert not np.any(strict["selected"] & ~s["selected"])
    assert not np.any(strict["closely_fought"] & ~s["closely_fought"])
    fr = selection_fractions(run, REST, {"selected": hi, "closely_fought": f})
    for stage, clean in fr["clean_selection"].items():
        if np.isfinite(clean):
            assert clean + fr["indecision"][stage] == pytest.approx(1.0)
            assert 0.0 <= fr["closely_fought"][stage] <= 1.0
    for name in ("occluded_indecision", "occluded_dorsal_control"):
        value = fr[name]["overall"]
        assert np.isnan(value) == (not run["landmark_occluded"].any())
    occluded = run["landmark_occluded"]
    total = stage_fractions(s["indecision"], run["stage"], among=occluded)["overall"]
    if occluded.any():
        assert total == s["indecision"][occluded].mean() == fr["occluded_indecision"]["overall"]


@pytest.fixture(scope="module")
def run():
    from neurorat.experiments.plus_maze.experiment import PlusMazeExperiment, PlusMazeProtocol

    exp = PlusMazeExperiment("kinematic", protocol=PlusMazeProtocol(300, 300, 300))
    return exp, exp.run(4, recording=Recording(variables="metrics"))


def test_a_read_out_parameter_changes_the_statistic_without_a_new_run(run, monkeypatch):
    from neurorat.experiments import plus_maze
    from neurorat.experiments.plus_maze.metrics import plus_maze_metrics

    exp, ds = run

    def no_run(*args, **kwargs):
        raise AssertionError("a read-out parameter started a new run")

    monkeypatch.setattr(plus_maze.PlusMazeExperiment, "run_pairs", no_run)
    paper = plus_maze_metrics(ds)
    looser = plus_maze_metrics(ds, read_out={"selected": 0.5, "closely_fought": 1.0})
    assert paper["read_out"]["selected"] == 0.1 and looser["read_out"]["selected"] == 0.5
    assert looser["clean_selection"]["overall"] != paper["clean_selection"]["overall"]
    assert looser["closely_fought"]["overall"] > paper["closely_fought"]["overall"]
    # the motor's own (labelled) statistics are the recorded flags, whatever the read-out
    assert looser["clean_selection_motor"] == paper["clean_selection_motor"]
    # at the motor's threshold the read-out judges every step as the motor did: the same rule
    # (exactly one of the 12 actions below 0.9 x rest) from the kept GPi and resting levels
    motor = selection_steps(ds, read_out={"selected": exp.brain.params().motor.disinhibition})
    np.testing.assert_array_equal(motor["clean"], ds["clean_selection"].values)
    assert 0.0 < paper["clean_selection"]["overall"] < motor["clean"].mean()
    rest = resting_levels(ds)
    np.testing.assert_array_equal(rest[0], exp.brain.resting_gpi[0])
    np.testing.assert_array_equal(rest[1], exp.brain.resting_gpi[1])
