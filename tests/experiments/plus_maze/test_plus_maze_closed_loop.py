"""The closed loop on the plus maze: the replication's claims and the lesion effects.

One vmapped batch (the replication's 7 conditions x 8 development seeds, kinematic physics, the
paper's 10,250 steps) is shared by the tests. The thresholds leave room for seed-to-seed variation but fail if the claim fails:
chance of a 7-5-3-1 order is 1/24.
"""

import dataclasses

import numpy as np
import pytest

from neurorat.environments import Observation
from neurorat.experiments.plus_maze.experiment import (
    PlusMazeExperiment,
    PlusMazeProtocol,
)
from neurorat.experiments.plus_maze.metrics import plus_maze_metrics

SEEDS = list(range(8))
TRAINING = "learning(place_cells->amygdala)@3001:6501steps"  # the training stage's steps
CONDITIONS = ["sham", "amygdala", "hippocampus", "place_cells->amygdala", TRAINING,
              "ventral.stn", "dopamine=0.05"]  # fmt: skip

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def experiment():
    return PlusMazeExperiment("kinematic")


@pytest.fixture(scope="module")
def metrics(experiment):
    ds = experiment.run_batch(SEEDS, CONDITIONS)
    return {
        c: [plus_maze_metrics(ds.isel(condition=i, seed=s)) for s in range(len(SEEDS))]
        for i, c in enumerate(CONDITIONS)
    }


def descending(runs, key="recall_order"):
    return np.mean([r[key] == [7, 5, 3, 1] for r in runs])


def test_trained_rats_recall_in_descending_order_of_reward(metrics):
    sham = metrics["sham"]
    assert descending(sham) >= 0.6
    assert descending(sham, "pretraining_order") <= 0.25  # before training: near chance
    assert all(r["training_rewards"] >= 8 for r in sham)  # guided trials were completed


def test_amygdala_lesion_removes_the_preference_but_not_the_visits(metrics):
    lesioned = metrics["amygdala"]
    assert descending(lesioned) <= 0.25
    assert np.mean([len(r["recall_order"]) for r in lesioned]) >= 3.5  # still visits lit arms
    assert all(r["value_places"] == 0 for r in lesioned)


def test_hippocampus_lesion_breaks_place_value_association(metrics):
    lesioned = metrics["hippocampus"]
    assert all(r["value_places"] == 0 for r in lesioned)
    assert all(r["value_places"] > 0 for r in metrics["sham"])
    assert descending(lesioned) <= 0.25
    assert np.mean([len(r["recall_order"]) for r in lesioned]) >= 3.5


def test_trained_rats_finish_their_first_recall_trial_without_stalling(metrics):
    sham = metrics["sham"]
    assert np.mean([len(r["recall_order"]) == 4 for r in sham]) >= 0.75
    assert sum(r["stall"]["stalled"] for r in sham) <= 2
    for r in sham:
        assert r["stall"]["longest_idle_s"] >= 0.0 and r["stall"]["stall_threshold_s"] == 60.0


def test_cutting_the_place_value_projection_removes_the_preference_not_the_learning(metrics):
    cut = metrics["place_cells->amygdala"]
    assert descending(cut) <= 0.25
    assert all(r["value_places"] > 0 for r in cut)  # learnt, but not read
    assert np.mean([len(r["recall_order"]) for r in cut]) >= 3.5


def test_no_place_value_learning_in_training_leaves_recall_unordered(metrics):
    runs = metrics[TRAINING]
    assert descending(runs) <= 0.25
    assert np.mean([len(r["recall_order"]) for r in runs]) >= 3.5


def test_without_the_ventral_stn_or_dopamine_the_basal_ganglia_stop_selecting(metrics):
    # as the motor module judges it (its threshold, 0.9 x rest): it stops the rat
    for condition in ("ventral.stn", "dopamine=0.05"):
        runs = metrics[condition]
        assert np.mean([r["clean_selection_motor"]["overall"] for r in runs]) < 0.2, condition
        assert np.mean([r["clean_selection_motor"]["overall"] for r in metrics["sham"]]) > 0.6
        assert descending(runs) <= 0.25, condition
    # by the paper's definitions depleted dopamine releases no action at all
    depleted = metrics["dopamine=0.05"]
    assert np.mean([r["clean_selection"]["overall"] for r in depleted]) < 0.02


def test_selection_fractions_are_fractions(metrics):
    groups = ("clean_selection", "indecision", "closely_fought", "clean_selection_motor",
              "closely_fought_loosened", "landmark_occluded")  # fmt: skip
    for r in metrics["sham"]:
        for stage in ("pretraining", "training", "recall", "overall"):
            for group in groups:
                assert 0.0 <= r[group][stage] <= 1.0, (group, stage)
            assert r["clean_selection"][stage] + r["indecision"][stage] == pytest.approx(1.0)
            for group in ("occluded_indecision", "occluded_dorsal_control"):
                assert np.isnan(r[group][stage]) or 0.0 <= r[group][stage] <= 1.0
        assert r["clean_selection_motor"]["overall"] > 0.6  # the motor acts on most steps
        # a step is clean by the paper's definitions only if its action is fully released,
        # which in this brain is far rarer than the motor's release (0.9 x rest)
        assert r["clean_selection"]["overall"] <= r["clean_selection_motor"]["overall"]
        occluded = r["landmark_occluded_steps"]
        assert occluded["with_indecision"] <= occluded["total"]
        assert occluded["with_dorsal_control"] <= occluded["total"]
        assert occluded["with_indecision"] + occluded["with_dorsal_control"] <= occluded["total"]


def test_place_map_covers_all_four_arms_and_the_centre(experiment):
    from neurorat.experiments.plus_maze.metrics import place_map

    ds = experiment.run(0)
    pm = place_map(ds)
    x, y = pm.x.values, pm.y.values
    arms = [x > 0.4, y > 0.4, x < -0.4, y < -0.4]
    # every arm's outer half holds place cells (seeds 0-3 give 1-9 per arm; the east arm's
    # landmark configuration changes least along it, so it has the fewest)
    assert all(arm.sum() >= 1 for arm in arms)
    assert pm.sizes["cell"] >= 20
    assert (np.hypot(x, y) < 0.3).sum() >= 1
    # value-associated places lie towards the arm ends (where rewards were found)
    valued = pm.value.values > 0.1
    assert valued.sum() >= 3
    assert np.all(np.maximum(np.abs(x[valued]), np.abs(y[valued])) > 0.5)
    assert ds.place_cells.dims == ("time", "cell")
    assert set(ds["ventral.gpi"].dims) == {"time", "ventral_channel"}


def test_a_lesion_window_acts_only_inside_it(experiment):
    """amygdala@2000:4000steps silences the amygdala population for exactly those steps."""
    short = PlusMazeExperiment("kinematic", protocol=PlusMazeProtocol(1500, 1500, 1500))
    ds = short.run(1, "amygdala@2000:4000steps")
    silent = ds.amygdala.values.max(axis=1) == 0
    steps = ds.step.values
    assert np.all(silent[(steps >= 2000) & (steps < 3999)])
    assert not np.all(silent[steps < 1999])


def test_the_brain_sees_only_what_a_rat_could_sense():
    fields = {f.name for f in dataclasses.fields(Observation)}
    assert fields == {"vision", "whiskers", "odometry", "gyro", "battery", "centre_floor"}
