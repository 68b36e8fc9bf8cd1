"""LIF spiking population: firing rate against the analytic formula."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from neurorat.populations import LIF


def run(pop, current, dt, n_steps):
    def body(state, _):
        state = pop.update(state, current, dt)
        return state, (state.spikes, pop.output(state))

    _, (spikes, rates) = jax.jit(
        lambda: jax.lax.scan(body, pop.initial_state(), None, length=n_steps)
    )()
    return np.asarray(spikes), np.asarray(rates)


def test_rate_matches_analytic_formula():
    pop = LIF(5, tau_m=0.02, threshold=1.0, reset=0.0, refractory=0.002, tau_rate=0.05)
    currents = jnp.array([0.5, 1.2, 1.5, 2.0, 4.0])
    dt, duration = 1e-4, 2.0
    spikes, rates = run(pop, currents, dt, int(duration / dt))
    analytic = np.asarray(pop.steady_rate(currents))
    counted = spikes[len(spikes) // 2 :].sum(axis=0) / (duration / 2)
    assert counted[0] == 0 and analytic[0] == 0  # below threshold: silent
    # Spikes are detected on the dt grid: each interval is late by up to one step (0.1 ms on
    # intervals of 2.5-40 ms), so counted rates sit within a few percent of the formula.
    np.testing.assert_allclose(counted[1:], analytic[1:], rtol=0.04)
    # The filtered rate output tracks the spike count rate.
    np.testing.assert_allclose(rates[len(rates) // 2 :].mean(axis=0)[1:], counted[1:], rtol=0.03)


def test_refractory_period_caps_rate():
    # a strong drive fires as fast as the refractory period lets it: the counted rate sits at
    # the analytic rate (with the refractory period in it), just under the cap of 1 / 5 ms, and
    # far above the same neuron's rate without a refractory period halved
    pop = LIF(2, refractory=0.005)
    drive = jnp.array([1000.0, 3.0])
    spikes, _ = run(pop, drive, 1e-4, 10000)
    counted = np.asarray(spikes.sum(axis=0)) / 1.0
    analytic = np.asarray(pop.steady_rate(drive))
    assert counted[0] <= 1 / 0.005 + 1
    assert counted[0] > 0.9 / 0.005  # the cap binds: not a neuron that never fires
    np.testing.assert_allclose(counted, analytic, rtol=0.05, atol=1.0)
    free = np.asarray(LIF(2, refractory=0.0).steady_rate(drive))
    assert free[0] > 10 * counted[0] and free[1] > counted[1] > 0


def test_same_interface_as_rate_population():
    from neurorat.populations import LeakyIntegrator

    for pop in (LIF(3), LeakyIntegrator(3)):
        s = pop.update(pop.initial_state(), jnp.ones(3), 1e-3)
        assert pop.output(s).shape == (3,)


def test_bad_time_constant():
    with pytest.raises(ValueError, match="tau_m must be positive"):
        LIF(3, tau_m=0.0)
