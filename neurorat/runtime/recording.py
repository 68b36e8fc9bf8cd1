"""What a run records: one small validated object passed to every run.

In the manner of Diffrax's ``SaveAt`` (``diffrax/_saveat.py``): instead of options threaded
through every signature, a run takes one :class:`Recording` that says what to record, every how
many steps, how many steps each compiled chunk holds, and whether the recording stays in memory
or is streamed to a file as it is made.
"""

from __future__ import annotations

import dataclasses
import os
from collections.abc import Sequence
from pathlib import Path

DEFAULT_CHUNK_STEPS = 1025
"""Steps per compiled chunk when a run gives none and shows progress or streams to a file: a
tenth of the plus-maze protocol (10,250 steps), so a progress bar moves ten times and a stream
holds a tenth of the recording at once."""


@dataclasses.dataclass(frozen=True)
class Recording:
    """What a run records and where.

    Parameters
    ----------
    variables : what to record. ``None``: every variable the run declares (the default); a
        sequence of names (populations, ``weights:<projection>``, declared variables); or the
        name of a selection the run declares (the plus maze's ``"metrics"``: only what its
        metrics read, as a study's batches record). Names are checked by the run against what
        it declares, with the nearest valid name for a misspelt one.
    every : keep every ``every``-th step (the steps ``every - 1, 2 every - 1, ...``; 1: all).
    chunk_steps : steps per compiled chunk: a progress meter moves, a signal is noticed and a
        streamed recording is written once per chunk. ``None``: the run's choice (the whole run
        at once, or :data:`DEFAULT_CHUNK_STEPS` when streaming or showing progress). Rounded up
        to a multiple of ``every``.
    file : a NetCDF path to stream the recording to as it is made (each chunk is written to a
        temporary folder beside it, then copied into the file one chunk at a time, atomically),
        so memory does not grow with the run; ``None`` keeps it in memory.
    """

    variables: str | tuple[str, ...] | None = None
    every: int = 1
    chunk_steps: int | None = None
    file: Path | None = None

    def __post_init__(self):
        variables = self.variables
        if variables is not None and not isinstance(variables, str):
            if not isinstance(variables, Sequence) or not all(
                isinstance(v, str) for v in variables
            ):
                raise TypeError(
                    "Recording(variables=...) takes None, a name or a sequence of names, got "
                    f"{variables!r}"
                )
            variables = tuple(variables)
            if not variables:
                raise ValueError("Recording(variables=()) records nothing: give at least one name")
            for i, name in enumerate(variables):
                if name in variables[:i]:
                    raise ValueError(f"Recording(variables=...) names {name!r} twice")
        object.__setattr__(self, "variables", variables)
        object.__setattr__(self, "every", _positive_int(self.every, "every"))
        if self.chunk_steps is not None:
            object.__setattr__(self, "chunk_steps", _positive_int(self.chunk_steps, "chunk_steps"))
        if self.file is not None:
            if not isinstance(self.file, str | os.PathLike) or not str(self.file).strip():
                raise ValueError(f"Recording(file=...) must be a file path, got {self.file!r}")
            object.__setattr__(self, "file", Path(self.file))

    def chunk(self, total: int, streaming: bool = False, default: int | None = None) -> int:
        """Steps per compiled chunk of a run of ``total`` steps: ``chunk_steps``, else the
        run's ``default``, else :data:`DEFAULT_CHUNK_STEPS` when ``streaming`` (a progress
        meter shows the run) or writing a file, else the whole run; at least one step, rounded
        up to a multiple of ``every``."""
        chunk = self.chunk_steps or default
        if chunk is None:
            chunk = DEFAULT_CHUNK_STEPS if streaming or self.file is not None else total
        chunk = max(1, min(int(chunk), int(total)))
        return -(-chunk // self.every) * self.every

    def kept(self, total: int) -> int:
        """How many of a run's ``total`` steps are kept (every ``every``-th)."""
        return total // self.every

    def names(self, declared: Sequence[str], selections=None, what: str = "variable") -> tuple:
        """The names this recording asks for, checked against ``declared`` (every name the run
        can record, in its order) and ``selections`` (name -> names, the run's named
        selections); ``None`` gives every declared name. Raises ``ValueError`` naming an
        unknown name and the nearest valid one."""
        from neurorat._core.names import unknown_name_message

        selections = dict(selections or {})
        if self.variables is None:
            return tuple(declared)
        if isinstance(self.variables, str):
            if self.variables in selections:
                return tuple(selections[self.variables])
            requested = (self.variables,)
        else:
            requested = self.variables
        for name in requested:
            if name not in declared:
                raise ValueError(unknown_name_message(what, name, [*declared, *selections]))
        return tuple(requested)


def _positive_int(value, name: str) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or value < 1:
        raise ValueError(f"Recording({name}=...) must be a whole number of steps, 1 or more, "
                         f"got {value!r}")  # fmt: skip
    return int(value)
