"""Name checks with suggestions: every bad name error says what the nearest valid name is."""

from __future__ import annotations

import difflib
from collections.abc import Iterable


def nearest(name: str, valid: Iterable[str]) -> str | None:
    """The valid name closest to ``name``, or ``None`` when nothing is close.

    Case is ignored (``STN`` -> ``stn``, ``Dorsal.GPI`` -> ``dorsal.gpi``): a name equal to a
    valid one but for case is the answer; otherwise the nearest by difflib ratio."""
    folded: dict[str, str] = {}
    for each in valid:
        folded.setdefault(str(each).lower(), each)
    key = str(name).lower()
    if key in folded:
        return folded[key]
    found = difflib.get_close_matches(key, list(folded), n=1, cutoff=0.5)
    return folded[found[0]] if found else None


def unknown_name_message(kind: str, name: str, valid: Iterable[str]) -> str:
    """``unknown population 'stm'; did you mean 'stn'? (valid: ...)``."""
    valid = sorted(valid)
    guess = nearest(name, valid)
    hint = f"; did you mean {guess!r}?" if guess else ""
    listing = ", ".join(repr(v) for v in valid) if valid else "none defined"
    return f"unknown {kind} {name!r}{hint} (valid {kind} names: {listing})"
