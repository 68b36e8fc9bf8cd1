"""Electrophysiology-style analysis of recordings: xarray in, xarray out.

Spatial rate maps and Skaggs spatial information, peri-event time histograms, population
rates of spike trains, and the group
statistics of lesion studies. Pure numpy / scipy / xarray: nothing here imports the simulator.
"""

from .peth import events_from_mask, peth
from .rate_maps import occupancy, rate_map
from .spatial_information import spatial_information, spatial_information_from_maps
from .spikes import population_rate
from .statistics import (
    BootstrapResult,
    Comparison,
    bootstrap_ci,
    compare_to_control,
    format_summary,
    summarize_groups,
    summary_to_csv,
)

__all__ = [
    "BootstrapResult",
    "Comparison",
    "bootstrap_ci",
    "compare_to_control",
    "events_from_mask",
    "format_summary",
    "occupancy",
    "peth",
    "population_rate",
    "rate_map",
    "spatial_information",
    "spatial_information_from_maps",
    "summarize_groups",
    "summary_to_csv",
]
