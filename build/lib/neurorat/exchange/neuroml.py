"""NeuroML 2 export of rate circuits, and a LEMS simulation of the five-phase experiment.

``to_neuroml(circuit, "bg.nml", lesion=None)`` writes two files (layout in
``docs/basal_ganglia.md``, "NeuroML export"):

* ``bg.nml``, a NeuroML 2 document (schema v2.3.1): one ``network`` with a ``populationList``
  per circuit input and population (one ``instance`` per unit) and one ``continuousProjection``
  per projection holding a ``continuousConnectionInstanceW`` for every nonzero entry of the
  projection's weight, its pattern expanded (``one_to_one``: unit i -> i; ``all_to_all``: every
  j -> i; ``all_but_self``: every j != i -> i; a matrix ``W``: ``W[i, j]`` for j -> i).
* ``bg.lems.xml``, the LEMS definitions the document's components need
  (:data:`COMPONENT_TYPES`): ``neuroratLeakyIntegrator`` (``tau da/dt = u - a`` with ``u`` the
  sum of its inputs, output ``y = lesionGain * f(a)``) with its output function as a child
  (``neuroratRamp``, ``neuroratSigmoid``, ``neuroratRectified``, ``neuroratLinear``),
  ``neuroratInput`` for circuit inputs, the two ends of a continuous connection (the
  postsynaptic ``neuroratRateSynapse`` adds ``weight * y_pre``), ``neuroratPulse`` for
  piecewise-constant external input, and one component per population and input.

What is written is the model at export: a modulated weight is written at the circuit
parameters in use (``weight * prod(1 + k * parameter)``, e.g. ``salience->striatum_d1`` times
``1 + dopamine``; defaults, or the levels a lesion sets such as ``dopamine=0.05``), a projection
lesion multiplies the weights (a cut projection has no connections), and a population or input
lesion is the ``lesionGain`` of its component, which scales its output and so everything it
projects to. What this static, deterministic form cannot hold is refused with
:class:`NeuroMLError` before anything is written: spiking (LIF) populations, input noise,
per-unit parameters, lesions with a time window. neurorat has no plasticity to export.

The document holds the ODEs, not neurorat's discretisation (``method="zoh"`` or ``"euler"``).
:func:`write_lems_selection_experiment` adds the standard five-phase salience schedule
(:func:`neurorat.experiments.selection.standard_schedule`) as ``neuroratPulse`` inputs and writes
a LEMS simulation that pylems (a LEMS simulator written by others; it integrates by forward
Euler) runs; :func:`run_lems` runs it and returns the recorded outputs. pylems cannot run
NeuroML's continuous projections itself (it has no per-connection coupling), so that file is a
flattened form of the written documents: they are read back (the network with libNeuroML, the
definitions with pylems), each component's LEMS dynamics is copied once per unit and each
connection becomes a term of its target's input sum. :func:`write_lems_simulation` does the same
for any circuit and input arrays.

The ComponentTypes are written so that pylems 0.6.9 runs them unchanged: no
``ConditionalDerivedVariable`` (pylems reads one a step late from other expressions and cannot
order one with a default case), no ``H()`` (undefined in pylems' generated code), and explicit
parentheses after a function call (pylems parses ``a - abs(b) + c`` as ``a - (abs(b) + c)``).
"""

from __future__ import annotations

import dataclasses
import re
import xml.etree.ElementTree as ET
from collections.abc import Mapping
from pathlib import Path

import numpy as np

from neurorat._atomic import atomic_path

DEFINITIONS_SUFFIX = ".lems.xml"
"""The definitions of ``bg.nml`` are written to ``bg.lems.xml`` (:func:`definitions_path`)."""

SILENT_SYNAPSE = "silent_rate_synapse"
RATE_SYNAPSE = "rate_synapse"
"""Ids of the pre- and postsynaptic components of every continuous connection."""

_LEMS_NS = "http://www.neuroml.org/lems/0.7.6"

