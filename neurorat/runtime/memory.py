"""Releasing compiled programs, for a process that builds many.

Each compiled XLA CPU program holds its machine code in a few memory mappings of its own. JAX
keeps the programs of every jitted function it has seen (up to 8192 of them), and neurorat
keeps its own in bounded caches (compiled circuits, a circuit's runtime programs, the resting
levels of a brain...), so that a repeated run reuses them. A process that builds thousands of
*different* programs (a test suite, a long notebook session trying many circuit shapes) can
reach the kernel's limit on a process's memory mappings (``vm.max_map_count``, 65530 by
default on Linux); past it, XLA's next allocation fails and the process aborts or crashes with
a segmentation fault, in whatever happens to compile or load a program then.

:func:`release_compiled_programs` drops every compiled program neurorat and JAX hold; the next
run compiles again (or reads its compile from the persistent cache). :func:`memory_maps` counts
the process's mappings, to see how near the limit it is.
"""

from __future__ import annotations

import gc
import sys
from pathlib import Path

MAPS_LIMIT = Path("/proc/sys/vm/max_map_count")
"""Where Linux states the per-process limit on memory mappings."""


def memory_maps() -> int | None:
    """How many memory mappings this process holds (Linux), or None where ``/proc`` does not
    tell."""
    try:
        with open("/proc/self/maps", "rb") as maps:
            return sum(1 for _ in maps)
    except OSError:
        return None


def memory_maps_limit() -> int | None:
    """The kernel's limit on a process's memory mappings (Linux), or None where unknown."""
    try:
        return int(MAPS_LIMIT.read_text())
    except (OSError, ValueError):
        return None


def _neurorat_caches():
    """Every ``functools`` cache of a loaded neurorat module (module-level functions), once."""
    seen = set()
    for name, module in list(sys.modules.items()):
        if module is None or not (name == "neurorat" or name.startswith("neurorat.")):
            continue
        for value in list(vars(module).values()):
            if callable(getattr(value, "cache_clear", None)) and hasattr(value, "cache_info"):
                if id(value) not in seen:
                    seen.add(id(value))
                    yield value


def release_compiled_programs() -> None:
    """Drop the compiled programs (and the descriptions that key them) that neurorat's caches
    and JAX's hold, then collect the garbage, which unmaps their code. Results do not change:
    a later run compiles its program again. Nothing is compiled by this call."""
    for cached in _neurorat_caches():
        cached.cache_clear()
    if "jax" in sys.modules:
        sys.modules["jax"].clear_caches()
    gc.collect()
