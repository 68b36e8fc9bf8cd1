"""A batch's lanes are set up on the host, the parameters once per condition, with the same
values as setting up each lane alone; its groups of lanes run side by side on threads with the
results of one group run alone."""

import jax
import numpy as np
import pytest

from neurorat.experiments import plus_maze
from neurorat.experiments.plus_maze import PlusMazeExperiment, PlusMazeProtocol


@pytest.fixture(scope="module")
def experiment():
    return PlusMazeExperiment("kinematic", protocol=PlusMazeProtocol(20, 20, 20))


def _assert_trees_equal(got, want):
    assert jax.tree.structure(got) == jax.tree.structure(want)
    for a, b in zip(jax.tree.leaves(got), jax.tree.leaves(want), strict=True):
        a, b = np.asarray(a), np.asarray(b)
        assert a.dtype == b.dtype and a.shape == b.shape
        np.testing.assert_array_equal(a, b)


def test_seeds_are_set_up_as_each_seed_alone(experiment):
    seeds = [0, 1, 2, 2**32 - 1]
    batched = experiment._lane_initial(seeds).device_tree()
    alone = plus_maze._stack([experiment.initial(seed) for seed in seeds])
    _assert_trees_equal(batched, alone)


def test_lane_parameters_are_each_conditions_own(experiment):
    sham, amygdala = experiment.check_lesion("sham"), experiment.check_lesion("amygdala")
    lanes = [sham, amygdala, sham, amygdala, amygdala]
    entries = experiment.brain.lesion_entries(lanes)
    got = experiment._lane_params(lanes, entries).device_tree()
    want = plus_maze._stack([experiment.brain.params(c, entries=entries) for c in lanes])
    _assert_trees_equal(got, want)
    # and the two conditions' lanes really differ (the silenced amygdala's gain)
    differ = [not np.array_equal(leaf[0], leaf[1]) for leaf in jax.tree.leaves(got) if leaf.ndim]
    assert any(differ)


@pytest.mark.slow
def test_three_groups_on_threads_equal_one_group(experiment, monkeypatch):
    # 6 lanes in 3 groups of 2: more groups than this machine's 2 cores, run on threads
    one = experiment.run_batch([0, 1, 2], ["sham", "amygdala"], chunk_steps=25)
    monkeypatch.setattr(plus_maze, "ONE_KERNEL_LANES", 2)
    grouped = experiment.run_batch([0, 1, 2], ["sham", "amygdala"], chunk_steps=25)
    for name in one.data_vars:
        np.testing.assert_array_equal(grouped[name].values, one[name].values, err_msg=name)


@pytest.mark.parametrize(
    ("cores", "lanes", "groups"),
    [
        (2, 2, 1),  # a single run, padded to two lanes: one kernel
        (2, 4, 2),  # one group per core
        (2, 64, 2),
        (2, 129, 4),  # three groups of at most 64 needed, rounded up to share 2 cores evenly
        (1, 129, 3),  # one core: only as many as the lane limit needs
        (16, 64, 16),
        (16, 6, 3),  # each group keeps at least two lanes
    ],
)
def test_lane_groups(monkeypatch, cores, lanes, groups):
    monkeypatch.setattr(plus_maze, "cores", lambda: cores)
    assert plus_maze.lane_groups(lanes) == groups
    assert -(-lanes // groups) <= plus_maze.ONE_KERNEL_LANES


def test_cores_follow_the_environment(monkeypatch):
    monkeypatch.setenv("NEURORAT_CORES", "3")
    assert plus_maze.cores() == 3
    monkeypatch.setenv("NEURORAT_CORES", "1")
    assert plus_maze.lane_groups(64) == 1
    for bad in ("0", "two", "-1"):
        monkeypatch.setenv("NEURORAT_CORES", bad)
        with pytest.raises(ValueError, match=rf"NEURORAT_CORES='{bad}': expected a whole number"):
            plus_maze.cores()
    monkeypatch.delenv("NEURORAT_CORES")
    assert plus_maze.cores() >= 1
