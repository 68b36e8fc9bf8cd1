"""NeuroML 2 export of circuits (``neurorat.exchange.to_neuroml``): the files are valid NeuroML,
read back (libNeuroML, pylems) to the circuit's populations, parameters and weights, and the
exported GPR basal ganglia, simulated by pylems (a LEMS simulator written by others) through
the standard five-phase experiment, gives neurorat's GPi outputs."""

from __future__ import annotations

import os

import jax.numpy as jnp
import lxml.etree
import neuroml
import neuroml.loaders
import neuroml.utils
import numpy as np
import pytest

from neurorat.circuits import with_population
from neurorat.circuits.projection import project
from neurorat.exchange import (
    NeuroMLError,
    run_lems,
    to_neuroml,
    write_lems_selection_experiment,
    write_lems_simulation,
)
from neurorat.exchange.neuroml import (
    definitions_path,
    pylems_path,
)
from neurorat.experiments.selection.experiment import standard_experiment
from neurorat.lesion import LesionError
from neurorat.models.gpr import basal_ganglia
from neurorat.populations import LIF, LeakyIntegrator
from neurorat.runtime.simulation import simulate

XSD = os.path.join(os.path.dirname(neuroml.__file__), "nml", "NeuroML_v2.3.1.xsd")


def read_back(nml):
    """The written document (libNeuroML) and the components of its new types, read from the
    LEMS file next to it: ``{id: (type, {parameter: value})}``."""
    doc = neuroml.loaders.read_neuroml2_file(str(nml))
    root = lxml.etree.parse(str(definitions_path(nml))).getroot()
    components = {
        e.get("id"): (lxml.etree.QName(e).localname,
                      {k: float(v) for k, v in e.attrib.items() if k != "id"})
        for e in root if isinstance(e.tag, str)
    }  # fmt: skip
    return doc, components


def file_weights(doc) -> dict:
    """``{(projection id, pre unit, post unit): weight}`` of every connection and input in the
    file (an input list ``<projection>__<unit>`` holds the input unit's weights)."""
    (network,) = doc.networks
    order = [(p.id, int(i.id)) for p in network.populations for i in p.instances]
    out = {}
    for p in network.continuous_projections:
        for c in p.continuous_connection_instance_ws:
            pre, post = (c.get_pre_cell_id(), c.get_post_cell_id())
            assert c.pre_cell.split("/")[1] == p.presynaptic_population
            assert c.post_cell.split("/")[1] == p.postsynaptic_population
            assert c.post_component == f"{p.presynaptic_population}__synapse"
            before = order.index((p.presynaptic_population, pre)) < order.index(
                (p.postsynaptic_population, post)
            )
            assert c.pre_component == ("latched_end" if before else "live_end")
            out[(p.id, pre, post)] = c.weight
    for inputs in network.input_lists:
        projection, _, unit = inputs.id.rpartition("__")
        assert inputs.component == f"{projection.split('__')[0]}_{unit}"
        for w in inputs.input_ws:
            assert w.target.split("/")[1] == inputs.populations
            out[(projection, int(unit), int(w.target.split("/")[2]))] = w.weight
    return out


def pulse_samples(doc, name, size, steps, dt) -> np.ndarray:
    """The input samples ``(steps, size)`` the ``pulseGenerator`` s of the input ``name``'s
    ``compoundInput`` s give, sample ``k`` at jLEMS's time of step ``k``, ``(k + 1) dt``."""
    compounds = {c.id: c for c in doc.compound_inputs}
    t = (np.arange(steps) + 1) * dt
    out = np.zeros((steps, size), np.float32)
    for unit in range(size):
        for pulse in compounds[f"{name}_{unit}"].pulse_generators:
            delay, duration = (float(getattr(pulse, k).split()[0]) for k in ("delay", "duration"))
            on = (t >= delay) & (t < delay + duration)
            out[on, unit] += np.float32(pulse.amplitude.split()[0])
    return out


def expected_weights(circuit, dopamine, gains=None) -> dict:
    """The same, from neurorat's own projection code: projecting unit vectors gives each
    projection's effective matrix (weight x modulation x lesion gain)."""
    sizes = {k: v.size for k, v in circuit.inputs.items()}
    sizes |= {k: v.n for k, v in circuit.populations.items()}
    out = {}
    for name, p in circuit.projections.items():
        w = jnp.asarray(circuit.weight(name)) * (gains or {}).get(name, 1.0)
        for _, k in p.modulation:
            w = w * (1 + k * dopamine)
        pid = name.replace("->", "__")
        for j in range(sizes[p.source]):
            unit = jnp.zeros(sizes[p.source]).at[j].set(1.0)
            column = np.asarray(project(p.pattern, w, unit, sizes[p.target]))
            for i in np.flatnonzero(column):
                out[(pid, j, int(i))] = float(column[i])
    return out


