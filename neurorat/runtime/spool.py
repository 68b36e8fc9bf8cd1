"""A run's recording streamed to disk chunk by chunk, so memory does not grow with the run.

Each chunk's outputs are written to a temporary folder beside the final file as the chunk
finishes (:func:`spill`); the records then read them back lazily, as dask arrays joined along
time (:func:`concatenate_on_disk`), and the NetCDF file is written from them one chunk at a time
(:func:`neurorat.recordings.netcdf.save`, atomically); the folder is removed after.
"""

from __future__ import annotations

import contextlib
import tempfile
from pathlib import Path

import numpy as np


@contextlib.contextmanager
def spool_beside(path: Path):
    """A temporary folder ``.<name>.chunks-*`` beside ``path`` (on its file system, so the final
    write is a rename), removed when the block ends."""
    path = Path(path)
    with tempfile.TemporaryDirectory(dir=path.parent, prefix=f".{path.name}.chunks-") as folder:
        yield Path(folder)


def spill(folder, begin: int, records: dict) -> dict:
    """Write one chunk's records to ``folder`` (one ``.npz`` file); return, for each record,
    where it is and its shape and dtype (what :func:`concatenate_on_disk` reads)."""
    path = Path(folder) / f"chunk-{begin:010d}.npz"
    np.savez(path, **records)
    return {name: (path, name, value.shape, value.dtype) for name, value in records.items()}


def _load_record(path, name) -> np.ndarray:
    with np.load(path) as chunk:
        return chunk[name]


def concatenate_on_disk(pieces, axis: int):
    """One lazy dask array of the chunks :func:`spill` wrote, joined along ``axis``: each chunk
    is read from its file only when that part is computed."""
    import dask
    import dask.array as da

    return da.concatenate(
        [
            da.from_delayed(dask.delayed(_load_record, pure=True)(path, name), shape, dtype)
            for path, name, shape, dtype in pieces
        ],
        axis=axis,
    )
