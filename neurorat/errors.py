"""Every error neurorat raises on purpose, under one base class.

Catch :class:`NeuroratError` to handle any of them; each is still a ``ValueError`` (as the
errors of bad values they are), so code that catches ``ValueError`` keeps working. The command
line turns each into one line and exit status 2. In the manner of ``nengo/exceptions.py``: the
classes are declared here, once, and raised where the problem is found.
"""

from __future__ import annotations


class NeuroratError(ValueError):
    """Base class of the errors neurorat raises for bad input: the message names the bad value
    and what was expected (the nearest valid name, for a misspelt one)."""


class CircuitError(NeuroratError):
    """A circuit definition is invalid: unknown or duplicate name, size mismatch, bad weight."""


class LesionError(NeuroratError):
    """A lesion is malformed, out of range, or names something the circuit does not have."""


class ParameterError(NeuroratError):
    """A parameter name is unknown, or its value has the wrong type or lies outside its range."""


class SeedError(NeuroratError):
    """A seed (or a seed specification) is malformed or outside ``[0, MAX_SEED]``."""


class StudyError(NeuroratError):
    """A study is misconfigured (protocol, physics, seeds, options) or its output folder holds a
    different study."""


class FitError(NeuroratError):
    """A fit is misconfigured (a bad target file, search range, option or seed) or its output
    folder holds a different fit."""


class ExportError(NeuroratError):
    """A recording cannot be exported (not a neurorat recording, or a bad selection)."""


class NeuroMLError(ExportError):
    """The circuit (or the lesion applied at export) cannot be expressed in the NeuroML/LEMS
    form written here; the message names the part and the reason."""


class NIRError(ExportError):
    """The circuit (or the lesion applied at export) cannot be written as a NIR graph."""


class RecordingError(NeuroratError):
    """A run records something its declaration does not know, or a recording is not one of
    neurorat's."""


__all__ = [
    "CircuitError",
    "ExportError",
    "FitError",
    "LesionError",
    "NIRError",
    "NeuroMLError",
    "NeuroratError",
    "ParameterError",
    "RecordingError",
    "SeedError",
    "StudyError",
]