COMPONENT_TYPES = """\
<Lems>
  <Dimension name="time" t="1"/>
  <Unit symbol="s" dimension="time" power="0"/>

  <ComponentType name="neuroratOutputFunction"
      description="Output function of a rate unit: y = f(a) of the activation a of its unit">
    <Requirement name="a" dimension="none"/>
    <Exposure name="y" dimension="none"/>
  </ComponentType>
  <ComponentType name="neuroratRamp" extends="neuroratOutputFunction"
      description="y = clip(slope (a - threshold), 0, 1) (neurorat.populations.Ramp), written
                   (|z| - |z - 1| + 1) / 2 with z = slope (a - threshold)">
    <Parameter name="threshold" dimension="none"/>
    <Parameter name="slope" dimension="none"/>
    <Dynamics>
      <DerivedVariable name="z" dimension="none" value="slope * (a - threshold)"/>
      <DerivedVariable name="y" dimension="none" exposure="y"
          value="((abs(z) - abs(z - 1)) + 1) / 2"/>
    </Dynamics>
  </ComponentType>
  <ComponentType name="neuroratSigmoid" extends="neuroratOutputFunction"
      description="y = 1 / (1 + exp(-gain (a - threshold))) (neurorat.populations.Sigmoid)">
    <Parameter name="gain" dimension="none"/>
    <Parameter name="threshold" dimension="none"/>
    <Dynamics>
      <DerivedVariable name="y" dimension="none" exposure="y"
          value="1 / (1 + exp(0 - gain * (a - threshold)))"/>
    </Dynamics>
  </ComponentType>
  <ComponentType name="neuroratRectified" extends="neuroratOutputFunction"
      description="y = gain max(0, a - threshold) (neurorat.populations.Rectified), written
                   gain (z + |z|) / 2 with z = a - threshold">
    <Parameter name="threshold" dimension="none"/>
    <Parameter name="gain" dimension="none"/>
    <Dynamics>
      <DerivedVariable name="z" dimension="none" value="a - threshold"/>
      <DerivedVariable name="y" dimension="none" exposure="y" value="gain * (z + abs(z)) / 2"/>
    </Dynamics>
  </ComponentType>
  <ComponentType name="neuroratLinear" extends="neuroratOutputFunction"
      description="y = gain a (neurorat.populations.Linear)">
    <Parameter name="gain" dimension="none"/>
    <Dynamics>
      <DerivedVariable name="y" dimension="none" exposure="y" value="gain * a"/>
    </Dynamics>
  </ComponentType>

  <ComponentType name="neuroratRateCurrent"
      description="Anything that adds a dimensionless input i to the unit it is attached to">
    <Exposure name="i" dimension="none"/>
  </ComponentType>
  <ComponentType name="neuroratSilentRateSynapse" extends="neuroratRateCurrent"
      description="Presynaptic end of a continuous connection: adds nothing to its unit (i = 0)">
    <Dynamics>
      <DerivedVariable name="i" dimension="none" exposure="i" value="0"/>
    </Dynamics>
  </ComponentType>
  <ComponentType name="neuroratRateSynapse" extends="neuroratRateCurrent"
      description="Postsynaptic end of a continuous connection: i = weight * ypeer, ypeer
                   the output y of the presynaptic unit (which the connection provides)">
    <Property name="weight" dimension="none" defaultValue="1"/>
    <Requirement name="ypeer" dimension="none"/>
    <Dynamics>
      <DerivedVariable name="i" dimension="none" exposure="i" value="weight * ypeer"/>
    </Dynamics>
  </ComponentType>
  <ComponentType name="neuroratPulse" extends="neuroratRateCurrent"
      description="Piecewise-constant input: i = amplitude for delay &lt; t &lt;= delay +
                   duration, else 0; c = ceil((t - delay) / duration) is 1 in the pulse, so
                   i = amplitude max(0, 1 - |c - 1|)">
    <Parameter name="delay" dimension="time"/>
    <Parameter name="duration" dimension="time"/>
    <Parameter name="amplitude" dimension="none"/>
    <Dynamics>
      <DerivedVariable name="c" dimension="none" value="ceil((t - delay) / duration)"/>
      <DerivedVariable name="i" dimension="none" exposure="i"
          value="amplitude * ((1 - abs(c - 1)) + abs(1 - abs(c - 1))) / 2"/>
    </Dynamics>
  </ComponentType>

  <ComponentType name="neuroratLeakyIntegrator"
      description="Leaky-integrator rate unit (neurorat.populations.LeakyIntegrator):
                   tau da/dt = u - a with u the sum of its inputs; output y = lesionGain f(a),
                   f its output function">
    <Parameter name="tau" dimension="time"/>
    <Parameter name="initial" dimension="none"/>
    <Parameter name="lesionGain" dimension="none"/>
    <Child name="output" type="neuroratOutputFunction"/>
    <Attachments name="inputs" type="neuroratRateCurrent"/>
    <Exposure name="a" dimension="none"/>
    <Exposure name="u" dimension="none"/>
    <Exposure name="y" dimension="none"/>
    <Dynamics>
      <StateVariable name="a" dimension="none" exposure="a"/>
      <DerivedVariable name="u" dimension="none" exposure="u" select="inputs[*]/i"
          reduce="add"/>
      <DerivedVariable name="f" dimension="none" select="output/y"/>
      <DerivedVariable name="y" dimension="none" exposure="y" value="lesionGain * f"/>
      <TimeDerivative variable="a" value="(u - a) / tau"/>
      <OnStart>
        <StateAssignment variable="a" value="initial"/>
      </OnStart>
    </Dynamics>
  </ComponentType>
  <ComponentType name="neuroratInput"
      description="A circuit input unit: y = lesionGain x with x the sum of its inputs (e.g.
                   neuroratPulse components attached by explicitInput; 0 without any)">
    <Parameter name="lesionGain" dimension="none"/>
    <Attachments name="inputs" type="neuroratRateCurrent"/>
    <Exposure name="y" dimension="none"/>
    <Dynamics>
      <DerivedVariable name="x" dimension="none" select="inputs[*]/i" reduce="add"/>
      <DerivedVariable name="y" dimension="none" exposure="y" value="lesionGain * x"/>
    </Dynamics>
  </ComponentType>
</Lems>
"""
"""The LEMS ComponentTypes of every export (the head of the definitions file)."""

