"""Exchange formats: recordings to NWB (:mod:`neurorat.exchange.nwb`), rate circuits to NeuroML
2 (:mod:`neurorat.exchange.neuroml`), spiking circuits to NIR (:mod:`neurorat.exchange.nir`).

Names load lazily, so ``import neurorat.exchange`` needs none of the optional dependencies;
using an exporter without its dependency (``pynwb``) raises an ImportError that says what to
install (``pip install 'neurorat[exchange]'``).
"""

from __future__ import annotations

import importlib

_LAZY = {
    "to_nwb": "neurorat.exchange.nwb",
    "export_nwb": "neurorat.exchange.nwb",
    "ExportError": "neurorat.exchange.nwb",
}
"""Public name -> the module that defines it (imported on first use)."""
_LAZY.update(dict.fromkeys(["NeuroMLError", "run_lems", "to_neuroml", "write_lems_simulation", "write_lems_selection_experiment"], "neurorat.exchange.neuroml"))  # fmt: skip

_LAZY.update(dict.fromkeys(["NIRError", "neuron_weights", "nir_graph", "to_nir"], "neurorat.exchange.nir"))  # fmt: skip

__all__ = sorted(_LAZY)


def __getattr__(name):
    if name in _LAZY:
        return getattr(importlib.import_module(_LAZY[name]), name)
    raise AttributeError(f"module 'neurorat.exchange' has no attribute {name!r}")
