"""Typed, validated parameters, each declared once: name, type, default, range, meaning, source.

A parameter class is a frozen dataclass whose every field is declared with :func:`field`::

    @parameter_set
    class MotorParams:
        fap_duration: float = field(0.4, low=0.0, units="s", doc="...", source="...")

Constructing one checks every value (its type, that it is finite, its range or choices) and
raises :class:`ParameterError` naming the parameter and its range. The class is a JAX pytree
(fields declared ``static=True`` are part of the compiled program's key, the rest are leaves):
JAX rebuilds it from its leaves without calling ``__init__``, so tracers and stacked batches
pass through transformations unchecked, and only what a user builds is checked.

A :class:`ParameterSpace` gathers the parameters of a whole model under dotted paths
(``motor.fap_duration``, ``hippocampus.place_width``, ``dorsal.dopamine``); it resolves a path,
suggesting the nearest valid one (:func:`neurorat._core.names.unknown_name_message`), checks a mapping
of settings, parses ``path=value`` text (the command line's ``--set``) and splits the parameter
settings out of a lesion (the lesion grammar's ``path=value`` terms, ``docs/lesions.md``).
"""

from __future__ import annotations

import dataclasses
import json
import math
from collections.abc import Iterable, Mapping

import jax
import numpy as np

from neurorat._core.modules import pytree_dataclass
from neurorat._core.names import unknown_name_message
from neurorat.errors import ParameterError

KINDS = ("float", "int", "bool", "str", "array")
"""The declared types of a parameter (a field's annotation names one of them; ``jax.Array`` and
``np.ndarray`` are ``array``)."""

_ANNOTATIONS = {"float": "float", "int": "int", "bool": "bool", "str": "str"}


