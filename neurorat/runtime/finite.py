"""Non-finite state caught as it appears: a run that diverges stops, it is never recorded as data.

A simulation that turns NaN or infinite (a parameter that makes an integration unstable, a
division by a vanishing width) would otherwise run to its end and write NaNs, or numbers made of
them, as if they were results. A :class:`FiniteWatch` looks at each chunk of a run as it finishes
(:func:`neurorat.runtime.loop.run`, ``watch=``): the step records (by name; the first step where one is
not finite gives the time) and the state carried to the next chunk (by its path in the state's
pytree, at the chunk's end). Lane by lane, it keeps the first non-finite variable and its time.

* A run of its own (``neurorat run``, :meth:`~neurorat.experiments.plus_maze.experiment.PlusMazeExperiment.run`)
  stops at the end of the chunk where a lane turns non-finite, with :class:`NonFiniteError`
  naming the variable and the time; the command line exits with status :data:`EXIT_STATUS`.
* A study's batch records each lane's failure and runs on (the other lanes are independent):
  the failed runs are kept as failed, with their reason, and never given metrics.
"""

from __future__ import annotations

import numpy as np

EXIT_STATUS = 3
"""The command line's exit status for a run whose state turned non-finite."""


class NonFiniteError(RuntimeError):
    """A run's state turned non-finite: ``variable`` (a record's name, or the path of a state
    variable) at ``time`` seconds (``step``: the 0-based step; None when only the state at the
    end of a chunk showed it, ``time`` is then that chunk's end). ``failures``: each lane's
    failure (a :class:`Failure` or None) when several were watched."""

    def __init__(self, failure: Failure, failures=None):
        super().__init__(failure.reason)
        self.failure = failure
        self.failures = failures

    @property
    def variable(self) -> str:
        return self.failure.variable

    @property
    def time(self) -> float:
        return self.failure.time


class Failure:
    """Where one lane turned non-finite (see :class:`NonFiniteError`)."""

    def __init__(self, variable: str, time: float, step: int | None, value: float):
        self.variable, self.time, self.step, self.value = variable, time, step, value

    @property
    def reason(self) -> str:
        """One line: ``place_cells is nan at t = 12.35 s (step 247)``."""
        what = "nan" if np.isnan(self.value) else ("inf" if self.value > 0 else "-inf")
        if self.step is None:
            return f"{self.variable} is {what} by t = {self.time:g} s (the end of a chunk)"
        return f"{self.variable} is {what} at t = {self.time:g} s (step {self.step})"

    def __repr__(self) -> str:
        return f"Failure({self.reason!r})"


def _first_bad(values: np.ndarray, lanes: int):
    """Per lane, the first index along axis 1 where ``values`` (lanes first) is not finite, and
    the value there; ``(-1, nan)`` for a finite lane."""
    if values.dtype.kind not in "fc" or values.size == 0:
        return None
    flat = values.reshape(lanes, values.shape[1] if values.ndim > 1 else 1, -1)
    bad = ~np.isfinite(flat)
    if not bad.any():
        return None
    per_step = bad.any(axis=2)
    first = np.where(per_step.any(axis=1), per_step.argmax(axis=1), -1)
    shown = []
    for lane, step in enumerate(first):
        if step < 0:
            shown.append(np.nan)
        else:
            row = flat[lane, step]
            shown.append(float(row[~np.isfinite(row)][0]))
    return first, shown


class FiniteWatch:
    """Watches the chunks of ``lanes`` lanes (the first ``real`` of them real runs, the rest
    copies that pad a batch), each step ``dt`` seconds long, its records keeping every
    ``every``-th step (:class:`~neurorat.runtime.recording.Recording`). ``stop``: raise
    :class:`NonFiniteError` as soon as one real lane turns non-finite (a run of its own), or
    only record it (``False``: a study's batch)."""

    def __init__(self, lanes: int, dt: float, *, real: int | None = None, stop: bool = True,
                 roots: tuple[str, ...] = (), every: int = 1):  # fmt: skip
        self.lanes, self.dt, self.stop = int(lanes), float(dt), bool(stop)
        self.every = int(every)
        self.real = self.lanes if real is None else int(real)
        self.roots = tuple(roots)
        """Names of the parts of a carried tuple (``("environment", "brain", "protocol")``)."""
        self.failures: list[Failure | None] = [None] * self.lanes

    def __call__(self, begin: int, end: int, carry, records: dict) -> None:
        """Look at one chunk: steps ``[begin, end)``, its ``records`` (name -> array with lanes
        first, steps second) and the ``carry`` at its end (a pytree with lanes first, or a list
        of such pytrees, one per group of lanes, joined in order)."""
        found = [None] * self.lanes
        for name, values in records.items():
            values = np.asarray(values)
            if values.ndim < 2 or values.shape[0] != self.lanes:
                continue
            bad = _first_bad(values, self.lanes)
            if bad is None:
                continue
            for lane, (step, value) in enumerate(zip(*bad, strict=True)):
                if step < 0 or (found[lane] is not None and found[lane].step <= begin + step):
                    continue
                k = begin + (int(step) + 1) * self.every - 1
                found[lane] = Failure(name, (k + 1) * self.dt, k, value)
        for name, values in _state_leaves(carry, self.lanes, self.roots):
            bad = ~np.isfinite(values.reshape(self.lanes, -1))
            for lane in np.flatnonzero(bad.any(axis=1)):
                if found[lane] is None:
                    row = values.reshape(self.lanes, -1)[lane]
                    value = float(row[~np.isfinite(row)][0])
                    found[lane] = Failure(name, end * self.dt, None, value)
        for lane, failure in enumerate(found):
            if failure is not None and self.failures[lane] is None:
                self.failures[lane] = failure
        if self.stop:
            first = [f for f in self.failures[: self.real] if f is not None]
            if first:
                earliest = min(first, key=lambda f: f.time)
                raise NonFiniteError(earliest, self.failures[: self.real])


def state_name(path, roots=()) -> str:
    """A state leaf's pytree ``path`` as a dotted name: ``brain.circuit.populations.place_cells
    .activation`` (``roots`` name the parts of a carried tuple by their index)."""
    import jax

    parts = []
    for i, key in enumerate(path):
        if isinstance(key, jax.tree_util.SequenceKey):
            index = key.idx
            parts.append(roots[index] if i == 0 and index < len(roots) else str(index))
        elif isinstance(key, jax.tree_util.DictKey):
            parts.append(str(key.key))
        elif isinstance(key, jax.tree_util.GetAttrKey):
            parts.append(key.name)
        else:
            parts.append(str(key).strip(".[]'\""))
    return ".".join(parts) or "state"


def _state_leaves(carry, lanes: int, roots=()):
    """``(name, NumPy array)`` of every floating leaf of ``carry`` (lanes first); a list of
    carries (groups of lanes) is joined along the lanes."""
    import jax

    groups = carry if isinstance(carry, list) else [carry]
    flat = [jax.tree_util.tree_flatten_with_path(g)[0] for g in groups]
    for i, (path, _) in enumerate(flat[0]):
        parts = [np.asarray(f[i][1]) for f in flat]
        if parts[0].dtype.kind not in "fc" or parts[0].ndim == 0:
            continue
        values = np.concatenate(parts) if len(parts) > 1 else parts[0]
        if values.shape[0] != lanes:
            continue
        yield state_name(path, roots), values