@pytest.fixture(scope="module")
def exported(tmp_path_factory):
    circuit = basal_ganglia(6)
    path = to_neuroml(circuit, tmp_path_factory.mktemp("nml") / "bg.nml")
    return circuit, path


def test_files_are_valid_neuroml_and_lems(exported):
    _, path = exported
    assert path.name == "bg.nml" and definitions_path(path).name == "bg.lems.xml"
    neuroml.utils.validate_neuroml2(str(path))  # libNeuroML's own validation
    schema = lxml.etree.XMLSchema(lxml.etree.parse(XSD))
    assert schema.validate(lxml.etree.parse(str(path))), schema.error_log
    doc, components = read_back(path)
    defined = {t.name for t in doc.ComponentType}
    assert defined == {"neuroratLiveEnd"} | {
        f"neurorat{f}{end}" for f in ("Ramp", "Sigmoid", "Rectified", "Linear")
        for end in ("Synapse", "Output")
    }  # fmt: skip
    assert {kind for kind, _ in components.values()} <= defined  # every component's type
    assert components["gpi__output"][0] == "neuroratRampOutput"


def test_populations_parameters_and_weights_equal_the_circuit(exported):
    circuit, path = exported
    doc, components = read_back(path)
    (network,) = doc.networks
    cells = {c.id: c for c in doc.iaf_cells}
    populations = {p.id: p for p in network.populations}
    assert list(populations) == list(circuit.populations)  # inputs are compoundInputs
    assert [c.id for c in doc.compound_inputs] == [f"salience_{k}" for k in range(6)]
    for name, pop in populations.items():
        assert pop.size == 6 and [int(i.id) for i in pop.instances] == list(range(6))
        props = {p.tag: p.value for p in pop.properties}
        assert props["neurorat_name"] == name and props["unit_dim"] == "channel"
        assert props["area"] == "basal_ganglia"
        population = circuit.population(name)
        cell = cells[pop.component]
        assert (cell.C, cell.leak_conductance) == (f"{population.tau:g} F", "1 S")
        assert cell.leak_reversal == "0.0 V" and float(cell.thresh.split()[0]) >= 1e30
        function = population.output_function
        for end in ("synapse", "output"):
            kind, values = components[f"{name}__{end}"]
            assert kind == f"neurorat{'Ramp'}{end.title()}"
            assert values == {"lesionGain": 1.0, "threshold": pytest.approx(function.threshold),
                              "slope": function.slope}  # fmt: skip
    explicit = {(e.target, e.input) for e in network.explicit_inputs}
    assert explicit == {(f"{p}/{i}/{p}__unit", f"{p}__output") for p in populations
                        for i in range(6)}  # fmt: skip
    written = file_weights(doc)
    expected = expected_weights(circuit, dopamine=0.2)
    assert written.keys() == expected.keys()
    assert len(written) == 6 * 7 + 2 * 36  # one_to_one x 7, the two diffuse STN projections
    for key, weight in expected.items():
        assert written[key] == pytest.approx(weight, abs=1e-7), key
    assert written[("salience__striatum_d1", 2, 2)] == pytest.approx(1.2)  # 1 + dopamine
    assert written[("salience__striatum_d2", 2, 2)] == pytest.approx(0.8)  # 1 - dopamine


