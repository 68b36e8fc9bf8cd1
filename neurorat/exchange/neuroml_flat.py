"""The flattened form of an exported NeuroML network, for pylems.

pylems 0.6.9 (a LEMS simulator written by others) cannot run NeuroML's networks: it has no
continuous projections, input lists or explicit inputs, and it raises ``InstanceRequirement
not yet implemented in PyLEMS!`` on the ``peer`` through which a continuous connection reads
its source. :func:`flat_simulation` therefore reads the files :func:`~neurorat.exchange.
neuroml.write_lems_simulation` wrote back (the document with libNeuroML, the components of its
new types from the LEMS file) and writes one LEMS ComponentType holding the whole network:

- every unit's ``iafCell`` (NeuroML's core type, its equations as NeuroML's ``Cells.xml`` gives
  them: ``C dv/dt = gL (E - v) + iSyn``, ``v = E`` at the start; its threshold must be
  :data:`~neurorat.exchange.neuroml_conventions.THRESHOLD`, never reached, so the reset is left out) as
  one state variable;
- every current attached to it as a term of its ``iSyn``: each continuous connection's
  postsynaptic end (the derived variables of its ComponentType, as the document defines them,
  copied once per connection, ``peer/v`` becoming the source unit's state), each input list's
  ``compoundInput`` times its ``inputW`` weight, the offset ``pulseGenerator`` (NeuroML's
  ``delay <= t < delay + duration``, written ``floor((t - delay) / duration) == 0`` with floor
  as ``-ceil(-x)``: pylems knows ``ceil``);
- every unit's read-out (its ComponentType's derived variables, ``v`` the unit's state) as the
  recorded ``y``.

In a single component every derived variable is computed from the states at the start of the
step before any state changes, which is the forward-Euler step of the whole network.
"""

from __future__ import annotations

import dataclasses
import re
import xml.etree.ElementTree as ET
from pathlib import Path

from neurorat.errors import NeuroMLError
from neurorat.exchange.neuroml_conventions import (
    LIVE_END,
    THRESHOLD,
    definitions_path,
    require_neuroml,
    require_pylems,
)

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

_SI = {"": 1.0, "m": 1e-3, "u": 1e-6, "n": 1e-9, "p": 1e-12}
_QUANTITY = re.compile(r"^\s*(-?[0-9.]+(?:[eE]-?[0-9]+)?)\s*([munp]?)(F|S|V|A|s)?\s*$")

_TOKEN = re.compile(r"(?<![.\w])[A-Za-z_]\w*(?!\w|\s*\()")
"""A name in a LEMS expression (not a function name, not the inside of ``.lt.``, not a number
exponent)."""


@dataclasses.dataclass
class _Flat:
    """One LEMS ComponentType holding a whole network, built term by term."""

    parameters: dict = dataclasses.field(default_factory=dict)  # name -> (value, dimension)
    states: list = dataclasses.field(default_factory=list)
    derived: dict = dataclasses.field(default_factory=dict)  # name -> expression
    rates: dict = dataclasses.field(default_factory=dict)  # state -> d/dt expression
    start: dict = dataclasses.field(default_factory=dict)  # state -> initial expression

    def parameter(self, name, value, dimension="none") -> str:
        text = repr(float(value)) + ("s" if dimension == "time" else "")
        self.parameters[name] = (text, dimension)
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


def quantity(text) -> float:
    """A NeuroML quantity in SI units: ``"0.04 F"`` -> 0.04, ``"-0.5ms"`` -> -0.0005."""
    match = _QUANTITY.match(str(text))
    if match is None:
        raise NeuroMLError(f"cannot read the quantity {text!r}")
    return float(match.group(1)) * _SI[match.group(2)]


def _rename(expression: str, table) -> str:
    def replace(match):
        name = match.group(0)
        if name == "t":
            return name
        target = table.get(name)
        if target is None:
            raise NeuroMLError(f"unknown name {name!r} in LEMS expression {expression!r}")
        return target

    return _TOKEN.sub(replace, expression)


def _components(nml: Path) -> dict[str, tuple[str, dict]]:
    """The components of the LEMS file next to ``nml``: id -> (type, attributes)."""
    root = ET.parse(definitions_path(nml)).getroot()
    return {
        e.get("id"): (e.tag.rpartition("}")[2], {k: v for k, v in e.attrib.items() if k != "id"})
        for e in root
        if isinstance(e.tag, str) and e.get("id")
    }