@dataclasses.dataclass(frozen=True)
class ParameterSpec:
    """The declaration of one parameter.

    ``name`` is the field name in its class (or the dotted path in a :class:`ParameterSpace`);
    ``kind`` one of :data:`KINDS`; ``low`` / ``high`` inclusive bounds (``positive``: strictly
    above 0); ``choices`` the allowed values of a ``str``; ``shape`` that of an ``array``;
    ``static`` parameters change array shapes or the compiled program (the rest are pytree
    leaves: changing them never recompiles, and a batch of values vmaps); ``units``, ``doc``
    (one line) and ``source`` (where the default comes from) are for people.
    """

    name: str
    kind: str
    default: object
    low: float = -math.inf
    high: float = math.inf
    positive: bool = False
    choices: tuple | None = None
    shape: tuple | None = None
    static: bool = False
    units: str = ""
    doc: str = ""
    source: str = ""

    def renamed(self, name: str) -> ParameterSpec:
        """The same declaration under another name (its dotted path in a space)."""
        return dataclasses.replace(self, name=name)

    def range_text(self) -> str:
        """The allowed values, as a message and the docs show them: ``[0, 1]``, ``(0, inf)``,
        ``one of 'a', 'b'``, ``true or false``."""
        if self.kind == "bool":
            return "true or false"
        if self.choices is not None:
            return "one of " + ", ".join(repr(c) for c in self.choices)
        if self.kind == "str":
            return "any text"
        low = (
            "(0" if self.positive else f"[{_number(self.low)}" if self.low > -math.inf else "(-inf"
        )
        high = f"{_number(self.high)}]" if self.high < math.inf else "inf)"
        return f"{low}, {high}"

    def check(self, value, name: str | None = None, *, convert: bool = True):
        """``value`` checked against the declaration and converted (an ``int`` given for a
        ``float`` becomes a ``float``; with ``convert``, an array becomes a float32 JAX array);
        raises :class:`ParameterError` naming the parameter (``name``, default its own) and its
        range. Traced values (inside ``jit`` / ``vmap``) pass unchecked."""
        name = self.name if name is None else name
        if isinstance(value, jax.core.Tracer):
            return value
        if self.kind == "bool":
            if not isinstance(value, bool | np.bool_):
                raise ParameterError(f"parameter {name!r} must be true or false, got {value!r}")
            return bool(value)
        if self.kind == "str":
            if not isinstance(value, str):
                raise ParameterError(f"parameter {name!r} must be text, got {value!r}")
            if self.choices is not None and value not in self.choices:
                raise ParameterError(
                    f"parameter {name!r}: " + unknown_name_message("value", value, self.choices)
                )
            return value
        if self.kind == "array":
            return self._check_array(value, name, convert)
        if isinstance(value, bool | np.bool_) or not _is_number(value):
            what = "an integer" if self.kind == "int" else "a number"
            raise ParameterError(f"parameter {name!r} must be {what}, got {value!r}")
        if np.ndim(value) == 0:
            number = float(value)
            if self.kind == "int":
                if not number.is_integer():
                    raise ParameterError(f"parameter {name!r} must be an integer, got {value!r}")
                value = int(number)
            elif isinstance(value, int | np.integer):
                value = number
        self._check_range(np.asarray(value, float), name)
        return value

    def parse(self, text: str, name: str | None = None):
        """The value written as ``text`` (a command line's ``--set path=text``), checked:
        a number, an integer, ``true``/``false``, text, or comma-separated numbers for an
        array (in row order: ``motor.restless_turn=0.4,-0.2``)."""
        from neurorat._core.seeds import is_digits
        from neurorat.lesion import ascii_float

        name = self.name if name is None else name
        text = text.strip()
        try:
            if self.kind == "bool":
                words = {"true": True, "1": True, "yes": True, "false": False, "0": False,
                         "no": False}  # fmt: skip
                value = words[text.lower()]
            elif self.kind == "str":
                value = text
            elif self.kind == "array":
                value = np.array([ascii_float(x) for x in text.split(",")], np.float32)
                if self.shape is not None and value.size == math.prod(self.shape):
                    value = value.reshape(self.shape)
            elif self.kind == "int":
                if not is_digits(text.lstrip("+-")):
                    raise ValueError(text)
                value = int(text)
            else:
                value = ascii_float(text)
        except (KeyError, ValueError):
            expected = {
                "bool": "true or false",
                "int": "an integer",
                "float": "a number",
                "array": f"{math.prod(self.shape or (1,))} comma-separated numbers",
            }[self.kind]
            raise ParameterError(f"parameter {name!r} must be {expected}, got {text!r}") from None
        return self.check(value, name)

    def _check_array(self, value, name, convert):
        try:
            array = np.asarray(value, dtype=np.float32)
        except (TypeError, ValueError):
            raise ParameterError(
                f"parameter {name!r} must be an array of numbers of shape {self.shape}, "
                f"got {value!r}"
            ) from None
        shape = tuple(self.shape or ())
        if array.shape[array.ndim - len(shape) :] != shape or array.ndim < len(shape):
            raise ParameterError(
                f"parameter {name!r} must have shape {shape} (a batch may add leading axes), "
                f"got shape {array.shape}"
            )
        self._check_range(array, name)
        if not convert or (isinstance(value, jax.Array) and value.dtype == np.float32):
            return value
        return jax.numpy.asarray(array)

    def _check_range(self, values: np.ndarray, name: str) -> None:
        bad = ~np.isfinite(values)
        if np.any(bad):
            raise ParameterError(
                f"parameter {name!r} must be finite, got {_number(values[bad].flat[0])}"
            )
        low = values <= 0 if self.positive else values < self.low
        outside = low | (values > self.high)
        if np.any(outside):
            shown = _number(values[outside].flat[0])
            raise ParameterError(
                f"{name}={shown} is outside the allowed range {self.range_text()} of parameter "
                f"{name!r}" + (f" ({self.doc})" if self.doc else "")
            )

    def to_json(self, value):
        """``value`` as plain JSON (numbers, text, nested lists)."""
        return _plain(value)


def field(
    default,
    *,
    low: float | None = None,
    high: float | None = None,
    positive: bool = False,
    choices: Iterable | None = None,
    static: bool = False,
    units: str = "",
    doc: str = "",
    source: str = "",
):
    """A parameter field of a :func:`parameter_set` class: its ``default`` (a nested tuple for an
    array), inclusive bounds ``low`` / ``high`` (``positive``: strictly above 0), the allowed
    ``choices`` of a text parameter, whether it is ``static`` (part of the compiled program:
    sizes, structure), and its ``units``, one-line ``doc`` and ``source``."""
    declared = {
        "low": -math.inf if low is None else float(low),
        "high": math.inf if high is None else float(high),
        "positive": bool(positive),
        "choices": None if choices is None else tuple(choices),
        "static": bool(static),
        "units": units,
        "doc": doc,
        "source": source,
    }
    metadata = {"parameter": declared, "static": bool(static)}
    if isinstance(default, list | np.ndarray):
        raise TypeError("give an array parameter's default as a (nested) tuple")
    return dataclasses.field(default=default, metadata=metadata)


