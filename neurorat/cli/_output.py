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
    "run": ("recording.nc", "metrics.json", "place_map.png", "selection.png"),
    "selection": ("selection.nc", "selection.png"),
    "selection-sweep": ("sweep.nc", "sweep.png"),
    "maze": ("maze.png",),
    "lesion": ("manifest.json", "study.nc", "summary.csv", "study.png", "batches"),
    "replicate": ("manifest.json", "study.nc", "replication.md", "replication.json", "batches"),
    "fit": ("fit.json", "fit.nc", "best.toml", "state.pkl", "generations"),
    "export": (),  # <stem>_<condition>_seed<seed>.nwb: known by its neurorat.json only
}
"""The files (or folders) each folder-writing command leaves in its ``--out``."""


def prepare_output(out, command: str, options: dict | None = None, *, param_hint="'--out'"):
    """Make sure ``out`` can take ``command``'s results, before any work; return it as a Path.

    Raises :class:`click.BadParameter` (exit 2, one line) when ``out`` is a file, lies under a
    file, cannot be created or written, or holds another command's results.
    """
    if command not in PRODUCTS:
        raise ValueError(f"unknown command {command!r} (known: {', '.join(PRODUCTS)})")
    out = Path(out)
    _make_writable_folder(out, param_hint)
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
    _make_writable_folder(path.parent if str(path.parent) else Path("."), param_hint)
    return path


def _make_writable_folder(folder: Path, param_hint) -> None:
    if folder.exists() and not folder.is_dir():
        raise click.BadParameter(
            f"{folder} is a file, not a folder; expected a folder to write into",
            param_hint=param_hint,
        )
    for parent in folder.parents:
        if parent.exists():
            if not parent.is_dir():
                raise click.BadParameter(
                    f"cannot create {folder}: {parent} is a file, not a folder",
                    param_hint=param_hint,
                )
            break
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
