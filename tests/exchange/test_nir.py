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
    dt = 1e-4  # the spiking time step the weights are scaled for
    assert float(graph.metadata["dt"]) == dt
    assert isinstance(graph.nodes["salience"], nir.Input)
    f32 = np.float32  # the simulation's precision
    # each CubaLIF's synapse: neurorat's spike filter where only spikes arrive (GPe, GPi), one
    # step where only the salience arrives (the striatum: neurorat adds it to the current at
    # once), a quarter of the spike filter where both arrive (the STN)
    tau_syn = {"striatum_d1": dt, "striatum_d2": dt, "stn": 0.25 * 0.04, "gpe": 0.04,
               "gpi": 0.04}  # fmt: skip
    for name, spec in circuit.populations.items():
        pool = spec.population
        assert pool.tau_rate == pytest.approx(0.04)
        cell = graph.nodes[name]
        assert isinstance(cell, nir.CubaLIF) and cell.tau_mem.shape == (3 * N,)
        np.testing.assert_array_equal(cell.tau_mem, f32(pool.tau_m))
        np.testing.assert_allclose(cell.tau_syn, f32(tau_syn[name]), rtol=1e-6)
        np.testing.assert_array_equal(cell.r, f32(pool.tau_m / dt))
        np.testing.assert_allclose(cell.w_in, f32(tau_syn[name] / dt), rtol=1e-6)
        np.testing.assert_array_equal(cell.v_leak, 0.0)
        np.testing.assert_array_equal(cell.v_threshold, f32(pool.threshold))
        np.testing.assert_array_equal(cell.v_reset, f32(pool.reset))
        # its spikes go to its slice of the one output
        readout = graph.nodes[f"{name}_readout"].weight
        start, size = json.loads(graph.metadata["neurorat"])["populations"][name]["output_slice"]
        np.testing.assert_array_equal(readout[start : start + size], np.eye(size))
        assert readout.sum() == size and (f"{name}_readout", "readout") in graph.edges
    assert ("readout", "spikes") in graph.edges
    assert [n for n, v in graph.nodes.items() if isinstance(v, nir.Output)] == ["spikes"]
    first = {}
    for name, p in circuit.projections.items():
        node = graph.nodes[name.replace("->", "_to_")]
        target = circuit.population(p.target)
        factor = 1.0 + dict(p.modulation).get("dopamine", 0.0) * 0.2
        scale = dt / (target.tau_m * tau_syn[p.target]) * (dt if p.source == "salience" else 1.0)
        np.testing.assert_allclose(node.weight, scale * expected_weight(circuit, name, factor),
                                   rtol=1e-5, atol=1e-9)  # fmt: skip
        source, pid = p.source, name.replace("->", "_to_")
        assert (source, pid) in graph.edges and (pid, p.target) in graph.edges
        if p.target not in first:
            first[p.target] = name
            bias_scale = dt * dt / (target.tau_m * tau_syn[p.target])
            np.testing.assert_allclose(
                node.bias, bias_scale * np.asarray(target.bias).ravel(), rtol=1e-6
            )
        else:
            assert isinstance(node, nir.Linear)
    assert set(first) == set(circuit.populations)
    meta = json.loads(graph.metadata["neurorat"])
    gpi = meta["populations"]["gpi"]
    assert {k: gpi[k] for k in ("units", "neurons", "dim", "coords", "area")} == {
        "units": 3, "neurons": N, "dim": "channel", "coords": [1, 2, 3], "area": "basal_ganglia"
    }  # fmt: skip
    np.testing.assert_allclose(gpi["decoders"], circuit.population("gpi").decoders, rtol=1e-6)
    assert json.loads(graph.metadata["not_expressed"]) == list(NOT_EXPRESSED)
    assert "Dirac" in graph.metadata["spike_amplitude"]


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
    pool = circuit.population("gpi")
    scale = 1e-4 / (pool.tau_m * pool.tau_rate)
    np.testing.assert_allclose(graph.nodes["gpe_to_gpi"].weight,
                               scale * neuron_weights(circuit, "gpe->gpi"), rtol=1e-6)  # fmt: skip
    for bad, message in (
        (["--circuit", "basal-ganglia", "--format", "nir", "--out", str(out)], "add --neurons lif"),
        (["--neurons", "lif", "--format", "nir", "--out", str(out)], "--circuit basal-ganglia"),
        (["--circuit", "basal-ganglia", "--neurons", "lif", "--format", "nir"], "needs --out"),
    ):
        result = CliRunner().invoke(describe, bad)
        assert result.exit_code == 2 and message in result.output, result.output
