"""NeuroML 2 export of rate circuits, and a LEMS simulation of the five-phase experiment.

``to_neuroml(circuit, "bg.nml", lesion=None)`` writes three files (layout in
``docs/basal_ganglia.md``, "NeuroML export"):

* ``bg.nml``, a NeuroML 2 document (schema v2.3.1) that ``pynml -validate`` passes with every
  test: every element it holds is one of NeuroML's core types except the ``ComponentType``
  definitions the schema allows in a document.

  - Every rate unit is a NeuroML ``iafCell`` whose membrane potential is the unit's activation
    ``a`` (1 V for 1): ``C dv/dt = gL (E - v) + iSyn`` with ``gL`` 1 S and ``C`` the unit's
    ``tau`` in F is ``tau da/dt = u - a`` with ``u`` the summed input (1 A for 1). ``E`` is the
    unit's initial activation (an ``iafCell`` starts at ``E``), and a unit whose initial value is
    not 0 gets a constant current ``-E`` (``<population>__offset``) that puts its rest back at
    0. Its threshold, :data:`THRESHOLD`, lies far above any activation: the cell never fires,
    so it is a leaky integrator.
  - One ``populationList`` per circuit population (one ``instance`` per unit).
  - One ``continuousProjection`` per projection between populations, holding a
    ``continuousConnectionInstanceW`` for every nonzero entry of the projection's weight, its
    pattern expanded (``one_to_one``: unit i -> i; ``all_to_all``: every j -> i;
    ``all_but_self``: every j != i -> i; a matrix ``W``: ``W[i, j]`` for j -> i). Its
    postsynaptic end is the source population's ``<source>__synapse`` (a
    ``neurorat<Function>Synapse``: ``i = weight lesionGain f(v_source)``, ``f`` the source's
    output function), its presynaptic end :data:`LATCHED_END` or :data:`LIVE_END` (below).
  - A circuit input unit is a NeuroML ``compoundInput`` ``<input>_<unit>`` (empty: no input;
    :func:`write_lems_simulation` fills it with ``pulseGenerator`` s), delivered by one
    ``inputList`` per projection from the input and input unit whose ``inputW`` weights are the
    projection's weights (times the input's lesion gain).
  - Every unit has its output read-out attached (``<population>__output``, a
    ``neurorat<Function>Output``: ``y = lesionGain f(a)``, adding no current), which is what the
    simulations record.
  - The ``ComponentType`` s ``neurorat<Function>Synapse`` and ``neurorat<Function>Output`` for
    ``Ramp``, ``Sigmoid``, ``Rectified`` and ``Linear`` (:data:`OUTPUT_FUNCTIONS`) and
    ``neuroratLiveEnd``.

* ``bg.lems.xml``, a LEMS file with the components of those new types (the synapse and the
  read-out of each population, with the population's output-function parameters and lesion
  gain, and :data:`LIVE_END`): a NeuroML document can define a ``ComponentType`` but not hold a
  component of it (the schema knows only its core elements), so these live in LEMS, as the
  NeuroML documentation prescribes for extensions.
* ``LEMS_bg.xml``, a jNeuroML ``Simulation`` of ``duration`` seconds at ``dt`` that records every
  unit's output ``y`` (``pynml LEMS_bg.xml -nogui`` runs it as it is).

**Every unit reads every other unit's activation of the start of the step**, as neurorat's
forward-Euler step does. jLEMS (jNeuroML's simulator) advances the network one component at a
time, in the order of the document: population after population, unit after unit, and for each
unit first what is attached to it (synapses, inputs, read-out), then the unit's own update,
which is then visible to every component advanced later in the step. A continuous connection
reads its source through its presynaptic end, ``peer/v``. NeuroML's ``silentSynapse``
(:data:`LATCHED_END`) requires ``v`` from its unit, so it holds a copy taken when its unit is
advanced, before the unit's update: the value of the start of the step for every target
advanced after the source. ``neuroratLiveEnd`` (:data:`LIVE_END`) holds no copy, so jLEMS looks
``v`` up in its unit itself: the value of the start of the step for every target advanced
before the source (or the source itself). The export writes the first when the source unit
comes before the target unit in the document and the second otherwise.

What is written is the model at export: a modulated weight is written at the circuit
parameters in use (``weight * prod(1 + k * parameter)``, e.g. ``salience->striatum_d1`` times
``1 + dopamine``; defaults, or the levels a lesion sets such as ``dopamine=0.05``), a projection
lesion multiplies the weights (a cut projection has no connections), a population lesion is the
``lesionGain`` of its synapse and read-out (it scales the unit's output, so everything it
projects to) and an input lesion scales the input's weights. What this static, deterministic
form cannot hold is refused with :class:`NeuroMLError` before anything is written: spiking (LIF)
populations, input noise, per-unit parameters, lesions with a time window. neurorat has no
plasticity to export.

The document holds the ODEs, not neurorat's discretisation (``method="zoh"`` or ``"euler"``).
:func:`write_lems_selection_experiment` adds the standard five-phase salience schedule
(:func:`neurorat.experiments.selection.experiment.standard_schedule`) as ``pulseGenerator``
inputs and writes the jNeuroML simulation and a flattened one for pylems (a LEMS simulator
written by others, forward Euler; it cannot run NeuroML's networks: :mod:`neurorat.exchange.
neuroml_flat`); :func:`run_jneuroml` and :func:`run_lems` run them and return the recorded
outputs. :func:`write_lems_simulation` does the same for any circuit and input arrays.

The ComponentTypes are written so that pylems 0.6.9 could run them unchanged: no
``ConditionalDerivedVariable``, no ``H()`` (undefined in pylems' generated code), and explicit
parentheses after a function call (pylems parses ``a - abs(b) + c`` as ``a - (abs(b) + c)``).
"""

