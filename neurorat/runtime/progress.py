"""Progress meters: how a run reports its progress, one small object passed to the runtime.

In the manner of Diffrax's ``progress_meter`` (``diffrax/_progress_meter.py``): a run takes a
meter and calls it as its chunks finish; the meter decides what the user sees. Three are
provided: :class:`NoProgressMeter` (the default: nothing), :class:`TqdmProgressMeter` (a bar,
as the command line shows) and :class:`TextProgressMeter` (a line per tenth, for logs and
batch jobs). A meter of your own implements :meth:`ProgressMeter.start`, returning an object
with ``update(done, note)`` and ``close()``.
"""

from __future__ import annotations

import dataclasses
import sys
from typing import Protocol


class Progress(Protocol):
    """One run's progress, as a meter shows it."""

    def update(self, done: int, note: str = "") -> None:
        """``done`` more units finished; ``note`` says where the run is (e.g. the stage)."""

    def close(self) -> None:
        """The run ended (finished or not)."""


class ProgressMeter(Protocol):
    """Makes the :class:`Progress` of a run of ``total`` units (steps, runs) labelled ``what``."""

    def start(self, total: int, what: str, unit: str = "step") -> Progress:
        """Begin showing a run's progress."""


class _Silent:
    def update(self, done: int, note: str = "") -> None:
        pass

    def close(self) -> None:
        pass


@dataclasses.dataclass(frozen=True)
class NoProgressMeter:
    """Shows nothing (the default)."""

    def start(self, total: int, what: str, unit: str = "step") -> Progress:
        """A progress that shows nothing."""
        return _Silent()


@dataclasses.dataclass(frozen=True)
class TqdmProgressMeter:
    """A ``tqdm`` bar (on stderr), with the note as its postfix."""

    def start(self, total: int, what: str, unit: str = "step") -> Progress:
        """A bar of ``total`` units."""
        from tqdm.auto import tqdm

        return _Bar(tqdm(total=total, desc=what, unit=unit))


@dataclasses.dataclass
class _Bar:
    bar: object

    def update(self, done: int, note: str = "") -> None:
        if note:
            self.bar.set_postfix_str(note)
        self.bar.update(done)

    def close(self) -> None:
        self.bar.close()


@dataclasses.dataclass(frozen=True)
class TextProgressMeter:
    """A line on ``stream`` (default stderr) at every tenth of the run: for logs, where a bar's
    carriage returns pile up."""

    stream: object = None

    def start(self, total: int, what: str, unit: str = "step") -> Progress:
        """Lines reporting ``what``'s progress in tenths."""
        return _Lines(self.stream or sys.stderr, total, what, unit)


@dataclasses.dataclass
class _Lines:
    stream: object
    total: int
    what: str
    unit: str
    done: int = 0
    tenth: int = 0

    def update(self, done: int, note: str = "") -> None:
        self.done += done
        tenth = 10 * self.done // max(self.total, 1)
        if tenth > self.tenth:
            self.tenth = tenth
            extra = f" ({note})" if note else ""
            print(f"{self.what}: {self.done}/{self.total} {self.unit}s{extra}", file=self.stream)

    def close(self) -> None:
        pass


def check_meter(meter) -> ProgressMeter:
    """``meter`` checked to be a progress meter (``None``: :class:`NoProgressMeter`)."""
    if meter is None:
        return NoProgressMeter()
    if not callable(getattr(meter, "start", None)):
        raise TypeError(
            "meter must be a progress meter (NoProgressMeter(), TqdmProgressMeter(), "
            f"TextProgressMeter() or one of your own), got {meter!r}"
        )
    return meter
