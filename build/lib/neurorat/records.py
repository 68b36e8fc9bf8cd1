"""Declarations of what a recording holds: every variable, dim, coordinate and attr said once.

A :class:`Schema` lists, for one kind of Dataset (the plus-maze ``recording.nc``, the selection
experiment's ``selection.nc``, a study's metrics), its dims (name, meaning, coords), its
variables (name, dims, units, dtype, a one-line meaning and where the value is read), its
coordinates and its attrs. From that one declaration come

* the Dataset: the dims of each variable (:meth:`Schema.variable`) and its ``long_name`` and
  ``units`` attrs (:meth:`Schema.annotate`);
* the check that a Dataset holds what is declared (:meth:`Schema.problems`);
* the tables of ``docs/recordings.md`` (:func:`dims_table`, :func:`variables_table`,
  :func:`attrs_table`, written between markers by :func:`sync_markdown`).

A circuit's populations are declared by the circuit itself (:meth:`Schema.with_circuit`): their
unit dims, sizes and labels are read from it. The module imports only numpy.
"""

from __future__ import annotations

import dataclasses
import re
from collections.abc import Callable, Iterable, Mapping

import numpy as np

from neurorat._names import unknown_name_message

RECORDED = ("always", "full")
"""When a variable is recorded: by every run (``always``: what the metrics read), or only by a
full recording (``full``)."""
STRING = "str"
"""The dtype of a text variable or coordinate (numpy kind ``U``, ``S`` or ``O``)."""


@dataclasses.dataclass(frozen=True)
class Dim:
    """A dim of a recording: its ``name``, a one-line ``meaning``, and, where the declaration
    fixes them, its ``coords`` (labels) and ``size`` (else they come from the circuit, the maze
    or the protocol, and stay ``None`` here)."""

    name: str
    meaning: str
    coords: tuple | None = None
    size: int | None = None

    def __post_init__(self):
        _check_name(self.name, "dim")
        if self.coords is not None:
            object.__setattr__(self, "coords", tuple(self.coords))
            if self.size is None:
                object.__setattr__(self, "size", len(self.coords))
            elif self.size != len(self.coords):
                raise ValueError(
                    f"dim {self.name!r}: {len(self.coords)} coords for size {self.size}"
                )


@dataclasses.dataclass(frozen=True)
class Variable:
    """A recorded variable (or coordinate, or metric): ``name``, ``dims`` (without the leading
    ``condition`` / ``seed`` of a batch), ``units`` (``""``: none, e.g. a flag or a label;
    ``"1"``: a dimensionless number), a one-line ``meaning``, its ``dtype`` (a numpy dtype name,
    or :data:`STRING`), ``source`` (where the closed loop reads it, a dotted path such as
    ``obs.vision.panel_lit``; ``None`` where the producer needs none) and ``recorded`` (one of
    :data:`RECORDED`)."""

    name: str
    dims: tuple[str, ...]
    units: str
    meaning: str
    dtype: str = "float32"
    source: str | None = None
    recorded: str = "full"

    def __post_init__(self):
        _check_name(self.name, "variable")
        object.__setattr__(self, "dims", tuple(self.dims))
        for dim in self.dims:
            _check_name(dim, f"dim of {self.name!r}")
        if self.recorded not in RECORDED:
            raise ValueError(
                f"variable {self.name!r}: "
                + unknown_name_message("recording level", str(self.recorded), RECORDED)
            )
        if self.dtype != STRING:
            np.dtype(self.dtype)  # a TypeError names the bad dtype

    @property
    def attrs(self) -> dict[str, str]:
        """``long_name`` (the meaning) and, when it has some, ``units``: the variable's attrs
        in a Dataset (CF conventions)."""
        return {"long_name": self.meaning} | ({"units": self.units} if self.units else {})


@dataclasses.dataclass(frozen=True)
class Attr:
    """A Dataset attr: its ``name`` and a one-line ``meaning``."""

    name: str
    meaning: str


