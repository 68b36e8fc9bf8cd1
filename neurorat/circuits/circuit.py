"""The circuit graph: named inputs, populations and projections, compiled into a pure step."""

from __future__ import annotations

import dataclasses
import json
import math
from collections.abc import Mapping, Sequence

import jax
import jax.numpy as jnp
import numpy as np

from neurorat._names import unknown_name_message
from neurorat._pytree import pytree_dataclass
from neurorat.circuits.errors import CircuitError
from neurorat.circuits.projection import PATTERNS, Projection, project
from neurorat.lesion import (
    Lesion,
    LesionError,
    LesionTerm,
    check_gain,
    check_repeats,
    unknown_target,
)


@dataclasses.dataclass(frozen=True)
class PopulationSpec:
    """Static facts about a population in a circuit: its name, size, area and unit dim."""

    name: str
    n: int
    area: str | None
    dim: str
    coords: tuple | None
    spiking: bool


@dataclasses.dataclass(frozen=True)
class InputSpec:
    """A named external input of ``size`` values per step."""

    name: str
    size: int
    dim: str
    coords: tuple | None


@dataclasses.dataclass(frozen=True)
class ParameterSpec:
    """A named scalar circuit parameter (e.g. dopamine) with its allowed range."""

    name: str
    default: float
    low: float
    high: float
    doc: str


@pytree_dataclass
class CircuitParams:
    """Every array a compiled circuit reads: populations (their time constants, thresholds),
    projection weights, circuit parameters, and the lesion gain table.

    ``lesion_table`` has shape ``(n_targets, K, 3)``: for each lesionable target (populations and
    inputs first, then projections, in circuit order) ``K`` entries ``(gain, start, stop)``; the
    gain applied at time ``t`` is the product of the gains whose window holds ``t``.
    """

    populations: dict
    weights: dict
    parameters: dict
    lesion_table: jax.Array


@pytree_dataclass
class CircuitState:
    """Per-population state plus the step counter and the noise key."""

    populations: dict
    step: jax.Array
    key: jax.Array


