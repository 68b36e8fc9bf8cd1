"""Recordings: stacked scan outputs turned into labelled ``xarray.Dataset`` objects.

Every Dataset neurorat writes has a ``time`` coordinate in seconds, named unit dims
(``channel``, ``cell``, ``unit`` ...), optional leading batch dims (``condition``, ``seed``),
and attrs carrying ``dt``, parameters and provenance. ``save`` writes NetCDF atomically.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np
import xarray as xr

from neurorat._atomic import atomic_path


def provenance() -> dict:
    """Attrs every saved result carries: library version and the command line."""
    import sys

    from neurorat import __version__

    return {"neurorat_version": __version__, "command_line": " ".join(sys.argv)}


def save(dataset: xr.Dataset, path: str | os.PathLike) -> Path:
    """Write ``dataset`` to NetCDF atomically (temp file in the same folder, then rename), so a
    crash never leaves a half-written file under ``path``."""
    with atomic_path(path) as tmp:
        dataset.to_netcdf(tmp)
    return Path(path)


def load(path: str | os.PathLike) -> xr.Dataset:
    """Read a recording written by :func:`save` (loaded into memory, file closed)."""
    with xr.open_dataset(path) as ds:
        return ds.load()


def json_attr(value) -> str:
    """Encode a nested structure for a NetCDF attribute (attrs must be flat)."""
    return json.dumps(value, default=_to_builtin, sort_keys=True)


def _to_builtin(value):
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, np.ndarray):
        return value.tolist()
    return str(value)


def write_json(value, path: str | os.PathLike) -> Path:
    """Write ``value`` as indented JSON atomically (temp file, then rename)."""
    with atomic_path(path) as tmp, open(tmp, "w") as handle:
        json.dump(value, handle, indent=2, default=_to_builtin)
    return Path(path)