def parameter_set(cls=None, *, pytree: bool = True):
    """Make ``cls`` a frozen dataclass of declared parameters (every field from :func:`field`)
    whose constructor checks every value; with ``pytree`` (the default) also a JAX pytree whose
    non-static fields are leaves. ``cls.__parameters__`` maps field names to their
    :class:`ParameterSpec`."""

    def wrap(cls):
        def __post_init__(self):
            for name, spec in self.__parameters__.items():
                value = spec.check(getattr(self, name), f"{type(self).__name__}.{name}")
                object.__setattr__(self, name, value)

        cls.__post_init__ = __post_init__  # before dataclass(): its __init__ then calls it
        if pytree:
            cls = pytree_dataclass(cls, checked=True)  # JAX rebuilds it unchecked
        else:
            cls = dataclasses.dataclass(frozen=True)(cls)
        specs = {}
        for f in dataclasses.fields(cls):
            if "parameter" not in f.metadata:
                raise TypeError(
                    f"{cls.__name__}.{f.name} must be declared with neurorat.parameters.field()"
                )
            annotation = f.type.__name__ if isinstance(f.type, type) else str(f.type).strip()
            kind = _ANNOTATIONS.get(annotation, "array")
            shape = np.shape(f.default) if kind == "array" else None
            spec = ParameterSpec(f.name, kind, f.default, shape=shape, **f.metadata["parameter"])
            spec.check(f.default, f"{cls.__name__}.{f.name}", convert=False)  # loud at import
            specs[f.name] = spec
        cls.__parameters__ = specs
        return cls

    return wrap if cls is None else wrap(cls)


def specs(cls_or_instance) -> dict[str, ParameterSpec]:
    """The declarations of a :func:`parameter_set` class (or of an instance's class)."""
    cls = cls_or_instance if isinstance(cls_or_instance, type) else type(cls_or_instance)
    try:
        return dict(cls.__parameters__)
    except AttributeError:
        raise TypeError(f"{cls.__name__} is not a parameter set") from None


def values(instance) -> dict:
    """A parameter set's values as plain JSON (field name -> value)."""
    return {name: _plain(getattr(instance, name)) for name in specs(instance)}


