"""One long scan run as consecutive compiled chunks.

A run is split into chunks so that a progress meter can move, a signal can stop it between
chunks (:func:`neurorat.runtime.interrupt.check`), and each chunk's outputs leave the device as
it finishes.
"""

from __future__ import annotations

from collections.abc import Callable

import jax
import numpy as np

from neurorat.runtime import interrupt
from neurorat.runtime.progress import NoProgressMeter, ProgressMeter


def scan_in_chunks(
    run_chunk: Callable,
    carry,
    total: int,
    chunk: int,
    *,
    meter: ProgressMeter | None = None,
    what: str = "run",
    note: Callable[[int], str] | None = None,
    keep: Callable | None = None,
    watch: Callable | None = None,
):
    """Call ``run_chunk(carry, begin, stop) -> (carry, outputs)`` for ``[0, total)`` in chunks of
    ``chunk`` steps; return the final carry and the list of each chunk's outputs as NumPy
    pytrees. ``meter`` shows the progress (labelled ``what``; ``note(stop)`` says where the run
    is, e.g. the protocol stage). ``keep(begin, stop, outputs)``, if given, receives each
    chunk's NumPy outputs as it finishes and the list holds what it returns instead (e.g. where
    it wrote them to disk), so a long run need not hold every chunk in memory.
    ``watch(begin, stop, carry, outputs)``, if given, looks at each chunk first and may stop the
    run by raising (:class:`~neurorat.runtime.finite.FiniteWatch`: a state turned
    non-finite)."""
    chunk = max(1, min(int(chunk), int(total)))
    progress = (meter or NoProgressMeter()).start(total, what)
    pieces = []
    try:
        for begin in range(0, total, chunk):
            stop = min(begin + chunk, total)
            carry, out = run_chunk(carry, begin, stop)
            out = jax.tree.map(np.asarray, out)
            if watch is not None:
                watch(begin, stop, carry, out)
            pieces.append(out if keep is None else keep(begin, stop, out))
            del out
            interrupt.check()
            progress.update(stop - begin, note(stop) if note is not None else "")
    finally:
        progress.close()
    return carry, pieces
