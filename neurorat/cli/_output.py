"""Output folders of the command line: checked before any computation, and never mixed.

Every command that writes a folder calls :func:`prepare_output` before it builds or simulates
anything. It creates the folder, proves that a file can be written there (so an unwritable
``--out`` is a one-line usage error, exit 2, not a traceback after minutes of simulation), and
writes ``neurorat.json``: the command and its options. A folder that holds another command's
results (by its ``neurorat.json``, or by the files that command writes) is refused; rerunning
the same command overwrites its files (``neurorat lesion`` resumes).

:func:`check_output_file` does the same for commands that write one file (``describe``,
``plot``): the parent folder must be writable and the extension one the command can write.
"""

from __future__ import annotations

import json
import os
import tempfile
from pathlib import Path

import click

MANIFEST = "neurorat.json"
FORMAT = "neurorat-output/1"

PRODUCTS = {
    "run": ("recording.nc", "metrics.json", "place_map.png", "selection.png",
            "trajectory_pretraining.png", "trajectory_training.png", "trajectory_recall.png"),
    "selection": ("selection.nc", "selection.png"),
    "selection-sweep": ("sweep.nc", "sweep.png"),
    "maze": ("maze.png",),
    "lesion": ("manifest.json", "study.nc", "summary.csv", "study.png", "firing_rates.md",
               "batches"),
    "replicate": ("manifest.json", "study.nc", "replication.md", "replication.json", "batches"),
    "fit": ("fit.json", "fit.nc", "best.toml", "state.pkl", "generations"),
    "export": (),  # <stem>_<condition>_seed<seed>.nwb: known by its neurorat.json only
}  # fmt: skip
"""The files (or folders) each folder-writing command leaves in its ``--out``."""
FOLDERS = ("batches", "generations")
"""The products that are folders (the others are files)."""


class OutputPath(click.Path):
    """A ``--out`` path, checked as text before anything else: not empty (``--out ''`` would
    write into the current folder), and no component longer than the file system allows
    (255 bytes on most), nor the whole longer than its path limit; a usage error (exit 2)
    naming the part, never an ``ENAMETOOLONG`` traceback after work."""

    def convert(self, value, param, ctx):
        if isinstance(value, str | os.PathLike):
            try:
                check_path_text(value)
            except ValueError as error:
                self.fail(str(error), param, ctx)
        return super().convert(value, param, ctx)


TEMPORARY_EXTRA = len(".") + len(".XXXXXXXX.tmp")
"""What :func:`neurorat._core.atomic.atomic_path` adds to a name for its temporary file."""


def check_path_text(path) -> None:
    """Raise ``ValueError`` when ``path`` is empty, or a component or the whole is too long for
    the file system that would hold it."""
    text = os.fspath(path)
    if isinstance(text, bytes):
        text = os.fsdecode(text)
    if not text.strip():
        raise ValueError("the path is empty; give a file or folder name")
    anchor = _existing_ancestor(Path(text).absolute())
    name_max = _pathconf(anchor, "PC_NAME_MAX", 255)
    path_max = _pathconf(anchor, "PC_PATH_MAX", 4096)
    parts = Path(text).parts
    for i, part in enumerate(parts):
        size = len(os.fsencode(part))
        # the last part is first written under a temporary name, '.<name>.XXXXXXXX.tmp'
        most = name_max - (TEMPORARY_EXTRA if i == len(parts) - 1 else 0)
        if size > most:
            shown = part if len(part) <= 40 else part[:20] + "..." + part[-12:]
            raise ValueError(
                f"the path component {shown!r} is {size} bytes long; a file or folder name "
                f"here may have at most {most}"
                + (" (it is written under a temporary name first)" if most < name_max else "")
            )
    size = len(os.fsencode(str(Path(text).absolute())))
    if size >= path_max:
        raise ValueError(f"the path is {size} bytes long; at most {path_max - 1} are allowed here")


def _existing_ancestor(path: Path) -> Path:
    for folder in (path, *path.parents):
        try:
            if folder.exists():
                return folder if folder.is_dir() else folder.parent
        except OSError:
            continue
    return Path("/")


def _pathconf(path: Path, name: str, default: int) -> int:
    try:
        return int(os.pathconf(path, name))
    except (OSError, ValueError, AttributeError):
        return default


