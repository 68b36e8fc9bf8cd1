"""Lesions resolved against a circuit description, once, at the API boundary.

:func:`resolve_lesion` turns a lesion in any accepted form (its string form, a
:class:`~neurorat.Lesion`, ``None``) into a :class:`ResolvedLesion`: every term mapped to the
targets it acts on (names checked, with the nearest valid name when one is unknown), gains in
[0, 1], parameter levels in their range, no target twice at overlapping times and, given the
run's length, no window that would never act. The compiled circuit (its gain table), the
diagram, the NeuroML export and the studies read only this resolved form; handing a
``ResolvedLesion`` to any of them (or to :func:`resolve_lesion` again) uses it as it is.

How names resolve (:mod:`neurorat.lesion` has the grammar):

* a parameter (``dopamine=0.05``) sets its level; it needs one and takes no window;
* an input, population or projection name acts on it; an area on every population in it;
* a short name matches by suffix inside included sub-circuits: ``stn`` is every ``<prefix>.stn``,
  ``gpe->stn`` every ``<prefix>.gpe-><prefix>.stn`` within one sub-circuit;
* ``learning(<projection>)`` (the same projection names) scales the weight change of a plastic
  projection: 0 (the default) stops learning, ``=0.5`` halves it, a window limits it in time.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping

import numpy as np

from neurorat._names import unknown_name_message
from neurorat.circuits.description import CircuitDescription, as_description, learning_target
from neurorat.lesion import (
    Lesion,
    LesionError,
    LesionTerm,
    check_gain,
    check_repeats,
    check_windows,
    unknown_target,
)

KINDS = ("gain", "learning", "parameter")
"""What a resolved term does: a gain on inputs, populations or projections; a gain on the
learning of plastic projections; a parameter level."""


@dataclasses.dataclass(frozen=True)
class ResolvedTerm:
    """One lesion term and what it acts on: ``kind`` (one of :data:`KINDS`) and the lesion-table
    names of its ``targets`` (``learning(<projection>)`` for a learning term)."""

    term: LesionTerm
    kind: str
    targets: tuple[str, ...]

    @property
    def value(self) -> float:
        """The gain (0 when the term gives none) or the parameter level."""
        return float(self.term.value) if self.kind == "parameter" else check_gain(self.term)


@dataclasses.dataclass(frozen=True)
class ResolvedLesion:
    """A lesion resolved against one circuit description (from :func:`resolve_lesion`).

    ``lesion`` is the parsed lesion, ``circuit`` the description it was resolved against,
    ``dt`` the step a window in ``steps`` counts (``None``: no such window allowed in the
    table), ``terms`` each term with its targets, and ``checked`` the run ``(duration, dt,
    steps)`` its windows were checked against (``None``: not checked).
    """

    lesion: Lesion
    circuit: CircuitDescription = dataclasses.field(repr=False)
    dt: float | None
    terms: tuple[ResolvedTerm, ...]
    checked: tuple | None = dataclasses.field(default=None, compare=False)

    def __str__(self) -> str:
        return str(self.lesion)

    @property
    def is_sham(self) -> bool:
        """True when the lesion changes nothing."""
        return self.lesion.is_sham

    @property
    def mapping(self) -> dict[str, tuple[str, ...]]:
        """Human-readable: each term's text -> the names it acts on."""
        return {str(r.term): r.targets for r in self.terms}

    @property
    def parameters(self) -> dict[str, float]:
        """The parameter levels the lesion sets."""
        return {n: r.value for r in self.terms if r.kind == "parameter" for n in r.targets}

    @property
    def windowed(self) -> bool:
        """Whether any gain acts only inside a time window."""
        return any(r.term.has_window for r in self.terms if r.kind != "parameter")

    def parameter_values(self) -> dict[str, float]:
        """The circuit parameters a run with this lesion uses: the defaults, overridden by the
        lesion's parameter terms (for provenance)."""
        values = {s.name: s.default for s in self.circuit.parameter_specs}
        values.update(self.parameters)
        return values

    def gains(self) -> dict[str, float]:
        """Each lesioned target -> its gain with every window taken as active (the product of
        its terms' gains), as the diagram and a static export show it."""
        out: dict[str, float] = {}
        for r in self.terms:
            if r.kind == "parameter":
                continue
            for name in r.targets:
                out[name] = out.get(name, 1.0) * r.value
        return out

    def rows(self) -> dict[str, list[tuple[float, float, float]]]:
        """Each lesioned target -> its ``(gain, start, stop)`` entries, windows in seconds."""
        out: dict[str, list[tuple[float, float, float]]] = {}
        for r in self.terms:
            if r.kind == "parameter":
                continue
            start, stop = r.term.window_seconds(self.dt)
            for name in r.targets:
                out.setdefault(name, []).append((r.value, start, stop))
        return out

    @property
    def entries(self) -> int:
        """Entries per target the gain table needs (``K``)."""
        return max([1] + [len(v) for v in self.rows().values()])

    def table(self, entries: int | None = None) -> np.ndarray:
        """The ``(n_targets, K, 3)`` gain table the compiled step reads (targets in the order
        of :attr:`~neurorat.circuits.CircuitDescription.lesion_targets`; unused entries are
        ``(1, -inf, inf)``). ``entries`` (at least :attr:`entries`) sizes ``K``."""
        rows = self.rows()
        k = self.entries
        if entries is not None:
            if entries < k:
                raise LesionError(f"lesion {self.lesion} needs {k} table entries, {entries} given")
            k = entries
        targets = self.circuit.lesion_targets
        table = np.tile(np.array([1.0, -np.inf, np.inf], np.float32), (len(targets), k, 1))
        for i, name in enumerate(targets):
            for j, entry in enumerate(rows.get(name, ())):
                table[i, j] = entry
        return table