def test_a_lesion_at_export_gives_the_lesioned_weights_and_gains(tmp_path):
    circuit = basal_ganglia(6)
    path = to_neuroml(circuit, tmp_path / "pd.nml", lesion="stn=0.5+gpe->stn+dopamine=0.05")
    doc, components = read_back(path)
    gains = {n: components[f"{n}__{end}"][1]["lesionGain"] for n in circuit.populations
             for end in ("synapse", "output")}  # fmt: skip
    assert gains == {"striatum_d1": 1.0, "striatum_d2": 1.0, "stn": 0.5, "gpe": 1.0, "gpi": 1.0}
    written = file_weights(doc)
    projections = {p.id for p in doc.networks[0].continuous_projections}
    assert "gpe__stn" not in projections and "stn__gpi" in projections  # cut: no connection
    expected = expected_weights(circuit, dopamine=0.05, gains={"gpe->stn": 0.0})
    assert written.keys() == expected.keys()
    for key, weight in expected.items():
        assert written[key] == pytest.approx(weight, abs=1e-7), key
    assert written[("salience__striatum_d1", 0, 0)] == pytest.approx(1.05)

    partial = to_neuroml(circuit, tmp_path / "half.nml", lesion="gpe->stn=0.25+salience=0.5")
    written = file_weights(read_back(partial)[0])
    assert {written[("gpe__stn", i, i)] for i in range(6)} == {-0.25}
    assert written[("salience__stn", 3, 3)] == pytest.approx(0.5)  # the input's lesion gain
    assert written[("salience__striatum_d1", 3, 3)] == pytest.approx(0.6)  # 1.2 x 0.5


@pytest.mark.parametrize(
    ("lesion", "words"),
    [
        ("stn@1:2", ["'stn@1:2'", "time window", "'stn'"]),
        ("gpe->stn=0.5@100:200steps", ["time window", "'gpe->stn=0.5'"]),
    ],
)
def test_a_windowed_lesion_is_refused_before_writing(tmp_path, lesion, words):
    with pytest.raises(NeuroMLError) as error:
        to_neuroml(basal_ganglia(6), tmp_path / "bg.nml", lesion=lesion)
    for word in words:
        assert word in str(error.value)
    assert list(tmp_path.iterdir()) == []


def test_what_lems_here_cannot_express_is_refused_with_the_population(tmp_path):
    spiking = with_population(basal_ganglia(6), "stn", LIF(6))
    with pytest.raises(NeuroMLError, match=r"population 'stn' is a spiking LIF population"):
        to_neuroml(spiking, tmp_path / "bg.nml")
    noisy = with_population(basal_ganglia(6), "gpe", LeakyIntegrator(6, noise=0.1))
    with pytest.raises(NeuroMLError, match=r"population 'gpe' has input noise \(noise=0.1\)"):
        to_neuroml(noisy, tmp_path / "bg.nml")
    per_unit = with_population(basal_ganglia(6), "gpi", LeakyIntegrator(6, tau=np.full(6, 0.04)))
    with pytest.raises(NeuroMLError, match=r"population 'gpi' has one tau per unit"):
        to_neuroml(per_unit, tmp_path / "bg.nml")
    with pytest.raises(NeuroMLError, match=r"bg.xml' has extension '.xml'.*'.nml'"):
        to_neuroml(basal_ganglia(6), tmp_path / "bg.xml")
    with pytest.raises(LesionError, match="did you mean 'stn'"):
        to_neuroml(basal_ganglia(6), tmp_path / "bg.nml", lesion="stm")
    assert list(tmp_path.iterdir()) == []


def test_pylems_runs_the_exported_gpr_circuit_to_neurorats_gpi(tmp_path):
    """The independent check. pylems integrates the exported ODEs by forward Euler at
    dt = 1 ms; neurorat's default (exact zero-order hold) reaches the same phase-end values, so
    they must agree to 1e-3; against neurorat's own Euler update the whole run of every
    nucleus must agree to float32 precision (the files hold exactly neurorat's model)."""
    lems = write_lems_selection_experiment(basal_ganglia(6), tmp_path, dt=0.001)
    assert sorted(p.name for p in tmp_path.iterdir()) == [
        "LEMS_selection.pylems.xml", "LEMS_selection.xml", "circuit.lems.xml", "circuit.nml"
    ]  # fmt: skip
    out = run_lems(pylems_path(lems))
    assert out["t"][0] == 0 and len(out["t"]) == 5001  # t = 0, 1 ms, ..., 5 s
    ends = [1000, 2000, 3000, 4000, 5000]  # samples at t = 1 s ... 5 s (the phase ends)
    reference = standard_experiment("gpr2001")
    np.testing.assert_allclose(
        out["gpi"][ends], reference.gpi.values[[e - 1 for e in ends]], atol=1e-3
    )
    rest = out["gpi"][1000, 0]
    assert out["gpi"][2000, 0] < rest and out["gpi"][3000, 1] < out["gpi"][3000, 0]
    euler = standard_experiment(circuit=basal_ganglia(6, method="euler"))
    doc, _ = read_back(tmp_path / "circuit.nml")
    np.testing.assert_array_equal(pulse_samples(doc, "salience", 6, 5000, 0.001),
                                  euler.salience.values)  # fmt: skip
    for name in ("striatum_d1", "striatum_d2", "stn", "gpe", "gpi"):
        np.testing.assert_allclose(out[name][1:], euler[name].values, atol=1e-5, err_msg=name)