def hold_output(out, what: str = "results", *, param_hint="'--out'") -> Path:
    """Take the lock of the output folder ``out`` (:func:`neurorat._core.lock.folder_lock`) for the
    rest of the command: a second command writing into the same folder at the same time is
    refused at once (exit 2) naming the one that holds it. A folder this creates, and leaves
    empty, is removed when the command ends. Returns ``out`` as a Path."""
    from neurorat._core.lock import FolderBusy, folder_lock

    out = Path(out)
    _check_folder_path(out, param_hint)
    ctx = click.get_current_context(silent=True)
    if ctx is None:  # called outside a command (a script preparing a folder): no lock to hold
        return out
    try:
        lock = ctx.with_resource(folder_lock(out, what))
    except FolderBusy as error:
        raise click.UsageError(str(error), ctx=ctx) from None
    except OSError as error:
        raise _unwritable(out, error, param_hint) from None
    if lock.stale is not None:
        from neurorat._core.lock import describe_holder

        click.echo(
            f"note: {out} was left locked by {describe_holder(lock.stale)}, which stopped "
            "without releasing it (killed?); the lock was stale and is taken over",
            err=True,
        )
    return out


def prepare_output(out, command: str, options: dict | None = None, *, param_hint="'--out'"):
    """Make sure ``out`` can take ``command``'s results, before any work; return it as a Path.
    The folder's lock is taken for the rest of the command (:func:`hold_output`).

    Raises :class:`click.BadParameter` (exit 2, one line) when ``out`` is a file, lies under a
    file, cannot be created or written, or holds another command's results, and
    :class:`click.UsageError` (exit 2) when another command is writing into it.
    """
    if command not in PRODUCTS:
        raise ValueError(f"unknown command {command!r} (known: {', '.join(PRODUCTS)})")
    out = Path(out)
    hold_output(out, f"'neurorat {command}' results", param_hint=param_hint)
    _make_writable_folder(out, param_hint)
    from neurorat._core.atomic import remove_leftovers

    locked = click.get_current_context(silent=True) is not None  # else no lock is held
    removed = remove_leftovers(out) if locked and out.is_dir() else []
    if removed:
        click.echo(
            f"note: removed what an interrupted command left in {out}: "
            + ", ".join(p.name for p in removed),
            err=True,
        )
    _check_products(out, command, param_hint)
    owner = _owner(out)
    if owner is not None and owner != command:
        raise click.BadParameter(
            f"{out} holds the results of 'neurorat {owner}'; refusing to mix them with "
            f"'neurorat {command}' results. Use another folder (or delete this one).",
            param_hint=param_hint,
        )
    record = {"format": FORMAT, "command": command, "options": _jsonable(options or {})}
    from neurorat import __version__
    from neurorat.recordings.netcdf import write_json

    record["neurorat_version"] = __version__
    try:
        write_json(record, out / MANIFEST)
    except OSError as error:
        raise _unwritable(out, error, param_hint) from None
    return out


def check_output_file(path, extensions, *, param_hint="'--out'") -> Path:
    """Check, before any work, that ``path`` has one of ``extensions`` (e.g. ``(".png",
    ".svg", ".pdf")``) and that its folder can be created and written."""
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix not in extensions:
        raise click.BadParameter(
            f"{str(path)!r} has extension {suffix or '(none)'!r}; expected one of "
            + ", ".join(extensions),
            param_hint=param_hint,
        )
    if path.is_dir():
        raise click.BadParameter(f"{path} is a folder; expected a file name", param_hint=param_hint)
    folder = path.parent if str(path.parent) else Path(".")
    # nothing is created here: the file's folder is made when the file is written, so a call
    # refused later leaves no empty folder behind; the nearest existing one must be writable
    existing = _check_folder_path(folder, param_hint)
    try:
        fd, probe = tempfile.mkstemp(prefix=".neurorat-probe.", dir=existing)
        os.close(fd)
        os.remove(probe)
    except OSError as error:
        raise _unwritable(folder, error, param_hint) from None
    _check_not_another_commands(path, param_hint)
    return path