class Circuit:
    """A graph of named populations connected by named projections.

    Build it with :meth:`add_input`, :meth:`add_population`, :meth:`connect` (each validated at
    once: unknown names get the nearest valid name, sizes must match, weights must be finite),
    then :meth:`compile` it into a pure step ``(params, state, inputs) -> (state, outputs)``.
    Arrays (weights, time constants, lesion gains) live in :meth:`params`, so changing them never
    recompiles.

    Example
    -------
    >>> from neurorat.circuits import Circuit
    >>> from neurorat.populations import LeakyIntegrator, Ramp
    >>> c = Circuit("mutual inhibition")
    >>> c.add_input("drive", 2)
    >>> c.add_population("left", LeakyIntegrator(1, tau=0.02, output=Ramp()))
    ...
    """

    def __init__(self, name: str = "circuit"):
        self.name = name
        self._inputs: dict[str, InputSpec] = {}
        self._populations: dict[str, PopulationSpec] = {}
        self._population_objects: dict = {}
        self._projections: dict[str, Projection] = {}
        self._weights: dict[str, np.ndarray] = {}
        self._parameters: dict[str, ParameterSpec] = {}
        self._compiled: dict = {}

    # ------------------------------------------------------------------ building
    def add_input(self, name: str, size: int, *, dim: str | None = None, coords=None) -> Circuit:
        """Declare an external input ``name`` carrying ``size`` values per step."""
        self._check_new_name(name)
        _check_size(name, size)
        dim = self._unit_dim(name, size, dim)
        coords = self._dim_coords(dim, coords)
        self._inputs[name] = InputSpec(name, int(size), dim, _coords(coords, size, name))
        self._changed()
        return self

    def add_population(
        self, name: str, population, *, area: str | None = None, dim: str | None = None, coords=None
    ) -> Circuit:
        """Add a population under ``name`` (optionally in a brain ``area``; its units are
        labelled by ``dim``, e.g. ``"channel"``, with optional ``coords``)."""
        self._check_new_name(name)
        for attr in ("n", "initial_state", "update", "output"):
            if not hasattr(population, attr):
                raise CircuitError(
                    f"population {name!r} must be a neurorat population with n, initial_state, "
                    f"update and output; {type(population).__name__} has no {attr!r}"
                )
        n = population.n
        dim = self._unit_dim(name, n, dim)
        coords = self._dim_coords(dim, coords)
        spiking = bool(getattr(population, "spiking", False))
        self._populations[name] = PopulationSpec(
            name, n, area, dim, _coords(coords, n, name), spiking
        )
        self._population_objects[name] = population
        self._changed()
        return self

    def add_parameter(
        self, name: str, default: float, *, low=-math.inf, high=math.inf, doc: str = ""
    ) -> Circuit:
        """Declare a scalar circuit parameter (e.g. ``dopamine``) that projections can be
        modulated by and lesions can set (``"dopamine=0.05"``)."""
        self._check_new_name(name)
        default = float(default)
        if not low <= default <= high:
            raise CircuitError(f"parameter {name!r} default {default} is outside [{low}, {high}]")
        self._parameters[name] = ParameterSpec(name, default, float(low), float(high), doc)
        self._changed()
        return self

    def connect(
        self,
        source: str,
        target: str,
        weight=1.0,
        pattern="one_to_one",
        *,
        name: str | None = None,
        modulation: Mapping[str, float] | None = None,
    ) -> Circuit:
        """Project ``source`` (an input or population) onto population ``target``.

        ``pattern`` is ``"one_to_one"``, ``"all_to_all"`` (diffuse), ``"all_but_self"`` or an
        explicit ``(target.n, source.n)`` weight matrix (then ``weight`` scales it). Negative
        weights inhibit. The projection is named ``"source->target"`` unless ``name`` is given.
        ``modulation={"dopamine": 1.0}`` multiplies the weight by ``1 + 1.0 * dopamine``.
        """
        sources = {**self._inputs, **self._populations}
        if source not in sources:
            raise CircuitError(unknown_name_message("source", source, sources))
        if target not in self._populations:
            hint = " (inputs cannot be targets)" if target in self._inputs else ""
            raise CircuitError(
                unknown_name_message("target population", target, self._populations) + hint
            )
        name = f"{source}->{target}" if name is None else name
        if name in self._projections:
            raise CircuitError(
                f"projection {name!r} already exists; give the second one its own name= "
                f"(existing: {', '.join(self._projections)})"
            )
        n_source = sources[source].size if source in self._inputs else sources[source].n
        n_target = self._populations[target].n
        weight = np.asarray(weight, dtype=np.float32)
        if isinstance(pattern, str):
            if pattern not in PATTERNS[:3]:
                raise CircuitError(
                    unknown_name_message("pattern", pattern, PATTERNS[:3]) + " or a matrix"
                )
            if pattern in ("one_to_one", "all_but_self") and n_source != n_target:
                raise CircuitError(
                    f"{pattern} projection {name!r} needs equal sizes: source {source!r} has "
                    f"{n_source} units, target {target!r} has {n_target}"
                )
            allowed = {(), (n_target,)}
            if weight.shape not in allowed:
                raise CircuitError(
                    f"weight of {name!r} must be a scalar or have shape ({n_target},), got "
                    f"shape {weight.shape}"
                )
        else:
            matrix = np.asarray(pattern, dtype=np.float32)
            if matrix.shape != (n_target, n_source):
                raise CircuitError(
                    f"matrix of projection {name!r} must have shape (target, source) = "
                    f"({n_target}, {n_source}), got {matrix.shape}"
                )
            if weight.shape != ():
                raise CircuitError(f"with a matrix pattern the weight of {name!r} must be a scalar")
            weight = (weight * matrix).astype(np.float32)
            pattern = "matrix"
        if not np.all(np.isfinite(weight)):
            raise CircuitError(f"weight of projection {name!r} is not finite: {weight}")
        modulation = tuple(sorted((modulation or {}).items()))
        for parameter, coefficient in modulation:
            if parameter not in self._parameters:
                raise CircuitError(
                    f"modulation of {name!r}: "
                    + unknown_name_message("parameter", parameter, self._parameters)
                )
            if not math.isfinite(coefficient):
                raise CircuitError(f"modulation coefficient of {name!r} is not finite")
        self._projections[name] = Projection(name, source, target, pattern, modulation)
        self._weights[name] = weight
        self._last_projection = name
        self._changed()
        return self

    def include(
        self,
        other: Circuit,
        prefix: str,
        *,
        sources: Mapping[str, str] | None = None,
        area: str | None = None,
        coords: Mapping[str, Sequence] | None = None,
        share_parameters: bool = True,
    ) -> Circuit:
        """Copy every population and projection of ``other`` into this circuit as
        ``"<prefix>.<name>"`` (e.g. two basal ganglia as ``dorsal.gpi`` and ``ventral.gpi``).

        ``sources`` maps inputs of ``other`` to inputs or populations of this circuit, so that
        ``other``'s projections from that input come from them instead (a basal ganglia's
        ``salience`` input fed by a salience population). Unmapped inputs become inputs
        ``"<prefix>.<input>"``. Parameters are shared by name (one dopamine level for the
        whole brain; their defaults must agree), or with ``share_parameters=False`` become the
        included circuit's own ``"<prefix>.<parameter>"`` (``dorsal.dopamine``; the short name
        ``dopamine`` then sets every one of them, as ``stn`` lesions every included STN).
        ``area`` overrides the included populations' area (default: ``prefix``). Unit dims are
        renamed ``"<prefix>_<dim>"`` (two included basal ganglia of different sizes get
        ``dorsal_channel`` and ``ventral_channel``);
        ``coords`` maps an original dim name to new unit labels.
        """
        coords = dict(coords or {})

        def dim_of(spec):
            return f"{prefix}_{spec.dim}"

        def coords_of(spec):
            return coords.get(spec.dim, spec.coords)

        sources = dict(sources or {})
        for name in sources:
            if name not in other._inputs:
                raise CircuitError(
                    unknown_name_message(f"input of {other.name!r}", name, other._inputs)
                )
        own = {} if share_parameters else {n: f"{prefix}.{n}" for n in other._parameters}
        for name, spec in other._parameters.items():
            if name in own:
                self.add_parameter(own[name], spec.default, low=spec.low, high=spec.high,
                                   doc=spec.doc)  # fmt: skip
            elif name in self._parameters:
                if self._parameters[name].default != spec.default:
                    raise CircuitError(
                        f"parameter {name!r} is {self._parameters[name].default} here but "
                        f"{spec.default} in {other.name!r}"
                    )
            else:
                self.add_parameter(name, spec.default, low=spec.low, high=spec.high, doc=spec.doc)
        renamed = {}
        for name, spec in other._inputs.items():
            if name in sources:
                renamed[name] = sources[name]
                continue
            renamed[name] = f"{prefix}.{name}"
            self.add_input(renamed[name], spec.size, dim=dim_of(spec), coords=coords_of(spec))
        for name, spec in other._populations.items():
            renamed[name] = f"{prefix}.{name}"
            self.add_population(
                renamed[name],
                other._population_objects[name],
                area=area or prefix,
                dim=dim_of(spec),
                coords=coords_of(spec),
            )
        for p in other._projections.values():
            own_name = p.name == f"{p.source}->{p.target}"
            self.connect(
                renamed[p.source],
                renamed[p.target],
                1.0,
                other._weights[p.name] if p.pattern == "matrix" else p.pattern,
                name=None if own_name else f"{prefix}.{p.name}",
                modulation={own.get(k, k): v for k, v in p.modulation},
            )
            if p.pattern != "matrix":
                self._weights[self._last_projection] = other._weights[p.name]
        return self

    def set_population(self, name: str, population) -> Circuit:
        """Replace the population object under ``name`` by one of the same size (e.g. swap a
        rate population for a spiking one)."""
        if name not in self._populations:
            raise CircuitError(unknown_name_message("population", name, self._populations))
        if population.n != self._populations[name].n:
            raise CircuitError(
                f"replacement for {name!r} has {population.n} units, expected "
                f"{self._populations[name].n}"
            )
        spec = dataclasses.replace(
            self._populations[name], spiking=bool(getattr(population, "spiking", False))
        )
        self._populations[name] = spec
        self._population_objects[name] = population
        self._changed()
        return self

    # ------------------------------------------------------------------ inspection
    @property
    def inputs(self) -> dict[str, InputSpec]:
        return dict(self._inputs)

    @property
    def populations(self) -> dict[str, PopulationSpec]:
        return dict(self._populations)

    @property
    def projections(self) -> dict[str, Projection]:
        return dict(self._projections)

    @property
    def parameters(self) -> dict[str, ParameterSpec]:
        return dict(self._parameters)

    def population(self, name: str):
        """The population object under ``name``."""
        if name not in self._population_objects:
            raise CircuitError(unknown_name_message("population", name, self._populations))
        return self._population_objects[name]

    def weight(self, name: str) -> np.ndarray:
        """The stored (unmodulated) weight of projection ``name``."""
        if name not in self._weights:
            raise CircuitError(unknown_name_message("projection", name, self._projections))
        return self._weights[name]

    @property
    def areas(self) -> dict[str, list[str]]:
        """Brain areas and the populations in each."""
        out: dict[str, list[str]] = {}
        for spec in self._populations.values():
            if spec.area is not None:
                out.setdefault(spec.area, []).append(spec.name)
        return out

    def graph(self):
        """The circuit as a ``networkx.MultiDiGraph``: nodes are inputs and populations
        (attrs ``kind``, ``size``, ``area``), edges are projections (attrs ``name``, ``pattern``,
        ``sign``, ``weight``)."""
        import networkx as nx

        g = nx.MultiDiGraph(name=self.name)
        for spec in self._inputs.values():
            g.add_node(spec.name, kind="input", size=spec.size, area=None)
        for spec in self._populations.values():
            g.add_node(spec.name, kind="population", size=spec.n, area=spec.area)
        for p in self._projections.values():
            w = self._weights[p.name]
            g.add_edge(
                p.source,
                p.target,
                key=p.name,
                name=p.name,
                pattern=p.pattern,
                sign=p.sign(w),
                weight=float(np.mean(w)) if w.ndim else float(w),
                modulation=dict(p.modulation),
            )
        return g

    def describe(self, file=None) -> str:
        """Print (and return) a table of inputs, populations, parameters and projections."""
        lines = [f"Circuit {self.name!r}"]
        if self._inputs:
            lines.append("  inputs:")
            for s in self._inputs.values():
                lines.append(f"    {s.name:<24} {s.size:>4} x {s.dim}")
        lines.append("  populations:")
        for s in self._populations.values():
            pop = self._population_objects[s.name]
            area = f"[{s.area}]" if s.area else ""
            lines.append(f"    {s.name:<24} {s.n:>4} x {s.dim:<10} {type(pop).__name__:<16} {area}")
        if self._parameters:
            lines.append("  parameters:")
            for p in self._parameters.values():
                lines.append(f"    {p.name:<24} {p.default:g}  {p.doc}")
        lines.append("  projections:")
        for p in self._projections.values():
            w = self._weights[p.name]
            wtext = f"{float(w):+.3g}" if w.ndim == 0 else f"{p.sign(w)} {w.shape}"
            mod = "".join(f" x(1{k:+g}*{m})" for m, k in p.modulation)
            lines.append(f"    {p.name:<28} {p.pattern:<13} {wtext}{mod}")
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
        """A JSON-able description of the structure and default parameters (for provenance)."""
        return {
            "name": self.name,
            "inputs": {k: v.size for k, v in self._inputs.items()},
            "populations": {
                k: {"n": v.n, "area": v.area, "type": type(self._population_objects[k]).__name__}
                for k, v in self._populations.items()
            },
            "parameters": {k: v.default for k, v in self._parameters.items()},
            "projections": {
                k: {
                    "pattern": p.pattern,
                    "weight": self._weights[k].tolist() if p.pattern != "matrix" else "matrix",
                    "modulation": dict(p.modulation),
                }
                for k, p in self._projections.items()
            },
        }

    def __repr__(self) -> str:
        return (
            f"Circuit({self.name!r}: {len(self._inputs)} inputs, {len(self._populations)} "
            f"populations, {len(self._projections)} projections)"
        )

    # ------------------------------------------------------------------ lesions
    @property
    def lesion_targets(self) -> tuple[str, ...]:
        """Names a lesion gain can act on, in table order: inputs, populations, projections."""
        return tuple(self._inputs) + tuple(self._populations) + tuple(self._projections)

    def resolve_lesion_term(self, term: LesionTerm) -> tuple[str, tuple[str, ...]]:
        """``("gain", targets)`` or ``("parameter", (name,))`` for a lesion term; raises
        :class:`~neurorat.lesion.LesionError` with the nearest valid name when it names nothing."""
        parameters = self.parameter_names(term.target)
        if parameters:
            if term.value is None:
                raise LesionError(
                    f"lesion {str(term)!r} sets parameter {term.target!r} and needs a level, "
                    f"e.g. '{term.target}=0.05'"
                )
            if term.has_window:
                raise LesionError(f"parameter lesion {str(term)!r} cannot have a time window")
            for name in parameters:
                spec = self._parameters[name]
                if not spec.low <= term.value <= spec.high:
                    raise LesionError(
                        f"{term.target}={term.value:g} is outside the allowed range "
                        f"[{spec.low:g}, {spec.high:g}]"
                    )
            return "parameter", parameters
        check_gain(term)
        if term.is_projection:
            if term.target in self._projections:
                return "gain", (term.target,)
            source, target = term.target.split("->")
            suffixed = tuple(
                n
                for n, p in self._projections.items()
                if p.source.endswith("." + source)
                and p.target.endswith("." + target)
                and p.source.rsplit(".", 1)[0] == p.target.rsplit(".", 1)[0]
            )
            if suffixed:  # "gpe->stn" cuts it in every included basal ganglia
                return "gain", suffixed
            raise unknown_target(term, self._projections)
        if term.target in self._populations or term.target in self._inputs:
            return "gain", (term.target,)
        if term.target in self._projections:  # a projection given its own name
            return "gain", (term.target,)
        areas = self.areas
        if term.target in areas:
            return "gain", tuple(areas[term.target])
        suffixed = tuple(n for n in self._populations if n.endswith("." + term.target))
        if suffixed:  # "stn" lesions every included STN ("dorsal.stn", "ventral.stn")
            return "gain", suffixed
        short = {n.rsplit(".", 1)[1] for n in [*self._populations, *self._parameters] if "." in n}
        valid = {*self._populations, *self._inputs, *areas, *self._parameters, *short}
        raise unknown_target(term, sorted(valid))

    def parameter_names(self, name: str) -> tuple[str, ...]:
        """The circuit parameters ``name`` sets: itself, or every ``"<prefix>.<name>"`` of the
        circuits included with their own parameters (``dopamine`` -> ``dorsal.dopamine``,
        ``ventral.dopamine``); empty when it names none."""
        if name in self._parameters:
            return (name,)
        return tuple(n for n in self._parameters if n.endswith("." + name))

    def lesion_table(self, lesion=None, dt: float | None = None, entries: int | None = None):
        """The ``(n_targets, K, 3)`` gain table and parameter overrides for ``lesion``."""
        lesion = Lesion.parse(lesion)
        index = {name: i for i, name in enumerate(self.lesion_targets)}
        rows: list[list[tuple[float, float, float]]] = [[] for _ in index]
        overrides = {}
        resolved = [(term, self.resolve_lesion_term(term)) for term in lesion.terms]
        check_repeats(resolved, dt)
        for term, (kind, names) in resolved:
            if kind == "parameter":
                overrides.update(dict.fromkeys(names, float(term.value)))
                continue
            start, stop = term.window_seconds(dt)
            for name in names:
                rows[index[name]].append((check_gain(term), start, stop))
        k = max([1] + [len(r) for r in rows])
        if entries is not None:
            if entries < k:
                raise LesionError(f"lesion {lesion} needs {k} table entries, {entries} given")
            k = entries
        table = np.tile(np.array([1.0, -np.inf, np.inf], np.float32), (len(rows), k, 1))
        for i, row in enumerate(rows):
            for j, entry in enumerate(row):
                table[i, j] = entry
        return table, overrides

    # ------------------------------------------------------------------ parameters and state
    def parameter_values(self, lesion=None) -> dict[str, float]:
        """The circuit parameters a run with ``lesion`` uses: the defaults, overridden by the
        lesion's parameter terms (``"dopamine=0.05"``). For provenance."""
        values = {k: v.default for k, v in self._parameters.items()}
        for term in Lesion.parse(lesion).terms:
            kind, names = self.resolve_lesion_term(term)
            if kind == "parameter":
                values.update(dict.fromkeys(names, float(term.value)))
        return values

    def params(
        self, lesion=None, *, dt: float | None = None, entries: int | None = None, **overrides
    ):
        """The :class:`CircuitParams` pytree: defaults, a ``lesion`` (Lesion or its string form)
        and parameter ``overrides`` (e.g. ``dopamine=0.1``)."""
        table, lesion_overrides = self.lesion_table(lesion, dt, entries)
        values = {k: v.default for k, v in self._parameters.items()}
        for key, value in {**lesion_overrides, **overrides}.items():
            names = self.parameter_names(key)
            if not names:
                raise CircuitError(unknown_name_message("parameter", key, values))
            values.update(dict.fromkeys(names, float(value)))
        return CircuitParams(
            populations=dict(self._population_objects),
            weights={k: jnp.asarray(v) for k, v in self._weights.items()},
            parameters={k: jnp.asarray(v, jnp.float32) for k, v in values.items()},
            lesion_table=jnp.asarray(table),
        )

    def initial_state(self, key=None, params: CircuitParams | None = None) -> CircuitState:
        """State at t = 0 (every population's own initial state) with noise key ``key``."""
        populations = params.populations if params is not None else self._population_objects
        key = jax.random.PRNGKey(0) if key is None else key
        return CircuitState(
            populations={k: p.initial_state() for k, p in populations.items()},
            step=jnp.zeros((), jnp.int32),
            key=key,
        )

    # ------------------------------------------------------------------ the step
    def compile(self, dt: float):
        """The pure step ``(params, state, inputs) -> (state, outputs)`` for time step ``dt``.

        ``inputs`` maps input names to arrays of their size (missing inputs are zero);
        ``outputs`` maps population names to their (lesioned) outputs, plus
        ``"<name>_spikes"`` for spiking populations. The step is not jitted: compose it with
        ``jax.jit``, ``jax.vmap`` and ``jax.lax.scan``.
        """
        dt = check_dt(dt)
        key = (dt, self._version)
        if key not in self._compiled:
            self._compiled[key] = _make_step(self._snapshot(), dt)
        return self._compiled[key]

    def _snapshot(self):
        return (
            tuple(self._inputs.values()),
            tuple(self._populations.values()),
            tuple(self._projections.values()),
            self.lesion_targets,
            tuple(_has_noise(self._population_objects[name]) for name in self._populations),
        )

    # ------------------------------------------------------------------ internals
    _version = 0

    def _changed(self):
        self._version = Circuit._version = Circuit._version + 1

    def _check_new_name(self, name):
        if not isinstance(name, str) or not name or "->" in name or "+" in name or "@" in name:
            raise CircuitError(
                f"names must be non-empty strings without '->', '+' or '@', got {name!r}"
            )
        for kind, table in (
            ("input", self._inputs),
            ("population", self._populations),
            ("parameter", self._parameters),
        ):
            if name in table:
                raise CircuitError(f"{kind} {name!r} already exists in circuit {self.name!r}")

    def _dim_coords(self, dim, coords):
        """Units sharing a dim share its coords: inherit them when none are given."""
        if coords is not None:
            return coords
        for spec in [*self._inputs.values(), *self._populations.values()]:
            if spec.dim == dim and spec.coords is not None:
                return spec.coords
        return None

    def _unit_dim(self, name, n, dim):
        if dim is not None:
            for spec in [*self._inputs.values(), *self._populations.values()]:
                size = spec.size if isinstance(spec, InputSpec) else spec.n
                if spec.dim == dim and size != n:
                    raise CircuitError(
                        f"dim {dim!r} of {name!r} has {n} units but {spec.name!r} already uses "
                        f"{dim!r} with {size}; choose another dim name"
                    )
            return dim
        sizes = {
            (s.size if isinstance(s, InputSpec) else s.n)
            for s in [*self._inputs.values(), *self._populations.values()]
            if s.dim == "unit"
        }
        return "unit" if not sizes or sizes == {n} else f"{name}_unit"


