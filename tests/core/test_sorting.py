"""The sort-free argsort of the one-kernel loops (neurorat._core.sorting): jnp.argsort's indices
exactly, and no sort in its program."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from neurorat._core.sorting import argsort


@pytest.mark.parametrize("dtype", [jnp.float32, jnp.int32])
def test_argsort_without_a_sort_equals_jnp_argsort(dtype):
    # ties (stable: earlier first), -0.0 next to 0.0, infinities and NaNs (last, in index order)
    rng = np.random.default_rng(3)
    values = np.array([0.0, -0.0, 1.0, -1.0, np.nan, np.inf, -np.inf, 2.5, 1e-30, np.nan])
    for n in range(1, 12):
        for _ in range(40):
            x = rng.choice(values, n) if dtype == jnp.float32 else rng.integers(-2, 3, n)
            x = jnp.asarray(x, dtype)
            np.testing.assert_array_equal(argsort(x), jnp.argsort(x))
    text = jax.jit(argsort).lower(jnp.ones(5)).as_text()
    assert "sort" not in text.replace("argsort", "")


def test_argsort_refuses_more_than_one_axis():
    with pytest.raises(ValueError, match=r"1-d vector; got shape \(2, 3\)"):
        argsort(jnp.ones((2, 3)))