def _check_not_another_commands(path: Path, param_hint) -> None:
    """Refuse a file ``path`` that belongs to the results of the command whose folder it is
    in (one of its :data:`PRODUCTS`, its ``neurorat.json``, or an ``.nwb`` file of an
    ``export`` folder): a single-file command (``plot``, ``describe``, ``export FILE.nwb``)
    never overwrites another command's output. Other names may be written beside them."""
    folder = path.parent if str(path.parent) else Path(".")
    if not folder.is_dir():
        return
    try:
        owner = _owner(folder)
    except click.BadParameter:
        return  # a folder with a foreign neurorat.json: not ours to judge
    if owner is None:
        return
    products = set()
    for name in owner.split("/"):
        products |= set(PRODUCTS.get(name, ()))
    exported = "export" in owner.split("/") and path.suffix.lower() == ".nwb"
    if path.name in products or path.name == MANIFEST or exported:
        raise click.BadParameter(
            f"{path} belongs to the results of 'neurorat {owner}' in {folder}; refusing to "
            "overwrite it. Write the file somewhere else.",
            param_hint=param_hint,
        )


def _check_products(out: Path, command: str, param_hint) -> None:
    """Refuse, before any work, a folder where one of ``command``'s files is a folder (or its
    folder of batches a file): writing it at the end would fail after all the work."""
    for name in (*PRODUCTS[command], MANIFEST):
        path = out / name
        wrong = path.exists() and (path.is_dir() != (name in FOLDERS))
        if wrong:
            kind = "a file" if name in FOLDERS else "a folder"
            raise click.BadParameter(
                f"{path} is {kind}, where 'neurorat {command}' writes "
                f"{'a folder' if name in FOLDERS else 'a file'}; move it away first",
                param_hint=param_hint,
            )


def _check_folder_path(folder: Path, param_hint) -> Path:
    """Refuse a ``folder`` that is a file or lies under one; return its nearest existing
    ancestor (itself when it exists)."""
    if folder.exists() and not folder.is_dir():
        raise click.BadParameter(
            f"{folder} is a file, not a folder; expected a folder to write into",
            param_hint=param_hint,
        )
    if folder.exists():
        return folder
    for parent in folder.parents:
        if parent.exists():
            if not parent.is_dir():
                raise click.BadParameter(
                    f"cannot create {folder}: {parent} is a file, not a folder",
                    param_hint=param_hint,
                )
            return parent
    return Path(".")  # pragma: no cover - the root exists


def _make_writable_folder(folder: Path, param_hint) -> None:
    _check_folder_path(folder, param_hint)
    try:
        folder.mkdir(parents=True, exist_ok=True)
        fd, probe = tempfile.mkstemp(prefix=".neurorat-probe.", dir=folder)
        os.close(fd)
        os.remove(probe)
    except OSError as error:
        raise _unwritable(folder, error, param_hint) from None


def _unwritable(folder: Path, error: OSError, param_hint) -> click.BadParameter:
    reason = error.strerror or str(error)
    return click.BadParameter(f"cannot write into {folder}: {reason}", param_hint=param_hint)


def _owner(out: Path) -> str | None:
    """The command whose results ``out`` holds: from its manifest, or from its files."""
    path = out / MANIFEST
    if path.exists():
        try:
            with open(path) as handle:
                record = json.load(handle)
        except (OSError, ValueError):
            record = None
        if isinstance(record, dict) and record.get("format") == FORMAT:
            return record.get("command")
        raise click.BadParameter(
            f"{path} is not a neurorat output manifest; refusing to write into {out}. "
            "Use another folder.",
            param_hint="'--out'",
        )
    found = {name for name, files in PRODUCTS.items() if any((out / f).exists() for f in files)}
    if not found:
        return None
    # selection.png is written by both 'run' and 'selection': the distinctive files decide.
    distinctive = {
        name
        for name in found
        if any((out / f).exists() for f in PRODUCTS[name] if f != "selection.png")
    }
    found = distinctive or found
    return sorted(found)[0] if len(found) == 1 else "/".join(sorted(found))


def _jsonable(options: dict) -> dict:
    out = {}
    for key, value in options.items():
        if isinstance(value, Path):
            value = str(value)
        elif isinstance(value, tuple):
            value = [str(v) if isinstance(v, Path) else v for v in value]
        elif value is not None and not isinstance(value, str | int | float | bool | list | dict):
            value = str(value)
        out[key] = value
    return out
