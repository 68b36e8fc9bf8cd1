"""The identity of a study's run: the whole condition, every field of every term.

A study stores each finished run under ``(condition key, seed)`` and runs two conditions with
the same key once. The key must therefore tell apart every pair of conditions that can give
different results, and only merge conditions that are the same: :func:`condition_key` is built
from *every* field of every :class:`~neurorat.lesion.LesionTerm` (its target, whether it acts
on the weight or on the learning of a projection, its gain or parameter level, its window and
the window's unit), so a field added to a term later is part of the key without a change here.

What makes two conditions equal (one key):

* the same terms in any order (``stn+gpe->stn`` is ``gpe->stn+stn``): gains on different
  targets multiply, and a target or parameter is named once per time;
* numbers equal as numbers (``stn=0.5``, ``stn=5e-1``; ``-0.0`` is ``0.0``);
* a gain or learning term without a value and the same term with ``=0`` (both silence:
  :func:`~neurorat.lesion.check_gain`); a parameter setting always has a value;
* ``sham``, ``intact``, ``none``, ``control`` and the empty spec (no term at all).

Everything else is a different condition, for example a window in seconds and the same numbers
in ``ms`` or ``steps``, an open window and a closed one, or a projection cut and the same
projection's learning stopped (``a->b`` against ``learning(a->b)``).

Studies written before this key existed (manifest format ``neurorat-study/1``) used a key that
left out the learning flag; :func:`upgrade_legacy_key` rebuilds a run's key from that key (for
its full-precision numbers) and the condition's text (for its flags), so an old study resumes
without rerunning what it holds, and a cut and a learning-off condition it had merged are
told apart again.
"""

from __future__ import annotations

import dataclasses
import json
import math

from neurorat.lesion import Lesion, LesionError, LesionTerm

IDENTITY = 2
"""The version of :func:`condition_key` (stored with every batch file as ``condition_identity``;
batch files without it hold :func:`legacy_key` keys)."""


def _lesion(condition) -> Lesion:
    """The parsed lesion of a condition in any form the studies handle: a
    :class:`~neurorat.Lesion` or its text, a :class:`~neurorat.circuits.ResolvedLesion` or a
    :class:`~neurorat.models.rat.brain.BrainCondition` (whose ``lesion`` is the whole condition,
    parameter settings included)."""
    while not isinstance(condition, Lesion | str | type(None)) and hasattr(condition, "lesion"):
        condition = condition.lesion
    return Lesion.parse(condition)


def _number(value):
    if value is None:
        return None
    value = float(value) + 0.0  # -0.0 -> 0.0; ints and NumPy scalars -> float
    if not math.isfinite(value):
        raise LesionError(f"a condition's numbers must be finite, got {value!r}")
    return value


def term_identity(term: LesionTerm) -> dict:
    """Every field of ``term`` as plain JSON values (numbers as floats, exact)."""
    out = {}
    for field in dataclasses.fields(term):
        value = getattr(term, field.name)
        if isinstance(value, bool) or isinstance(value, str):
            out[field.name] = value
        else:
            out[field.name] = _number(value)
    if out.get("value") is None:  # a gain or learning term without a value silences
        out["value"] = 0.0
    return out


def condition_key(condition) -> str:
    """The study store's identity of ``condition``: canonical JSON of every field of every
    term, in a fixed order (see the module docstring for what counts as equal)."""
    terms = [
        json.dumps(term_identity(t), sort_keys=True, allow_nan=False)
        for t in _lesion(condition).terms
    ]
    return "[" + ",".join(sorted(terms)) + "]"


def legacy_key(condition) -> str:
    """The key of manifest format ``neurorat-study/1`` (target, value, start, stop, unit of
    each term, in order; no learning flag): what batch files without ``condition_identity``
    hold."""
    return json.dumps([[t.target, t.value, t.start, t.stop, t.unit]
                       for t in _lesion(condition).terms])  # fmt: skip


def upgrade_legacy_key(old_key: str, text: str) -> str:
    """The :func:`condition_key` of a run stored under the legacy key ``old_key`` with the
    condition text ``text`` (its ``lesion`` coordinate, or the manifest's ``lesion`` entry).

    The legacy key holds the terms' numbers at full precision but not their learning flags;
    the text holds the flags (``learning(a->b)``) with numbers rounded for display. Raises
    :class:`ValueError` when the two do not describe the same terms."""
    try:
        rows = json.loads(old_key)
        parsed = Lesion.parse(text)
    except (TypeError, ValueError) as error:
        raise ValueError(f"cannot read the legacy condition key {old_key!r}: {error}") from None
    if not isinstance(rows, list) or len(rows) != len(parsed.terms):
        raise ValueError(
            f"the legacy condition key {old_key!r} does not match its condition {text!r}"
        )
    terms = []
    for row, term in zip(rows, parsed.terms, strict=True):
        if not isinstance(row, list) or len(row) != 5 or row[0] != term.target:
            raise ValueError(
                f"the legacy condition key {old_key!r} does not match its condition {text!r}"
            )
        target, value, start, stop, unit = row
        terms.append(dataclasses.replace(term, value=value, start=start, stop=stop, unit=unit))
    return condition_key(Lesion(tuple(terms)))