@dataclasses.dataclass(frozen=True)
class Schema:
    """What one kind of recording holds (see the module docstring). Names are unique per part
    and every dim a variable uses is declared."""

    name: str
    dims: tuple[Dim, ...] = ()
    variables: tuple[Variable, ...] = ()
    coords: tuple[Variable, ...] = ()
    attrs: tuple[Attr, ...] = ()

    def __post_init__(self):
        for part in ("dims", "variables", "coords", "attrs"):
            entries = tuple(getattr(self, part))
            object.__setattr__(self, part, entries)
            names = [entry.name for entry in entries]
            twice = sorted({n for n in names if names.count(n) > 1})
            if twice:
                raise ValueError(f"schema {self.name!r}: {part} {twice} declared twice")
        declared = {dim.name for dim in self.dims}
        for entry in (*self.variables, *self.coords):
            for dim in entry.dims:
                if dim not in declared:
                    raise ValueError(
                        f"schema {self.name!r}: variable {entry.name!r} uses "
                        + unknown_name_message("dim", dim, declared)
                    )

    # ------------------------------------------------------------------------------ look-up
    def variable(self, name: str) -> Variable:
        """The variable ``name``; a ``KeyError`` names the nearest declared one."""
        for entry in self.variables:
            if entry.name == name:
                return entry
        raise KeyError(
            f"schema {self.name!r}: "
            + unknown_name_message("recorded variable", name, [v.name for v in self.variables])
        )

    def dim(self, name: str) -> Dim:
        """The dim ``name``; a ``KeyError`` names the nearest declared one."""
        for entry in self.dims:
            if entry.name == name:
                return entry
        raise KeyError(
            f"schema {self.name!r}: "
            + unknown_name_message("dim", name, [d.name for d in self.dims])
        )

    def names(self, recorded: str | None = None) -> tuple[str, ...]:
        """Names of the variables, in declaration order (only those ``recorded`` so, if given:
        a ``full`` recording holds every variable, any other run only the ``always`` ones)."""
        if recorded is not None and recorded not in RECORDED:
            raise ValueError(unknown_name_message("recording level", str(recorded), RECORDED))
        return tuple(
            v.name
            for v in self.variables
            if recorded is None or recorded == "full" or v.recorded == recorded
        )

    # ------------------------------------------------------------------------------ building
    def extended(self, dims=(), variables=(), coords=(), attrs=()) -> Schema:
        """This schema with more entries. A dim named like a declared one completes it (its
        ``coords`` and ``size`` fill the declared dim's; the declared meaning stays)."""
        own = {d.name: d for d in self.dims}
        new = []
        for dim in dims:
            if dim.name in own:
                old = own[dim.name]
                own[dim.name] = Dim(
                    old.name,
                    old.meaning,
                    old.coords if old.coords is not None else dim.coords,
                    old.size if old.size is not None else dim.size,
                )
            elif dim.name not in {d.name for d in new}:
                new.append(dim)
        return Schema(
            self.name,
            (*own.values(), *new),
            (*self.variables, *variables),
            (*self.coords, *coords),
            (*self.attrs, *attrs),
        )

    def with_circuit(self, circuit, lead: tuple[str, ...] = ("time",)) -> Schema:
        """This schema with every population of ``circuit`` as a float32 variable over
        ``(*lead, unit dim)`` (its output: a dimensionless rate for rate populations, so no
        ``units``; spiking populations add ``<name>_spikes``, 0/1 per step) and the circuit's
        unit dims, sizes and labels (declared dims keep their meaning)."""
        dims, variables = {}, []
        for name, spec in circuit.populations.items():
            area = f" (area {spec.area})" if spec.area else ""
            dims.setdefault(
                spec.dim, Dim(spec.dim, f"units of {name}{area}", spec.coords, int(spec.n))
            )
            variables.append(
                Variable(
                    name,
                    (*lead, spec.dim),
                    "",
                    f"output of the population {name}{area}",
                    source=f"brain.{name}",
                )
            )
            if getattr(spec, "spiking", False):
                pool = getattr(spec.population, "neurons", None) is not None  # a LIFPool
                if pool:
                    dims.setdefault("neuron", Dim("neuron", "neurons of each unit's spiking pool"))
                variables.append(
                    Variable(
                        f"{name}_spikes",
                        (*lead, spec.dim, *(("neuron",) if pool else ())),
                        "",
                        f"spikes (0/1) of {name}",
                        source=f"brain.{name}_spikes",
                    )  # fmt: skip
                )
        return self.extended(dims=dims.values(), variables=variables)

    # ------------------------------------------------------------------------------ datasets
    def annotate(self, ds):
        """``ds`` with the ``long_name`` and ``units`` attrs of every declared variable and
        coordinate it holds (in place; returned for chaining)."""
        for entry in (*self.variables, *self.coords):
            if entry.name in ds.variables:
                ds[entry.name].attrs.update(entry.attrs)
        return ds

    def problems(self, ds, lead: tuple[str, ...] = (), recorded: str = "full") -> list[str]:
        """Where ``ds`` and this declaration disagree (empty: they agree): variables missing or
        undeclared, dims, dtypes, sizes and labels of dims, coordinates, attrs. ``lead``: the
        batch dims in front of the variables (``("condition", "seed")``; a variable shared by
        the whole batch, such as an input schedule, may lack them); ``recorded``: which
        variables the Dataset should hold (:meth:`names`)."""
        out = []
        wanted = set(self.names(recorded))
        for name in sorted(set(map(str, ds.data_vars)) - {v.name for v in self.variables}):
            out.append(f"variable {name!r} is not declared")
        for name in sorted(wanted - set(map(str, ds.data_vars))):
            out.append(f"variable {name!r} is declared but missing")
        for entry in self.variables:
            if entry.name in ds.data_vars:
                out += _entry_problems(entry, ds[entry.name], (*lead, *entry.dims))
        for entry in self.coords:
            if entry.name not in ds.coords:
                out.append(f"coordinate {entry.name!r} is declared but missing")
            else:
                out += _entry_problems(entry, ds[entry.name], entry.dims, "coordinate")
        declared = {d.name: d for d in self.dims}
        for dim, size in ds.sizes.items():
            if dim in lead:
                continue
            if dim not in declared:
                out.append(f"dim {dim!r} is not declared")
                continue
            d = declared[dim]
            if d.size is not None and d.size != size:
                out.append(f"dim {dim!r} has size {size}, declared {d.size}")
            labels = tuple(ds[dim].values.tolist()) if dim in ds.coords else None
            if d.coords is not None and labels != d.coords:
                out.append(f"dim {dim!r} has coords {labels}, declared {d.coords}")
        attrs = {a.name for a in self.attrs}
        if attrs:
            for name in sorted(set(ds.attrs) - attrs):
                out.append(f"attr {name!r} is not declared")
            for name in sorted(attrs - set(ds.attrs)):
                out.append(f"attr {name!r} is declared but missing")
        return out


