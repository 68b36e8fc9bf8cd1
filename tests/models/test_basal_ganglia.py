"""The GPR basal ganglia circuit: structure, variants, and its dynamics against independent
plain-NumPy / SciPy computations of the model's equations (Gurney et al. 2001)."""

import jax
import numpy as np
import pytest
import scipy.optimize

from neurorat.circuits import compile_circuit
from neurorat.experiments.selection.experiment import standard_experiment
from neurorat.models.gpr import THRESHOLDS, VARIANTS, basal_ganglia
from neurorat.runtime.simulation import simulate

EPS = dict(d1=0.2, d2=0.2, stn=-0.25, gpe=-0.2, gpi=-0.2)  # Gurney et al. 2001, part II


def ramp(a, eps):
    return np.clip(a - eps, 0.0, 1.0)


def gpr_inputs(a, c, lam=0.2, w_stn=0.9, w_gpe_gpi=-0.3):
    """Right-hand sides u of the GPR (2001) equations for activations a = (d1, d2, stn, gpe,
    gpi), written out independently of neurorat."""
    d1, d2, stn, gpe, _ = a
    y_d1, y_d2 = ramp(d1, EPS["d1"]), ramp(d2, EPS["d2"])
    y_stn, y_gpe = ramp(stn, EPS["stn"]), ramp(gpe, EPS["gpe"])
    return np.stack(
        [
            c * (1 + lam),
            c * (1 - lam),
            c - y_gpe,
            w_stn * y_stn.sum() - y_d2,
            w_stn * y_stn.sum() + w_gpe_gpi * y_gpe - y_d1,
        ]
    )


def fixed_point_gpi(c, **kw):
    n = c.size
    solution = scipy.optimize.root(
        lambda x: (x.reshape(5, n) - gpr_inputs(x.reshape(5, n), c, **kw)).ravel(),
        np.zeros(5 * n),
        method="hybr",
        options={"xtol": 1e-12},
    )
    a = solution.x.reshape(5, n)
    assert np.max(np.abs(a - gpr_inputs(a, c, **kw))) < 1e-9, "not a fixed point"
    return ramp(a[4], EPS["gpi"])


def numpy_run(c_schedule, dt=0.001, tau=0.04, **kw):
    """Plain-NumPy exact (zero-order-hold) integration; returns GPi output per step."""
    a = np.zeros((5, c_schedule.shape[1]))
    decay = np.exp(-dt / tau)
    out = []
    for c in c_schedule:
        u = gpr_inputs(a, c, **kw)
        a = (a - u) * decay + u
        out.append(ramp(a[4], EPS["gpi"]))
    return np.array(out)


@pytest.fixture(scope="module")
def circuit():
    return basal_ganglia(6)


def test_structure_names_areas_and_defaults(circuit):
    assert list(circuit.inputs) == ["salience"]
    assert circuit.inputs["salience"].coords == (1, 2, 3, 4, 5, 6)
    assert circuit.areas == {"basal_ganglia": ["striatum_d1", "striatum_d2", "stn", "gpe", "gpi"]}
    for name in circuit.populations:
        assert circuit.populations[name].dim == "channel"
        assert circuit.population(name).output_function.threshold == THRESHOLDS[name]
        assert circuit.population(name).tau == 0.04
    assert circuit.parameters["dopamine"].default == 0.2
    assert (circuit.parameters["dopamine"].low, circuit.parameters["dopamine"].high) == (0, 1)
    p = circuit.projections
    assert p["stn->gpi"].pattern == "all_to_all" and p["stn->gpe"].pattern == "all_to_all"
    assert float(circuit.weight("gpe->gpi")) == pytest.approx(-0.3)
    assert dict(p["salience->striatum_d1"].modulation) == {"dopamine": 1.0}
    assert dict(p["salience->striatum_d2"].modulation) == {"dopamine": -1.0}


def test_variants_weights():
    h = basal_ganglia(4, variant="humphries2002")
    assert float(h.weight("stn->gpi")) == pytest.approx(0.8)
    assert float(h.weight("stn->gpe")) == pytest.approx(0.8)
    assert float(h.weight("gpe->gpi")) == pytest.approx(-0.4)
    g = basal_ganglia(4, variant="gurney2004")
    for name in ("gpi->gpi", "gpe->gpe"):
        assert g.projections[name].pattern == "all_but_self"
        assert float(g.weight(name)) == pytest.approx(-0.2)
    assert float(g.weight("striatum_d1->gpe")) == pytest.approx(-0.25)
    p = basal_ganglia(4, variant="prescott2006")
    assert set(p.areas["thalamocortical"]) == {"cortex", "thalamus", "trn"}
    assert float(p.weight("salience->striatum_d1")) == pytest.approx(0.5)
    assert float(p.weight("cortex->stn")) == pytest.approx(0.5)
    assert dict(p.projections["cortex->striatum_d1"].modulation) == {"dopamine": 1.0}
    assert float(p.weight("trn->thalamus")) == pytest.approx(-0.4)
    assert p.projections["trn->thalamus"].pattern == "all_but_self"
    assert float(p.weight("trn->thalamus.within")) == pytest.approx(-0.125)
    assert float(p.weight("gpi->trn")) == pytest.approx(-0.2)


