"""Circuits: graphs of named populations and projections, and the brain areas built from them.

* :class:`Circuit` builds, step by step, a :class:`CircuitDescription`: an immutable, hashable
  value (inspect it, draw it, write it as JSON);
* :func:`compile_circuit` compiles a description for a time step into a
  :class:`CompiledCircuit` (its pure step, parameters and initial state), cached by the compiler;
* :func:`resolve_lesion` resolves a lesion against a description, once, into the
  :class:`ResolvedLesion` that the compiled step, the diagram and the studies read;
* :mod:`neurorat.circuits.plasticity`: learning rules for plastic projections.
"""

from neurorat.circuits.builder import Circuit
from neurorat.circuits.compiler import (
    CircuitParams,
    CircuitState,
    CompiledCircuit,
    compile_circuit,
    lesion_gains,
)
from neurorat.circuits.description import CircuitDescription, as_description
from neurorat.circuits.errors import CircuitError
from neurorat.circuits.plasticity import (
    Hebbian,
    Imprint,
    LearningRule,
    Recruitment,
    RewardMax,
    ThreeFactor,
)
from neurorat.circuits.projection import PATTERNS, TRANSFERS, Projection
from neurorat.circuits.resolution import ResolvedLesion, resolve_lesion
from neurorat.circuits.serialisation import register_type
from neurorat.circuits.specs import Inclusion, InputSpec, ParameterSpec, PopulationSpec

__all__ = [
    "PATTERNS",
    "TRANSFERS",
    "Circuit",
    "CircuitDescription",
    "CircuitError",
    "CircuitParams",
    "CircuitState",
    "CompiledCircuit",
    "Hebbian",
    "Imprint",
    "Inclusion",
    "InputSpec",
    "LearningRule",
    "ParameterSpec",
    "PopulationSpec",
    "Projection",
    "Recruitment",
    "ResolvedLesion",
    "RewardMax",
    "ThreeFactor",
    "as_description",
    "compile_circuit",
    "lesion_gains",
    "register_type",
    "resolve_lesion",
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
from neurorat.circuits.spiking_basal_ganglia import spiking_circuit  # noqa: E402

__all__ += [
    "VARIANTS",
    "basal_ganglia",
    "clean_selection",
    "closely_fought",
    "disinhibited",
    "efficiency",
    "resting_level",
    "selected",
    "spiking_circuit",
]
