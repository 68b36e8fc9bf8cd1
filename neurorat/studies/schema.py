"""The JSON Schema of a study's ``manifest.json``, checked whenever a study is resumed.

A manifest edited by hand (a condition removed or of the wrong type, the manifest a list,
negative seeds) is refused with one line naming the first bad entry, before any work, instead
of failing somewhere later with a traceback. :func:`validate_manifest` checks the schema
(:data:`MANIFEST_SCHEMA`, with the ``jsonschema`` package) and then what a schema cannot say:
that each condition's key is the identity of its lesion text (:mod:`neurorat.studies.identity`).
"""

from __future__ import annotations

from pathlib import Path

from neurorat._core.seeds import MAX_SEED
from neurorat.errors import StudyError
from neurorat.studies.protocols import PROTOCOLS

_SEED = {"type": "integer", "minimum": 0, "maximum": MAX_SEED}
_RANGE = {
    "type": "object",
    "required": ["start", "stop"],
    "properties": {
        "start": _SEED,
        "stop": {"type": "integer", "minimum": 1, "maximum": MAX_SEED + 1},
        "step": {"type": "integer", "minimum": 1},
    },
    "additionalProperties": False,
}

MANIFEST_SCHEMA = {
    "$schema": "https://json-schema.org/draft/2020-12/schema",
    "title": "neurorat study manifest",
    "type": "object",
    "required": ["format", "protocol", "physics", "parameters", "record", "conditions", "seeds"],
    "properties": {
        "format": {"type": "string"},
        "protocol": {"enum": sorted(PROTOCOLS)},
        "physics": {"type": "string", "minLength": 1},
        "parameters": {"type": "object"},
        "record": {"type": "boolean"},
        "conditions": {
            "type": "object",
            "minProperties": 1,
            "propertyNames": {"minLength": 1},
            "additionalProperties": {
                "type": "object",
                "required": ["lesion", "key", "parameters"],
                "properties": {
                    "lesion": {"type": "string"},
                    "key": {"type": "string"},
                    "parameters": {"type": "object"},
                },
            },
        },
        "digest": {"type": "string", "pattern": "^sha256:[0-9a-f]{64}$"},
        "seeds": {
            "oneOf": [
                _RANGE,
                {"type": "array", "minItems": 1, "items": {"oneOf": [_SEED, _RANGE]}},
            ]
        },
    },
}
"""What a manifest must hold (JSON Schema draft 2020-12)."""


def _where(error) -> str:
    path = ".".join(str(p) for p in error.absolute_path)
    return path or "the manifest"


def validate_manifest(manifest, path, *, keys: bool = True) -> None:
    """Raise :class:`~neurorat.studies.StudyError` naming the first entry of ``manifest`` (read
    from ``path``) that breaks :data:`MANIFEST_SCHEMA`, or (with ``keys``) a condition whose
    key is not the identity of its lesion (a legacy manifest's lesion text rounds its numbers:
    its keys are rebuilt instead, :func:`~neurorat.studies.identity.upgrade_legacy_key`)."""
    import jsonschema

    from neurorat.studies import identity

    path = Path(path)
    validator = jsonschema.Draft202012Validator(MANIFEST_SCHEMA)
    error = jsonschema.exceptions.best_match(validator.iter_errors(manifest))
    if error is not None:
        shown = repr(error.instance)
        shown = shown if len(shown) <= 80 else shown[:77] + "..."
        reason = error.message if len(error.message) <= 160 else error.message[:157] + "..."
        raise StudyError(
            f"{path} is not a valid study manifest: {_where(error)} ({shown}): {reason}. Was it "
            "edited by hand? Restore it, or use a new output folder"
        )
    for name, entry in manifest["conditions"].items() if keys else ():
        try:
            key = identity.condition_key(entry["lesion"])
        except ValueError as error:
            raise StudyError(
                f"{path} is not a valid study manifest: conditions.{name}.lesion "
                f"({entry['lesion']!r}) cannot be read: {error}"
            ) from None
        if key != entry["key"]:
            raise StudyError(
                f"{path} is not a valid study manifest: the key of condition {name!r} is not "
                f"that of its lesion {entry['lesion']!r}. Was it edited by hand? Restore it, "
                "or use a new output folder"
            )
