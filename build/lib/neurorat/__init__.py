"""neurorat: rate-coded and spiking brain circuits in JAX, embodied in a simulated rat.

The public API is re-exported here; implementation lives in private-by-convention modules.
Everything loads lazily on first use: ``import neurorat`` imports neither JAX nor Brax,
changes no process-wide setting and writes nothing. Subpackages are attributes
(``nr.environments``, ``nr.agent``, ...), imported when first touched.

JAX's persistent compilation cache is switched on by the ``neurorat`` command line, or by a
program calling :func:`enable_compilation_cache` (its folder: ``$NEURORAT_JAX_CACHE`` or
``~/.cache/neurorat/jax``). Importing neurorat never does, whatever the environment holds.
"""

from __future__ import annotations

import importlib
from importlib import metadata

try:
    __version__ = metadata.version("neurorat")
except metadata.PackageNotFoundError:  # running from a source tree that was never installed
    __version__ = "0+unknown"

_EXPORTS = {
    "Circuit": "neurorat.circuits",
    "CircuitError": "neurorat.circuits",
    "Lesion": "neurorat.lesion",
    "LesionError": "neurorat.lesion",
    "enable_compilation_cache": "neurorat._jax_setup",
    "load": "neurorat.recording",
    "save": "neurorat.recording",
    "simulate": "neurorat.simulation",
    "study": "neurorat.studies",
}
_SUBPACKAGES = (
    "agent",
    "analysis",
    "circuits",
    "cli",
    "environments",
    "experiments",
    "plots",
    "populations",
    "studies",
)

__all__ = sorted([*_EXPORTS, *_SUBPACKAGES, "__version__"])


def __getattr__(name: str):
    if name in _EXPORTS:
        value = getattr(importlib.import_module(_EXPORTS[name]), name)
    elif name in _SUBPACKAGES:
        value = importlib.import_module(f"neurorat.{name}")
    else:
        raise AttributeError(f"module 'neurorat' has no attribute {name!r}")
    globals()[name] = value
    return value


def __dir__():
    return __all__
