"""JAX's persistent compilation cache, switched on explicitly.

Brax and long ``lax.scan`` programs compile slowly on a CPU; the persistent cache makes a second
run of the same program skip most of that. Nothing turns it on at import: the ``neurorat``
command line does, a program can call :func:`enable_compilation_cache`, and setting the
environment variable ``NEURORAT_JAX_CACHE`` to a folder turns it on when ``neurorat`` is imported.
The command line's folder is ``$NEURORAT_JAX_CACHE`` or ``~/.cache/neurorat/jax``;
``NEURORAT_JAX_CACHE=off`` keeps it off everywhere. Beside the compiled programs, the folder's
subfolder ``exported`` keeps traced programs (:mod:`neurorat.runtime.export`: the recorded plus-maze
closed loop; the :data:`neurorat.runtime.export.KEEP` most recently used of each), so a later process
neither traces nor lowers them; deleting the folder is safe.

XLA logs a spurious "machine type doesn't match" error (C++ logging, not a Python warning) for
every program it loads from the cache on some CPUs. The command line quiets XLA's C++ log
(``TF_CPP_MIN_LOG_LEVEL=3`` unless already set); a program of your own can set the same
variable before it imports JAX.
"""

from __future__ import annotations

import os
from pathlib import Path

DEFAULT_CACHE = Path.home() / ".cache" / "neurorat" / "jax"

EXPORTED = "exported"
"""The subfolder of the cache folder that holds exported traced programs (:mod:`neurorat.runtime.export`)."""

_folder: Path | None = None


def enable_compilation_cache(path: str | os.PathLike | None = None) -> Path | None:
    """Point JAX's persistent compilation cache at ``path`` (default ``$NEURORAT_JAX_CACHE`` or
    ``~/.cache/neurorat/jax``); returns the folder, or None when ``NEURORAT_JAX_CACHE=off``.
    Idempotent."""
    import jax

    where = os.environ.get("NEURORAT_JAX_CACHE", "") if path is None else str(path)
    if where.strip().lower() == "off":
        return None
    folder = Path(where) if where.strip() else DEFAULT_CACHE
    folder.mkdir(parents=True, exist_ok=True)
    jax.config.update("jax_compilation_cache_dir", str(folder))
    # every program, however quick to compile: a run makes ~270 small ones (eager operations
    # while the brain, maze and outputs are set up), ~20-40 ms each to compile here, ~4.5 s
    # of a warm start-up when they are not kept (docs/benchmarks.md)
    jax.config.update("jax_persistent_cache_min_compile_time_secs", 0.0)
    jax.config.update("jax_persistent_cache_min_entry_size_bytes", 0)
    global _folder
    _folder = folder
    return folder


def exported_folder() -> Path | None:
    """Where traced programs are kept (:mod:`neurorat.runtime.export`): the subfolder ``exported`` of
    the folder :func:`enable_compilation_cache` last switched the persistent cache on in, or None
    while it is off (an exported program saves its tracing, but its compile only where the
    persistent cache holds it)."""
    if _folder is None:
        return None
    import jax

    if jax.config.jax_compilation_cache_dir != str(_folder):  # pointed elsewhere since
        return None
    return _folder / EXPORTED
