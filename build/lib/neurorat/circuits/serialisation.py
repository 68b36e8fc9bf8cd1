"""A circuit description as JSON text, and back, exactly.

``from_json(to_json(c)) == c`` holds for every description: weights are written as the exact
decimal form of each float32 value, and every population, output function and learning rule
(frozen dataclasses) as its type name and constructor fields. Types are looked up by name in a
registry: neurorat's populations, output functions and learning rules are known, a learning rule
registers itself when its class is defined, and :func:`register_type` adds any other frozen
dataclass (a population type of your own).

The format (``"format": "neurorat.circuit/1"``)::

    {"format": ..., "name": ..., "inputs": [{name, size, dim, coords, area}],
     "parameters": [{name, default, low, high, doc}],   # an infinite bound is null
     "populations": [{name, n, area, dim, coords, "population": OBJECT}],
     "projections": [{name, source, target, pattern, modulation, "weight": ARRAY,
                      transfer, width, "rule": OBJECT or null, modulator}],
     "included": [{circuit, prefix, sources, area}]}

    OBJECT = {"type": "LeakyIntegrator", "fields": {"n": 3, "tau": 0.02, ...}}
    ARRAY  = {"array": {"dtype": "float32", "shape": [...], "data": [flat values]}}
"""

from __future__ import annotations

import dataclasses
import json
import math

import numpy as np

from neurorat._names import unknown_name_message
from neurorat.circuits.errors import CircuitError

FORMAT = "neurorat.circuit/1"
"""The format tag of the JSON text."""

_TYPES: dict[str, type] = {}


def register_type(cls: type) -> type:
    """Make the frozen dataclass ``cls`` (a population type, an output function) known to
    :func:`from_json` by its class name; returns ``cls`` (usable as a decorator)."""
    if not dataclasses.is_dataclass(cls) or not isinstance(cls, type):
        raise TypeError(f"only dataclasses can be registered, got {cls!r}")
    _TYPES[cls.__name__] = cls
    return cls


def known_types() -> dict[str, type]:
    """Every type name :func:`from_json` can rebuild."""
    from neurorat import populations
    from neurorat.circuits.plasticity import RULES

    known = {name: getattr(populations, name) for name in populations.__all__}
    known = {k: v for k, v in known.items() if dataclasses.is_dataclass(v)}
    return {**known, **RULES, **_TYPES}


# ---------------------------------------------------------------------- values
def encode_value(value):
    """A field value as JSON: plain numbers, strings and None as they are, arrays (NumPy, JAX
    or NumPy scalars) as ``{"array": ...}``, dataclasses as ``{"type", "fields"}``, tuples as
    ``{"tuple": [...]}``."""
    if value is None or isinstance(value, bool | str):
        return value
    if isinstance(value, int):
        return value
    if isinstance(value, float):
        return {"float": repr(value)} if not math.isfinite(value) else value
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return encode_object(value)
    if isinstance(value, tuple):
        return {"tuple": [encode_value(v) for v in value]}
    if isinstance(value, list):
        return [encode_value(v) for v in value]
    if hasattr(value, "shape") and hasattr(value, "dtype"):
        return {"array": encode_array(value)}
    raise CircuitError(
        f"cannot write {value!r} ({type(value).__name__}) in a circuit description: fields hold "
        "numbers, strings, arrays or frozen dataclasses"
    )


def decode_value(data):
    """The inverse of :func:`encode_value`."""
    if isinstance(data, list):
        return [decode_value(v) for v in data]
    if not isinstance(data, dict):
        return data
    if "array" in data:
        return decode_array(data["array"])
    if "tuple" in data:
        return tuple(decode_value(v) for v in data["tuple"])
    if "float" in data:
        return float(data["float"])
    return decode_object(data)


def encode_object(obj) -> dict:
    """A frozen dataclass as ``{"type": name, "fields": {...}}`` (its constructor fields)."""
    name = type(obj).__name__
    known = known_types()
    if known.get(name) is not type(obj):
        name = f"{type(obj).__module__}.{type(obj).__qualname__}"  # readable, not loadable
    fields = {f.name: encode_value(getattr(obj, f.name)) for f in dataclasses.fields(obj)}
    return {"type": name, "fields": fields}


def decode_object(data: dict):
    """Rebuild a dataclass written by :func:`encode_object` from the type registry."""
    known = known_types()
    name = data.get("type")
    if name not in known:
        raise CircuitError(
            unknown_name_message("type", str(name), known)
            + "; register your own types with neurorat.circuits.register_type"
        )
    fields = {k: decode_value(v) for k, v in data.get("fields", {}).items()}
    return known[name](**fields)