_SIMULATION_TYPES = """\
<Lems>
  <ComponentType name="Simulation">
    <Parameter name="length" dimension="time"/>
    <Parameter name="step" dimension="time"/>
    <ComponentReference name="target" type="Component"/>
    <Children name="outputs" type="OutputFile"/>
    <Dynamics>
      <StateVariable name="t" dimension="time"/>
    </Dynamics>
    <Simulation>
      <Run component="target" variable="t" increment="step" total="length"/>
    </Simulation>
  </ComponentType>
  <ComponentType name="OutputFile">
    <Text name="path"/>
    <Text name="fileName"/>
    <Children name="columns" type="OutputColumn"/>
    <Simulation>
      <DataWriter path="path" fileName="fileName"/>
    </Simulation>
  </ComponentType>
  <ComponentType name="OutputColumn">
    <Path name="quantity"/>
    <Simulation>
      <Record quantity="quantity"/>
    </Simulation>
  </ComponentType>
</Lems>
"""

_OUTPUTS = {
    "Ramp": ("neuroratRamp", ("threshold", "slope")),
    "Sigmoid": ("neuroratSigmoid", ("gain", "threshold")),
    "Rectified": ("neuroratRectified", ("threshold", "gain")),
    "Linear": ("neuroratLinear", ("gain",)),
}
"""neurorat output function class -> (its ComponentType, its parameters)."""

_ID = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")


class NeuroMLError(ValueError):
    """The circuit (or the lesion applied at export) cannot be expressed in the NeuroML/LEMS
    form written here; the message names the part and the reason."""


def definitions_path(path) -> Path:
    """The LEMS definitions file written next to the NeuroML document ``path``
    (``bg.nml`` -> ``bg.lems.xml``)."""
    path = Path(path)
    return path.with_name(path.stem + DEFINITIONS_SUFFIX)


def to_neuroml(circuit, path, *, lesion=None) -> Path:
    """Write ``circuit`` (with ``lesion`` applied) as the NeuroML 2 document ``path`` (``.nml``)
    and its LEMS definitions :func:`definitions_path` (``.lems.xml``); returns ``path``.

    ``lesion`` is a :class:`~neurorat.Lesion` or its string form (``"stn=0.5+gpe->stn"``,
    ``"dopamine=0.05"``); it must hold for the whole run (no time window). Raises
    :class:`NeuroMLError` (or the circuit's :class:`~neurorat.lesion.LesionError` for a
    malformed or unknown lesion) before writing anything. See the module docstring for what the
    files hold.
    """
    path = _nml_path(path)
    _write(_export(circuit, lesion), path)
    return path


def write_lems_simulation(
    circuit, folder, inputs: Mapping, dt: float, *, lesion=None, name: str = "simulation"
) -> Path:
    """Write ``circuit`` driven by ``inputs`` into ``folder`` and return the LEMS simulation
    file to run (with :func:`run_lems`, or the ``pylems`` command from ``folder``).

    ``inputs`` maps circuit input names to arrays ``(steps, size)``, sample ``k`` being the
    input over step ``k`` (from ``k dt`` to ``(k + 1) dt``), as for :func:`neurorat.simulate`;
    inputs not given are zero. Writes ``circuit.nml`` and ``circuit.lems.xml`` (as
    :func:`to_neuroml`, plus one ``neuroratPulse`` per run of constant nonzero input of a
    unit, attached by ``explicitInput``) and ``LEMS_<name>.xml``: the flattened form of those
    two files (module docstring) with a ``Simulation`` of time step ``dt`` over the inputs'
    steps, recording every unit's output ``y`` (columns ``<population>_<unit>``, written to
    ``<name>.dat`` by the ``pylems`` command). Pulses start and end half a step off the time
    grid, so a simulator that sums ``dt`` in floating point switches on the intended step. A
    population's sample at ``t`` is its output after ``t / dt`` steps (the sample neurorat labels
    ``t``); an input's sample at ``t`` is its value over the step from ``t`` (neurorat labels it by
    the step's end, ``t + dt``)."""
    from neurorat._names import unknown_name_message
    from neurorat.circuits.compiler import check_dt

    dt = check_dt(dt)
    if not isinstance(name, str) or not _ID.match(name):
        raise NeuroMLError(f"name must be letters, digits and '_', got {name!r}")
    arrays, steps = {}, set()
    for key, value in inputs.items():
        if key not in circuit.inputs:
            raise NeuroMLError(unknown_name_message("input", key, circuit.inputs))
        array = np.asarray(value, np.float32)
        size = circuit.inputs[key].size
        if array.ndim != 2 or array.shape[1] != size:
            raise NeuroMLError(f"input {key!r} must have shape (steps, {size}), got {array.shape}")
        if not np.all(np.isfinite(array)):
            raise NeuroMLError(f"input {key!r} is not finite")
        arrays[key] = array
        steps.add(array.shape[0])
    if not arrays:
        raise NeuroMLError(
            "give at least one input array (its length is the number of steps); valid inputs: "
            + ", ".join(repr(k) for k in circuit.inputs)
        )
    if len(steps) != 1 or 0 in steps:
        raise NeuroMLError(
            f"inputs must all have the same number of steps (at least 1), got {sorted(steps)}"
        )
    folder = Path(folder)
    if folder.exists() and not folder.is_dir():
        raise NeuroMLError(f"{folder} is a file; expected a folder to write the simulation into")
    spec = _export(circuit, lesion)
    for key, array in arrays.items():
        spec.pulses += _pulses(array, dt, spec.ids[key], len(spec.pulses))
    nml = folder / "circuit.nml"
    _write(spec, nml)
    lems = folder / f"LEMS_{name}.xml"
    text = _flat_simulation(nml, dt, steps.pop(), f"{name}.dat")
    with atomic_path(lems) as tmp:
        tmp.write_text(text)
    return lems


