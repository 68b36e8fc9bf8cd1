"""The circuit builder: add inputs, populations, parameters and projections one call at a time,
each validated at once, then :meth:`Circuit.build` the frozen
:class:`~neurorat.circuits.CircuitDescription`.

The builder is mutable on purpose: ``c.add_input(...)`` on a line of its own must not be lost
(a builder returning new values would silently drop an unchained call). Every function that runs
or draws a circuit accepts the builder as well as the description and builds it first; the brain
areas (:func:`~neurorat.circuits.basal_ganglia`, the rat's brain) return descriptions.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping, Sequence

import numpy as np

from neurorat._names import unknown_name_message
from neurorat.circuits.description import CircuitDescription, as_description
from neurorat.circuits.errors import CircuitError
from neurorat.circuits.projection import PATTERNS, TRANSFERS, Projection, full_matrix
from neurorat.circuits.specs import (
    Inclusion,
    InputSpec,
    ParameterSpec,
    PopulationSpec,
    check_coords,
    check_parameter,
    check_size,
)


class Circuit:
    """A graph of named populations connected by named projections, built step by step.

    Build it with :meth:`add_input`, :meth:`add_population`, :meth:`add_parameter`,
    :meth:`connect` and :meth:`include` (each validated at once: unknown names get the nearest
    valid name, sizes must match, weights must be finite; each returns the builder, so calls
    chain), then :meth:`build` the immutable :class:`~neurorat.circuits.CircuitDescription`.
    :func:`~neurorat.simulate`, :func:`~neurorat.circuits.compile_circuit` and
    :func:`~neurorat.circuits.resolve_lesion` take either. The inspection methods
    (:meth:`describe`, :meth:`plot`, :meth:`graph`, :meth:`to_json` ...) are those of the built
    description.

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
        self._projections: dict[str, Projection] = {}
        self._parameters: dict[str, ParameterSpec] = {}
        self._included: list[Inclusion] = []
        self._built: CircuitDescription | None = None

    @classmethod
    def from_description(cls, description) -> Circuit:
        """A builder holding a copy of ``description``, to extend or edit it."""
        d = as_description(description)
        c = cls(d.name)
        c._inputs = dict(d.inputs)
        c._populations = dict(d.populations)
        c._projections = dict(d.projections)
        c._parameters = dict(d.parameters)
        c._included = list(d.included)
        return c

    def build(self) -> CircuitDescription:
        """The immutable description of the circuit as built so far."""
        if self._built is None:
            self._built = CircuitDescription(
                name=self.name,
                input_specs=tuple(self._inputs.values()),
                population_specs=tuple(self._populations.values()),
                projection_specs=tuple(self._projections.values()),
                parameter_specs=tuple(self._parameters.values()),
                included=tuple(self._included),
            )
        return self._built

    # ------------------------------------------------------------------ building
    def add_input(
        self, name: str, size: int, *, dim: str | None = None, coords=None, area: str | None = None
    ) -> Circuit:
        """Declare an external input ``name`` carrying ``size`` values per step (optionally in
        a brain ``area``: drawn in its box, silenced by a lesion of the area)."""
        self._check_new_name(name)
        size = check_size(name, size)
        dim = self._unit_dim(name, size, dim)
        coords = self._dim_coords(dim, coords)
        if area is not None and (not isinstance(area, str) or not area):
            raise CircuitError(f"area of {name!r} must be a non-empty string, got {area!r}")
        self._inputs[name] = InputSpec(name, size, dim, check_coords(coords, size, name), area)
        return self._changed()

    def add_population(
        self, name: str, population, *, area: str | None = None, dim: str | None = None, coords=None
    ) -> Circuit:
        """Add a population under ``name`` (optionally in a brain ``area``; its units are
        labelled by ``dim``, e.g. ``"channel"``, with optional ``coords``)."""
        self._check_new_name(name)
        _check_population(name, population)
        n = population.n
        dim = self._unit_dim(name, n, dim)
        coords = self._dim_coords(dim, coords)
        spec = PopulationSpec(name, n, area, dim, check_coords(coords, n, name), population)
        self._populations[name] = spec
        return self._changed()

    def add_parameter(
        self, name: str, default: float, *, low=-math.inf, high=math.inf, doc: str = ""
    ) -> Circuit:
        """Declare a scalar circuit parameter (e.g. ``dopamine``) that projections can be
        modulated by and lesions can set (``"dopamine=0.05"``)."""
        self._check_new_name(name)
        default, low, high = check_parameter(name, default, low, high)
        self._parameters[name] = ParameterSpec(name, default, low, high, doc)
        return self._changed()

    def connect(
        self,
        source: str,
        target: str,
        weight=1.0,
        pattern="one_to_one",
        *,
        name: str | None = None,
        modulation: Mapping[str, float] | None = None,
        transfer: str = "linear",
        width: float | None = None,
        rule=None,
        modulator: str | None = None,
    ) -> Circuit:
        """Project ``source`` (an input or population) onto population ``target``.

        ``pattern`` is ``"one_to_one"``, ``"all_to_all"`` (diffuse), ``"all_but_self"`` or an
        explicit ``(target.n, source.n)`` weight matrix (then ``weight`` scales it). Negative
        weights inhibit. The projection is named ``"source->target"`` unless ``name`` is given.
        ``modulation={"dopamine": 1.0}`` multiplies the contribution by ``1 + 1.0 * dopamine``.

        ``transfer="gaussian_match"`` (with a tuning ``width``) reads each row of the matrix as
        a stored pattern; ``transfer="stored"`` keeps the learnt weights as a memory that drives
        nothing (see :class:`~neurorat.circuits.Projection`). ``rule`` (a learning rule
        of :mod:`neurorat.circuits.plasticity`) makes the projection plastic: the weights,
        stored as a full ``(target, source)`` matrix (a string pattern is expanded), are the
        initial value of a weight that lives in the circuit's state; ``modulator`` names the
        input or population (one unit, or one per target unit) whose output is the rule's third
        factor (e.g. ``"reward"``), for rules that need one.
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
        n_source = self._size(source)
        n_target = self._populations[target].n
        weight, pattern = _check_weight(name, source, target, weight, pattern, n_source, n_target)
        modulation = tuple(sorted((modulation or {}).items()))
        for parameter, coefficient in modulation:
            if parameter not in self._parameters:
                raise CircuitError(
                    f"modulation of {name!r}: "
                    + unknown_name_message("parameter", parameter, self._parameters)
                )
            if not math.isfinite(coefficient):
                raise CircuitError(f"modulation coefficient of {name!r} is not finite")
        modulation = tuple((p, float(k)) for p, k in modulation)
        width = _check_transfer(name, transfer, width, pattern)
        if transfer == "stored" and rule is None:
            raise CircuitError(
                f"transfer='stored' of {name!r} keeps learnt weights that drive nothing: it "
                "needs a learning rule (rule=)"
            )
        if rule is not None and pattern != "matrix":
            weight, pattern = full_matrix(pattern, weight, n_target, n_source), "matrix"
        weight = np.array(weight, np.float32)
        weight.flags.writeable = False
        projection = Projection(
            name, source, target, pattern, modulation, weight, transfer, width, rule, modulator
        )
        self._check_rule(projection, n_source, n_target)
        self._projections[name] = projection
        self._last_projection = name
        return self._changed()

    def include(
        self,
        other,
        prefix: str,
        *,
        sources: Mapping[str, str] | None = None,
        area: str | None = None,
        coords: Mapping[str, Sequence] | None = None,
        share_parameters: bool = True,
    ) -> Circuit:
        """Copy every population and projection of ``other`` (a builder or a description) into
        this circuit as ``"<prefix>.<name>"`` (e.g. two basal ganglia as ``dorsal.gpi`` and
        ``ventral.gpi``).

        ``sources`` maps inputs of ``other`` to inputs or populations of this circuit, so that
        ``other``'s projections from that input come from them instead (a basal ganglia's
        ``salience`` input fed by a salience population). Unmapped inputs become inputs
        ``"<prefix>.<input>"``. Parameters are shared by name (one dopamine level for the
        whole brain; their defaults must agree), or with ``share_parameters=False`` become the
        included circuit's own ``"<prefix>.<parameter>"`` (``dorsal.dopamine``; the short name
        ``dopamine`` then sets every one of them, as ``stn`` lesions every included STN).
        ``area`` overrides the included populations' area (default: ``prefix``). Unit dims are renamed ``"<prefix>_<dim>"`` (two included
        basal ganglia of different sizes get ``dorsal_channel`` and ``ventral_channel``);
        ``coords`` maps an original dim name to new unit labels. The inclusion is recorded in
        the description (:attr:`~neurorat.circuits.CircuitDescription.included`).
        """
        other = as_description(other)
        coords = dict(coords or {})

        def dim_of(spec):
            return f"{prefix}_{spec.dim}"

        def coords_of(spec):
            return coords.get(spec.dim, spec.coords)

        sources = dict(sources or {})
        for name in sources:
            if name not in other.inputs:
                raise CircuitError(
                    unknown_name_message(f"input of {other.name!r}", name, other.inputs)
                )
        own = {} if share_parameters else {n: f"{prefix}.{n}" for n in other.parameters}
        for name, spec in other.parameters.items():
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
        for name, spec in other.inputs.items():
            if name in sources:
                renamed[name] = sources[name]
                continue
            renamed[name] = f"{prefix}.{name}"
            self.add_input(
                renamed[name],
                spec.size,
                dim=dim_of(spec),
                coords=coords_of(spec),
                area=(area or prefix) if spec.area is not None else None,
            )
        for name, spec in other.populations.items():
            renamed[name] = f"{prefix}.{name}"
            self.add_population(
                renamed[name],
                spec.population,
                area=area or prefix,
                dim=dim_of(spec),
                coords=coords_of(spec),
            )
        for p in other.projection_specs:
            own_name = p.name == f"{p.source}->{p.target}"
            self.connect(
                renamed[p.source],
                renamed[p.target],
                1.0,
                p.weight if p.pattern == "matrix" else p.pattern,
                name=None if own_name else f"{prefix}.{p.name}",
                modulation={own.get(k, k): v for k, v in p.modulation},
                transfer=p.transfer,
                width=p.width,
                rule=p.rule,
                modulator=None if p.modulator is None else renamed[p.modulator],
            )
            if p.pattern != "matrix":  # keep the weight as it was (a scalar or per unit)
                last = self._projections[self._last_projection]
                self._projections[last.name] = dataclasses.replace(last, weight=p.weight)
        self._included.append(
            Inclusion(other.name, prefix, tuple(sorted(sources.items())), area or prefix)
        )
        return self._changed()

    def set_population(self, name: str, population) -> Circuit:
        """Replace the population object under ``name`` by one of the same size (e.g. swap a
        rate population for a spiking one)."""
        if name not in self._populations:
            raise CircuitError(unknown_name_message("population", name, self._populations))
        _check_population(name, population)
        if population.n != self._populations[name].n:
            raise CircuitError(
                f"replacement for {name!r} has {population.n} units, expected "
                f"{self._populations[name].n}"
            )
        self._populations[name] = dataclasses.replace(
            self._populations[name], population=population
        )
        return self._changed()

    # ------------------------------------------------------------------ inspection
    @property
    def inputs(self) -> dict[str, InputSpec]:
        """Inputs by name."""
        return dict(self._inputs)

    @property
    def populations(self) -> dict[str, PopulationSpec]:
        """Populations by name."""
        return dict(self._populations)

    @property
    def projections(self) -> dict[str, Projection]:
        """Projections by name."""
        return dict(self._projections)

    @property
    def parameters(self) -> dict[str, ParameterSpec]:
        """Circuit parameters by name."""
        return dict(self._parameters)

    @property
    def areas(self) -> dict[str, list[str]]:
        """Brain areas and the populations in each."""
        return self.build().areas

    @property
    def lesion_targets(self) -> tuple[str, ...]:
        """See :attr:`CircuitDescription.lesion_targets`."""
        return self.build().lesion_targets

    def population(self, name: str):
        """The population object under ``name``."""
        return self.build().population(name)

    def weight(self, name: str) -> np.ndarray:
        """The stored (unmodulated) weight of projection ``name``."""
        return self.build().weight(name)

    def graph(self):
        """See :meth:`CircuitDescription.graph`."""
        return self.build().graph()

    def describe(self, file=None) -> str:
        """See :meth:`CircuitDescription.describe`."""
        return self.build().describe(file)

    def plot(self, ax=None, lesion=None, **kwargs):
        """See :meth:`CircuitDescription.plot`."""
        return self.build().plot(ax=ax, lesion=lesion, **kwargs)

    def to_dict(self) -> dict:
        """See :meth:`CircuitDescription.to_dict`."""
        return self.build().to_dict()

    def to_json(self, indent: int | None = None) -> str:
        """See :meth:`CircuitDescription.to_json`."""
        return self.build().to_json(indent)

    def __repr__(self) -> str:
        return (
            f"Circuit({self.name!r}: {len(self._inputs)} inputs, {len(self._populations)} "
            f"populations, {len(self._projections)} projections)"
        )

    # ------------------------------------------------------------------ internals
    def _changed(self) -> Circuit:
        self._built = None
        return self

    def _size(self, name: str) -> int:
        spec = self._inputs.get(name) or self._populations[name]
        return spec.size if isinstance(spec, InputSpec) else spec.n

    def _check_rule(self, p: Projection, n_source: int, n_target: int) -> None:
        from neurorat.circuits.plasticity import LearningRule

        if p.rule is None:
            if p.modulator is not None:
                raise CircuitError(
                    f"projection {p.name!r} names a modulator ({p.modulator!r}) but no learning "
                    "rule to read it"
                )
            return
        if not isinstance(p.rule, LearningRule):
            raise CircuitError(
                f"rule of {p.name!r} must be a learning rule of neurorat.circuits.plasticity "
                f"(Hebbian, ThreeFactor, Recruitment ...), got {type(p.rule).__name__}"
            )
        kind = type(p.rule).__name__
        if p.rule.uses_modulator:
            if p.modulator is None:
                raise CircuitError(
                    f"the {kind} rule of {p.name!r} needs a modulator= (an input or population "
                    "whose output is the third factor, e.g. 'reward')"
                )
            names = {**self._inputs, **self._populations}
            if p.modulator not in names:
                raise CircuitError(
                    f"modulator of {p.name!r}: "
                    + unknown_name_message("input or population", p.modulator, names)
                )
            size = self._size(p.modulator)
            if size not in (1, n_target):
                raise CircuitError(
                    f"modulator {p.modulator!r} of {p.name!r} has {size} units; it needs 1 or "
                    f"one per target unit ({n_target})"
                )
        elif p.modulator is not None:
            raise CircuitError(f"the {kind} rule of {p.name!r} reads no modulator; drop modulator=")
        reason = p.rule.check(p, n_source, n_target)
        if reason:
            raise CircuitError(f"projection {p.name!r}: {reason}")

    def _check_new_name(self, name):
        bad = "->", "+", "@", "(", ")", ":"
        if not isinstance(name, str) or not name or any(b in name for b in bad):
            raise CircuitError(
                "names must be non-empty strings without '->', '+', '@', '(', ')' or ':', got "
                f"{name!r}"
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


def _check_population(name, population) -> None:
    for attr in ("n", "initial_state", "update", "output"):
        if not hasattr(population, attr):
            raise CircuitError(
                f"population {name!r} must be a neurorat population with n, initial_state, "
                f"update and output; {type(population).__name__} has no {attr!r}"
            )
    if not dataclasses.is_dataclass(population):
        raise CircuitError(
            f"population {name!r} must be a frozen dataclass (as neurorat.populations are), so "
            f"that the description can be compared and written; got {type(population).__name__}"
        )


def _check_weight(name, source, target, weight, pattern, n_source, n_target):
    """The weight array and pattern of a projection, checked."""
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
    return weight, pattern


def _check_transfer(name, transfer, width, pattern):
    if transfer not in TRANSFERS:
        raise CircuitError(unknown_name_message("transfer", str(transfer), TRANSFERS))
    if transfer in ("linear", "stored"):
        if width is not None:
            raise CircuitError(f"width= of {name!r} is for transfer='gaussian_match' only")
        return None
    if pattern != "matrix":
        raise CircuitError(
            f"transfer='gaussian_match' of {name!r} reads each row of a (target, source) matrix "
            "as a stored pattern: give the patterns (e.g. np.zeros((target, source)) for empty "
            "slots) as the pattern"
        )
    try:
        width = float(width)
    except (TypeError, ValueError):
        raise CircuitError(
            f"transfer='gaussian_match' of {name!r} needs a positive width=, got {width!r}"
        ) from None
    if not math.isfinite(width) or width <= 0:
        raise CircuitError(f"width of {name!r} must be a positive number, got {width!r}")
    return width
