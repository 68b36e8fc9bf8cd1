"""Output functions: values and bounds over random inputs."""

import jax.numpy as jnp
import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from neurorat.populations import Ramp, Rectified, Sigmoid

activations = arrays(np.float32, st.integers(1, 20), elements=st.floats(-50, 50, width=32))
params = st.floats(-2, 2, width=32)
slopes = st.floats(0.125, 8, width=32)


@settings(max_examples=60, deadline=None)
@given(activations, params, slopes)
def test_ramp_values_and_bounds(a, threshold, slope):
    y = np.asarray(Ramp(threshold, slope)(jnp.asarray(a)))
    assert np.all((y >= 0) & (y <= 1))
    expected = np.clip(slope * (a.astype(np.float64) - threshold), 0, 1)
    np.testing.assert_allclose(y, expected, atol=1e-4)
    assert np.all(y[a < threshold] == 0)
    assert np.all(y[a > threshold + 1.0 / slope + 1e-3] == 1)


@settings(max_examples=60, deadline=None)
@given(activations, slopes, params)
def test_sigmoid_values_and_bounds(a, gain, threshold):
    y = np.asarray(Sigmoid(gain, threshold)(jnp.asarray(a)))
    assert np.all((y >= 0) & (y <= 1))
    expected = 1 / (1 + np.exp(-gain * (a.astype(np.float64) - threshold)))
    np.testing.assert_allclose(y, expected, atol=1e-5)
    assert float(Sigmoid(gain, threshold)(jnp.float32(threshold))) == 0.5


@settings(max_examples=60, deadline=None)
@given(activations, params)
def test_rectified_values_and_bounds(a, threshold):
    y = np.asarray(Rectified(threshold)(jnp.asarray(a)))
    assert np.all(y >= 0)
    np.testing.assert_allclose(y, np.maximum(a.astype(np.float64) - threshold, 0), atol=1e-4)
