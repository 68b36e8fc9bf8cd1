"""The NeuroML export's conventions that its two writers share (the document and its LEMS
simulation, :mod:`neurorat.exchange.neuroml`; the flattened form for pylems,
:mod:`neurorat.exchange.neuroml_flat`): file names, the never-reached threshold, the
presynaptic end of a connection read live, and the optional packages each needs."""

from __future__ import annotations

from pathlib import Path

DEFINITIONS_SUFFIX = ".lems.xml"
"""The components of ``bg.nml``'s new types are written to ``bg.lems.xml``
(:func:`definitions_path`)."""

LIVE_END = "live_end"
"""The presynaptic end of a connection from a unit that comes after its target (or is the
target): a ``neuroratLiveEnd`` (no current, no copy: its peer reads the unit's ``v``)."""

THRESHOLD = "1e30 V"
"""The firing threshold of every unit's ``iafCell``: never reached, so the cell never fires."""


def definitions_path(path) -> Path:
    """The LEMS file of components written next to the NeuroML document ``path``
    (``bg.nml`` -> ``bg.lems.xml``)."""
    path = Path(path)
    return path.with_name(path.stem + DEFINITIONS_SUFFIX)


def require_neuroml():
    """libNeuroML's ``neuroml`` and ``neuroml.writers``; an ImportError naming the extra
    without it."""
    try:
        import neuroml
        import neuroml.writers
    except ImportError:
        raise ImportError(
            "NeuroML export needs libNeuroML: pip install 'neurorat[exchange]' "
            "(or pip install libneuroml)"
        ) from None
    return neuroml, neuroml.writers


def require_pylems():
    """Check that pylems is installed; an ImportError naming the extra without it."""
    try:
        import lems  # noqa: F401
    except ImportError:
        raise ImportError(
            "running or flattening LEMS needs pylems: pip install 'neurorat[exchange]' "
            "(or pip install pylems)"
        ) from None
