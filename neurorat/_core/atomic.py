"""Atomic file writes: results appear complete under their name, or not at all."""

from __future__ import annotations

import contextlib
import os
import tempfile
from pathlib import Path


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike):
    """Yield a temporary path next to ``path``; on success it is renamed onto ``path`` (with the
    usual 0666-less-umask permissions), on any error it is removed, so a crash never leaves a
    half-written file under ``path``."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    os.close(fd)
    try:
        yield Path(tmp)
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.remove(tmp)


SPOOL = ".chunks-"
"""What the name of a temporary folder of chunks holds (``.recording.nc.chunks-XXXX``: a run
streamed to disk, :meth:`neurorat.experiments.plus_maze.experiment.PlusMazeExperiment.run`)."""


def remove_leftovers(folder) -> list[Path]:
    """Remove what killed writers left in ``folder``: temporary files of :func:`atomic_path`
    (``.<name>.XXXXXXXX.tmp``) and temporary folders of chunks (``.<name>.chunks-XXXX``).
    Call it only while holding the folder's lock (:mod:`neurorat._core.lock`): then no writer is
    using them. Returns what was removed."""
    import shutil

    folder = Path(folder)
    removed = []
    if not folder.is_dir():
        return removed
    for path in folder.glob(".*"):
        if path.is_file() and path.name.endswith(".tmp"):
            path.unlink(missing_ok=True)
            removed.append(path)
        elif path.is_dir() and SPOOL in path.name and not path.is_symlink():
            shutil.rmtree(path, ignore_errors=True)
            removed.append(path)
    return removed