from __future__ import annotations

import dataclasses
import re
import xml.etree.ElementTree as ET
from collections.abc import Mapping
from pathlib import Path

import numpy as np

from neurorat._core.atomic import atomic_path
from neurorat.errors import NeuroMLError
from neurorat.exchange.neuroml_conventions import (
    DEFINITIONS_SUFFIX,
    LIVE_END,
    THRESHOLD,
    definitions_path,
)
from neurorat.exchange.neuroml_conventions import require_neuroml as _require_neuroml
from neurorat.exchange.neuroml_conventions import require_pylems as _require_pylems

LATCHED_END = "latched_end"
"""The presynaptic end of a connection from a unit that comes before its target: NeuroML's
``silentSynapse`` (it adds no current and holds a copy of its unit's ``v`` taken before the
unit's update)."""


_LEMS_NS = "http://www.neuroml.org/lems/0.7.6"

OUTPUT_FUNCTIONS = {
    "Ramp": (
        ("threshold", "slope"),
        (("z", "slope * (x - threshold)"),),
        "((abs(z) - abs(z - 1)) + 1) / 2",
        "clip(slope (x - threshold), 0, 1) (neurorat.populations.Ramp), written "
        "(|z| - |z - 1| + 1) / 2 with z = slope (x - threshold)",
    ),
    "Sigmoid": (
        ("gain", "threshold"),
        (),
        "1 / (1 + exp(0 - gain * (x - threshold)))",
        "1 / (1 + exp(-gain (x - threshold))) (neurorat.populations.Sigmoid)",
    ),
    "Rectified": (
        ("threshold", "gain"),
        (("z", "x - threshold"),),
        "gain * (z + abs(z)) / 2",
        "gain max(0, x - threshold) (neurorat.populations.Rectified), written gain (z + |z|) / 2 "
        "with z = x - threshold",
    ),
    "Linear": (("gain",), (), "gain * x", "gain x (neurorat.populations.Linear)"),
}
"""neurorat output function class -> (its parameters, intermediate LEMS derived variables, the
LEMS expression of ``f(x)``, its description)."""

NEUROML_CORE_TYPES = (
    "NeuroMLCoreDimensions.xml",
    "Cells.xml",
    "Synapses.xml",
    "Networks.xml",
    "Inputs.xml",
    "Simulation.xml",
)
"""NeuroML's core LEMS files a jNeuroML simulation includes (jNeuroML finds them in its jar):
the dimensions and units, and the cell, synapse, network, input and Simulation types."""

_ID = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")


def synapse_type(function: str) -> str:
    """The ComponentType of the postsynaptic end of connections from units with output
    ``function`` (``"Ramp"`` -> ``"neuroratRampSynapse"``)."""
    return f"neurorat{function}Synapse"


def output_type(function: str) -> str:
    """The ComponentType of the read-out of units with output ``function``
    (``"Ramp"`` -> ``"neuroratRampOutput"``)."""
    return f"neurorat{function}Output"


def simulation_path(path) -> Path:
    """The jNeuroML simulation file written next to the NeuroML document ``path``
    (``bg.nml`` -> ``LEMS_bg.xml``)."""
    path = Path(path)
    return path.with_name(f"LEMS_{path.stem}.xml")


