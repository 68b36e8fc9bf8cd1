"""neurorat: rate-coded and spiking brain circuits in JAX, embodied in a simulated rat.

The public API is re-exported here; implementation lives in private-by-convention modules.
Everything loads lazily on first use: ``import neurorat`` imports neither JAX nor Brax,
changes no process-wide setting and writes nothing. Subpackages are attributes
(``nr.environments``, ``nr.models``, ...), imported when first touched.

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
    "CircuitError": "neurorat.errors",
    "Lesion": "neurorat.lesion",
    "LesionError": "neurorat.errors",
    "NeuroratError": "neurorat.errors",
    "ParameterError": "neurorat.errors",
    "StudyError": "neurorat.errors",
    "enable_compilation_cache": "neurorat.runtime.cache",
    "load": "neurorat.recordings.netcdf",
    "save": "neurorat.recordings.netcdf",
    "simulate": "neurorat.runtime.simulation",
    "study": "neurorat.studies",
}
_SUBPACKAGES = (
    "analysis",
    "circuits",
    "cli",
    "environments",
    "errors",
    "exchange",
    "experiments",
    "fit",
    "lesion",
    "models",
    "parameters",
    "plots",
    "populations",
    "recordings",
    "runtime",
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
