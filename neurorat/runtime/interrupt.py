"""One SIGINT or SIGTERM always stops a run or a study promptly.

Python delivers a signal by raising ``KeyboardInterrupt`` in whatever Python code runs next,
and an exception raised inside a garbage-collector callback (XLA registers one) is printed as
"Exception ignored" and lost, so a plain Ctrl-C is sometimes swallowed. Inside
:func:`handling`, the first SIGINT or SIGTERM is also *remembered*; long loops (the chunks of a
simulation, the batches of a study) call :func:`check` between pieces of work, which raises
:class:`Interrupted` when a signal arrived, even one whose exception was swallowed. A signal
that arrives inside a garbage-collector callback or an import is not raised there but delivered
again as soon as the main thread has left it, so it is neither lost nor printed as ignored, and
no C extension is left half-initialised. What is finished
stays on disk; the command line exits 130 (SIGINT) or 143 (SIGTERM).
"""

from __future__ import annotations

import _thread
import contextlib
import gc
import signal
import sys
import threading
import time

_pending: int | None = None


class Interrupted(KeyboardInterrupt):
    """A run or study was stopped by a signal (``signum``: SIGINT or SIGTERM)."""

    def __init__(self, signum: int = signal.SIGINT):
        super().__init__(signal.Signals(signum).name)
        self.signum = int(signum)

    @property
    def exit_code(self) -> int:
        """The shell's convention: 128 + the signal number (130 for SIGINT, 143 for SIGTERM)."""
        return 128 + self.signum


def _handler(signum, frame):
    global _pending
    if _pending is None:
        _pending = signum
    if _unsafe_to_raise(frame):
        # Raised in a garbage-collector callback (XLA has one), the exception would be printed
        # as "Exception ignored" and lost; raised inside an import, it can break a C extension
        # half-way through its initialisation (seen with matplotlib: a crash at exit). Raise it
        # again once the main thread has left both.
        _thread.start_new_thread(_redeliver, (signum,))
        return
    raise Interrupted(signum)


def _unsafe_to_raise(frame) -> bool:
    """Whether ``frame`` (or a caller) is a garbage-collector callback or an import."""
    codes = {getattr(callback, "__code__", None) for callback in gc.callbacks}
    while frame is not None:
        if frame.f_code in codes or frame.f_code.co_filename.startswith("<frozen importlib"):
            return True
        frame = frame.f_back
    return False


def _redeliver(signum) -> None:
    """From another thread: signal the main thread again when it has left the gc callback or
    the import (and never while the interpreter shuts down)."""
    main = threading.main_thread().ident
    while _pending is not None and not sys.is_finalizing():
        if not _unsafe_to_raise(sys._current_frames().get(main)):
            _thread.interrupt_main(signum)
            return
        time.sleep(0.001)


_depth = 0


@contextlib.contextmanager
def handling():
    """Within the block, SIGINT and SIGTERM raise :class:`Interrupted` and are remembered for
    :func:`check`. Outside the main thread this changes nothing (signals go to the main thread).
    Blocks nest: the command line handles signals from its start (a signal during the imports
    of a command is remembered, not lost), and a command's own block inside it keeps what
    arrived before it."""
    global _pending, _depth
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    if _depth:
        _depth += 1
        try:
            yield
        finally:
            _depth -= 1
        return
    previous = {s: signal.signal(s, _handler) for s in (signal.SIGINT, signal.SIGTERM)}
    _pending = None
    _depth = 1
    try:
        yield
    finally:
        _depth = 0
        for s, old in previous.items():
            signal.signal(s, old)
        _pending = None


def check() -> None:
    """Raise :class:`Interrupted` if a signal arrived inside :func:`handling` (a no-op
    otherwise). Call it between pieces of work that must not be cut in half."""
    if _pending is not None:
        raise Interrupted(_pending)


def exit_code(error: BaseException) -> int:
    """130 for a plain ``KeyboardInterrupt``, 128 + signal for :class:`Interrupted`."""
    return error.exit_code if isinstance(error, Interrupted) else 130