def resolve_lesion(lesion, circuit, dt: float | None = None, *, steps: int | None = None,
                   what: str = "the run") -> ResolvedLesion:  # fmt: skip
    """Resolve ``lesion`` against ``circuit`` (a description or a builder), once.

    ``lesion`` is a string of the grammar (:mod:`neurorat.lesion`), a
    :class:`~neurorat.Lesion`, ``None`` (sham) or a :class:`ResolvedLesion` (used as it is
    when it was resolved against an equal circuit and the same ``dt``). ``dt`` is the step a
    window in ``steps`` counts; with the run's ``steps`` a window that would never act in it is
    refused (:func:`~neurorat.lesion.check_windows`; ``what`` names the run in the message).
    A list or dict is refused: a batch of lesions is explicit (``conditions=``). Raises
    :class:`~neurorat.LesionError` naming the bad part and the nearest valid name.
    """
    d = as_description(circuit)
    if isinstance(lesion, ResolvedLesion):
        resolved = _reuse(lesion, d, dt)
    else:
        if isinstance(lesion, list | tuple | Mapping):
            raise LesionError(
                f"one lesion was expected, got a {type(lesion).__name__}: give a batch of "
                "lesions as conditions=[...] (a list) or conditions={name: lesion} (a dict), "
                "which adds a 'condition' dim, or combine terms with '+'"
            )
        parsed = Lesion.parse(lesion)
        terms = tuple(_resolve_term(term, d) for term in parsed.terms)
        check_repeats([(r.term, (r.kind, r.targets)) for r in terms], dt)
        resolved = ResolvedLesion(parsed, d, None if dt is None else float(dt), terms)
    if steps is not None:
        run = (float(steps) * float(dt), float(dt), int(steps))
        if resolved.checked != run:
            check_windows(resolved.lesion, run[0], run[1], steps=run[2], what=what)
            resolved = dataclasses.replace(resolved, checked=run)
    return resolved


