"""One writer per output folder: an advisory lock on ``<folder>/.neurorat.lock``.

Two commands (or two studies) writing into one folder at once would overwrite each other's
files, so whatever writes a folder first takes its lock (:func:`folder_lock`) and holds it
until it is done; a second writer is refused at once (:class:`FolderBusy`, exit status 2 on the
command line), naming the holder: its command, process id, host and start time, which the lock
file holds.

The lock is ``fcntl.flock`` on the lock file: the kernel releases it when its process ends,
however it ends, so a killed writer never blocks the folder. The holder's record stays in the
file when a writer is killed (a writer that finishes removes the file): the next writer finds
it, takes the lock and reports the stale one (:attr:`FolderLock.stale`). Within one process the
lock is re-entrant (a command that holds it may call an API that takes it again).
"""

from __future__ import annotations

import contextlib
import dataclasses
import datetime
import fcntl
import json
import os
import socket
import sys
from pathlib import Path

LOCK = ".neurorat.lock"
"""The lock file's name inside the folder it guards."""

_held: dict[str, list] = {}  # real path of the lock file -> [file object, depth, FolderLock]


class FolderBusy(RuntimeError):
    """Another process holds the folder's lock (``holder``: its record, a dict)."""

    def __init__(self, message: str, folder: Path, holder: dict | None):
        super().__init__(message)
        self.folder = folder
        self.holder = holder


@dataclasses.dataclass
class FolderLock:
    """A held lock: its ``folder``, and ``stale``, the record of a writer that was killed while
    it held the folder (None when there was none)."""

    folder: Path
    stale: dict | None = None


def describe_holder(record: dict | None) -> str:
    """``'neurorat lesion ...' (pid 123 on host, since 2026-12-19 21:03:04)``."""
    if not record:
        return "another process"
    command = str(record.get("command") or "a process")
    if len(command) > 120:
        command = command[:117] + "..."
    return (
        f"{command!r} (pid {record.get('pid', '?')} on {record.get('host', '?')}, since "
        f"{record.get('started', '?')})"
    )


def _read(handle) -> dict | None:
    handle.seek(0)
    text = handle.read()
    if not text.strip():
        return None
    try:
        record = json.loads(text)
    except ValueError:
        return {"command": "an unreadable lock record"}
    return record if isinstance(record, dict) else None


def _record() -> dict:
    argv = [Path(sys.argv[0]).name, *sys.argv[1:]] if sys.argv and sys.argv[0] else []
    return {
        "pid": os.getpid(),
        "host": socket.gethostname(),
        "command": " ".join(argv) or "python",
        "started": datetime.datetime.now().isoformat(sep=" ", timespec="seconds"),
    }


@contextlib.contextmanager
def folder_lock(folder, what: str = "results"):
    """Hold the lock of ``folder`` (created if missing, and removed again on the way out when
    this call created it and it is left empty) for the block; yields a :class:`FolderLock`.
    Raises :class:`FolderBusy` at once when another process holds it."""
    folder = Path(folder)
    created = [p for p in (folder, *folder.parents) if not p.exists()]
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / LOCK
    key = os.path.realpath(path)
    if key in _held:
        _held[key][1] += 1
        try:
            yield _held[key][2]
        finally:
            _held[key][1] -= 1
        return
    handle = _acquire(path, folder, what)
    try:
        stale = _read(handle)
        handle.seek(0)
        handle.truncate()
        handle.write(json.dumps(_record()))
        handle.flush()
        lock = FolderLock(folder, stale)
        _held[key] = [handle, 1, lock]
        yield lock
    finally:
        _held.pop(key, None)
        with contextlib.suppress(OSError):
            path.unlink()
        handle.close()  # releases the lock
        for parent in created:  # deepest first: a refused or failed call leaves no folder
            try:
                parent.rmdir()
            except OSError:
                break


def _acquire(path: Path, folder: Path, what: str):
    """The lock file, open and locked by this process (retried when the file was replaced
    between opening and locking it)."""
    for _ in range(100):
        handle = open(path, "a+")  # noqa: SIM115 - held open while the lock is held
        try:
            fcntl.flock(handle.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            holder = _read(handle)
            handle.close()
            raise FolderBusy(
                f"{folder} is in use by {describe_holder(holder)}, which is writing its "
                f"{what} there; wait for it to finish, or write into another folder",
                folder,
                holder,
            ) from None
        except OSError:
            handle.close()
            raise
        try:
            same = os.fstat(handle.fileno()).st_ino == os.stat(path).st_ino
        except FileNotFoundError:
            same = False
        if same:
            return handle
        handle.close()  # its last holder removed it while we opened it: open the new one
    raise FolderBusy(f"{folder}: could not take its lock", folder, None)  # pragma: no cover


def held(folder) -> bool:
    """Whether this process holds the lock of ``folder``."""
    return os.path.realpath(Path(folder) / LOCK) in _held