# ------------------------------------------------------------------------------ a whole model
class ParameterSpace(Mapping):
    """Every settable parameter of a model under its dotted path (a read-only mapping path ->
    :class:`ParameterSpec`), with ``aliases``: short or alternative paths that stand for one or
    more paths (``dopamine`` for ``dorsal.dopamine`` and ``ventral.dopamine``).

    ``namespaces`` are the first path components that only parameters use (``motor``,
    ``hippocampus``...): a lesion term under one of them is a parameter setting, so a misspelt
    one is refused with the nearest parameter path rather than taken for a population.
    """

    def __init__(
        self,
        declared: Mapping[str, ParameterSpec],
        aliases: Mapping[str, tuple[str, ...]] | None = None,
        namespaces: Iterable[str] = (),
    ):
        self._specs = {path: spec.renamed(path) for path, spec in declared.items()}
        self.aliases = {k: tuple(v) for k, v in (aliases or {}).items()}
        for alias, paths in self.aliases.items():
            missing = [p for p in paths if p not in self._specs]
            if missing or alias in self._specs:
                raise ValueError(f"alias {alias!r} must name declared paths, got {paths}")
        self.namespaces = frozenset(namespaces)

    def __getitem__(self, path):
        return self._specs[path]

    def __iter__(self):
        return iter(self._specs)

    def __len__(self):
        return len(self._specs)

    @property
    def names(self) -> list[str]:
        """Every path and alias a setting may use."""
        return [*self._specs, *self.aliases]

    def knows(self, path: str) -> bool:
        """Whether ``path`` names parameters (a path or an alias)."""
        return path in self._specs or path in self.aliases

    def resolve(self, path: str) -> tuple[str, ...]:
        """The declared paths ``path`` stands for; :class:`ParameterError` with the nearest valid
        name when it names none."""
        if path in self._specs:
            return (path,)
        if path in self.aliases:
            return self.aliases[path]
        raise ParameterError(unknown_name_message("parameter", str(path), self.names))

    def check(self, settings: Mapping | None) -> dict:
        """``settings`` (path or alias -> value) as declared path -> checked value; refuses an
        unknown name, a bad value, or two names setting the same parameter."""
        if settings is None:
            return {}
        if not isinstance(settings, Mapping):
            raise ParameterError(
                f"parameters must map parameter paths to values, got {type(settings).__name__}"
            )
        out, given = {}, {}
        for name, value in settings.items():
            if not isinstance(name, str):
                raise ParameterError(f"a parameter path is text, got {name!r}")
            for path in self.resolve(name):
                if path in out:
                    raise ParameterError(
                        f"parameter {path!r} is set twice ({given[path]!r} and {name!r}): "
                        "set each parameter once"
                    )
                out[path], given[path] = self._specs[path].check(value, name), name
        return out

    def parse(self, text: str) -> dict:
        """``"path=value"`` (one ``--set``) as declared path -> checked value."""
        name, sep, value = str(text).partition("=")
        name = name.strip()
        if not sep or not name or not value.strip():
            raise ParameterError(
                f"expected PATH=VALUE (e.g. 'motor.fap_duration=0.5'), got {text!r}"
            )
        return {path: self._specs[path].parse(value, name) for path in self.resolve(name)}

    def parse_all(self, texts: Iterable[str]) -> dict:
        """Several ``"path=value"`` texts (repeated ``--set``), each parameter set once."""
        out, given = {}, {}
        for text in texts:
            for path, value in self.parse(text).items():
                if path in out:
                    raise ParameterError(
                        f"parameter {path!r} is set twice ({given[path]!r} and {text!r}): "
                        "set each parameter once"
                    )
                out[path], given[path] = value, text
        return out

    def split(self, lesion, *, per_run: bool = False):
        """A lesion's parameter settings apart from its lesion terms: ``(lesion, settings)``.

        A term ``path=value`` naming a parameter (or an alias) is a setting; one under a
        parameter-only namespace that names none is refused with the nearest path. A setting
        needs a value and takes no time window; two terms setting one parameter are refused;
        with ``per_run`` (a run of a batch, a study's condition) so is a static parameter.
        Raises :class:`~neurorat.lesion.LesionError` (the error of every bad lesion term)."""
        from neurorat.lesion import Lesion, LesionError

        lesion = Lesion.parse(lesion)
        kept, settings, given = [], {}, {}
        for term in lesion.terms:
            target = term.target
            if not self.knows(target):
                namespace, dot, _ = target.partition(".")
                if dot and not term.is_projection and namespace in self.namespaces:
                    raise LesionError(
                        f"in {str(term)!r}: "
                        + unknown_name_message("parameter", target, self.names)
                    )
                kept.append(term)
                continue
            if term.value is None:
                example = self._specs[self.resolve(target)[0]].default
                raise LesionError(
                    f"lesion {str(term)!r} sets parameter {target!r} and needs a level, e.g. "
                    f"'{target}={_number(example)}'"
                )
            if term.has_window:
                raise LesionError(
                    f"parameter setting {str(term)!r} cannot have a time window (a parameter "
                    "holds for the whole run)"
                )
            for path in self.resolve(target):
                if per_run and self._specs[path].static:
                    raise LesionError(
                        f"parameter {target!r} is static (it changes array shapes or the "
                        "compiled program), so it cannot be set per run or varied across the "
                        "conditions of a study, which share one compile: set it for the whole "
                        "model (RatBrain(parameters=...), 'neurorat run --set') and run one study "
                        "per value"
                    )
                if path in settings:
                    raise LesionError(
                        f"lesion terms {given[path]!r} and {str(term)!r} both set parameter "
                        f"{path!r}: set each parameter once"
                    )
                try:
                    settings[path] = self._specs[path].check(term.value, target)
                except ParameterError as error:
                    raise LesionError(str(error)) from None
                given[path] = str(term)
        return Lesion(tuple(kept)), settings

    def defaults(self) -> dict:
        """Every declared path -> its default."""
        return {path: spec.default for path, spec in self._specs.items()}

    def table(self, paths: Iterable[str] | None = None) -> str:
        """A Markdown table of the parameters (path, type, default, range, units, meaning and
        source), then of the aliases (all of them unless ``paths`` picks some), as
        ``docs/brain.md`` shows it."""
        rows = [
            "| path | type | default | range | units | meaning (source) |",
            "|---|---|---|---|---|---|",
        ]
        for path in self._specs if paths is None else paths:
            spec = self._specs[path]
            kind = spec.kind + (", static" if spec.static else "")
            default = json.dumps(_plain(spec.default))
            meaning = spec.doc + (f" ({spec.source})" if spec.source else "")
            rng = spec.range_text().replace("|", "\\|")
            rows.append(f"| `{path}` | {kind} | `{default}` | {rng} | {spec.units} | {meaning} |")
        if paths is None:
            for alias, targets in self.aliases.items():
                names = " and ".join(f"`{t}`" for t in targets)
                rows.append(f"| `{alias}` | alias | | | | sets {names} |")
        return "\n".join(rows)


def _is_number(value) -> bool:
    if isinstance(value, int | float | np.integer | np.floating):
        return True
    if isinstance(value, np.ndarray | jax.Array):
        return np.issubdtype(np.asarray(value).dtype, np.number)
    return False


def _number(x) -> str:
    return f"{float(x):g}"


def _plain(value):
    """JSON of a value; float32 numbers as their shortest float32 text (-0.35, not
    -0.3499999940395355), so a default and the array made of it read the same."""
    if isinstance(value, str | bool | int | float) or value is None:
        return value
    array = np.asarray(value)
    if array.dtype == bool or np.issubdtype(array.dtype, np.integer):
        return array.tolist()
    if array.dtype == np.float32:
        array = array.astype(str).astype(float)
    return np.asarray(array, float).tolist() if array.ndim else float(array)
