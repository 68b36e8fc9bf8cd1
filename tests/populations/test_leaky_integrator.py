"""Leaky integrator dynamics against the analytic step response."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from neurorat.populations import LeakyIntegrator, Linear, Ramp


def step_response(pop, u, dt, n_steps):
    def body(state, _):
        state = pop.update(state, u, dt)
        return state, state.activation

    _, trace = jax.lax.scan(body, pop.initial_state(), None, length=n_steps)
    return np.asarray(trace)


def test_zoh_step_response_is_exact():
    tau, u, dt = 0.04, 0.7, 0.001
    pop = LeakyIntegrator(3, tau=tau, output=Linear())
    trace = step_response(pop, jnp.full(3, u), dt, 400)
    t = (np.arange(400) + 1) * dt
    expected = u * (1 - np.exp(-t / tau))
    np.testing.assert_allclose(trace, np.repeat(expected[:, None], 3, axis=1), atol=1e-6)


def test_zoh_exact_even_for_large_steps():
    # ZOH is exact for a held input whatever dt: one 40 ms step reaches u (1 - e^-1).
    pop = LeakyIntegrator(1, tau=0.04)
    state = pop.update(pop.initial_state(), jnp.array([1.0]), 0.04)
    assert float(state.activation[0]) == pytest.approx(1 - np.exp(-1), abs=1e-6)


def test_euler_converges_at_first_order():
    tau, u, t_end = 0.04, 1.0, 0.1
    exact = u * (1 - np.exp(-t_end / tau))
    errors = []
    for dt in (0.004, 0.002, 0.001, 0.0005):
        pop = LeakyIntegrator(1, tau=tau, method="euler")
        trace = step_response(pop, jnp.array([u]), dt, int(round(t_end / dt)))
        errors.append(abs(trace[-1, 0] - exact))
    ratios = np.array(errors[:-1]) / np.array(errors[1:])
    # Halving dt halves a first-order method's error: ratios near 2 (not 4, not 1).
    np.testing.assert_allclose(ratios, 2.0, rtol=0.1)
    assert errors[-1] < 2e-3


def test_vmap_over_time_constants_and_jit():
    pop = LeakyIntegrator(2, tau=0.04)
    taus = jnp.array([0.01, 0.02, 0.08])

    @jax.jit
    def one(tau):
        p = LeakyIntegrator(2, tau=tau)
        return p.update(p.initial_state(), jnp.ones(2), 0.01).activation

    out = np.asarray(jax.vmap(one)(taus))
    np.testing.assert_allclose(out[:, 0], 1 - np.exp(-0.01 / np.asarray(taus)), rtol=1e-5)
    leaves = jax.tree_util.tree_leaves(pop)
    assert 0.04 in leaves  # tau is a pytree leaf, not static


def test_output_function_applies():
    pop = LeakyIntegrator(2, tau=0.04, output=Ramp(threshold=0.2, slope=1.0))
    state = type(pop.initial_state())(activation=jnp.array([0.1, 0.7]))
    np.testing.assert_allclose(pop.output(state), [0.0, 0.5], atol=1e-7)


@pytest.mark.parametrize(
    "kwargs, message",
    [
        (dict(n=0), "positive integer"),
        (dict(n=2.5), "positive integer"),
        (dict(n=2, tau=-1.0), "tau must be positive"),
        (dict(n=2, method="rk4"), "method must be one of"),
    ],
)
def test_bad_construction(kwargs, message):
    with pytest.raises(ValueError, match=message):
        LeakyIntegrator(**kwargs)