def _current(flat: _Flat, ctype, component_id, attrs, prefix, names) -> dict[str, str]:
    """Copy the derived variables of a component of the new ``ctype`` (a libNeuroML
    ComponentType) into ``flat`` under ``prefix``; ``names`` gives what its ``select`` s and
    requirements read (``"peer/v"``, ``"v"``) and its ``weight``. Returns its names."""
    table = dict(names)
    for p in ctype.Parameter:
        if p.name not in attrs:
            raise NeuroMLError(f"component {component_id!r} sets no {p.name!r}")
        table[p.name] = flat.parameter(f"{component_id}__{p.name}", attrs[p.name])
    for c in ctype.Constant:
        table[c.name] = repr(quantity(c.value))
    for r in ctype.Requirement:
        if r.name not in table:
            raise NeuroMLError(f"nothing provides {r.name!r} required by {component_id!r}")
    (dynamics,) = ctype.Dynamics
    if dynamics.StateVariable or dynamics.TimeDerivative or dynamics.OnCondition:
        raise NeuroMLError(f"{ctype.name}: only derived variables can be flattened")
    variables = list(dynamics.DerivedVariable)
    for d in variables:
        table[d.name] = prefix + d.name
    for d in variables:
        if d.select is not None:
            if d.select not in names:
                raise NeuroMLError(f"{ctype.name}: cannot flatten select {d.select!r}")
            flat.derived[table[d.name]] = names[d.select]
        else:
            flat.derived[table[d.name]] = _rename(d.value, table)
    return table


CLOCK = "jlems_clock"
"""The parameter (the time step) added to pylems' ``t`` where the flattened network reads the
time: jLEMS, the NeuroML reference simulator, computes the step from ``t`` to ``t + dt`` at the
time ``t + dt`` (it advances its clock first), pylems at ``t``; the files are written for jLEMS."""


def _pulse(flat: _Flat, pulse, prefix, weight="1") -> str:
    """A ``pulseGenerator`` as a derived current, read at jLEMS's time; returns its name."""
    delay = flat.parameter(f"{prefix}delay", quantity(pulse.delay), "time")
    duration = flat.parameter(f"{prefix}duration", quantity(pulse.duration), "time")
    amplitude = flat.parameter(f"{prefix}amplitude", quantity(pulse.amplitude))
    flat.derived[f"{prefix}c"] = f"0 - ceil(0 - (t + {CLOCK} - {delay}) / {duration})"
    flat.derived[f"{prefix}i"] = (
        f"{weight} * {amplitude} * ((1 - abs({prefix}c)) + abs(1 - abs({prefix}c))) / 2"
    )
    return f"{prefix}i"