def test_overrides_and_errors():
    c = basal_ganglia(3, weights={"stn->gpi": 0.7}, thresholds={"gpi": -0.1}, tau=0.02)
    assert float(c.weight("stn->gpi")) == pytest.approx(0.7)
    assert c.population("gpi").output_function.threshold == -0.1
    assert c.population("stn").tau == 0.02
    with pytest.raises(ValueError, match="did you mean 'gpr2001'"):
        basal_ganglia(variant="gpr2002")
    with pytest.raises(ValueError, match="did you mean 'stn->gpi'"):
        basal_ganglia(weights={"stn->gpj": 1.0})
    with pytest.raises(ValueError, match="did you mean 'gpi'"):
        basal_ganglia(thresholds={"gpj": 0.0})
    with pytest.raises(ValueError, match="dopamine"):
        basal_ganglia(dopamine=1.5)
    with pytest.raises(ValueError, match="n_channels"):
        basal_ganglia(0)
    assert set(VARIANTS) == {"gpr2001", "humphries2002", "gurney2004", "prescott2006"}


def test_settled_gpi_equals_fixed_point_of_the_equations(circuit):
    rng = np.random.default_rng(2001)
    c = rng.uniform(0.0, 1.0, (6, 6)).astype(np.float32)
    c[0] = 0.0  # the resting state
    ds = simulate(
        circuit, {"salience": c}, 0.001, duration=3.0, recording=["gpi"], batch_dim="pair"
    )
    settled = ds.gpi.isel(time=-1).values
    for k in range(len(c)):
        np.testing.assert_allclose(settled[k], fixed_point_gpi(c[k].astype(float)), atol=1e-4)


def test_trajectory_matches_plain_numpy_integration(circuit):
    ds = standard_experiment(circuit=circuit, phase_duration=0.3)
    reference = numpy_run(ds.salience.values.astype(float))
    np.testing.assert_allclose(ds.gpi.values, reference, atol=1e-4)


def test_dopamine_is_a_parameter_without_recompiling(circuit):
    compiled = compile_circuit(circuit, 0.001)
    jitted = jax.jit(compiled.step)
    c = np.array([0.5, 0.3, 0, 0, 0, 0], np.float32)

    def settle(params):
        state = compiled.initial_state()
        for _ in range(1500):
            state, out = jitted(params, state, {"salience": c})
        return np.asarray(out["gpi"])

    high = settle(compiled.params())
    low = settle(compiled.params(lesion="dopamine=0.05"))
    assert jitted._cache_size() == 1
    np.testing.assert_allclose(high, fixed_point_gpi(c.astype(float), lam=0.2), atol=1e-4)
    np.testing.assert_allclose(low, fixed_point_gpi(c.astype(float), lam=0.05), atol=1e-4)
    assert low[0] > high[0]  # less dopamine, less dis-inhibition of the winner
    np.testing.assert_allclose(settle(compiled.params(dopamine=0.05)), low, atol=1e-7)


def test_humphries_variant_matches_its_equations():
    c = np.array([0.7, 0.2, 0.45, 0.0], np.float32)
    ds = simulate(
        basal_ganglia(4, variant="humphries2002"),
        {"salience": c},
        0.001,
        duration=3.0,
        recording=["gpi"],
    )
    expected = fixed_point_gpi(c.astype(float), w_stn=0.8, w_gpe_gpi=-0.4)
    np.testing.assert_allclose(ds.gpi.values[-1], expected, atol=1e-4)


def test_prescott_loop_holds_on_to_the_incumbent():
    """Hysteresis: the loop keeps channel 1 (selected first) when the more salient channel 2
    arrives, and breaks the c1 = c2 tie in phase 4 in favour of its incumbent; gpr2001 switches
    to channel 2 at once and treats the tie symmetrically."""
    gpr = standard_experiment("gpr2001").gpi
    loop = standard_experiment("prescott2006").gpi
    at = dict(time=2.5, method="nearest")
    assert loop.sel(**at, channel=1) < loop.sel(**at, channel=2)  # incumbent still wins
    assert gpr.sel(**at, channel=2) < gpr.sel(**at, channel=1)  # gpr2001 switched
    rest_loop = float(loop.sel(time=1.0, channel=1))
    assert float(loop.sel(time=3.0, channel=1)) < rest_loop  # ch 1 not yet released
    assert float(gpr.sel(time=3.0, channel=1)) > float(gpr.sel(time=1.0, channel=1))
    g4, l4 = gpr.sel(time=4.0), loop.sel(time=4.0)
    assert abs(float(g4.sel(channel=1) - g4.sel(channel=2))) < 1e-4
    assert float(l4.sel(channel=2) - l4.sel(channel=1)) > 0.1  # history decides the tie