def test_every_output_function_pattern_and_input_lesion_through_pylems(tmp_path, mixed_circuit):
    """A small circuit with Sigmoid, Rectified and Linear units, a matrix and an all_but_self
    projection, an input on from the first step and a lesioned input, run by pylems and by
    neurorat (Euler) step for step."""
    c = mixed_circuit
    drive = np.zeros((300, 3), np.float32)
    drive[:, 0] = 0.8  # on from step 0
    drive[100:200, 1] = 0.5
    bias = np.full((300, 3), 0.3, np.float32)
    lems = write_lems_simulation(c, tmp_path, {"drive": drive, "bias": bias}, 0.001,
                                 lesion="bias=0.5", name="mixed")  # fmt: skip
    out = run_lems(pylems_path(lems))
    ds = simulate(c, {"drive": drive, "bias": bias}, 0.001, lesion="bias=0.5")
    for name in ("sig", "rect", "lin", "ramp"):
        np.testing.assert_allclose(out[name][1:], ds[name].values, atol=1e-5, err_msg=name)
    doc, _ = read_back(tmp_path / "circuit.nml")
    np.testing.assert_array_equal(pulse_samples(doc, "drive", 3, 300, 0.001), drive)
    np.testing.assert_array_equal(pulse_samples(doc, "bias", 3, 300, 0.001), bias)
    weights = file_weights(doc)
    assert [weights[("bias__rect", i, i)] for i in range(3)] == [0.25, 0.5, 0.75]  # x 0.5
    assert np.ptp(out["ramp"]) > 0.1


def test_simulation_inputs_are_checked_before_writing(tmp_path):
    circuit = basal_ganglia(6)
    with pytest.raises(NeuroMLError, match="did you mean 'salience'"):
        write_lems_simulation(circuit, tmp_path, {"saliense": np.zeros((5, 6))}, 0.001)
    with pytest.raises(NeuroMLError, match=r"shape \(steps, 6\), got \(5, 4\)"):
        write_lems_simulation(circuit, tmp_path, {"salience": np.zeros((5, 4))}, 0.001)
    with pytest.raises(NeuroMLError, match="at least one input array.*'salience'"):
        write_lems_simulation(circuit, tmp_path, {}, 0.001)
    with pytest.raises(ValueError, match="dt must be a positive number"):
        write_lems_simulation(circuit, tmp_path, {"salience": np.zeros((5, 6))}, 0.0)
    with pytest.raises(NeuroMLError, match="time window"):
        write_lems_selection_experiment(circuit, tmp_path, lesion="stn@1:2")
    assert list(tmp_path.iterdir()) == []


def test_describe_exports_neuroml_and_refuses_what_it_cannot_hold(tmp_path):
    from click.testing import CliRunner

    from neurorat.cli import main

    out = tmp_path / "bg.nml"
    args = ["describe", "--circuit", "basal-ganglia", "--format", "neuroml", "--out", str(out)]
    result = CliRunner().invoke(main, [*args, "--lesion", "gpe->stn"])
    assert result.exit_code == 0, result.output
    assert out.exists() and out.with_suffix("").with_suffix(".lems.xml").exists()
    import re

    text = out.read_text()
    cut = re.search(r'continuousProjection id="gpe__stn".*?</continuousProjection>', text, re.S)
    kept = re.search(r'continuousProjection id="gpe__gpi".*?</continuousProjection>', text, re.S)
    assert kept and "continuousConnectionInstanceW" in kept.group(0)
    assert cut is None or "continuousConnectionInstanceW" not in cut.group(0)  # cut: none left
    refused = tmp_path / "windowed.nml"
    args[-1] = str(refused)
    result = CliRunner().invoke(main, [*args, "--lesion", "stn@1:2"])
    assert result.exit_code == 2 and "time window" in result.output
    assert "Circuit" not in result.output and not refused.exists()
    result = CliRunner().invoke(main, [*args[:-2], "--out", str(tmp_path / "x.png")])
    assert result.exit_code == 2 and ".nml" in result.output