def check_dt(dt) -> float:
    """``dt`` must be a positive finite number of seconds."""
    try:
        value = float(dt)
    except (TypeError, ValueError):
        raise ValueError(f"dt must be a positive number of seconds, got {dt!r}") from None
    if not math.isfinite(value) or value <= 0:
        raise ValueError(f"dt must be a positive number of seconds, got {dt!r}")
    return value


def lesion_gains(table: jax.Array, t: jax.Array) -> jax.Array:
    """Gain per lesion target at time ``t`` from a ``(n_targets, K, 3)`` table."""
    gain, start, stop = table[..., 0], table[..., 1], table[..., 2]
    active = (t >= start) & (t < stop)
    return jnp.prod(jnp.where(active, gain, 1.0), axis=-1)


def _make_step(snapshot, dt):
    inputs, populations, projections, targets, noisy = snapshot
    index = {name: i for i, name in enumerate(targets)}
    sizes = {s.name: s.n for s in populations}

    def step(params: CircuitParams, state: CircuitState, external: Mapping[str, jax.Array]):
        t = (state.step + 1).astype(jnp.float32) * dt
        gains = lesion_gains(params.lesion_table, t)
        pops = params.populations
        values = {}
        for spec in inputs:
            x = external.get(spec.name)
            x = jnp.zeros((spec.size,), jnp.float32) if x is None else jnp.asarray(x, jnp.float32)
            values[spec.name] = gains[index[spec.name]] * x
        outputs = {spec.name: values[spec.name] for spec in inputs}
        for spec in populations:
            values[spec.name] = gains[index[spec.name]] * pops[spec.name].output(
                state.populations[spec.name]
            )
        drive = {spec.name: jnp.zeros((spec.n,), jnp.float32) for spec in populations}
        for p in projections:
            w = params.weights[p.name] * gains[index[p.name]]
            for parameter, coefficient in p.modulation:
                w = w * (1.0 + coefficient * params.parameters[parameter])
            drive[p.target] = drive[p.target] + project(
                p.pattern, w, values[p.source], sizes[p.target]
            )
        key, *keys = jax.random.split(state.key, len(populations) + 1)
        new_states = {}
        for spec, k, has_noise in zip(populations, keys, noisy, strict=True):
            pop = pops[spec.name]
            s = pop.update(
                state.populations[spec.name], drive[spec.name], dt, k if has_noise else None
            )
            new_states[spec.name] = s
            outputs[spec.name] = gains[index[spec.name]] * pop.output(s)
            if spec.spiking:
                outputs[f"{spec.name}_spikes"] = gains[index[spec.name]] * s.spikes
        return CircuitState(new_states, state.step + 1, key), outputs

    return step


def _has_noise(pop) -> bool:
    """Noise is drawn only for populations built with non-zero ``noise``."""
    return bool(np.any(np.asarray(getattr(pop, "noise", 0.0)) != 0))


def _check_size(name, size):
    if not isinstance(size, int | np.integer) or isinstance(size, bool) or size < 1:
        raise CircuitError(f"size of {name!r} must be a positive integer, got {size!r}")


def _coords(coords, n, name):
    if coords is None:
        return None
    coords = tuple(coords)
    if len(coords) != n:
        raise CircuitError(f"coords of {name!r} must have {n} entries, got {len(coords)}")
    return coords


def params_to_json(params: CircuitParams) -> str:
    """Circuit parameters (scalars) as JSON for provenance attrs."""
    return json.dumps({k: float(v) for k, v in params.parameters.items()})
