"""Circuit graph: building, validation, compiled step, fixed points."""

import jax
import numpy as np
import pytest
import scipy.integrate
import scipy.linalg

import neurorat as nr
from neurorat.circuits import Circuit, CircuitError, compile_circuit
from neurorat.populations import LIF, LeakyIntegrator, Ramp


def mutual_inhibition(w=0.4, tau=0.02):
    c = Circuit("mutual inhibition")
    c.add_input("drive", 2)
    c.add_population("left", LeakyIntegrator(1, tau=tau, output=Ramp(0.0, 1.0)), area="cortex")
    c.add_population("right", LeakyIntegrator(1, tau=tau, output=Ramp(0.0, 1.0)), area="cortex")
    c.connect("drive", "left", pattern=np.array([[1.0, 0.0]]))
    c.connect("drive", "right", pattern=np.array([[0.0, 1.0]]))
    c.connect("left", "right", -w)
    c.connect("right", "left", -w)
    return c


def test_linear_circuit_settles_to_the_linear_fixed_point():
    w, u = 0.4, np.array([0.8, 0.6])
    ds = nr.simulate(mutual_inhibition(w), {"drive": u}, dt=0.001, duration=1.0)
    settled = np.array([ds.left.values[-1, 0], ds.right.values[-1, 0]])
    # In the ramp's linear range (0 < y < 1): a = u + W a with W the inhibition matrix.
    W = np.array([[0.0, -w], [-w, 0.0]])
    fixed = scipy.linalg.solve(np.eye(2) - W, u)
    assert np.all((fixed > 0) & (fixed < 1))
    np.testing.assert_allclose(settled, fixed, atol=1e-5)


def test_transient_matches_solve_ivp():
    w, tau, u = 0.4, 0.02, np.array([0.8, 0.6])
    ds = nr.simulate(mutual_inhibition(w, tau), {"drive": u}, dt=0.0005, duration=0.2)
    W = np.array([[0.0, -w], [-w, 0.0]])
    sol = scipy.integrate.solve_ivp(
        lambda t, a: (u + W @ np.clip(a, 0, 1) - a) / tau,
        (0, 0.2),
        [0, 0],
        t_eval=ds.time.values,
        rtol=1e-9,
        atol=1e-12,
    )
    # ZOH holds the coupling input over a step: error O(dt/tau) of the coupling term.
    np.testing.assert_allclose(ds.left.values[:, 0], sol.y[0], atol=5e-3)
    np.testing.assert_allclose(ds.right.values[:, 0], sol.y[1], atol=5e-3)


def test_patterns():
    c = Circuit()
    c.add_input("x", 3)
    c.add_population("one", LeakyIntegrator(3, tau=0.01, output=Ramp(-10, 0.05)))
    c.add_population("diffuse", LeakyIntegrator(2, tau=0.01, output=Ramp(-10, 0.05)))
    c.add_population("lateral", LeakyIntegrator(3, tau=0.01, output=Ramp(-10, 0.05)))
    c.connect("x", "one", 2.0, "one_to_one")
    c.connect("x", "diffuse", 1.0, "all_to_all")
    c.connect("x", "lateral", 1.0, "all_but_self")
    compiled = compile_circuit(c, 0.01)
    step = compiled.step
    params = compiled.params()
    state = compiled.initial_state()
    # One step of tau: a = u (1 - e^-1) for each population's input u.
    _, out = jax.jit(step)(params, state, {"x": np.array([1.0, 2.0, 3.0], np.float32)})
    k = 1 - np.exp(-1)

    def inverse(y):
        return np.asarray(y) / 0.05 - 10  # undo the ramp to read the activation

    np.testing.assert_allclose(inverse(out["one"]), k * np.array([2, 4, 6]), atol=1e-3)
    np.testing.assert_allclose(inverse(out["diffuse"]), k * np.array([6, 6]), atol=1e-3)
    np.testing.assert_allclose(inverse(out["lateral"]), k * np.array([5, 4, 3]), atol=1e-3)


def test_graph_and_describe(capsys):
    c = mutual_inhibition()
    g = c.graph()
    assert set(g.nodes) == {"drive", "left", "right"}
    edge = g.get_edge_data("left", "right")["left->right"]
    assert edge["sign"] == "inhibitory" and edge["pattern"] == "one_to_one"
    assert g.nodes["left"]["area"] == "cortex"
    text = c.describe()
    assert "left->right" in text and "LeakyIntegrator" in text
    assert "left->right" in capsys.readouterr().out


def test_rate_population_can_be_swapped_for_spiking():
    c = mutual_inhibition()
    c.set_population("left", LIF(1, rate_gain=0.01))
    ds = nr.simulate(c, {"drive": [2.0, 0.2]}, dt=0.0005, duration=0.5)
    assert "left_spikes" in ds and ds.left_spikes.values.sum() > 5
    assert float(ds.left.values[-100:].mean()) > 0.1


class TestValidation:
    def test_unknown_source_suggests_nearest(self):
        c = mutual_inhibition()
        with pytest.raises(CircuitError, match="did you mean 'left'"):
            c.connect("lefft", "right", -1.0)

    def test_unknown_target_suggests_nearest(self):
        c = mutual_inhibition()
        with pytest.raises(CircuitError, match="did you mean 'right'"):
            c.connect("left", "rigth", -1.0, name="other")

    def test_duplicate_names(self):
        c = mutual_inhibition()
        with pytest.raises(CircuitError, match="population 'left' already exists"):
            c.add_population("left", LeakyIntegrator(1))
        with pytest.raises(CircuitError, match="projection 'left->right' already exists"):
            c.connect("left", "right", -1.0)

    def test_size_mismatch(self):
        c = Circuit()
        c.add_population("a", LeakyIntegrator(3))
        c.add_population("b", LeakyIntegrator(4))
        with pytest.raises(CircuitError, match="needs equal sizes.*3 units.*4"):
            c.connect("a", "b", 1.0, "one_to_one")
        with pytest.raises(CircuitError, match=r"\(4, 3\)"):
            c.connect("a", "b", pattern=np.ones((3, 4)))

    def test_nan_weight(self):
        c = Circuit()
        c.add_population("a", LeakyIntegrator(2))
        with pytest.raises(CircuitError, match="not finite"):
            c.connect("a", "a", float("nan"))

    def test_bad_pattern_suggests(self):
        c = Circuit()
        c.add_population("a", LeakyIntegrator(2))
        with pytest.raises(CircuitError, match="did you mean 'all_to_all'"):
            c.connect("a", "a", 1.0, "all_too_all")

    def test_inputs_cannot_be_targets(self):
        c = mutual_inhibition()
        with pytest.raises(CircuitError, match="inputs cannot be targets"):
            c.connect("left", "drive", 1.0, "all_to_all")
