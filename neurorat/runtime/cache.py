"""JAX's persistent compilation cache, switched on explicitly.

Brax and long ``lax.scan`` programs compile slowly on a CPU; the persistent cache makes a second
run of the same program skip most of that. Nothing turns it on at import (``import neurorat``
imports no JAX and touches no folder, whatever the environment holds): the ``neurorat`` command
line does, when a command first needs JAX, and a program calls :func:`enable_compilation_cache`.
The folder is ``$NEURORAT_JAX_CACHE`` or ``~/.cache/neurorat/jax``; ``NEURORAT_JAX_CACHE=off``
keeps it off everywhere. A folder that cannot be used (a file, a path under a file, a place no
folder can be made) is a :class:`CacheError` naming it; on the command line a bad
``NEURORAT_JAX_CACHE`` is a usage error (exit status 2), while an unusable default folder only
costs time (a warning).

Inside the folder, compiled programs live in a subfolder per kind of machine,
``xla-<machine>`` (:func:`machine`: the CPU's model and instruction-set features), so that a
cache shared between machines (a home folder on a cluster) never hands a program compiled for
one CPU to another: XLA would load it, warn that it "could lead to execution errors such as
SIGILL", and might crash. The subfolder ``exported`` keeps traced programs
(:mod:`neurorat.runtime.export`: the recorded plus-maze closed loop; the
:data:`neurorat.runtime.export.KEEP` most recently used of each), which do not depend on the machine;
deleting the folder is safe.

XLA logs a warning (C++ logging, not a Python warning) for every program it loads from the cache
("Assume version compatibility"), and on some CPUs a "machine type doesn't match" error. The
command line quiets XLA's C++ log before JAX is loaded (``TF_CPP_MIN_LOG_LEVEL=3`` unless
already set; :class:`neurorat.cli.LazyGroup`); a program of your own can set the same variable
before it imports JAX.
"""

from __future__ import annotations

import functools
import hashlib
import os
import platform
import tempfile
from pathlib import Path

DEFAULT_CACHE = Path.home() / ".cache" / "neurorat" / "jax"

EXPORTED = "exported"
"""The subfolder of the cache folder that holds exported traced programs (:mod:`neurorat.runtime.export`)."""

VARIABLE = "NEURORAT_JAX_CACHE"

_folder: Path | None = None


class CacheError(ValueError):
    """The compilation cache's folder cannot be used (the message names it and why)."""


def chosen() -> bool:
    """Whether the user chose a cache folder (``NEURORAT_JAX_CACHE`` set, and not ``off``)."""
    value = os.environ.get(VARIABLE, "").strip()
    return bool(value) and value.lower() != "off"


def cache_folder(path: str | os.PathLike | None = None) -> Path | None:
    """The cache folder for ``path`` (default ``$NEURORAT_JAX_CACHE`` or
    ``~/.cache/neurorat/jax``), created and checked writable, without importing JAX; None when
    ``NEURORAT_JAX_CACHE=off``. Raises :class:`CacheError` naming the folder and the reason."""
    where = os.environ.get(VARIABLE, "") if path is None else os.fspath(path)
    if where.strip().lower() == "off":
        return None
    folder = Path(where) if where.strip() else DEFAULT_CACHE
    named = f"{VARIABLE}={where}" if path is None and where.strip() else str(folder)
    if folder.exists() and not folder.is_dir():
        raise CacheError(f"the JAX compilation cache {named} is a file, not a folder")
    for parent in folder.parents:
        if parent.exists():
            if not parent.is_dir():
                raise CacheError(
                    f"the JAX compilation cache {named} cannot be made: {parent} is a file"
                )
            break
    try:
        folder.mkdir(parents=True, exist_ok=True)
        fd, probe = tempfile.mkstemp(prefix=".neurorat-probe.", dir=folder)
        os.close(fd)
        os.remove(probe)
    except OSError as error:
        raise CacheError(
            f"the JAX compilation cache {named} cannot be used: {error.strerror or error}"
        ) from None
    return folder


@functools.cache
def machine() -> str:
    """A short name for this kind of machine: a digest of the CPU architecture, model and
    instruction-set features (``/proc/cpuinfo`` on Linux), what a compiled program depends on."""
    parts = [platform.machine(), platform.system()]
    try:
        with open("/proc/cpuinfo") as handle:
            for line in handle:
                key, _, value = line.partition(":")
                key = key.strip()
                if key in ("model name", "flags", "Features", "CPU implementer", "CPU part"):
                    parts.append(f"{key}={' '.join(sorted(value.split()))}")
                if not line.strip() and len(parts) > 2:  # the first processor is enough
                    break
    except OSError:
        parts.append(platform.processor())
    return hashlib.blake2b("\n".join(parts).encode(), digest_size=6).hexdigest()


def programs_folder(folder: Path) -> Path:
    """Where compiled programs of this machine live inside the cache ``folder``."""
    return Path(folder) / f"xla-{machine()}"


def enable_compilation_cache(path: str | os.PathLike | None = None) -> Path | None:
    """Point JAX's persistent compilation cache at ``path`` (default ``$NEURORAT_JAX_CACHE`` or
    ``~/.cache/neurorat/jax``); returns the folder, or None when ``NEURORAT_JAX_CACHE=off``.
    Idempotent. Raises :class:`CacheError` for a folder that cannot be used."""
    folder = cache_folder(path)
    if folder is None:
        return None
    import jax

    programs = programs_folder(folder)
    try:
        programs.mkdir(exist_ok=True)
    except OSError as error:
        raise CacheError(f"cannot make {programs}: {error.strerror or error}") from None
    jax.config.update("jax_compilation_cache_dir", str(programs))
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

    if jax.config.jax_compilation_cache_dir != str(programs_folder(_folder)):  # pointed elsewhere
        return None
    return _folder / EXPORTED
