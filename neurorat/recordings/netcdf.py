"""Recordings: stacked scan outputs turned into labelled ``xarray.Dataset`` objects.

Every Dataset neurorat writes has a ``time`` coordinate in seconds, named unit dims
(``channel``, ``cell``, ``unit`` ...), optional leading batch dims (``condition``, ``seed``),
and attrs carrying ``dt``, parameters and provenance. ``save`` writes NetCDF atomically.
"""

from __future__ import annotations

import json
import math
import os
from pathlib import Path

import numpy as np
import xarray as xr

from neurorat._core.atomic import atomic_path
from neurorat.recordings.integrity import DamagedFileError, checksummed, open_checked, seal, verify

__all__ = ["DamagedFileError", "json_attr", "load", "provenance", "save", "write_json"]


def provenance() -> dict:
    """Attrs every saved result carries: library version and the command line."""
    import sys

    from neurorat import __version__

    return {"neurorat_version": __version__, "command_line": " ".join(sys.argv)}


def save(dataset: xr.Dataset, path: str | os.PathLike) -> Path:
    """Write ``dataset`` to NetCDF atomically (temp file in the same folder, then rename), so a
    crash never leaves a half-written file under ``path``. Every variable carries checksums
    (:mod:`neurorat.recordings.integrity`), so a damaged file is refused when read (:func:`load`)."""
    with atomic_path(path) as tmp:
        try:
            dataset.to_netcdf(tmp, encoding=checksummed(dataset))
            seal(tmp)
        except RuntimeError as error:  # HDF5 says "HDF error" for a full disk or a size limit
            raise _write_error(tmp, path, error) from None
    return Path(path)


def _write_error(tmp: Path, path, error: RuntimeError) -> BaseException:
    """The ``OSError`` behind a failed NetCDF write (a file-size limit, a full disk), or
    ``error`` itself when neither explains it."""
    import errno
    import resource
    import shutil

    try:
        size = os.path.getsize(tmp)
    except OSError:
        size = 0
    limit = resource.getrlimit(resource.RLIMIT_FSIZE)[0]
    if limit != resource.RLIM_INFINITY and size + 2**20 >= limit:
        return OSError(errno.EFBIG, "File too large", os.fspath(path))
    try:
        free = shutil.disk_usage(Path(tmp).parent).free
    except OSError:
        free = None
    if free is not None and free < 2**24:
        return OSError(errno.ENOSPC, "No space left on device", os.fspath(path))
    return error


NETCDF_SIGNATURES = (b"\x89HDF\r\n\x1a\n", b"CDF\x01", b"CDF\x02", b"CDF\x05")
"""The first bytes of a NetCDF-4 (HDF5) file and of the classic NetCDF formats."""


def load(path: str | os.PathLike) -> xr.Dataset:
    """Read a recording written by :func:`save` (loaded into memory, file closed).

    Raises ``ValueError`` ("... is not a NetCDF file") for a file of another kind, whatever its
    name, :class:`DamagedFileError` (a ``ValueError``) naming the file and the variable for one
    whose checksums fail or that cannot be opened, and ``OSError`` for one that cannot be
    read at all."""
    with open(path, "rb") as handle:
        head = handle.read(8)
    if not head.startswith(NETCDF_SIGNATURES):
        kind = "it is empty" if not head else f"it starts with {head!r}"
        if head.lstrip()[:1] in (b"{", b"["):
            kind = "it looks like JSON"
        raise ValueError(
            f"{os.fspath(path)} is not a NetCDF file ({kind}); neurorat recordings are NetCDF "
            "files written by neurorat.save or the command line"
        )
    with open_checked(path) as ds:
        return verify(ds, path).load()


def json_attr(value) -> str:
    """Encode a nested structure for a NetCDF attribute (attrs must be flat), as strict JSON:
    a NaN or an infinity is ``null``."""
    return json.dumps(strict_json(value), sort_keys=True, allow_nan=False)


def _to_builtin(value):
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, np.ndarray):
        return value.tolist()
    return str(value)


def strict_json(value):
    """``value`` with NumPy values made plain and every non-finite float (NaN, infinities,
    which JSON does not have) made ``None``, so that ``json.dumps(..., allow_nan=False)``
    writes standard JSON (``null``)."""
    if isinstance(value, dict):
        return {k if isinstance(k, str) else str(k): strict_json(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [strict_json(v) for v in value]
    if isinstance(value, np.generic | np.ndarray):
        return strict_json(_to_builtin(value))
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if value is None or isinstance(value, str | int | float | bool):
        return value
    return str(value)


def write_json(value, path: str | os.PathLike) -> Path:
    """Write ``value`` as indented, standard JSON atomically (temp file, then rename): a NaN
    (a measure with nothing to measure, such as a fraction of no trials) is ``null``."""
    text = json.dumps(strict_json(value), indent=2, allow_nan=False)
    with atomic_path(path) as tmp, open(tmp, "w") as handle:
        handle.write(text)
    return Path(path)
