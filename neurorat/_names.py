"""Name checks with suggestions: every bad name error says what the nearest valid name is."""

from __future__ import annotations

import difflib
from collections.abc import Iterable


class NameError_(ValueError):
    """Base class of neurorat's bad-name errors (a ``ValueError``)."""


def nearest(name: str, valid: Iterable[str]) -> str | None:
    """The valid name closest to ``name`` (difflib ratio), or ``None`` when nothing is close."""
    valid = list(valid)
    found = difflib.get_close_matches(str(name), valid, n=1, cutoff=0.5)
    return found[0] if found else None


def unknown_name_message(kind: str, name: str, valid: Iterable[str]) -> str:
    """``unknown population 'stm'; did you mean 'stn'? (valid: ...)``."""
    valid = sorted(valid)
    guess = nearest(name, valid)
    hint = f"; did you mean {guess!r}?" if guess else ""
    listing = ", ".join(repr(v) for v in valid) if valid else "none defined"
    return f"unknown {kind} {name!r}{hint} (valid {kind} names: {listing})"
