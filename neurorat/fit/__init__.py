"""Fitting the brain's open parameters to target statistics: ``neurorat fit`` in the API.

Public API::

    fit(targets=None, out=..., *, free=(), population=16, generations=20, seeds="0-15", ...)
                                   CMA-ES over the free parameters, each generation one vmapped
                                   plus-maze study; writes and resumes ``out``
    plan_fit(...) -> FitPlan       check a fit (targets, ranges, seeds, options) before any work
    run_fit(plan, meter=None)      run it
    load_fit(out) -> FitResult     a fit's history (fit.nc), best candidate and measures
    load_targets(path=None)        a target file (default the paper's, KOENE)
    search_space(free, defaults=True)   the free parameters and their ranges (DEFAULT_FREE)
    read_parameters(path) / write_parameters(path, parameters)
                                   parameter files (``best.toml``, ``--params FILE``)
    FitError                       a bad target file, range, option or output folder

The user's guide is ``docs/fit.md``. Everything loads on first use (no JAX at import).
"""

from __future__ import annotations

import importlib

_EXPORTS = {
    "FitError": "neurorat.errors",
    "FitPlan": "neurorat.fit.search",
    "FitResult": "neurorat.fit.search",
    "fit": "neurorat.fit.search",
    "plan_fit": "neurorat.fit.search",
    "run_fit": "neurorat.fit.search",
    "load_fit": "neurorat.fit.search",
    "DEVELOPMENT_SEEDS": "neurorat.fit.search",
    "Target": "neurorat.fit.loss",
    "TargetSet": "neurorat.fit.loss",
    "load_targets": "neurorat.fit.loss",
    "KOENE": "neurorat.fit.loss",
    "DEFAULT_FREE": "neurorat.fit.space",
    "SearchSpace": "neurorat.fit.space",
    "search_space": "neurorat.fit.space",
    "read_parameters": "neurorat.fit.parameter_file",
    "write_parameters": "neurorat.fit.parameter_file",
}

__all__ = sorted(_EXPORTS)


def __getattr__(name):
    if name in _EXPORTS:
        value = getattr(importlib.import_module(_EXPORTS[name]), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'neurorat.fit' has no attribute {name!r}")


def __dir__():
    return __all__
