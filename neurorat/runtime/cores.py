"""How many CPU cores the simulations of one process may use side by side."""

from __future__ import annotations

import os


def cores() -> int:
    """How many lane groups of a study's batch may run side by side: ``$NEURORAT_CORES`` if
    set (e.g. ``1`` for several Dask workers on one machine), else the CPU cores this process
    may run on."""
    from neurorat._core.seeds import is_digits

    value = os.environ.get("NEURORAT_CORES", "").strip()
    if value:
        if not is_digits(value) or int(value) < 1:
            raise ValueError(
                f"NEURORAT_CORES={value!r}: expected a whole number of cores, 1 or more"
            )
        return int(value)
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - not on Linux
        return os.cpu_count() or 1
