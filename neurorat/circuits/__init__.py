"""Circuits: graphs of named populations and projections, and the brain areas built from them."""

from neurorat.circuits.circuit import (
    Circuit,
    CircuitParams,
    CircuitState,
    InputSpec,
    ParameterSpec,
    PopulationSpec,
    lesion_gains,
)
from neurorat.circuits.errors import CircuitError
from neurorat.circuits.projection import PATTERNS, Projection

__all__ = [
    "PATTERNS",
    "Circuit",
    "CircuitError",
    "CircuitParams",
    "CircuitState",
    "InputSpec",
    "ParameterSpec",
    "PopulationSpec",
    "Projection",
    "lesion_gains",
]