def write_lems_selection_experiment(
    circuit, folder, *, lesion=None, dt: float = 0.001, phase_duration: float | None = None
) -> Path:
    """Write the standard five-phase selection experiment
    (:func:`~neurorat.experiments.selection.standard_experiment`: the salience schedule of
    :func:`~neurorat.experiments.selection.standard_schedule`, 1 s phases by default) for
    ``circuit`` (a basal ganglia with input ``salience``) into ``folder`` with
    :func:`write_lems_simulation`; returns ``folder/LEMS_selection.xml``."""
    from neurorat.experiments.selection import PHASE_DURATION, standard_schedule

    if "salience" not in circuit.inputs:
        from neurorat._names import unknown_name_message

        raise NeuroMLError(
            "the selection experiment drives the input 'salience'; "
            + unknown_name_message("input", "salience", circuit.inputs)
        )
    duration = PHASE_DURATION if phase_duration is None else phase_duration
    salience, _ = standard_schedule(circuit.inputs["salience"].size, dt, duration)
    return write_lems_simulation(
        circuit, folder, {"salience": salience}, dt, lesion=lesion, name="selection"
    )


def run_lems(path) -> dict[str, np.ndarray]:
    """Run the LEMS simulation file ``path`` in pylems (no files written) and return what it
    records: ``"t"`` (seconds) and, for columns named ``<population>_<unit>``, one
    ``(time, unit)`` array per population (other columns under their own name)."""
    _require_pylems()
    from lems.model.model import Model
    from lems.sim.build import SimulationBuilder

    model = Model()
    model.import_from_file(str(path))
    simulation = SimulationBuilder(model.resolve()).build()
    simulation.run()
    names = {
        element.get("quantity"): element.get("id")
        for element in ET.parse(path).iter()
        if element.tag.rpartition("}")[2] == "OutputColumn"
    }
    columns: dict[str, list] = {}
    pending = list(simulation.runnables.values())
    while pending:
        runnable = pending.pop(0)
        pending.extend(runnable.children.values())
        pending.extend(runnable.array)
        for recording in runnable.recorded_variables:
            name = names.get(recording.full_path, recording.full_path)
            columns.setdefault(name, recording.values)
    if not columns:
        raise NeuroMLError(f"{path} records nothing")
    first = next(iter(columns.values()))
    out = {"t": np.array([t for t, _ in first])}
    groups: dict[str, dict[int, np.ndarray]] = {}
    for name, values in columns.items():
        series = np.array([v for _, v in values], dtype=float)
        base, _, index = name.rpartition("_")
        if base and index.isdigit():
            groups.setdefault(base, {})[int(index)] = series
        else:
            out[name] = series
    for base, units in groups.items():
        out[base] = np.stack([units[i] for i in sorted(units)], axis=1)
    return out


# ------------------------------------------------------------------------------ export


@dataclasses.dataclass
class _Export:
    """Everything the two files hold, checked and computed before anything is written."""

    name: str
    notes: str
    ids: dict  # input or population name -> NeuroML id
    units: list  # (id, name, size, area, dim, component element)
    projections: list  # (id, name, pre id, post id, [(pre unit, post unit, weight text)])
    pulses: list = dataclasses.field(default_factory=list)  # (id, target id, unit, attrs)