def _reuse(resolved: ResolvedLesion, d: CircuitDescription, dt) -> ResolvedLesion:
    if resolved.circuit != d:
        raise LesionError(
            f"lesion {resolved.lesion} was resolved against circuit {resolved.circuit.name!r}, "
            f"not {d.name!r}: resolve it against the circuit that runs it"
        )
    if dt is not None and resolved.dt is not None and float(dt) != resolved.dt:
        if any(r.term.unit == "steps" for r in resolved.terms):
            raise LesionError(
                f"lesion {resolved.lesion} counts windows in steps of {resolved.dt:g} s, but "
                f"this run's steps are {float(dt):g} s: resolve it for this run"
            )
    if dt is not None and resolved.dt is None:  # windows in steps and seconds now compare
        check_repeats([(r.term, (r.kind, r.targets)) for r in resolved.terms], dt)
        return dataclasses.replace(resolved, dt=float(dt))
    return resolved


def _resolve_term(term: LesionTerm, d: CircuitDescription) -> ResolvedTerm:
    parameters = d.parameters
    if term.learning:
        check_gain(term)
        names = _projection_names(term, d, d.plastic)
        return ResolvedTerm(term, "learning", tuple(learning_target(n) for n in names))
    named = parameter_names(d, term.target)
    if named:
        if term.value is None:
            raise LesionError(
                f"lesion {str(term)!r} sets parameter {term.target!r} and needs a level, "
                f"e.g. '{term.target}=0.05'"
            )
        if term.has_window:
            raise LesionError(f"parameter lesion {str(term)!r} cannot have a time window")
        for name in named:
            spec = parameters[name]
            if not spec.low <= term.value <= spec.high:
                raise LesionError(
                    f"{term.target}={term.value:g} is outside the allowed range "
                    f"[{spec.low:g}, {spec.high:g}]"
                )
        return ResolvedTerm(term, "parameter", named)
    check_gain(term)
    projections = d.projections
    if term.is_projection:
        return ResolvedTerm(term, "gain", _projection_names(term, d, projections))
    populations, inputs = d.populations, d.inputs
    if term.target in populations or term.target in inputs or term.target in projections:
        return ResolvedTerm(term, "gain", (term.target,))
    areas = d.areas
    if term.target in areas:
        return ResolvedTerm(term, "gain", tuple(areas[term.target]))
    suffixed = tuple(n for n in populations if n.endswith("." + term.target))
    if suffixed:  # "stn" lesions every included STN ("dorsal.stn", "ventral.stn")
        return ResolvedTerm(term, "gain", suffixed)
    short = {n.rsplit(".", 1)[1] for n in [*populations, *parameters] if "." in n}
    valid = {*populations, *inputs, *areas, *parameters, *short}
    raise unknown_target(term, sorted(valid))


def parameter_names(d: CircuitDescription, name: str) -> tuple[str, ...]:
    """The circuit parameters ``name`` sets: itself, or every ``"<prefix>.<name>"`` of the
    circuits included with their own parameters (``dopamine`` -> ``dorsal.dopamine``,
    ``ventral.dopamine``); empty when it names none."""
    parameters = d.parameters
    if name in parameters:
        return (name,)
    return tuple(n for n in parameters if n.endswith("." + name))


def _projection_names(term: LesionTerm, d: CircuitDescription, allowed) -> tuple[str, ...]:
    """The projections (among ``allowed``) a projection term names: itself, or by suffix in
    every included sub-circuit (``gpe->stn`` is ``dorsal.gpe->dorsal.stn`` and
    ``ventral.gpe->ventral.stn``)."""
    if term.target in allowed:
        return (term.target,)
    if term.is_projection:
        source, target = term.target.split("->")
        suffixed = tuple(
            n
            for n, p in allowed.items()
            if p.source.endswith("." + source)
            and p.target.endswith("." + target)
            and p.source.rsplit(".", 1)[0] == p.target.rsplit(".", 1)[0]
        )
        if suffixed:
            return suffixed
    if term.learning:
        if term.target in d.projections:
            plastic = ", ".join(repr(n) for n in allowed) or "none"
            raise LesionError(
                f"in lesion {str(term)!r}: projection {term.target!r} is not plastic, so it has no "
                f"learning to lesion (plastic projections: {plastic})"
            )
        raise LesionError(
            f"in lesion {str(term)!r}: "
            + unknown_name_message("plastic projection", term.target, allowed)
        )
    raise unknown_target(term, allowed)
