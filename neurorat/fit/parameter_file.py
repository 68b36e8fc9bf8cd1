"""Parameter files: a set of brain parameters in TOML, as ``neurorat fit`` writes ``best.toml``
and ``neurorat run``, ``lesion`` and ``replicate`` read it (``--params FILE``)::

    # comments are kept by nobody
    source = "fitted to neurorat/fit/targets/koene.toml on seeds 0-31 by neurorat fit"

    [parameters]
    "motor.disinhibition" = 0.62
    "sensory.panel_innate" = 0.81

Under ``[parameters]`` a parameter is a dotted path in quotes, or a nested table
(``[parameters.motor]`` then ``disinhibition = 0.62``); every path is one of
:func:`~neurorat.models.rat.conditions.brain_parameters` (docs/brain.md) and every value is
checked against its declared range. ``source`` (optional text) says where the set comes from;
``fit`` (optional table) is what the fit records of it (loss, generation, ...).
"""

from __future__ import annotations

import json
import math
import tomllib
from pathlib import Path

from neurorat._core.atomic import atomic_path
from neurorat._core.names import unknown_name_message
from neurorat.errors import FitError, ParameterError

FORMAT = "neurorat-parameters/1"
_KEYS = ("format", "source", "fit", "parameters")


def _flatten(table: dict, prefix: str = "") -> dict:
    out = {}
    for key, value in table.items():
        path = f"{prefix}{key}"
        if isinstance(value, dict):
            out.update(_flatten(value, path + "."))
        else:
            out[path] = value
    return out


def read_parameters(path, space=None) -> dict:
    """The parameters of the file ``path`` as declared path -> checked value; a missing file,
    bad TOML, an unknown key or parameter (the nearest valid name is suggested) or a value
    outside its range is a :class:`~neurorat.errors.FitError` naming the file."""
    path = Path(path)
    try:
        text = path.read_text()
    except OSError as error:
        raise FitError(
            f"cannot read the parameter file {path}: {error.strerror or error}"
        ) from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as error:
        raise FitError(f"parameter file {path} is not valid TOML: {error}") from None
    for key in data:
        if key not in _KEYS:
            raise FitError(f"parameter file {path}: " + unknown_name_message("key", key, _KEYS))
    if data.get("format", FORMAT) != FORMAT:
        raise FitError(f"parameter file {path}: format {data['format']!r}, expected {FORMAT!r}")
    table = data.get("parameters")
    if not isinstance(table, dict) or not table:
        raise FitError(
            f"parameter file {path} sets no parameters: write them under [parameters], e.g. "
            '"motor.disinhibition" = 0.6'
        )
    if space is None:
        from neurorat.models.rat.conditions import brain_parameters

        space = brain_parameters()
    settings = {}
    for name, value in _flatten(table).items():
        if isinstance(value, list):  # an array parameter, in row order
            value = tuple(tuple(v) if isinstance(v, list) else v for v in value)
        settings[name] = value
    try:
        return space.check(settings)
    except ParameterError as error:
        raise FitError(f"parameter file {path}: {error}") from None


def _toml_value(value) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int | float):
        value = float(value) if isinstance(value, float) else value
        if isinstance(value, float) and not math.isfinite(value):
            raise FitError(f"cannot write the non-finite value {value!r} to a parameter file")
        return repr(value)
    if isinstance(value, str):
        return json.dumps(value)
    if isinstance(value, list | tuple):
        return "[" + ", ".join(_toml_value(v) for v in value) + "]"
    raise FitError(f"cannot write {value!r} to a parameter file")


def write_parameters(path, parameters: dict, *, source: str = "", fit: dict | None = None,
                     comment: str = "") -> Path:  # fmt: skip
    """Write ``parameters`` (path -> value) to the TOML file ``path``, atomically, with its
    ``source`` and what the fit records of it (``fit``: plain numbers and text)."""
    lines = [f"# {line}" for line in comment.splitlines()] if comment else []
    lines += [f"format = {_toml_value(FORMAT)}"]
    if source:
        lines.append(f"source = {_toml_value(source)}")
    if fit:
        lines += ["", "[fit]"] + [f"{k} = {_toml_value(v)}" for k, v in fit.items()]
    lines += ["", "[parameters]"]
    for name, value in parameters.items():
        if hasattr(value, "tolist"):
            value = value.tolist()
        lines.append(f"{json.dumps(name)} = {_toml_value(value)}")
    path = Path(path)
    with atomic_path(path) as tmp:
        tmp.write_text("\n".join(lines) + "\n")
    return path