def _export(circuit, lesion) -> _Export:
    from neurorat import __version__
    from neurorat.circuits import as_description, resolve_lesion

    circuit = as_description(circuit)
    resolved = resolve_lesion(lesion, circuit)  # checks every name (LesionError, nearest name)
    parsed = resolved.lesion
    for term in parsed.terms:
        if term.has_window:
            whole_run = dataclasses.replace(term, start=None, stop=None, unit="s")
            raise NeuroMLError(
                f"lesion term {str(term)!r} has a time window: a NeuroML export is one static "
                f"model, so it holds only lesions that last the whole run (e.g. {str(whole_run)!r})"
            )
    for p in circuit.projection_specs:
        if p.plastic or p.transfer != "linear":
            what = "is plastic" if p.plastic else f"reads its source by {p.transfer}"
            raise NeuroMLError(
                f"projection {p.name!r} {what}: the NeuroML export writes fixed, linear "
                "(continuous) projections only"
            )
    lesioned = resolved.gains()
    gains = {name: np.float32(lesioned.get(name, 1.0)) for name in circuit.lesion_targets}
    values = resolved.parameter_values()
    ids = _ids(circuit)

    units = []
    for name, spec in circuit.inputs.items():
        component = ET.Element("neuroratInput", id=f"{ids[name]}__unit")
        component.set("lesionGain", _number(gains[name]))
        units.append((ids[name], name, spec.size, None, spec.dim, component))
    for name, spec in circuit.populations.items():
        component = _population_component(name, ids[name], circuit.population(name), gains[name])
        units.append((ids[name], name, spec.n, spec.area, spec.dim, component))

    sizes = {name: size for _, name, size, *_ in units}
    projections, lines = [], []
    for name, p in circuit.projections.items():
        weight = np.asarray(circuit.weight(name), np.float32) * np.float32(gains[name])
        factor = np.float32(1.0)
        for parameter, k in p.modulation:
            factor = factor * (np.float32(1.0) + np.float32(k) * np.float32(values[parameter]))
        weight = weight * factor
        entries = _expand(p.pattern, weight, sizes[p.source], sizes[p.target])
        pid = _projection_id(name)
        modulation = "".join(
            f" x (1 {'-' if k < 0 else '+'} {abs(k):g} {m})" for m, k in p.modulation
        )
        lesioned = "" if gains[name] == 1 else f" x lesion gain {_number(gains[name])}"
        lines.append(
            f"  {pid}: {name} ({p.pattern}{modulation}{lesioned}), {len(entries)} connections"
        )
        if entries:
            projections.append((pid, name, ids[p.source], ids[p.target], entries))
    if len({pid for pid, *_ in projections} | set(ids.values())) != len(projections) + len(ids):
        raise NeuroMLError(
            "projection ids collide with population ids after replacing characters NeuroML "
            "ids do not allow; rename the circuit's populations or projections"
        )
    parameters = ", ".join(f"{k}={v:g}" for k, v in values.items()) or "none"
    notes = "\n".join(
        [
            f"Circuit {circuit.name!r} exported by neurorat {__version__} "
            "(neurorat.exchange.neuroml.to_neuroml).",
            f"Lesion applied at export: {parsed}. Circuit parameters: {parameters}; modulated "
            "weights are written at these values (weight x (1 + k parameter)).",
            "Components and their LEMS ComponentTypes are in the definitions file "
            f"<name>{DEFINITIONS_SUFFIX} next to this file.",
            "Projections (id: neurorat name (pattern), connections written):",
            *lines,
        ]
    )
    return _Export(circuit.name, notes, ids, units, projections)


def _population_component(name, nid, pop, gain) -> ET.Element:
    """The ``neuroratLeakyIntegrator`` element of population ``name``, or NeuroMLError."""
    kind = type(pop).__name__
    if getattr(pop, "spiking", False):
        raise NeuroMLError(
            f"population {name!r} is a spiking {kind} population: the NeuroML export writes "
            "rate units joined by continuous (graded) projections, which cannot carry spikes; "
            "swap in a LeakyIntegrator (circuit.with_population) to export the circuit"
        )
    if kind != "LeakyIntegrator":
        raise NeuroMLError(
            f"population {name!r} is a {kind}; the NeuroML export knows LeakyIntegrator "
            "populations only"
        )
    if np.any(np.asarray(pop.noise) != 0):
        raise NeuroMLError(
            f"population {name!r} has input noise (noise={_number_or_array(pop.noise)}): the "
            "exported LEMS model is deterministic (LEMS has no Gaussian noise); build the "
            "population with noise=0 to export it"
        )
    function = pop.output_function
    fkind = type(function).__name__
    if fkind not in _OUTPUTS:
        raise NeuroMLError(
            f"population {name!r} has output function {fkind}; the NeuroML export knows "
            + ", ".join(_OUTPUTS)
        )
    component = ET.Element("neuroratLeakyIntegrator", id=f"{nid}__unit")
    component.set("tau", _number(_scalar(name, "tau", pop.tau)) + "s")
    component.set("initial", _number(_scalar(name, "initial", pop.initial)))
    component.set("lesionGain", _number(gain))
    ctype, fields = _OUTPUTS[fkind]
    output = ET.SubElement(component, ctype, id=f"{nid}__output")
    for field in fields:
        output.set(field, _number(_scalar(name, f"{fkind} {field}", getattr(function, field))))
    return component


def _expand(pattern, weight, n_pre, n_post) -> list[tuple[int, int, str]]:
    """One ``(pre unit, post unit, weight)`` per nonzero entry of the expanded weight matrix."""
    if pattern == "matrix":
        matrix = np.asarray(weight, np.float32)
    else:
        per_target = np.broadcast_to(np.asarray(weight, np.float32), (n_post,))
        if pattern == "one_to_one":
            matrix = np.diag(per_target)
        else:
            matrix = np.repeat(per_target[:, None], n_pre, axis=1)
            if pattern == "all_but_self":
                np.fill_diagonal(matrix, 0.0)
    return [
        (j, i, _number(matrix[i, j]))
        for i in range(n_post)
        for j in range(n_pre)
        if matrix[i, j] != 0
    ]


def _ids(circuit) -> dict[str, str]:
    """NeuroML ids (``[A-Za-z_][A-Za-z0-9_]*``) for every input and population."""
    ids: dict[str, str] = {}
    for name in [*circuit.inputs, *circuit.populations]:
        nid = re.sub(r"\W", "_", name)
        if not _ID.match(nid):
            nid = "_" + nid
        if nid in ids.values():
            other = next(k for k, v in ids.items() if v == nid)
            raise NeuroMLError(
                f"{name!r} and {other!r} both become the NeuroML id {nid!r} (NeuroML ids allow "
                "letters, digits and '_'); rename one of them to export the circuit"
            )
        ids[name] = nid
    return ids


