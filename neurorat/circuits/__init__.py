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

from neurorat.circuits.basal_ganglia import VARIANTS, basal_ganglia  # noqa: E402
from neurorat.circuits.selection import (  # noqa: E402
    clean_selection,
    closely_fought,
    disinhibited,
    efficiency,
    resting_level,
    selected,
)

__all__ += [
    "VARIANTS",
    "basal_ganglia",
    "clean_selection",
    "closely_fought",
    "disinhibited",
    "efficiency",
    "resting_level",
    "selected",
]