# ---------------------------------------------------------------------------------- markdown
def dims_table(schema: Schema, names: Iterable[str] | None = None) -> str:
    """A markdown table of the dims (``names`` only, in that order, if given): dim, size,
    coords, meaning."""
    dims = schema.dims if names is None else [schema.dim(n) for n in names]
    rows = ["| dim | size | coords | meaning |", "|---|---|---|---|"]
    for d in dims:
        size = "" if d.size is None else str(d.size)
        coords = ", ".join(f"`{c}`" for c in d.coords) if d.coords is not None else ""
        rows.append(f"| `{d.name}` | {size} | {coords} | {_cell(d.meaning)} |")
    return "\n".join(rows)


def variables_table(
    schema: Schema, select: Callable[[Variable], bool] | None = None, coords: bool = False
) -> str:
    """A markdown table of the variables (or, with ``coords``, the coordinates) for which
    ``select`` is true: name, dims, dtype, units, meaning, and whether every run records it."""
    entries = schema.coords if coords else schema.variables
    rows = ["| name | dims | dtype | units | meaning |", "|---|---|---|---|---|"]
    for v in entries:
        if select is not None and not select(v):
            continue
        always = " *(every run)*" if v.recorded == "always" and not coords else ""
        dims = ", ".join(v.dims) if v.dims else "(scalar)"
        units = f"`{v.units}`" if v.units else ""
        rows.append(f"| `{v.name}` | {dims} | {v.dtype} | {units} | {_cell(v.meaning)}{always} |")
    return "\n".join(rows)


def attrs_table(schema: Schema) -> str:
    """A markdown table of the attrs: name, meaning."""
    rows = ["| attr | meaning |", "|---|---|"]
    rows += [f"| `{a.name}` | {_cell(a.meaning)} |" for a in schema.attrs]
    return "\n".join(rows)


_BLOCK = re.compile(
    r"(<!-- generated: (?P<key>[\w.]+) -->\n)(?P<body>.*?)(<!-- end generated -->)", re.S
)


def sync_markdown(text: str, tables: Mapping[str, str]) -> str:
    """``text`` with each block ``<!-- generated: KEY -->`` ... ``<!-- end generated -->``
    replaced by ``tables[KEY]``; a marker whose key is not in ``tables``, or a key of
    ``tables`` with no marker, is a ``ValueError``."""
    found = [m.group("key") for m in _BLOCK.finditer(text)]
    for key in found:
        if key not in tables:
            raise ValueError(unknown_name_message("generated table", key, tables))
    missing = sorted(set(tables) - set(found))
    if missing:
        raise ValueError(f"no <!-- generated: KEY --> block for tables {missing}")

    def block(match):
        return match.group(1) + tables[match.group("key")].rstrip("\n") + "\n" + match.group(4)

    return _BLOCK.sub(block, text)


# ---------------------------------------------------------------------------------- helpers
def _check_name(name, what: str) -> None:
    if not isinstance(name, str) or not name:
        raise ValueError(f"{what} name must be a non-empty string, got {name!r}")


def _cell(text: str) -> str:
    return str(text).replace("|", "\\|").replace("\n", " ")


def _entry_problems(entry: Variable, da, dims, what: str = "variable") -> list[str]:
    out = []
    if tuple(da.dims) not in (tuple(dims), entry.dims):  # without the lead: shared by the batch
        out.append(f"{what} {entry.name!r} has dims {tuple(da.dims)}, declared {tuple(dims)}")
    kind = da.dtype.kind
    if entry.dtype == STRING:
        if kind not in "USO":
            out.append(f"{what} {entry.name!r} has dtype {da.dtype}, declared text")
    elif da.dtype != np.dtype(entry.dtype):
        out.append(f"{what} {entry.name!r} has dtype {da.dtype}, declared {entry.dtype}")
    return out
