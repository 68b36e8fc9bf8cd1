"""Plots of recordings and studies; every function returns ``(fig, ax)`` and never shows.

Figures are made with ``matplotlib.pyplot`` and the backend is left to the user (headless
sessions fall back to Agg; set ``MPLBACKEND=Agg`` to be sure). Save with
``fig.savefig("out.png")``.
"""

from .groups import group_comparison
from .heatmap import heatmap
from .peth import peth
from .raster import raster
from .rate_maps import rate_maps
from .selection import selection

__all__ = ["group_comparison", "heatmap", "peth", "raster", "rate_maps", "selection"]