def flat_simulation(nml: Path, dt: float, steps: int, output_file: str) -> str:
    """The flattened LEMS simulation of the NeuroML document ``nml`` and its LEMS components
    (module docstring): ``steps`` steps of ``dt``, every unit's ``y`` written to
    ``output_file`` (columns ``<population>_<unit>``)."""
    require_neuroml()
    require_pylems()
    import neuroml.loaders

    nml = Path(nml)
    doc = neuroml.loaders.read_neuroml2_file(str(nml))
    components = _components(nml)
    types = {t.name: t for t in doc.ComponentType}
    cells = {c.id: c for c in doc.iaf_cells}
    pulses = {p.id: p for p in doc.pulse_generators}
    compounds = {c.id: c for c in doc.compound_inputs}
    silent = {s.id for s in doc.silent_synapses}
    (network,) = doc.networks
    flat = _Flat()
    flat.parameter(CLOCK, dt, "time")

    def new_type(component_id):
        if component_id not in components:
            raise NeuroMLError(f"{component_id!r} is in neither {nml.name} nor its LEMS file")
        kind, attrs = components[component_id]
        if kind not in types:
            raise NeuroMLError(f"{component_id!r} is a {kind}, which {nml.name} does not define")
        return types[kind], attrs

    units, terms, recorded = {}, {}, []
    for pop in network.populations:
        cell = cells.get(pop.component)
        if cell is None:
            raise NeuroMLError(f"population {pop.id!r}: only iafCell units can be flattened")
        if quantity(cell.thresh) < quantity(THRESHOLD):
            raise NeuroMLError(f"{cell.id!r} fires (threshold {cell.thresh}): cannot be flattened")
        for instance in pop.instances:
            prefix = f"{pop.id}__{instance.id}__"
            v = prefix + "v"
            flat.states.append(v)
            units[(pop.id, int(instance.id))] = {
                "v": v,
                "C": flat.parameter(prefix + "C", quantity(cell.C)),
                "gL": flat.parameter(prefix + "gL", quantity(cell.leak_conductance)),
                "E": flat.parameter(prefix + "E", quantity(cell.leak_reversal)),
            }
            terms[(pop.id, int(instance.id))] = []

    def cell(path):  # "../stn/3/stn__unit" or "stn/3/stn__unit" -> ("stn", 3)
        population, index, _ = path.removeprefix("../").split("/")
        return population, int(index)

    for projection in network.continuous_projections:
        for c in projection.continuous_connection_instance_ws:
            pre, post = cell(c.pre_cell), cell(c.post_cell)
            if c.pre_component not in silent and c.pre_component != LIVE_END:
                raise NeuroMLError(f"unknown presynaptic end {c.pre_component!r}")
            ctype, attrs = new_type(c.post_component)
            names = {"peer/v": units[pre]["v"], "weight": repr(float(c.weight))}
            table = _current(flat, ctype, c.post_component, attrs,
                             f"{projection.id}__{c.id}__", names)  # fmt: skip
            terms[post].append(table["i"])
    for inputs in network.input_lists:
        compound = compounds.get(inputs.component)
        if compound is None:
            raise NeuroMLError(f"input list {inputs.id!r}: only compoundInputs can be flattened")
        total = f"{compound.id}__i"
        if total not in flat.derived:
            parts = [_pulse(flat, p, f"{compound.id}__{p.id}__") for p in
                     compound.pulse_generators]  # fmt: skip
            flat.derived[total] = " + ".join(parts) if parts else "0"
        for w in inputs.input_ws:
            terms[cell(w.target)].append(f"({float(w.weight)!r} * {total})")
    for explicit in network.explicit_inputs:
        target = cell(explicit.target)
        prefix = f"{target[0]}__{target[1]}__{explicit.input}__"
        if explicit.input in pulses:
            terms[target].append(_pulse(flat, pulses[explicit.input], prefix))
            continue
        ctype, attrs = new_type(explicit.input)
        table = _current(flat, ctype, explicit.input, attrs, prefix, {"v": units[target]["v"]})
        terms[target].append(table["i"])
        if "y" in table:
            recorded.append((f"{target[0]}_{target[1]}", table["y"]))
    for key, unit in units.items():
        synaptic = f"{key[0]}__{key[1]}__iSyn"
        flat.derived[synaptic] = " + ".join(terms[key]) if terms[key] else "0"
        v, gl, e, c = unit["v"], unit["gL"], unit["E"], unit["C"]
        flat.rates[v] = f"({gl} * ({e} - {v}) + {synaptic}) / {c}"
        flat.start[v] = e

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
    for name, (_, dimension) in flat.parameters.items():
        ET.SubElement(ctype, "Parameter", name=name, dimension=dimension)
    for _, quantity_name in recorded:
        ET.SubElement(ctype, "Exposure", name=quantity_name, dimension="none")
    dynamics = ET.SubElement(ctype, "Dynamics")
    for name in flat.states:
        ET.SubElement(dynamics, "StateVariable", name=name, dimension="none")
    exposed = {q for _, q in recorded}
    for name in flat.ordered_derived():
        exposure = {"exposure": name} if name in exposed else {}
        ET.SubElement(dynamics, "DerivedVariable", name=name, dimension="none",
                      value=flat.derived[name], **exposure)  # fmt: skip
    for name, rate in flat.rates.items():
        ET.SubElement(dynamics, "TimeDerivative", variable=name, value=rate)
    on_start = ET.SubElement(dynamics, "OnStart")
    for name, value in flat.start.items():
        ET.SubElement(on_start, "StateAssignment", variable=name, value=value)
    values = {name: value for name, (value, _) in flat.parameters.items()}
    ET.SubElement(root, "neuroratFlatNetwork", id="network", **values)
    simulation = ET.SubElement(
        root,
        "Simulation",
        id="simulation",
        length=f"{(steps + 0.5) * dt!r}s",
        step=f"{dt!r}s",
        target="network",
    )
    output = ET.SubElement(simulation, "OutputFile", id="outputs", path=".", fileName=output_file)
    for column, quantity_name in recorded:
        ET.SubElement(output, "OutputColumn", id=column, quantity=quantity_name)
    ET.indent(root, space="  ")
    return ET.tostring(root, encoding="unicode", xml_declaration=True) + "\n"
