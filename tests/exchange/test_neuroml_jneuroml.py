"""The NeuroML export in the NeuroML tools themselves: pyNeuroML's ``pynml -validate`` and
jNeuroML, the reference LEMS simulator (the jar pyNeuroML bundles; it needs Java).

Each test skips, naming what is missing, without pyNeuroML or Java."""

from __future__ import annotations

import shutil
import subprocess
import sys

import numpy as np
import pytest

from neurorat.exchange import to_neuroml, write_lems_selection_experiment, write_lems_simulation
from neurorat.exchange.neuroml import run_jneuroml, simulation_path
from neurorat.experiments.selection.experiment import standard_experiment
from neurorat.models.gpr import basal_ganglia
from neurorat.populations import LeakyIntegrator, Sigmoid
from neurorat.runtime.simulation import simulate

pytest.importorskip("pyneuroml", reason="pyNeuroML (pip install pyneuroml) is not installed")
if shutil.which("java") is None:
    pytest.skip("jNeuroML needs Java: no 'java' on PATH", allow_module_level=True)

PYNML = [sys.executable, "-m", "pyneuroml.pynml"]


def pynml(*args, cwd):
    """``pynml ARGS`` (pyNeuroML's command line) in ``cwd``; returns its output."""
    result = subprocess.run(
        [*PYNML, *map(str, args)], cwd=cwd, capture_output=True, text=True, timeout=300
    )
    return result.returncode, result.stdout + result.stderr


@pytest.mark.parametrize(
    ("name", "lesion"),
    [("gpr", None), ("gpr", "stn=0.5+gpe->stn+dopamine=0.05"), ("mixed", "bias=0.5")],
    ids=["gpr", "gpr-lesioned", "mixed"],
)  # fmt: skip
def test_pynml_validate_passes_every_test(tmp_path, request, name, lesion):
    """``pynml -validate`` (jNeuroML's validator: the NeuroML v2.3.1 schema, then its tests,
    among them 10020, "Component in population should exist", which looks a population's
    component up among the document's NeuroML elements) passes the exported document."""
    circuit = request.getfixturevalue("mixed_circuit") if name == "mixed" else basal_ganglia(6)
    path = to_neuroml(circuit, tmp_path / "bg.nml", lesion=lesion)
    code, output = pynml(path.name, "-validate", cwd=tmp_path)
    assert "Valid against schema and all tests" in output, output
    assert "failed" not in output and "All valid and no warnings" in output, output
    assert code == 0


def test_jneuroml_runs_the_written_simulation_as_it_is(tmp_path):
    """``pynml LEMS_bg.xml -nogui`` runs the simulation :func:`to_neuroml` writes next to the
    document, unchanged, and writes every unit's output: the circuit at rest (no salience)
    settles where neurorat's does (to 1e-4; the file holds 6 significant digits)."""
    circuit = basal_ganglia(6)
    path = to_neuroml(circuit, tmp_path / "bg.nml", duration=0.5, dt=0.001)
    lems = simulation_path(path)
    assert lems.name == "LEMS_bg.xml"
    code, output = pynml(lems.name, "-nogui", cwd=tmp_path)
    assert code == 0, output
    table = np.loadtxt(tmp_path / "bg.dat")
    assert table.shape == (502, 1 + 5 * 6)  # t = 0 .. 501 ms, t and the 30 units
    np.testing.assert_allclose(table[:, 0], np.arange(502) * 0.001, atol=1e-9)
    rest = simulate(basal_ganglia(6, method="euler"), {"salience": np.zeros((500, 6))}, 0.001)
    gpi = table[-1, 1 + 4 * 6 :]  # the last six columns: gpi_0 .. gpi_5, after 500 steps
    np.testing.assert_allclose(gpi, rest.gpi.values[-1], atol=1e-4)  # measured 1.5e-5


def test_jneuroml_runs_the_gpr_circuit_through_the_five_phases(tmp_path):
    """jNeuroML on the exported GPR circuit and the standard five-phase schedule: its GPi
    matches neurorat's (default, exact zero-order hold) to 1e-3 at every phase end, and every
    nucleus matches neurorat's forward-Euler update (jNeuroML's method) at every one of the
    5000 steps to 1e-5 (measured 1.4e-6). jNeuroML writes outputs one step late (its row at
    t + dt is neurorat's sample at t; :func:`run_jneuroml` aligns them), and it computes the
    step from t to t + dt at the time t + dt, for which the input pulses are written
    (docs/basal_ganglia.md)."""
    lems = write_lems_selection_experiment(basal_ganglia(6), tmp_path, dt=0.001)
    out = run_jneuroml(lems)
    assert len(out["t"]) == 5001
    np.testing.assert_allclose(out["t"], np.arange(5001) * 0.001, atol=1e-9)
    ends = [1000, 2000, 3000, 4000, 5000]
    reference = standard_experiment("gpr2001")
    np.testing.assert_allclose(
        out["gpi"][ends], reference.gpi.values[[e - 1 for e in ends]], atol=1e-3
    )
    euler = standard_experiment(circuit=basal_ganglia(6, method="euler"))
    for name in ("striatum_d1", "striatum_d2", "stn", "gpe", "gpi"):
        np.testing.assert_allclose(out[name][1:], euler[name].values, atol=1e-5, err_msg=name)
    # the selections: channel 1 wins phase 2, channel 2 phase 3 (GPi falls below rest)
    rest = out["gpi"][1000, 0]
    assert out["gpi"][2000, 0] < rest and out["gpi"][3000, 1] < out["gpi"][3000, 0]


def test_jneuroml_runs_every_output_function(tmp_path, mixed_circuit):
    """The mixed circuit (every output function, a unit starting at 0.1, a lesioned input,
    connections both ways in the document's order) follows neurorat's Euler update at every
    step in jNeuroML (to 1e-5)."""
    c = mixed_circuit
    drive = np.zeros((1000, 3), np.float32)
    drive[:, 0] = 0.8
    drive[100:200, 1] = 0.5
    bias = np.full((1000, 3), 0.3, np.float32)
    lems = write_lems_simulation(c, tmp_path, {"drive": drive, "bias": bias}, 0.001,
                                 lesion="bias=0.5", name="mixed")  # fmt: skip
    out = run_jneuroml(lems)
    assert len(out["t"]) == 1001
    ds = simulate(c, {"drive": drive, "bias": bias}, 0.001, lesion="bias=0.5")
    for name in ("sig", "rect", "lin", "ramp"):
        np.testing.assert_allclose(out[name][1:], ds[name].values, atol=1e-5, err_msg=name)
    np.testing.assert_allclose(out["sig"][0], LeakyIntegrator(3, output=Sigmoid(4.0, 0.3))
                               .output_function(np.full(3, 0.1)), atol=1e-6)  # fmt: skip
    assert np.ptp(out["ramp"]) > 0.1 and np.ptp(out["rect"]) > 0.1