def pylems_path(lems) -> Path:
    """The flattened simulation for pylems written next to a jNeuroML simulation file
    (``LEMS_selection.xml`` -> ``LEMS_selection.pylems.xml``)."""
    lems = Path(lems)
    return lems.with_name(lems.stem + ".pylems.xml")


def to_neuroml(circuit, path, *, lesion=None, duration: float = 1.0, dt: float = 0.001) -> Path:
    """Write ``circuit`` (with ``lesion`` applied) as the NeuroML 2 document ``path`` (``.nml``),
    the LEMS file of its new types' components :func:`definitions_path` (``.lems.xml``) and a
    jNeuroML simulation :func:`simulation_path` (``LEMS_<name>.xml``: ``duration`` seconds at time
    step ``dt`` without external input, every unit's output ``y`` written to ``<name>.dat``,
    which ``pynml LEMS_<name>.xml -nogui`` runs as it is); returns ``path``.

    ``lesion`` is a :class:`~neurorat.Lesion` or its string form (``"stn=0.5+gpe->stn"``,
    ``"dopamine=0.05"``); it must hold for the whole run (no time window). Raises
    :class:`NeuroMLError` (or the circuit's :class:`~neurorat.lesion.LesionError` for a
    malformed or unknown lesion) before writing anything. See the module docstring for what the
    files hold.
    """
    from neurorat.circuits.compiler import check_dt

    path = _nml_path(path)
    dt = check_dt(dt)
    steps = _steps(duration, dt)
    spec = _export(circuit, lesion)
    _write(spec, path)
    with atomic_path(simulation_path(path)) as tmp:
        tmp.write_text(_native_simulation(path, spec, dt, steps, f"{path.stem}.dat"))
    return path


def _steps(duration, dt) -> int:
    try:
        duration = float(duration)
    except (TypeError, ValueError):
        raise NeuroMLError(f"duration must be a number of seconds, got {duration!r}") from None
    if not (np.isfinite(duration) and duration > 0):
        raise NeuroMLError(f"duration must be a positive number of seconds, got {duration!r}")
    steps = int(round(duration / dt))
    if steps < 1:
        raise NeuroMLError(f"duration {duration:g} s is shorter than one step of {dt:g} s")
    return steps


def write_lems_simulation(
    circuit, folder, inputs: Mapping, dt: float, *, lesion=None, name: str = "simulation"
) -> Path:
    """Write ``circuit`` driven by ``inputs`` into ``folder`` and return the jNeuroML simulation
    file ``LEMS_<name>.xml`` (run it with :func:`run_jneuroml`, or ``pynml LEMS_<name>.xml
    -nogui`` from ``folder``); the same simulation flattened for pylems is written next to it as
    :func:`pylems_path` (``LEMS_<name>.pylems.xml``; run it with :func:`run_lems`).

    ``inputs`` maps circuit input names to arrays ``(steps, size)``, sample ``k`` being the
    input over step ``k`` (from ``k dt`` to ``(k + 1) dt``), as for :func:`neurorat.simulate`;
    inputs not given are zero. Writes ``circuit.nml`` and ``circuit.lems.xml`` (as
    :func:`to_neuroml`; each input unit's ``compoundInput`` holds one ``pulseGenerator`` per run
    of constant nonzero input), ``LEMS_<name>.xml``: a ``Simulation`` of time step ``dt`` over
    the inputs' steps that includes NeuroML's core types and the two files and records every
    unit's output ``y`` (columns ``<population>_<unit>``, written to ``<name>.dat``), and its
    flattened form for pylems. Pulses start and end half a step off the time grid, so a
    simulator that sums ``dt`` in floating point switches on the intended step.

    Samples: in pylems a population's sample at ``t`` is its output after ``t / dt`` steps
    (the sample neurorat labels ``t``); jNeuroML (jLEMS) writes a derived variable such as ``y``
    as evaluated before the step's update, so its sample at ``t + dt`` is neurorat's at ``t``
    (:func:`run_jneuroml` returns it so aligned)."""
    from neurorat._core.names import unknown_name_message
    from neurorat.circuits.compiler import check_dt
    from neurorat.exchange.neuroml_flat import flat_simulation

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
        spec.pulses[spec.ids[key]] = _pulses(array, dt)
    nml = folder / "circuit.nml"
    _write(spec, nml)
    n_steps = steps.pop()
    lems = folder / f"LEMS_{name}.xml"
    with atomic_path(lems) as tmp:
        tmp.write_text(_native_simulation(nml, spec, dt, n_steps, f"{name}.dat"))
    text = flat_simulation(nml, dt, n_steps, f"{name}.dat")
    with atomic_path(pylems_path(lems)) as tmp:
        tmp.write_text(text)
    return lems


