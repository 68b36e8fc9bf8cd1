"""NIR export of the spiking basal ganglia: read back with nir, every population, parameter and
weight equals the circuit's."""

import json

import numpy as np
import pytest
from click.testing import CliRunner

from neurorat.circuits.projection import full_matrix
from neurorat.exchange.nir import NOT_EXPRESSED, NIRError, neuron_weights, to_nir
from neurorat.lesion import LesionError
from neurorat.models.gpr import basal_ganglia

nir = pytest.importorskip("nir")

N = 4  # neurons per channel


@pytest.fixture(scope="module")
def circuit():
    return basal_ganglia(3, neurons="lif", neurons_per_channel=N, seed=5)


def expected_weight(circuit, name, factor=1.0):
    """The neuron-level weight computed here from the description, entry by entry."""
    p = circuit.projections[name]
    target = circuit.population(p.target)
    n_source = circuit.inputs[p.source].size if p.source in circuit.inputs else 3
    w = full_matrix(p.pattern, p.weight, 3, n_source) * factor
    gain = np.asarray(target.gain)
    if p.source in circuit.inputs:
        out = np.zeros((3 * N, n_source))
        for c in range(3):
            for i in range(N):
                out[c * N + i] = gain[c, i] * w[c]
        return out
    d = np.asarray(circuit.population(p.source).decoders)
    out = np.zeros((3 * N, 3 * N))
    for c in range(3):
        for i in range(N):
            for j in range(3):
                for k in range(N):
                    out[c * N + i, j * N + k] = gain[c, i] * w[c, j] * d[j, k]
    return out


def test_read_back_equals_the_circuit(circuit, tmp_path):
    path = to_nir(circuit, tmp_path / "bg.nir")
    graph = nir.read(path)
    assert isinstance(graph.nodes["salience"], nir.Input)
    for name, spec in circuit.populations.items():
        pool = spec.population
        lif, synapse = graph.nodes[name], graph.nodes[f"{name}.synapse"]
        assert isinstance(lif, nir.LIF) and isinstance(synapse, nir.LI)
        assert lif.tau.shape == (3 * N,)
        f32 = np.float32  # the simulation's precision
        np.testing.assert_array_equal(lif.tau, f32(pool.tau_m))
        np.testing.assert_array_equal(lif.r, 1.0)
        np.testing.assert_array_equal(lif.v_leak, 0.0)
        np.testing.assert_array_equal(lif.v_threshold, f32(pool.threshold))
        np.testing.assert_array_equal(lif.v_reset, f32(pool.reset))
        np.testing.assert_array_equal(synapse.tau, f32(pool.tau_rate))
        decode = graph.nodes[f"{name}.decode"].weight
        for c in range(3):
            np.testing.assert_array_equal(decode[c, c * N : (c + 1) * N], pool.decoders[c])
        assert (name, f"{name}.synapse") in graph.edges
    first = {}
    for name, p in circuit.projections.items():
        node = graph.nodes[name]
        factor = 1.0 + dict(p.modulation).get("dopamine", 0.0) * 0.2
        np.testing.assert_allclose(node.weight, expected_weight(circuit, name, factor),
                                   rtol=1e-5, atol=1e-6)  # fmt: skip
        source = p.source if p.source == "salience" else f"{p.source}.synapse"
        assert (source, name) in graph.edges and (name, p.target) in graph.edges
        if p.target not in first:
            first[p.target] = name
            np.testing.assert_array_equal(
                node.bias, np.asarray(circuit.population(p.target).bias).ravel()
            )
        else:
            assert isinstance(node, nir.Linear)
    assert set(first) == set(circuit.populations)
    meta = json.loads(graph.metadata["neurorat"])
    assert meta["populations"]["gpi"] == {"units": 3, "neurons": N, "dim": "channel",
                                          "coords": [1, 2, 3], "area": "basal_ganglia"}  # fmt: skip
    assert json.loads(graph.metadata["not_expressed"]) == list(NOT_EXPRESSED)


def test_lesion_and_parameters_are_in_the_weights(circuit):
    lesioned = neuron_weights(circuit, "stn->gpi", lesion="stn->gpi=0.5")
    np.testing.assert_allclose(lesioned, 0.5 * neuron_weights(circuit, "stn->gpi"), rtol=1e-6)
    low = neuron_weights(circuit, "salience->striatum_d1", lesion="dopamine=0.05")
    np.testing.assert_allclose(low, expected_weight(circuit, "salience->striatum_d1", 1.05),
                               rtol=1e-5)  # fmt: skip
    silent = neuron_weights(circuit, "stn->gpe", lesion="stn")
    assert np.all(silent == 0)


def test_what_nir_cannot_hold_is_refused(circuit, tmp_path):
    with pytest.raises(NIRError, match="time window"):
        to_nir(circuit, tmp_path / "a.nir", lesion="stn@1:2")
    with pytest.raises(NIRError, match="neurons='lif'"):
        to_nir(basal_ganglia(3), tmp_path / "b.nir")
    with pytest.raises(LesionError, match="'stn'"):
        to_nir(circuit, tmp_path / "c.nir", lesion="stm")
    with pytest.raises(NIRError, match="'stn->gpi'"):
        neuron_weights(circuit, "stn->gpj")
    assert not list(tmp_path.iterdir())


def test_describe_writes_nir(tmp_path):
    from neurorat.cli.describe import describe

    out = tmp_path / "bg.nir"
    args = ["--circuit", "basal-ganglia", "--channels", "3", "--neurons", "lif",
            "--neurons-per-channel", str(N), "--tuning-seed", "5", "--format", "nir",
            "--out", str(out)]  # fmt: skip
    result = CliRunner().invoke(describe, args)
    assert result.exit_code == 0, result.output
    graph = nir.read(out)
    circuit = basal_ganglia(3, neurons="lif", neurons_per_channel=N, seed=5)
    np.testing.assert_array_equal(graph.nodes["gpe->gpi"].weight,
                                  neuron_weights(circuit, "gpe->gpi"))  # fmt: skip
    for bad, message in (
        (["--circuit", "basal-ganglia", "--format", "nir", "--out", str(out)], "add --neurons lif"),
        (["--neurons", "lif", "--format", "nir", "--out", str(out)], "--circuit basal-ganglia"),
        (["--circuit", "basal-ganglia", "--neurons", "lif", "--format", "nir"], "needs --out"),
    ):
        result = CliRunner().invoke(describe, bad)
        assert result.exit_code == 2 and message in result.output, result.output
