"""Process-wide JAX settings: the persistent compilation cache.

Brax and long ``lax.scan`` programs compile slowly on a CPU; the persistent cache makes a second
run of the same program skip most of that. The cache folder is ``$NEURORAT_JAX_CACHE`` or
``~/.cache/neurorat/jax``; set ``NEURORAT_JAX_CACHE=off`` to disable it.
"""

from __future__ import annotations

import os
from pathlib import Path

# XLA logs a spurious "machine type doesn't match" error for every program it loads from the
# persistent cache (it compares tuning flags such as +prefer-no-gather with the host's CPU
# features). Quiet XLA's C++ logging unless the user asked for it; Python-level errors are
# unaffected. Set TF_CPP_MIN_LOG_LEVEL=0 to see XLA's logs again.
os.environ.setdefault("TF_CPP_MIN_LOG_LEVEL", "3")

import jax  # noqa: E402


def enable_compilation_cache() -> Path | None:
    """Point JAX's persistent compilation cache at neurorat's cache folder (idempotent)."""
    where = os.environ.get("NEURORAT_JAX_CACHE", str(Path.home() / ".cache" / "neurorat" / "jax"))
    if where.lower() == "off":
        return None
    path = Path(where)
    path.mkdir(parents=True, exist_ok=True)
    jax.config.update("jax_compilation_cache_dir", str(path))
    jax.config.update("jax_persistent_cache_min_compile_time_secs", 1.0)
    jax.config.update("jax_persistent_cache_min_entry_size_bytes", 0)
    return path