def write_lems_selection_experiment(
    circuit, folder, *, lesion=None, dt: float = 0.001, phase_duration: float | None = None
) -> Path:
    """Write the standard five-phase selection experiment
    (:func:`~neurorat.experiments.selection.experiment.standard_experiment`: the salience schedule of
    :func:`~neurorat.experiments.selection.experiment.standard_schedule`, 1 s phases by default) for
    ``circuit`` (a basal ganglia with input ``salience``) into ``folder`` with
    :func:`write_lems_simulation`; returns ``folder/LEMS_selection.xml``."""
    from neurorat.experiments.selection.experiment import (
        PHASE_DURATION,
        standard_schedule,
    )

    if "salience" not in circuit.inputs:
        from neurorat._core.names import unknown_name_message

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
    series = {name: np.array([v for _, v in values], dtype=float) for name, values in
              columns.items()}  # fmt: skip
    return {"t": np.array([t for t, _ in first]), **_group(series)}


def _group(series: Mapping[str, np.ndarray]) -> dict[str, np.ndarray]:
    """Columns ``<population>_<unit>`` stacked into one ``(time, unit)`` array per population
    (other columns under their own name)."""
    out: dict[str, np.ndarray] = {}
    groups: dict[str, dict[int, np.ndarray]] = {}
    for name, values in series.items():
        base, _, index = name.rpartition("_")
        if base and index.isdigit():
            groups.setdefault(base, {})[int(index)] = values
        else:
            out[name] = values
    for base, units in groups.items():
        out[base] = np.stack([units[i] for i in sorted(units)], axis=1)
    return out


def _native_simulation(nml: Path, spec, dt: float, steps: int, output_file: str) -> str:
    """``LEMS_<name>.xml``: NeuroML's core types, the document and the components of its new
    types, and a ``Simulation`` of ``steps`` steps plus one (jNeuroML writes derived variables
    one step late, :func:`run_jneuroml`) recording every unit's ``y``."""
    root = ET.Element("Lems", xmlns=_LEMS_NS)
    root.append(
        ET.Comment(
            f" {spec.name!r} exported by neurorat; run it in jNeuroML with `pynml <this file> "
            "-nogui`. Output columns: t, then <population>_<unit>, the output y of each unit. "
            "jNeuroML writes y as evaluated before each step's update: the row at t + dt holds "
            "the output after t / dt steps. "
        )
    )
    ET.SubElement(root, "Target", component="simulation")
    for core in NEUROML_CORE_TYPES:
        ET.SubElement(root, "Include", file=core)
    ET.SubElement(root, "Include", file=nml.name)
    ET.SubElement(root, "Include", file=definitions_path(nml).name)
    simulation = ET.SubElement(
        root,
        "Simulation",
        id="simulation",
        length=_number((steps + 1) * dt) + "s",  # jLEMS runs round(length / step) steps
        step=_number(dt) + "s",
        target="network",
    )
    output = ET.SubElement(simulation, "OutputFile", id="outputs", fileName=output_file)
    for pop in spec.populations:
        for i in range(pop.size):
            ET.SubElement(
                output, "OutputColumn", id=f"{pop.id}_{i}", quantity=read_out_path(pop.id, i)
            )
    ET.indent(root, space="  ")
    return ET.tostring(root, encoding="unicode", xml_declaration=True) + "\n"


def read_out_path(population: str, unit: int) -> str:
    """The LEMS path of the output ``y`` of ``unit`` of ``population`` (a NeuroML id): its
    read-out, the attachment ``<population>__output`` of its cell."""
    return f"{population}/{unit}/{population}__unit/synapses:{population}__output:0/y"


