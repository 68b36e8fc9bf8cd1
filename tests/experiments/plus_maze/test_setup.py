"""The plus-maze set-up runs as a compiled program (the initial state of a seed): the same
arrays, dtypes and weak types, bit for bit, as the operations run one by one. A batch's lanes are set up on the host (the parameters once per condition) with the same values
as each lane's own, and its groups of lanes run side by side on threads with the results of one
group run alone."""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from neurorat.experiments.plus_maze.experiment import PlusMazeExperiment, PlusMazeProtocol
from neurorat.runtime import lanes as lane_module
from neurorat.runtime.lanes import HostLanes
from neurorat.runtime.recording import Recording


@pytest.fixture(scope="module")
def experiment():
    return PlusMazeExperiment("kinematic", protocol=PlusMazeProtocol(10, 10, 10))


def _assert_same(a, b, *, weak_types=True):
    assert jax.tree.structure(a) == jax.tree.structure(b)
    for x, y in zip(jax.tree.leaves(a), jax.tree.leaves(b), strict=True):
        assert x.shape == y.shape and x.dtype == y.dtype
        if weak_types:
            assert getattr(x, "weak_type", False) == getattr(y, "weak_type", False)
        np.testing.assert_array_equal(np.asarray(x), np.asarray(y))


@pytest.mark.parametrize("seed", [0, 7, 2**31 + 5, 2**32 - 1])
def test_compiled_initial_state_equals_the_eager_one(experiment, seed):
    # operation by operation, as before (the maze's reset is its own compiled program)
    eager = experiment._initial(jax.random.PRNGKey(seed))
    _assert_same(experiment.initial(seed), eager)


def test_seeds_give_different_initial_states(experiment):
    a, b = experiment.initial(0), experiment.initial(1)
    assert not all(
        np.array_equal(x, y) for x, y in zip(jax.tree.leaves(a), jax.tree.leaves(b), strict=True)
    )


def _eager_stack(trees):
    return jax.tree.map(lambda *xs: jnp.stack(xs), *trees)


def test_host_stacking_equals_the_eager_one(experiment):
    lesions = [experiment.check_lesion(x) for x in ("sham", "amygdala", "stn")]
    entries = experiment.brain.lesion_entries(lesions)
    for trees in (
        [experiment.brain.params(x, entries=entries) for x in lesions],  # weakly typed leaves
        [experiment.initial(s) for s in (0, 1, 2)],
    ):
        lanes = HostLanes.stack(trees)
        assert lanes.lanes == 3
        _assert_same(lanes.device_tree(), _eager_stack(trees), weak_types=False)
        _assert_same(lanes.device_tree(slice(1, 2)), _eager_stack(trees[1:2]), weak_types=False)
        _assert_same(lanes.take([2, 0]).device_tree(), _eager_stack([trees[2], trees[0]]),
                     weak_types=False)  # fmt: skip


def test_seeds_are_set_up_as_each_seed_alone(experiment):
    seeds = [0, 1, 2, 2**32 - 1]
    batched = experiment._lane_initial(seeds).device_tree()
    alone = _eager_stack([experiment.initial(seed) for seed in seeds])
    _assert_same(batched, alone, weak_types=False)


def test_lane_parameters_are_each_conditions_own(experiment):
    sham, amygdala = experiment.check_lesion("sham"), experiment.check_lesion("amygdala")
    lanes = [sham, amygdala, sham, amygdala, amygdala]
    entries = experiment.brain.lesion_entries(lanes)
    got = experiment._lane_params(lanes, entries).device_tree()
    want = _eager_stack([experiment.brain.params(c, entries=entries) for c in lanes])
    _assert_same(got, want, weak_types=False)  # host arrays are strongly typed
    # and the two conditions' lanes really differ (the silenced amygdala's gain)
    differ = [not np.array_equal(leaf[0], leaf[1]) for leaf in jax.tree.leaves(got) if leaf.ndim]
    assert any(differ)


@pytest.mark.slow
def test_three_groups_on_threads_equal_one_group(experiment, monkeypatch):
    # 6 lanes in 3 groups of 2: more groups than this machine's 2 cores, run on threads
    one = experiment.run_batch(
        [0, 1, 2], ["sham", "amygdala"], recording=Recording(variables="metrics", chunk_steps=25)
    )
    monkeypatch.setattr(lane_module, "ONE_KERNEL_LANES", 2)
    grouped = experiment.run_batch(
        [0, 1, 2], ["sham", "amygdala"], recording=Recording(variables="metrics", chunk_steps=25)
    )
    for name in one.data_vars:
        np.testing.assert_array_equal(grouped[name].values, one[name].values, err_msg=name)
