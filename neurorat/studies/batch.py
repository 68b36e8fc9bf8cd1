"""One batch of a study: (condition, seed) runs padded to the batch's lanes, run as one vmapped
program, as the batch Dataset a batch file holds. In-process studies and every Dask worker run
a batch through :func:`run_batch`."""

from __future__ import annotations

import xarray as xr

from neurorat.runtime.progress import ProgressMeter
from neurorat.studies import store
from neurorat.studies.protocols import StudyProtocol


def _run_batch(protocol: StudyProtocol, pairs, *, record: bool, meter) -> list[dict]:
    """Run one batch (the seam tests patch to simulate a crash)."""
    return protocol.run_batch(pairs, record=record, meter=meter)


def run_batch(protocol: StudyProtocol, pairs, lanes: int, *, record: bool,
              meter: ProgressMeter | None = None) -> xr.Dataset:  # fmt: skip
    """One batch of a study as its batch Dataset (what ``batches/batch-NNNNN.nc`` holds):
    ``pairs`` of ``(Lesion, seed)`` padded with copies of the last to ``lanes``, run as one
    vmapped program. In-process studies and every Dask worker
    (:mod:`neurorat.studies.distributed`) run a batch through this one function; it depends
    only on its arguments, so a batch run again (a retried task) gives the same Dataset."""
    padded = list(pairs) + [pairs[-1]] * (lanes - len(pairs))
    results = _run_batch(protocol, padded, record=record, meter=meter)[: len(pairs)]
    return store.batch_dataset(pairs, results, list(protocol.metric_docs))
