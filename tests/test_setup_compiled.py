"""The plus-maze set-up runs as compiled programs (the initial state of a seed, the lanes
stacked): the same arrays, dtypes and weak types, bit for bit, as the operations run one by one."""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from neurorat.experiments.plus_maze import PlusMazeExperiment, PlusMazeProtocol, _stack


@pytest.fixture(scope="module")
def experiment():
    return PlusMazeExperiment("kinematic", protocol=PlusMazeProtocol(10, 10, 10))


def _assert_same(a, b):
    assert jax.tree.structure(a) == jax.tree.structure(b)
    for x, y in zip(jax.tree.leaves(a), jax.tree.leaves(b), strict=True):
        assert x.shape == y.shape and x.dtype == y.dtype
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


def test_compiled_stack_equals_the_eager_one(experiment):
    lesions = [experiment.check_lesion(x) for x in ("sham", "amygdala", "stn")]
    entries = experiment.brain.lesion_entries(lesions)
    for trees in (
        [experiment.brain.params(x, entries=entries) for x in lesions],  # weakly typed leaves
        [experiment.initial(s) for s in (0, 1, 2)],
    ):
        eager = jax.tree.map(lambda *xs: jnp.stack(xs), *trees)
        stacked = _stack(trees)
        _assert_same(stacked, eager)
        assert jax.tree.leaves(stacked)[0].shape[0] == 3
