"""The NIR export in the tools NIR exists for: snnTorch (``snntorch.import_nir.import_from_nir``)
and Norse (``norse.torch.from_nir``) each import the exported spiking basal ganglia and run the
five-phase selection experiment; each selects the channel neurorat selects in every phase, and
their GPi correlates with neurorat's. Skipped, naming the tool, without it (CPU torch, the
``test`` extra)."""

from __future__ import annotations

import json
import subprocess
import sys
import textwrap

import numpy as np
import pytest

from neurorat.exchange.nir import OUTPUT, to_nir
from neurorat.experiments.selection.experiment import standard_experiment, standard_schedule
from neurorat.experiments.selection.spiking import phase_means
from neurorat.models.gpr import basal_ganglia
from neurorat.models.spiking_basal_ganglia import error_bound, spiking_circuit

torch = pytest.importorskip("torch", reason="torch (CPU) is not installed")
nir = pytest.importorskip("nir")

NEURONS = 50  # per channel
PHASE = 0.3  # s: the five phases shortened (a step of the imported modules costs ~3-4 ms)
SEED = 0
REFRACTORY = 1e-6  # s, below the step: no refractory period, which NIR's neurons lack


@pytest.fixture(scope="module")
def exported(tmp_path_factory):
    """The spiking GPR basal ganglia without a refractory period (NIR's neurons have none;
    docs/spiking.md gives the default circuit's figures), its NIR file read back, and
    neurorat's own run."""
    circuit = spiking_circuit(basal_ganglia(6), NEURONS, SEED, refractory=REFRACTORY)
    path = to_nir(circuit, tmp_path_factory.mktemp("nir") / "bg.nir")
    graph = nir.read(path)
    meta = json.loads(graph.metadata["neurorat"])
    reference = standard_experiment(circuit=circuit, dt=meta["dt"], phase_duration=PHASE,
                                    recording=["gpi"])  # fmt: skip
    reference.attrs["gpi_error_bound"] = error_bound(circuit)
    return graph, meta, reference


def run(net, graph, meta, spikes_of):
    """Drive an imported module with the five-phase salience, one step of ``dt`` per call;
    returns the GPi spikes ``(steps, channels, neurons)``. ``spikes_of(output, state)`` picks
    the GPi's spikes of a step."""
    salience, _ = standard_schedule(6, meta["dt"], PHASE)
    x = torch.tensor(salience, dtype=torch.float32)
    state, trains = None, []
    with torch.no_grad():
        for k in range(x.shape[0]):
            output, state = net(x[k : k + 1], state)
            trains.append(np.asarray(spikes_of(output, state), np.float32).ravel())
    return np.array(trains).reshape(len(trains), 6, NEURONS)


def decoded(trains, meta):
    """neurorat's read-out of spike trains: filtered with tau_rate (spikes/s), decoded."""
    gpi = meta["populations"]["gpi"]
    decoders, tau, dt = np.asarray(gpi["decoders"]), gpi["tau_rate"], meta["dt"]
    rate, decay, out = np.zeros(decoders.shape), np.exp(-dt / tau), []
    for spikes in trains:
        rate = rate * decay + spikes / tau
        out.append((decoders * rate).sum(-1))
    return np.array(out, np.float32)


def assert_selects_as_neurorat(trains, meta, reference):
    """The same channel in every phase, judged as ``neurorat selection --neurons lif`` judges
    (the mean GPi over the last 0.2 s of each phase, ``phase_means``), and the GPi correlated
    with neurorat's at 0.95 or better over the whole run (every step of the five phases).
    Returns the correlation."""
    gpi = decoded(trains, meta)
    imported = reference.copy()
    imported["gpi"] = (reference.gpi.dims, gpi)
    ours, theirs = phase_means(reference), phase_means(imported)
    assert ours.selected.values.tolist() == [-1, 1, 2, -1, 2]  # the GPR schedule's winners
    np.testing.assert_array_equal(theirs.selected.values, ours.selected.values)
    r = np.corrcoef(gpi.ravel(), reference.gpi.values.ravel())[0, 1]
    assert r >= 0.95, r
    assert trains.sum() > 0
    return r


def test_graph_states_its_spike_convention_and_has_one_output(exported):
    graph, meta, _ = exported
    assert "amplitude 1 lasting one time step" in graph.metadata["spike_amplitude"]
    assert float(graph.metadata["dt"]) == meta["dt"] == 1e-4
    outputs = [n for n, node in graph.nodes.items() if isinstance(node, nir.Output)]
    assert outputs == [OUTPUT]
    assert all(isinstance(graph.nodes[meta["populations"][p]["node"]], nir.CubaLIF)
               for p in meta["populations"])  # fmt: skip


@pytest.mark.slow
def test_snntorch_imports_and_selects_as_neurorat(exported):
    import_nir = pytest.importorskip("snntorch.import_nir", reason="snnTorch is not installed")
    graph, meta, reference = exported
    torch.set_num_threads(1)
    net = import_nir.import_from_nir(graph)
    start, size = meta["populations"]["gpi"]["output_slice"]
    trains = run(net, graph, meta, lambda output, state: output[0, start : start + size])
    r = assert_selects_as_neurorat(trains, meta, reference)
    print(f"GPi correlation with neurorat over the whole run: {r:.4f}")


@pytest.mark.slow
def test_norse_imports_and_selects_as_neurorat(exported):
    """Norse 1.1 builds its module with nirtorch's older GraphExecutor, which returns the
    output of the last node of its execution order rather than the graph's Output node; a
    population's spikes are read from the state it returns (``state.cache``)."""
    norse_torch = pytest.importorskip("norse.torch", reason="Norse is not installed")
    graph, meta, reference = exported
    torch.set_num_threads(1)
    net = norse_torch.from_nir(graph, dt=meta["dt"])
    node = meta["populations"]["gpi"]["node"]
    trains = run(net, graph, meta, lambda output, state: state.cache[node][0])
    r = assert_selects_as_neurorat(trains, meta, reference)
    print(f"GPi correlation with neurorat over the whole run: {r:.4f}")


def _two_outputs():
    """Build the smallest graph with two Output nodes in nirtorch (run in a subprocess)."""
    code = textwrap.dedent(
        """
        import nir, nirtorch, numpy as np
        g = nir.NIRGraph(
            nodes={"in": nir.Input(input_type={"input": np.array([1])}),
                   "a": nir.Linear(weight=np.ones((1, 1), np.float32)),
                   "out1": nir.Output(output_type={"output": np.array([1])}),
                   "out2": nir.Output(output_type={"output": np.array([1])})},
            edges=[("in", "a"), ("a", "out1"), ("a", "out2")])
        nirtorch.nir_to_torch(g, {})
        print("built")
        """
    )
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          timeout=20)  # fmt: skip


def test_nirtorch_never_builds_two_outputs_so_the_export_writes_one():
    """The upstream bug the export works around (docs/spiking.md): nirtorch 2.6 defers an
    Output node while anything is left in its queue, so two Output nodes wait for each other
    forever. If a nirtorch release builds the two-output graph, this test fails: the export
    could then write one Output per population again."""
    pytest.importorskip("nirtorch", reason="nirtorch is not installed")
    with pytest.raises(subprocess.TimeoutExpired):
        _two_outputs()