def _projection_id(name) -> str:
    """The NeuroML id of projection ``name`` (``"gpe->stn"`` -> ``"gpe__stn"``)."""
    if "->" in name:
        source, target = name.split("->", 1)
        return "__".join(re.sub(r"\W", "_", part) for part in (source, target))
    return re.sub(r"\W", "_", name)


def _pulses(array, dt, target, first=0) -> list:
    """One ``neuroratPulse`` per run of constant nonzero input of a unit (numbered from
    ``first``)."""
    pulses = []
    for unit in range(array.shape[1]):
        column = array[:, unit]
        start = 0
        for k in range(1, len(column) + 1):
            if k == len(column) or column[k] != column[start]:
                if column[start] != 0:
                    attrs = {
                        "delay": f"{(start - 0.5) * dt:.12g}s",
                        "duration": f"{(k - start) * dt:.12g}s",
                        "amplitude": _number(column[start]),
                    }
                    pulse_id = f"{target}_{unit}__pulse{first + len(pulses)}"
                    pulses.append((pulse_id, target, unit, attrs))
                start = k
    return pulses


def _write(spec: _Export, path: Path) -> None:
    neuroml, writers = _require_neuroml()
    doc = neuroml.NeuroMLDocument(id=_document_id(spec.name), notes=spec.notes)
    network = neuroml.Network(id="network", notes=f"The circuit {spec.name!r}")
    doc.networks.append(network)
    for nid, name, size, area, dim, component in spec.units:
        properties = [neuroml.Property(tag="neurorat_name", value=name)]
        properties.append(neuroml.Property(tag="unit_dim", value=dim))
        if area is not None:
            properties.append(neuroml.Property(tag="area", value=area))
        network.populations.append(
            neuroml.Population(
                id=nid,
                component=component.get("id"),
                size=size,
                type="populationList",
                properties=properties,
                instances=[
                    neuroml.Instance(id=i, location=neuroml.Location(x=i, y=0, z=0))
                    for i in range(size)
                ],
            )
        )
    unit_component = {nid: component.get("id") for nid, *_, component in spec.units}
    for pid, _, pre, post, entries in spec.projections:
        projection = neuroml.ContinuousProjection(
            id=pid, presynaptic_population=pre, postsynaptic_population=post
        )
        for k, (j, i, weight) in enumerate(entries):
            projection.continuous_connection_instance_ws.append(
                neuroml.ContinuousConnectionInstanceW(
                    id=k,
                    pre_cell=f"../{pre}/{j}/{unit_component[pre]}",
                    post_cell=f"../{post}/{i}/{unit_component[post]}",
                    pre_component=SILENT_SYNAPSE,
                    post_component=RATE_SYNAPSE,
                    weight=weight,
                )
            )
        network.continuous_projections.append(projection)
    for pulse_id, target, unit, _ in spec.pulses:
        network.explicit_inputs.append(
            neuroml.ExplicitInput(
                target=f"../{target}/{unit}/{unit_component[target]}",
                input=pulse_id,
                destination="inputs",
            )
        )

    root = ET.fromstring(COMPONENT_TYPES)
    root.set("xmlns", _LEMS_NS)
    for element in root.iter("ComponentType"):
        element.set("description", " ".join(element.get("description", "").split()))
    for *_, component in spec.units:
        root.append(component)
    ET.SubElement(root, "neuroratSilentRateSynapse", id=SILENT_SYNAPSE)
    ET.SubElement(root, "neuroratRateSynapse", id=RATE_SYNAPSE)
    for pulse_id, _, _, attrs in spec.pulses:
        ET.SubElement(root, "neuroratPulse", id=pulse_id, **attrs)
    ET.indent(root, space="  ")

    with atomic_path(definitions_path(path)) as tmp:
        ET.ElementTree(root).write(tmp, encoding="unicode", xml_declaration=True)
    with atomic_path(path) as tmp:
        writers.NeuroMLWriter.write(doc, str(tmp))


def _document_id(name) -> str:
    nid = re.sub(r"\W", "_", name).strip("_") or "circuit"
    return nid if _ID.match(nid) else "_" + nid


def _nml_path(path) -> Path:
    path = Path(path)
    if path.suffix.lower() != ".nml":
        raise NeuroMLError(
            f"{str(path)!r} has extension {path.suffix or '(none)'!r}; a NeuroML document is "
            "written to a '.nml' file (its LEMS definitions go next to it as '.lems.xml')"
        )
    if path.is_dir():
        raise NeuroMLError(f"{path} is a folder; expected a '.nml' file name")
    return path


def _scalar(population, field, value) -> float:
    array = np.asarray(value)
    if array.ndim != 0:
        raise NeuroMLError(
            f"population {population!r} has one {field} per unit (shape {array.shape}): the "
            "NeuroML export writes one component per population, so it needs a single value"
        )
    return value


