"""Experiments: protocols, their read-outs and figures (selection experiments of the basal
ganglia first)."""

from neurorat.experiments.selection import (
    efficiency_sweep,
    format_phase_table,
    phase_table,
    plot_selection,
    plot_sweep,
    standard_experiment,
    standard_schedule,
)

__all__ = [
    "efficiency_sweep",
    "format_phase_table",
    "phase_table",
    "plot_selection",
    "plot_sweep",
    "standard_experiment",
    "standard_schedule",
]