def run_jneuroml(path) -> dict[str, np.ndarray]:
    """Run the LEMS simulation file ``path`` (:func:`to_neuroml`'s or
    :func:`write_lems_simulation`'s ``LEMS_<name>.xml``) in jNeuroML, the NeuroML reference
    simulator (the jar bundled with pyNeuroML; needs Java), and return its output as
    :func:`run_lems` does: ``"t"`` and one ``(time, unit)`` array per population.

    jNeuroML (jLEMS) writes a derived variable such as ``y`` as evaluated before each step's
    state update, so its row at ``t + dt`` is the output after ``t / dt`` steps; the rows are
    returned shifted by that one step (sample ``k``: the output after ``k`` steps, the sample
    neurorat labels ``k dt``), and the simulation runs one step longer to keep the last one.
    Raises :class:`NeuroMLError` if pyNeuroML is missing or jNeuroML fails."""
    import shutil

    path = Path(path).resolve()
    try:
        from pyneuroml import pynml
    except ImportError:
        raise ImportError("running jNeuroML needs pyNeuroML: pip install pyneuroml") from None
    if shutil.which("java") is None:
        raise NeuroMLError("jNeuroML needs Java (no 'java' on PATH)")
    tree = ET.parse(path)
    outputs = [e for e in tree.iter() if e.tag.rpartition("}")[2] == "OutputFile"]
    if len(outputs) != 1:
        raise NeuroMLError(f"{path} must write exactly one OutputFile, found {len(outputs)}")
    columns = [e.get("id") for e in outputs[0] if e.tag.rpartition("}")[2] == "OutputColumn"]
    data_file = path.parent / outputs[0].get("fileName")
    data_file.unlink(missing_ok=True)
    ok = pynml.run_lems_with_jneuroml(
        str(path), nogui=True, exec_in_dir=str(path.parent), exit_on_fail=False, verbose=False
    )
    if not ok or not data_file.exists():
        raise NeuroMLError(f"jNeuroML failed to run {path} (run `pynml {path.name} -nogui`)")
    table = np.loadtxt(data_file, ndmin=2)
    series = {name: table[1:, k + 1] for k, name in enumerate(columns)}
    return {"t": table[:-1, 0], **_group(series)}


# ------------------------------------------------------------------------------ export


@dataclasses.dataclass
class _Population:
    id: str
    name: str
    size: int
    area: str | None
    dim: str
    tau: str
    initial: str
    gain: str
    function: str  # the output function's class name (a key of OUTPUT_FUNCTIONS)
    parameters: dict  # output function parameter -> text


@dataclasses.dataclass
class _Input:
    id: str
    name: str
    size: int
    dim: str


@dataclasses.dataclass
class _Export:
    """Everything the files hold, checked and computed before anything is written."""

    name: str
    notes: str
    ids: dict  # input or population name -> NeuroML id
    inputs: list  # _Input
    populations: list  # _Population, in the document's (and jLEMS's update) order
    projections: list  # (id, name, pre id, post id, [(pre unit, post unit, weight text)])
    input_projections: list  # (id, name, input id, target id, [(input unit, unit, weight)])
    pulses: dict = dataclasses.field(default_factory=dict)  # input id -> [(unit, attrs)]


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
        if p.plastic or p.transfer != "linear" or p.pattern == "max":
            what = "is plastic" if p.plastic else f"reads its source by {p.transfer}"
            what = "reads the largest of its source's outputs" if p.pattern == "max" else what
            raise NeuroMLError(
                f"projection {p.name!r} {what}: the NeuroML export writes fixed, linear "
                "(continuous) projections only"
            )
    lesioned = resolved.gains()
    gains = {name: np.float32(lesioned.get(name, 1.0)) for name in circuit.lesion_targets}
    values = resolved.parameter_values()
    ids = _ids(circuit)

    inputs = [_Input(ids[n], n, s.size, s.dim) for n, s in circuit.inputs.items()]
    populations = [
        _population(name, ids[name], spec, circuit.population(name), gains[name])
        for name, spec in circuit.populations.items()
    ]
    sizes = {i.name: i.size for i in inputs} | {p.name: p.size for p in populations}
    projections, input_projections, lines = [], [], []
    for name, p in circuit.projections.items():
        weight = np.asarray(circuit.weight(name), np.float32) * np.float32(gains[name])
        factor = np.float32(1.0)
        for parameter, k in p.modulation:
            factor = factor * (np.float32(1.0) + np.float32(k) * np.float32(values[parameter]))
        weight = weight * factor
        from_input = p.source in circuit.inputs
        if from_input:  # an input's lesion gain scales what it delivers
            weight = weight * gains[p.source]
        entries = _expand(p.pattern, weight, sizes[p.source], sizes[p.target])
        pid = _projection_id(name)
        modulation = "".join(
            f" x (1 {'-' if k < 0 else '+'} {abs(k):g} {m})" for m, k in p.modulation
        )
        lesions = [f"lesion gain {_number(gains[name])}"] if gains[name] != 1 else []
        if from_input and gains[p.source] != 1:
            lesions.append(f"input lesion gain {_number(gains[p.source])}")
        lesions = "".join(f" x {x}" for x in lesions)
        kind = "input lists" if from_input else "continuous connections"
        lines.append(f"  {pid}: {name} ({p.pattern}{modulation}{lesions}), {len(entries)} {kind}")
        if entries:
            (input_projections if from_input else projections).append(
                (pid, name, ids[p.source], ids[p.target], entries)
            )
    taken = set(ids.values())
    written = [pid for pid, *_ in projections]
    written += [f"{pid}__{j}" for pid, *_, entries in input_projections for j in
                sorted({e[0] for e in entries})]  # fmt: skip
    if len(set(written) | taken) != len(written) + len(taken):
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
            "Each rate unit is an iafCell whose membrane potential is the unit's activation "
            "(1 V for 1; C = tau in F, leak conductance 1 S, so C dv/dt = gL (E - v) + iSyn is "
            "tau da/dt = u - a, 1 A of input for 1); its threshold is never reached. A "
            "connection's postsynaptic end <source>__synapse adds weight x lesionGain x f(v of "
            "the source unit), f the source's output function; the read-out <population>__output "
            "of each unit exposes its output y = lesionGain f(a). Those components (of the "
            "ComponentTypes defined below) are in the LEMS file <name>"
            f"{DEFINITIONS_SUFFIX} next to this file.",
            "Circuit inputs are compoundInputs <input>_<unit>, delivered by inputLists whose "
            "inputW weights are the input projections' weights.",
            "Projections (id: neurorat name (pattern), connections written):",
            *lines,
        ]
    )
    return _Export(circuit.name, notes, ids, inputs, populations, projections, input_projections)