def _number(value) -> str:
    """The shortest text that reads back as ``value`` at its own precision (float32 weights
    stay ``0.9``, not ``0.8999999761581421``)."""
    array = np.asarray(value)
    if array.dtype == np.float32:
        return str(float(np.format_float_positional(array[()], unique=True, trim="-")))
    return repr(float(array))


def _number_or_array(value) -> str:
    array = np.asarray(value)
    return _number(array) if array.ndim == 0 else str(array.tolist())


def _require_neuroml():
    try:
        import neuroml
        import neuroml.writers
    except ImportError:
        raise ImportError(
            "NeuroML export needs libNeuroML: pip install 'neurorat[exchange]' "
            "(or pip install libneuroml)"
        ) from None
    return neuroml, neuroml.writers


def _require_pylems():
    try:
        import lems  # noqa: F401
    except ImportError:
        raise ImportError(
            "running or flattening LEMS needs pylems: pip install 'neurorat[exchange]' "
            "(or pip install pylems)"
        ) from None


# ------------------------------------------------------------------------------ flattening


@dataclasses.dataclass
class _Flat:
    """One LEMS ComponentType holding a whole network, built component by component."""

    parameters: dict = dataclasses.field(default_factory=dict)  # name -> (value, dimension)
    states: list = dataclasses.field(default_factory=list)
    derived: dict = dataclasses.field(default_factory=dict)  # name -> expression
    rates: dict = dataclasses.field(default_factory=dict)  # state -> d/dt expression
    start: dict = dataclasses.field(default_factory=dict)  # state -> initial expression

    def declare(self, fat, prefix, requirements, properties=None) -> dict[str, str]:
        """Names of ``fat``'s (a pylems FatComponent) quantities in the flat type, its
        requirements taken from ``requirements`` (the host unit's names)."""
        table = dict(requirements)
        for p in fat.parameters:
            table[p.name] = self._parameter(prefix + p.name, p)
        for p in fat.properties:
            value = (properties or {}).get(p.name, p.default_value)
            table[p.name] = prefix + p.name
            self.parameters[prefix + p.name] = (_number(float(value)), "none")
        dynamics = fat.dynamics
        for s in dynamics.state_variables:
            table[s.name] = prefix + s.name
        for d in dynamics.derived_variables:
            table[d.name] = prefix + d.name
        for r in fat.requirements:
            if r.name not in requirements:
                raise NeuroMLError(f"nothing provides {r.name!r} required by {fat.id!r}")
        for child in fat.child_components:
            name = next(c.name for c in fat.children if c.type in child.types)
            table[name] = self.component(child, f"{prefix}{name}__", table)
        return table

    def define(self, fat, table, attached=()) -> dict[str, str]:
        """Add ``fat``'s dynamics under the names of ``table``; ``attached`` lists the tables
        of the components attached to it."""
        dynamics = fat.dynamics
        if dynamics.event_handlers and not all(
            type(h).__name__ == "OnStart" for h in dynamics.event_handlers
        ):
            raise NeuroMLError(f"{fat.id!r}: only OnStart event handlers can be flattened")
        if dynamics.regimes or dynamics.kinetic_schemes or dynamics.conditional_derived_variables:
            raise NeuroMLError(
                f"{fat.id!r}: regimes, kinetic schemes and conditional derived variables cannot "
                "be flattened (pylems reads a conditional derived variable one step late)"
            )
        for s in dynamics.state_variables:
            self.states.append(table[s.name])
        for d in dynamics.derived_variables:
            if d.value is not None:
                self.derived[table[d.name]] = _rename(d.value, table)
            elif d.reduce:
                match = re.fullmatch(r"\w+\[\*\]/(\w+)", d.select)
                if d.reduce != "add" or match is None:
                    raise NeuroMLError(f"{fat.id!r}: cannot flatten select {d.select!r}")
                terms = [t[match.group(1)] for t in attached]
                self.derived[table[d.name]] = " + ".join(terms) if terms else "0"
            else:  # a plain path: an alias of a child's quantity
                head, _, exposure = d.select.partition("/")
                source = table.get(head)
                if not isinstance(source, dict) or exposure not in source:
                    raise NeuroMLError(f"{fat.id!r}: cannot resolve select {d.select!r}")
                self.derived[table[d.name]] = source[exposure]
        for rate in dynamics.time_derivatives:
            self.rates[table[rate.variable]] = _rename(rate.value, table)
        for handler in dynamics.event_handlers:
            for action in handler.actions:
                self.start[table[action.variable]] = _rename(action.value, table)
        return table

    def component(self, fat, prefix, requirements, properties=None):
        """Declare and define a component that nothing is attached to."""
        return self.define(fat, self.declare(fat, prefix, requirements, properties))

    def _parameter(self, name, p) -> str:
        if p.dimension not in ("none", "time"):
            raise NeuroMLError(f"parameter {p.name!r} has dimension {p.dimension!r}")
        unit = "s" if p.dimension == "time" else ""
        self.parameters[name] = (_number(p.numeric_value) + unit, p.dimension)
        return name

    def ordered_derived(self) -> list[str]:
        """Derived variables in dependency order (pylems then orders them in linear time)."""
        done: list[str] = []
        seen: set[str] = set()

        def visit(name, stack=()):
            if name in seen:
                return
            if name in stack:
                raise NeuroMLError(f"derived variables depend on each other in a loop: {name}")
            for token in _TOKEN.findall(self.derived[name]):
                if token in self.derived:
                    visit(token, (*stack, name))
            seen.add(name)
            done.append(name)

        for name in self.derived:
            visit(name)
        return done


