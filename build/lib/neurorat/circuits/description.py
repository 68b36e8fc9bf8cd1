"""The circuit description: an immutable, hashable value naming a circuit's inputs,
populations, projections, parameters, areas and included sub-circuits.

A description carries no simulation code (as Nengo's model objects, which its builder compiles):
build one with the :class:`~neurorat.circuits.Circuit` builder, inspect it (:meth:`graph`,
:meth:`describe`), draw it (:meth:`plot`), write it as JSON (:meth:`to_json`, exact round trip),
compile it for a time step with :func:`~neurorat.circuits.compile_circuit` and resolve lesions
against it with :func:`~neurorat.circuits.resolve_lesion`. Two descriptions are equal when their
JSON text is, so a description is a cache key for its compiled form.
"""

from __future__ import annotations

import dataclasses
import functools

import numpy as np

from neurorat._names import unknown_name_message
from neurorat.circuits.errors import CircuitError
from neurorat.circuits.projection import Projection
from neurorat.circuits.specs import Inclusion, InputSpec, ParameterSpec, PopulationSpec


def learning_target(projection: str) -> str:
    """The lesion-table name of a plastic projection's learning, ``learning(<projection>)``."""
    return f"learning({projection})"


@dataclasses.dataclass(frozen=True, eq=False)
class CircuitDescription:
    """A circuit as an immutable value (see the module docstring).

    The fields are tuples in circuit order; :attr:`inputs`, :attr:`populations`,
    :attr:`projections` and :attr:`parameters` give them as dicts by name.
    """

    name: str
    input_specs: tuple[InputSpec, ...] = ()
    population_specs: tuple[PopulationSpec, ...] = ()
    projection_specs: tuple[Projection, ...] = ()
    parameter_specs: tuple[ParameterSpec, ...] = ()
    included: tuple[Inclusion, ...] = ()

    # ------------------------------------------------------------------ identity
    @functools.cached_property
    def _key(self) -> str:
        return self.to_json()

    def __eq__(self, other) -> bool:
        if not isinstance(other, CircuitDescription):
            return NotImplemented
        return self is other or self._key == other._key

    def __hash__(self) -> int:
        return hash(self._key)

    def __getstate__(self):
        return {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}

    def __setstate__(self, state):
        for name, value in state.items():
            object.__setattr__(self, name, value)

    # ------------------------------------------------------------------ inspection
    @property
    def inputs(self) -> dict[str, InputSpec]:
        """Inputs by name, in circuit order."""
        return {s.name: s for s in self.input_specs}

    @property
    def populations(self) -> dict[str, PopulationSpec]:
        """Populations by name, in circuit order."""
        return {s.name: s for s in self.population_specs}

    @property
    def projections(self) -> dict[str, Projection]:
        """Projections by name, in circuit order."""
        return {p.name: p for p in self.projection_specs}

    @property
    def parameters(self) -> dict[str, ParameterSpec]:
        """Circuit parameters by name."""
        return {s.name: s for s in self.parameter_specs}

    @property
    def plastic(self) -> dict[str, Projection]:
        """The projections that carry a learning rule (their weights are state)."""
        return {p.name: p for p in self.projection_specs if p.plastic}

    def population(self, name: str):
        """The population object under ``name``."""
        spec = self.populations.get(name)
        if spec is None:
            raise CircuitError(unknown_name_message("population", name, self.populations))
        return spec.population

    def weight(self, name: str) -> np.ndarray:
        """The stored (unmodulated) weight of projection ``name`` (for a plastic projection:
        its initial weight)."""
        p = self.projections.get(name)
        if p is None:
            raise CircuitError(unknown_name_message("projection", name, self.projections))
        return p.weight

    @property
    def sources_and_targets(self) -> tuple[str, ...]:
        """Inputs and populations, in circuit order."""
        return tuple(self.inputs) + tuple(self.populations)

    @property
    def areas(self) -> dict[str, list[str]]:
        """Brain areas and the inputs and populations in each."""
        out: dict[str, list[str]] = {}
        for spec in (*self.input_specs, *self.population_specs):
            if spec.area is not None:
                out.setdefault(spec.area, []).append(spec.name)
        return out

    @property
    def lesion_targets(self) -> tuple[str, ...]:
        """What a lesion gain can act on, in the order of the lesion table: inputs,
        populations, projections, then the learning of each plastic projection
        (``learning(<projection>)``)."""
        return (
            self.sources_and_targets
            + tuple(self.projections)
            + tuple(learning_target(p) for p in self.plastic)
        )

    def graph(self):
        """The circuit as a ``networkx.MultiDiGraph``: nodes are inputs and populations
        (attrs ``kind``, ``size``, ``area``), edges are projections (attrs ``name``,
        ``pattern``, ``sign``, ``weight``, ``modulation``, ``transfer``, ``rule``)."""
        import networkx as nx

        g = nx.MultiDiGraph(name=self.name)
        for spec in self.input_specs:
            g.add_node(spec.name, kind="input", size=spec.size, area=spec.area)
        for spec in self.population_specs:
            g.add_node(spec.name, kind="population", size=spec.n, area=spec.area)
        for p in self.projection_specs:
            w = p.weight
            g.add_edge(
                p.source,
                p.target,
                key=p.name,
                name=p.name,
                pattern=p.pattern,
                sign=p.sign(),
                weight=float(np.mean(w)) if w.ndim else float(w),
                modulation=dict(p.modulation),
                transfer=p.transfer,
                rule=None if p.rule is None else type(p.rule).__name__,
            )
        return g

    def describe(self, file=None) -> str:
        """Print (and return) a table of inputs, populations, parameters, projections and
        included sub-circuits."""
        lines = [f"Circuit {self.name!r}"]
        if self.input_specs:
            lines.append("  inputs:")
            for s in self.input_specs:
                area = f"[{s.area}]" if s.area else ""
                lines.append(f"    {s.name:<24} {s.size:>4} x {s.dim:<10} {'':<16} {area}".rstrip())
        lines.append("  populations:")
        for s in self.population_specs:
            area = f"[{s.area}]" if s.area else ""
            kind = type(s.population).__name__
            lines.append(f"    {s.name:<24} {s.n:>4} x {s.dim:<10} {kind:<16} {area}")
        if self.parameter_specs:
            lines.append("  parameters:")
            for p in self.parameter_specs:
                lines.append(f"    {p.name:<24} {p.default:g}  {p.doc}")
        lines.append("  projections:")
        for p in self.projection_specs:
            w = p.weight
            wtext = f"{float(w):+.3g}" if w.ndim == 0 else f"{p.sign()} {w.shape}"
            mod = "".join(f" x(1{k:+g}*{m})" for m, k in p.modulation)
            extra = {"linear": "", "stored": " stored"}.get(p.transfer)
            extra = f" {p.transfer}(width={p.width:g})" if extra is None else extra
            if p.rule is not None:
                extra += f" plastic: {type(p.rule).__name__}"
                if p.modulator is not None:
                    extra += f" (modulator {p.modulator})"
            lines.append(f"    {p.name:<28} {p.pattern:<13} {wtext}{mod}{extra}")
        if self.included:
            lines.append("  included:")
            for i in self.included:
                fed = ", ".join(f"{a} <- {b}" for a, b in i.sources)
                lines.append(
                    f"    {i.prefix:<24} {i.circuit} [{i.area}]" + (f" ({fed})" if fed else "")
                )
        text = "\n".join(lines)
        print(text, file=file)
        return text

    def plot(self, ax=None, lesion=None, **kwargs):
        """Draw the circuit graph (areas as boxes, excitatory arrows, inhibitory bars, lesioned
        parts greyed out); see :func:`neurorat.circuits.diagram.plot_circuit`. Returns
        ``(fig, ax)``."""
        from neurorat.circuits.diagram import plot_circuit

        return plot_circuit(self, ax=ax, lesion=lesion, **kwargs)

    def to_dict(self) -> dict:
        """A short JSON-able summary of the structure and default parameters (for provenance;
        :meth:`to_json` is the complete, exact form)."""
        return {
            "name": self.name,
            "inputs": {s.name: s.size for s in self.input_specs},
            "populations": {
                s.name: {"n": s.n, "area": s.area, "type": type(s.population).__name__}
                for s in self.population_specs
            },
            "parameters": {s.name: s.default for s in self.parameter_specs},
            "projections": {
                p.name: {
                    "pattern": p.pattern,
                    "weight": p.weight.tolist() if p.pattern != "matrix" else "matrix",
                    "modulation": dict(p.modulation),
                    **({"transfer": p.transfer} if p.transfer != "linear" else {}),
                    **({"rule": type(p.rule).__name__} if p.rule is not None else {}),
                }
                for p in self.projection_specs
            },
        }

    def to_json(self, indent: int | None = None) -> str:
        """The complete description as JSON text; :meth:`from_json` reads it back equal."""
        from neurorat.circuits.serialisation import to_json

        return to_json(self, indent)

    @staticmethod
    def from_json(text: str) -> CircuitDescription:
        """The description written by :meth:`to_json`."""
        from neurorat.circuits.serialisation import from_json

        return from_json(text)

    # ------------------------------------------------------------------ new values
    def with_population(self, name: str, population) -> CircuitDescription:
        """A copy with the population object under ``name`` replaced by one of the same size
        (e.g. a rate population swapped for a spiking one)."""
        from neurorat.circuits.builder import Circuit

        return Circuit.from_description(self).set_population(name, population).build()

    def __repr__(self) -> str:
        plastic = len(self.plastic)
        return (
            f"CircuitDescription({self.name!r}: {len(self.input_specs)} inputs, "
            f"{len(self.population_specs)} populations, {len(self.projection_specs)} projections"
            + (f", {plastic} plastic" if plastic else "")
            + ")"
        )


def as_description(circuit) -> CircuitDescription:
    """The frozen description of ``circuit`` (a :class:`~neurorat.circuits.Circuit` builder is
    built; a description passes through)."""
    if isinstance(circuit, CircuitDescription):
        return circuit
    build = getattr(circuit, "build", None)
    if callable(build):
        return build()
    raise CircuitError(
        f"expected a circuit (a neurorat Circuit or CircuitDescription), got "
        f"{type(circuit).__name__}"
    )
