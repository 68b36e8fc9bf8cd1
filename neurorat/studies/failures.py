"""Failed runs of a study: kept as failed, with their reason, never given metrics.

A run whose state turns non-finite (:mod:`neurorat.runtime.finite`) has no meaningful metrics. Its
batch records it instead: every metric of the run is NaN ("not a number": the statistics leave
it out, :func:`neurorat.analysis.summarize_groups` counts only the runs that have it), and the
variable :data:`FAILURE` of the batch file and of ``study.nc`` holds the reason (``""`` for a
run that finished): the first non-finite variable and the time. A failed run is done: a resumed
study does not run it again (it would fail the same way: runs are deterministic).
"""

from __future__ import annotations

import math

import numpy as np

FAILURE = "failure"
"""The variable holding why each run failed (``""``: it did not)."""
DOC = ("why the run failed: its first non-finite variable and the time ('' if it did not)", "")


def failed_result(protocol, failure, recording=None) -> dict:
    """The result of a run that failed (see the module docstring): NaN for every metric and
    per-run array of ``protocol``, and the reason."""
    metrics = dict.fromkeys(protocol.metric_docs, math.nan)
    extra = {}
    arrays = getattr(protocol, "run_arrays", None)
    for name, (dims, shape) in (arrays or {}).items():
        extra[name] = (dims, np.full(shape, np.nan))
    return {"metrics": metrics, "extra": extra, "recording": recording,
            FAILURE: failure.reason}  # fmt: skip


def failures(ds) -> list[tuple[str, int, str]]:
    """``(condition, seed, reason)`` of every failed run of an assembled study ``ds``."""
    if FAILURE not in ds:
        return []
    out = []
    values = ds[FAILURE].transpose("condition", "seed").values
    for c, condition in enumerate(ds.condition.values):
        for s, seed in enumerate(ds.seed.values):
            reason = str(values[c, s])
            if reason:
                out.append((str(condition), int(seed), reason))
    return out