_TOKEN = re.compile(r"(?<![.\w])[A-Za-z_]\w*(?!\w|\s*\()")
"""A name in a LEMS expression (not a function name, not the inside of ``.lt.``, not a number
exponent)."""


def _rename(expression: str, table: Mapping[str, str]) -> str:
    def replace(match):
        name = match.group(0)
        if name == "t":
            return name
        target = table.get(name)
        if not isinstance(target, str):
            raise NeuroMLError(f"unknown name {name!r} in LEMS expression {expression!r}")
        return target

    return _TOKEN.sub(replace, expression)


def _flat_simulation(nml: Path, dt: float, steps: int, output_file: str) -> str:
    """The flattened LEMS simulation of the NeuroML document ``nml`` and its definitions."""
    _require_neuroml()
    _require_pylems()
    import neuroml.loaders
    from lems.model.model import Model

    doc = neuroml.loaders.read_neuroml2_file(str(nml))
    model = Model()
    model.import_from_file(str(definitions_path(nml)))
    fat = model.resolve().fat_components
    (network,) = doc.networks
    flat = _Flat()

    units, attached = {}, {}
    for pop in network.populations:
        for instance in pop.instances:
            key = (pop.id, int(instance.id))
            units[key] = flat.declare(fat[pop.component], f"{pop.id}__{instance.id}__", {})
            attached[key] = []

    def cell(path):  # "../stn/3/stn__unit" -> ("stn", 3)
        _, population, index, _ = path.split("/")
        return population, int(index)

    for projection in network.continuous_projections:
        for c in projection.continuous_connection_instance_ws:
            pre, post = cell(c.pre_cell), cell(c.post_cell)
            prefix = f"{projection.id}__{c.id}__"
            pre_end = flat.component(fat[c.pre_component], prefix + "pre__", units[pre])
            post_end = flat.component(
                fat[c.post_component],
                prefix + "post__",
                {**units[post], "ypeer": units[pre]["y"]},
                properties={"weight": c.weight},
            )
            attached[pre].append(pre_end)
            attached[post].append(post_end)
    for explicit in network.explicit_inputs:
        target = cell(explicit.target)
        prefix = f"{target[0]}__{target[1]}__{explicit.input}__"
        attached[target].append(flat.component(fat[explicit.input], prefix, units[target]))
    for pop in network.populations:
        for instance in pop.instances:
            key = (pop.id, int(instance.id))
            flat.define(fat[pop.component], units[key], attached[key])

    root = ET.fromstring(_SIMULATION_TYPES)
    root.insert(0, ET.Element("Target", component="simulation"))
    root.insert(1, ET.Element("Dimension", name="time", t="1"))
    root.insert(2, ET.Element("Unit", symbol="s", dimension="time", power="0"))
    ctype = ET.SubElement(
        root,
        "ComponentType",
        name="neuroratFlatNetwork",
        description=f"{nml.name} and {definitions_path(nml).name} flattened for pylems",
    )
    recorded = [(f"{pid}_{i}", units[(pid, i)]["y"]) for pid, i in units]
    for name, (_, dimension) in flat.parameters.items():
        ET.SubElement(ctype, "Parameter", name=name, dimension=dimension)
    for _, quantity in recorded:
        ET.SubElement(ctype, "Exposure", name=quantity, dimension="none")
    dynamics = ET.SubElement(ctype, "Dynamics")
    for name in flat.states:
        ET.SubElement(dynamics, "StateVariable", name=name, dimension="none")
    exposed = {quantity for _, quantity in recorded}
    for name in flat.ordered_derived():
        exposure = {"exposure": name} if name in exposed else {}
        ET.SubElement(
            dynamics,
            "DerivedVariable",
            name=name,
            dimension="none",
            value=flat.derived[name],
            **exposure,
        )
    for name, rate in flat.rates.items():
        ET.SubElement(dynamics, "TimeDerivative", variable=name, value=rate)
    if flat.start:
        on_start = ET.SubElement(dynamics, "OnStart")
        for name, value in flat.start.items():
            ET.SubElement(on_start, "StateAssignment", variable=name, value=value)
    values = {name: value for name, (value, _) in flat.parameters.items()}
    ET.SubElement(root, "neuroratFlatNetwork", id="network", **values)
    simulation = ET.SubElement(
        root,
        "Simulation",
        id="simulation",
        length=_number((steps + 0.5) * dt) + "s",
        step=_number(dt) + "s",
        target="network",
    )
    output = ET.SubElement(simulation, "OutputFile", id="outputs", path=".", fileName=output_file)
    for column, quantity in recorded:
        ET.SubElement(output, "OutputColumn", id=column, quantity=quantity)
    ET.indent(root, space="  ")
    return ET.tostring(root, encoding="unicode", xml_declaration=True) + "\n"