def encode_array(value) -> dict:
    """An array as its dtype, shape and flat values (exact for float32 and float64)."""
    a = np.asarray(value)
    flat = [_number(x) for x in a.ravel().tolist()]
    return {"dtype": str(a.dtype), "shape": list(a.shape), "data": flat}


def decode_array(data: dict) -> np.ndarray:
    """The inverse of :func:`encode_array` (a read-only array)."""
    values = [float(x) if isinstance(x, str) else x for x in data["data"]]
    a = np.array(values, dtype=data["dtype"]).reshape(data["shape"])
    a.flags.writeable = False
    return a


def _number(x):
    if isinstance(x, float) and not math.isfinite(x):
        return repr(x)
    return x


# ---------------------------------------------------------------------- descriptions
def description_to_data(d) -> dict:
    """A :class:`~neurorat.circuits.CircuitDescription` as JSON-able data."""

    def bound(x):
        return None if math.isinf(x) else x

    return {
        "format": FORMAT,
        "name": d.name,
        "inputs": [
            {
                "name": s.name,
                "size": s.size,
                "dim": s.dim,
                "coords": _coords(s.coords),
                "area": s.area,
            }
            for s in d.input_specs
        ],
        "parameters": [
            {
                "name": s.name,
                "default": s.default,
                "low": bound(s.low),
                "high": bound(s.high),
                "doc": s.doc,
            }
            for s in d.parameter_specs
        ],
        "populations": [
            {
                "name": s.name,
                "n": s.n,
                "area": s.area,
                "dim": s.dim,
                "coords": _coords(s.coords),
                "population": encode_object(s.population),
            }
            for s in d.population_specs
        ],
        "projections": [
            {
                "name": p.name,
                "source": p.source,
                "target": p.target,
                "pattern": p.pattern,
                "modulation": [[m, k] for m, k in p.modulation],
                "weight": {"array": encode_array(p.weight)},
                "transfer": p.transfer,
                "width": p.width,
                "rule": None if p.rule is None else encode_object(p.rule),
                "modulator": p.modulator,
            }
            for p in d.projection_specs
        ],
        "included": [
            {
                "circuit": i.circuit,
                "prefix": i.prefix,
                "sources": [list(pair) for pair in i.sources],
                "area": i.area,
            }
            for i in d.included
        ],
    }


def description_from_data(data: dict):
    """Rebuild a description from :func:`description_to_data`'s output."""
    from neurorat.circuits.description import CircuitDescription
    from neurorat.circuits.projection import Projection
    from neurorat.circuits.specs import Inclusion, InputSpec, ParameterSpec, PopulationSpec

    if not isinstance(data, dict) or data.get("format") != FORMAT:
        found = data.get("format") if isinstance(data, dict) else type(data).__name__
        raise CircuitError(
            f"not a neurorat circuit description (format {found!r}, need {FORMAT!r})"
        )

    def tup(coords):
        return None if coords is None else tuple(coords)

    def bound(x, default):
        return default if x is None else float(x)

    return CircuitDescription(
        name=data["name"],
        input_specs=tuple(
            InputSpec(s["name"], s["size"], s["dim"], tup(s["coords"]), s.get("area"))
            for s in data["inputs"]
        ),
        population_specs=tuple(
            PopulationSpec(
                s["name"],
                s["n"],
                s["area"],
                s["dim"],
                tup(s["coords"]),
                decode_object(s["population"]),
            )
            for s in data["populations"]
        ),
        projection_specs=tuple(
            Projection(
                p["name"],
                p["source"],
                p["target"],
                p["pattern"],
                tuple((m, float(k)) for m, k in p["modulation"]),
                decode_value(p["weight"]),
                p["transfer"],
                p["width"],
                None if p["rule"] is None else decode_object(p["rule"]),
                p["modulator"],
            )
            for p in data["projections"]
        ),
        parameter_specs=tuple(
            ParameterSpec(
                s["name"],
                float(s["default"]),
                bound(s["low"], -math.inf),
                bound(s["high"], math.inf),
                s["doc"],
            )
            for s in data["parameters"]
        ),
        included=tuple(
            Inclusion(i["circuit"], i["prefix"], tuple(tuple(p) for p in i["sources"]), i["area"])
            for i in data["included"]
        ),
    )


def to_json(d, indent: int | None = None) -> str:
    """The description ``d`` as JSON text (see the module docstring for the format)."""
    return json.dumps(description_to_data(d), indent=indent, allow_nan=False)


def from_json(text: str):
    """The description written by :func:`to_json`."""
    try:
        data = json.loads(text)
    except json.JSONDecodeError as error:
        raise CircuitError(f"not a circuit description: invalid JSON ({error})") from None
    return description_from_data(data)


def _coords(coords):
    return None if coords is None else list(coords)
