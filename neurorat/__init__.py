"""neurorat: rate-coded and spiking brain circuits in JAX, embodied in a simulated rat.

The public API is re-exported here; implementation lives in private-by-convention modules.
"""

__version__ = "0.1.0"

from neurorat._jax_setup import enable_compilation_cache
from neurorat.circuits import Circuit, CircuitError
from neurorat.lesion import Lesion, LesionError
from neurorat.recording import load, save
from neurorat.simulate import simulate
from neurorat.studies import study

enable_compilation_cache()

__all__ = [
    "Circuit",
    "CircuitError",
    "Lesion",
    "LesionError",
    "__version__",
    "load",
    "save",
    "simulate",
    "study",
]