def _population(name, nid, spec, pop, gain) -> _Population:
    """The checked, written form of population ``name``, or NeuroMLError."""
    kind = type(pop).__name__
    if getattr(pop, "spiking", False):
        raise NeuroMLError(
            f"population {name!r} is a spiking {kind} population: the NeuroML export writes "
            "rate units joined by continuous (graded) projections, which cannot carry spikes; "
            "swap in a LeakyIntegrator (neurorat.circuits.with_population) to export the circuit"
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
    if fkind not in OUTPUT_FUNCTIONS:
        raise NeuroMLError(
            f"population {name!r} has output function {fkind}; the NeuroML export knows "
            + ", ".join(OUTPUT_FUNCTIONS)
        )
    fields = OUTPUT_FUNCTIONS[fkind][0]
    return _Population(
        id=nid,
        name=name,
        size=int(spec.n),
        area=spec.area,
        dim=spec.dim,
        tau=_number(_scalar(name, "tau", pop.tau)),
        initial=_number(_scalar(name, "initial", pop.initial)),
        gain=_number(gain),
        function=fkind,
        parameters={
            f: _number(_scalar(name, f"{fkind} {f}", getattr(function, f))) for f in fields
        },
    )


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


def _pulses(array, dt) -> list:
    """``(unit, pulseGenerator attributes)`` for every run of constant nonzero input of a unit,
    samples ``start`` to ``stop - 1``: on from ``(start + 0.5) dt`` to ``(stop + 0.5) dt``.
    jLEMS advances its clock before each step (it computes the step from ``t`` to ``t + dt``
    with the time ``t + dt``), so this pulse acts on the steps ``start`` to ``stop - 1``, as
    neurorat's input sample ``k`` acts on step ``k``; the half step keeps the edges off the
    time grid, which jLEMS reaches by summing ``dt``."""
    pulses = []
    for unit in range(array.shape[1]):
        column = array[:, unit]
        start = 0
        for k in range(1, len(column) + 1):
            if k == len(column) or column[k] != column[start]:
                if column[start] != 0:
                    attrs = {
                        "delay": f"{(start + 0.5) * dt:.12g} s",
                        "duration": f"{(k - start) * dt:.12g} s",
                        "amplitude": f"{_number(column[start])} A",
                    }
                    pulses.append((unit, attrs))
                start = k
    return pulses


def _jlems_order(spec: _Export) -> dict[tuple[str, int], int]:
    """``(population id, unit) -> position`` in jLEMS's update order: the document's order of
    populations, then of their instances."""
    order = {}
    for pop in spec.populations:
        for i in range(pop.size):
            order[(pop.id, i)] = len(order)
    return order


def _component_types(neuroml) -> list:
    """The ComponentTypes of the export: a synapse and a read-out per output function, and the
    presynaptic end that keeps no copy of its unit's ``v``."""
    volt = neuroml.Constant(name="VOLT", dimension="voltage", value="1V")
    amp = neuroml.Constant(name="AMP", dimension="current", value="1A")
    types = []
    for kind, (fields, steps, expression, description) in OUTPUT_FUNCTIONS.items():
        parameters = [neuroml.Parameter(name=f, dimension="none") for f in fields]
        parameters.append(neuroml.Parameter(name="lesionGain", dimension="none"))

        def function(source, steps=steps, expression=expression):
            return [
                neuroml.DerivedVariable(name="x", dimension="none", value=f"{source} / VOLT"),
                *(neuroml.DerivedVariable(name=n, dimension="none", value=v) for n, v in steps),
                neuroml.DerivedVariable(name="f", dimension="none", value=expression),
            ]

        types.append(
            neuroml.ComponentType(
                name=synapse_type(kind),
                extends="baseGradedSynapse",
                description=(
                    "Postsynaptic end of a continuous connection from a unit with output "
                    f"function f(x) = {description}: adds the current i = weight lesionGain "
                    "f(vpeer / 1 V) (1 A), vpeer the v of the presynaptic unit, read through the "
                    "connection's other end (peer)"
                ),
                Property=[
                    neuroml.LEMS_Property(name="weight", dimension="none", default_value=1.0)
                ],
                Parameter=parameters,
                Constant=[volt, amp],
                Exposure=[neuroml.Exposure(name="i", dimension="current")],
                InstanceRequirement=[
                    neuroml.InstanceRequirement(name="peer", type="baseGradedSynapse")
                ],
                Dynamics=[
                    neuroml.Dynamics(
                        DerivedVariable=[
                            neuroml.DerivedVariable(
                                name="vpeer", dimension="voltage", select="peer/v"
                            ),  # fmt: skip
                            *function("vpeer"),
                            neuroml.DerivedVariable(
                                name="i",
                                dimension="current",
                                exposure="i",
                                value="weight * lesionGain * f * AMP",
                            ),  # fmt: skip
                        ]
                    )
                ],
            )
        )
        types.append(
            neuroml.ComponentType(
                name=output_type(kind),
                extends="baseSynapse",
                description=(
                    f"Read-out of a unit with output function f(x) = {description}: exposes the "
                    "unit's output y = lesionGain f(v / 1 V), v its activation; adds no current"
                ),
                Parameter=parameters,
                Constant=[volt, amp],
                Exposure=[
                    neuroml.Exposure(name="i", dimension="current"),
                    neuroml.Exposure(name="y", dimension="none"),
                ],
                Requirement=[neuroml.Requirement(name="v", dimension="voltage")],
                Dynamics=[
                    neuroml.Dynamics(
                        DerivedVariable=[
                            *function("v"),
                            neuroml.DerivedVariable(
                                name="y", dimension="none", exposure="y", value="lesionGain * f"
                            ),  # fmt: skip
                            neuroml.DerivedVariable(
                                name="i", dimension="current", exposure="i", value="0 * AMP"
                            ),  # fmt: skip
                        ]
                    )
                ],
            )
        )
    types.append(
        neuroml.ComponentType(
            name="neuroratLiveEnd",
            extends="baseGradedSynapse",
            description=(
                "Presynaptic end of a continuous connection that adds no current and, unlike "
                "silentSynapse, requires no v: its peer's select peer/v then reads the v of the "
                "unit itself (jLEMS looks a name up in a component, then in its parent), not a "
                "copy taken at the unit's last update"
            ),
            Property=[neuroml.LEMS_Property(name="weight", dimension="none", default_value=1.0)],
            Constant=[amp],
            Exposure=[neuroml.Exposure(name="i", dimension="current")],
            Dynamics=[
                neuroml.Dynamics(
                    DerivedVariable=[
                        neuroml.DerivedVariable(
                            name="i", dimension="current", exposure="i", value="0 * AMP"
                        )  # fmt: skip
                    ]
                )
            ],
        )
    )
    return types


def _write(spec: _Export, path: Path) -> None:
    neuroml, writers = _require_neuroml()
    doc = neuroml.NeuroMLDocument(id=_document_id(spec.name), notes=spec.notes)
    doc.silent_synapses.append(neuroml.SilentSynapse(id=LATCHED_END))
    for pop in spec.populations:
        doc.iaf_cells.append(
            neuroml.IafCell(
                id=f"{pop.id}__unit",
                C=f"{pop.tau} F",
                leak_conductance="1 S",
                leak_reversal=f"{pop.initial} V",
                thresh=THRESHOLD,
                reset=f"{pop.initial} V",
            )
        )
        if float(pop.initial) != 0:
            doc.pulse_generators.append(
                neuroml.PulseGenerator(
                    id=f"{pop.id}__offset",
                    delay="0 s",
                    duration="1e30 s",
                    amplitude=f"{_number(-np.float32(pop.initial))} A",
                )
            )
    for source in spec.inputs:
        pulses = spec.pulses.get(source.id, [])
        for unit in range(source.size):
            doc.compound_inputs.append(
                neuroml.CompoundInput(
                    id=f"{source.id}_{unit}",
                    pulse_generators=[
                        neuroml.PulseGenerator(id=f"{source.id}_{unit}__pulse{k}", **attrs)
                        for k, (u, attrs) in enumerate(pulses)
                        if u == unit
                    ],
                )
            )
    network = neuroml.Network(id="network", notes=f"The circuit {spec.name!r}")
    doc.networks.append(network)
    for pop in spec.populations:
        properties = [
            neuroml.Property(tag="neurorat_name", value=pop.name),
            neuroml.Property(tag="unit_dim", value=pop.dim),
        ]
        if pop.area is not None:
            properties.append(neuroml.Property(tag="area", value=pop.area))
        network.populations.append(
            neuroml.Population(
                id=pop.id,
                component=f"{pop.id}__unit",
                size=pop.size,
                type="populationList",
                properties=properties,
                instances=[
                    neuroml.Instance(id=i, location=neuroml.Location(x=i, y=0, z=0))
                    for i in range(pop.size)
                ],
            )
        )
    order = _jlems_order(spec)
    for pid, _, pre, post, entries in spec.projections:
        projection = neuroml.ContinuousProjection(
            id=pid, presynaptic_population=pre, postsynaptic_population=post
        )
        for k, (j, i, weight) in enumerate(entries):
            latched = order[(pre, j)] < order[(post, i)]
            projection.continuous_connection_instance_ws.append(
                neuroml.ContinuousConnectionInstanceW(
                    id=k,
                    pre_cell=f"../{pre}/{j}/{pre}__unit",
                    post_cell=f"../{post}/{i}/{post}__unit",
                    pre_component=LATCHED_END if latched else LIVE_END,
                    post_component=f"{pre}__synapse",
                    weight=weight,
                )
            )
        network.continuous_projections.append(projection)
    for pid, _, source, target, entries in spec.input_projections:
        for j in sorted({e[0] for e in entries}):
            network.input_lists.append(
                neuroml.InputList(
                    id=f"{pid}__{j}",
                    populations=target,
                    component=f"{source}_{j}",
                    input_ws=[
                        neuroml.InputW(
                            id=k,
                            target=f"../{target}/{i}/{target}__unit",
                            destination="synapses",
                            weight=float(weight),
                        )
                        for k, (_, i, weight) in enumerate(e for e in entries if e[0] == j)
                    ],
                )  # fmt: skip
            )
    for pop in spec.populations:
        for i in range(pop.size):
            cell = f"{pop.id}/{i}/{pop.id}__unit"
            if float(pop.initial) != 0:
                network.explicit_inputs.append(
                    neuroml.ExplicitInput(
                        target=cell, input=f"{pop.id}__offset", destination="synapses"
                    )  # fmt: skip
                )
            network.explicit_inputs.append(
                neuroml.ExplicitInput(
                    target=cell, input=f"{pop.id}__output", destination="synapses"
                )  # fmt: skip
            )
    doc.ComponentType.extend(_component_types(neuroml))

    root = ET.Element("Lems", xmlns=_LEMS_NS)
    root.append(
        ET.Comment(
            f" The components of the new ComponentTypes that {path.name} defines and uses "
            "(a NeuroML document can hold only components of NeuroML's core types). "
        )
    )
    for pop in spec.populations:
        values = {"lesionGain": pop.gain, **pop.parameters}
        ET.SubElement(root, synapse_type(pop.function), id=f"{pop.id}__synapse", **values)
        ET.SubElement(root, output_type(pop.function), id=f"{pop.id}__output", **values)
    ET.SubElement(root, "neuroratLiveEnd", id=LIVE_END)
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
            "written to a '.nml' file (its LEMS components go next to it as '.lems.xml')"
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
