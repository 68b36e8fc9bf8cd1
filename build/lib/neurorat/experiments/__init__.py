"""Experiments: protocols, their read-outs and figures (the basal ganglia selection experiments
and the plus-maze replication).

The selection experiment's functions are re-exported here and load on first use, so the light
declaration modules (:mod:`neurorat.experiments.plus_maze_records`) import without JAX.
"""

from __future__ import annotations

import importlib

__all__ = [
    "efficiency_sweep",
    "format_phase_table",
    "phase_table",
    "plot_selection",
    "plot_sweep",
    "standard_experiment",
    "standard_schedule",
]
_MODULES = (
    "plus_maze",
    "plus_maze_metrics",
    "plus_maze_plots",
    "plus_maze_records",
    "selection",
    "selection_plots",
)


def __getattr__(name: str):
    if name in __all__:
        value = getattr(importlib.import_module("neurorat.experiments.selection"), name)
        globals()[name] = value
        return value
    if name in _MODULES:
        return importlib.import_module(f"neurorat.experiments.{name}")
    raise AttributeError(f"module 'neurorat.experiments' has no attribute {name!r}")


def __dir__():
    return sorted([*__all__, *_MODULES])
