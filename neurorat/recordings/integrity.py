"""Checksums on every NetCDF file neurorat writes, checked on every read.

Two layers, both written by :func:`neurorat.recordings.netcdf.save`:

* **HDF5's Fletcher-32** (netCDF4's ``fletcher32=True``, through xarray's ``encoding``) on every
  variable with a dimension (:func:`checksummed`): HDF5 verifies it whenever a chunk is read and
  fails the read otherwise. It does not cover 0-d variables (stored contiguously) nor the
  characters of text (variable-length strings live in a heap), and it has blind spots: it
  sums 16-bit words modulo 65535, so 0xFFFF written over a 0x0000 word (the high bytes of small
  integers, for one) leaves it unchanged (``tests/test_damaged_files.py`` shows one).
* **A digest per variable** (BLAKE2b of its decoded values, its shape and its attributes; and
  one of the file's global attributes), written by :func:`seal` after the data is written and
  read back, into a group of the file (:data:`GROUP`) that xarray does not open, so the Dataset
  read is the one written. :func:`verify` recomputes them: any change to the data, the metadata
  or the digests themselves is caught.

:func:`verify` reads a file variable by variable and raises :class:`DamagedFileError` naming
the file and the first variable that fails. Files written before these checks (no digest) are
read with the HDF5 checks they have.
"""

from __future__ import annotations

import hashlib
import json
import os
from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:  # numpy and xarray load when a file is checked, not with the command line
    import xarray as xr

GROUP = "neurorat_checksums"
"""The NetCDF group holding the digests: one attribute per variable, and :data:`ATTRS`."""
ATTRS = "__attrs__"
"""The digest of the file's global attributes (an attribute of :data:`GROUP`)."""


class DamagedFileError(ValueError):
    """A NetCDF file fails its checksums or cannot be read as what it claims to be; the message
    names the file and, where known, the variable (``path``, ``variable``)."""

    def __init__(self, message: str, path=None, variable: str | None = None):
        super().__init__(message)
        self.path = None if path is None else Path(path)
        self.variable = variable


def checksummed(dataset: xr.Dataset) -> dict:
    """The ``encoding`` that gives every variable of ``dataset`` HDF5's Fletcher-32 checksum.
    A 0-d variable is stored contiguously, which HDF5 cannot checksum, and the characters of
    variable-length text lie in a heap outside the checksummed chunks: the digests of
    :func:`seal` cover both."""
    return {name: {"fletcher32": True} for name, var in dataset.variables.items() if var.ndim}


def _plain(value):
    import numpy as np

    if isinstance(value, np.ndarray):
        return [_plain(v) for v in value.tolist()]
    if isinstance(value, list | tuple):
        return [_plain(v) for v in value]
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, bytes):
        return value.decode("utf-8", "replace")
    return value


def _attrs_text(attrs) -> bytes:
    plain = {str(k): _plain(v) for k, v in attrs.items()}
    return json.dumps(plain, sort_keys=True, default=str).encode()


def digest(values, attrs) -> str:
    """The digest of a variable's decoded ``values`` (shape and contents: NaNs compare as one
    value) and its ``attrs``."""
    import numpy as np

    h = hashlib.blake2b(digest_size=16)
    array = np.asarray(values)
    h.update(repr(array.shape).encode())
    if array.dtype.kind == "O" or array.dtype.kind == "U":
        h.update("\x00".join(str(x) for x in array.ravel()).encode("utf-8", "surrogatepass"))
    elif array.dtype.kind == "f":
        h.update(np.ascontiguousarray(np.where(np.isnan(array), np.nan, array)).tobytes())
    else:
        h.update(np.ascontiguousarray(array).tobytes())
    h.update(_attrs_text(attrs))
    return h.hexdigest()


def _attrs_digest(attrs) -> str:
    return hashlib.blake2b(_attrs_text(attrs), digest_size=16).hexdigest()


def seal(path) -> None:
    """Read the NetCDF file ``path`` back variable by variable and write each one's digest,
    and that of its global attributes, into the file's group :data:`GROUP` (a group xarray
    does not open: the Dataset read back is the one written): what :func:`verify` checks."""
    import netCDF4
    import xarray as xr

    digests = {}
    with xr.open_dataset(path) as ds:
        for name in ds.variables:
            var = ds.variables[name]
            digests[str(name)] = digest(var.values, var.attrs)
        digests[ATTRS] = _attrs_digest(ds.attrs)
    with netCDF4.Dataset(path, "a") as handle:
        group = handle.createGroup(GROUP)
        group.setncatts(digests)


def stored_digests(path) -> dict[str, str] | None:
    """The digests :func:`seal` wrote into ``path`` (variable name -> digest, and
    :data:`ATTRS`), or None for a file without them (written before they existed)."""
    import netCDF4

    try:
        with netCDF4.Dataset(path) as handle:
            if GROUP not in handle.groups:
                return None
            group = handle.groups[GROUP]
            return {str(k): str(group.getncattr(k)) for k in group.ncattrs()}
    except (OSError, RuntimeError, AttributeError, KeyError, ValueError) as error:
        raise DamagedFileError(
            f"{os.fspath(path)} is damaged: its checksums cannot be read ({error})", path
        ) from None


def verify(dataset: xr.Dataset, path) -> xr.Dataset:
    """Read every variable of the open ``dataset`` (from the file ``path``) into memory, one at
    a time, so that HDF5 checks its Fletcher-32 checksums, and compare each digest :func:`seal`
    wrote; raises :class:`DamagedFileError` naming the file and the first variable that fails
    (or that is missing, or was added). Returns the dataset, loaded."""
    where = os.fspath(path)
    digests = stored_digests(path)
    for name in list(dataset.variables):
        var = dataset.variables[name]
        try:
            var.load()
        except (RuntimeError, OSError, ValueError) as error:
            raise DamagedFileError(
                f"{where} is damaged: variable {str(name)!r} cannot be read "
                f"({str(error).strip() or type(error).__name__}: its checksum or its storage "
                "does not check out)",
                path,
                str(name),
            ) from None
        if digests is None:
            continue
        stored = digests.get(str(name))
        if stored is None or digest(var.values, var.attrs) != stored:
            raise DamagedFileError(
                f"{where} is damaged: variable {str(name)!r} does not match its checksum",
                path,
                str(name),
            )
    if digests is not None:
        missing = sorted(set(digests) - {str(n) for n in dataset.variables} - {ATTRS})
        if missing:
            raise DamagedFileError(
                f"{where} is damaged: variable {missing[0]!r} is missing", path, missing[0]
            )
        if _attrs_digest(dataset.attrs) != digests.get(ATTRS):
            raise DamagedFileError(
                f"{where} is damaged: its attributes do not match their checksum", path
            )
    return dataset


OPEN_DEADLINE: float | None = None
"""Seconds opening one file may take before the process gives up on it (None: no limit).
Some damaged HDF5 headers send the HDF5 library into a loop it never leaves, out of reach of
Ctrl-C; the ``neurorat`` command line sets a limit (:func:`give_up_opening_after`): such a
file is refused with one line and exit status 2. A program of its own may set one too."""


def give_up_opening_after(seconds: float | None) -> None:
    """Set :data:`OPEN_DEADLINE` (see there)."""
    global OPEN_DEADLINE
    OPEN_DEADLINE = None if seconds is None else float(seconds)


def _give_up(path) -> None:  # pragma: no cover - runs in a timer thread, then exits
    import sys

    sys.stderr.write(
        f"Error: {os.fspath(path)} is damaged: opening it did not finish within "
        f"{OPEN_DEADLINE:g} s (its HDF5 header does not check out)\n"
    )
    sys.stderr.flush()
    os._exit(2)


def open_checked(path) -> xr.Dataset:
    """``xarray.open_dataset(path)`` (lazy); a failure to open it is a :class:`DamagedFileError`
    naming the file and, where one is to blame, the variable (coordinates are read when the
    file is opened). With :data:`OPEN_DEADLINE` set, a file whose opening does not finish in
    time ends the process with exit status 2 and one line."""
    import xarray as xr

    timer = None
    if OPEN_DEADLINE is not None:
        import threading

        timer = threading.Timer(OPEN_DEADLINE, _give_up, (path,))
        timer.daemon = True
        timer.start()
    try:
        return xr.open_dataset(path)
    except (OSError, ValueError, RuntimeError, KeyError, IndexError) as error:
        variable = _unreadable_variable(path)
        where = f": variable {variable!r} cannot be read" if variable else ""
        reason = str(error).strip() or type(error).__name__
        raise DamagedFileError(
            f"{os.fspath(path)} is damaged{where} ({reason}); it cannot be opened as a "
            "neurorat NetCDF file",
            path,
            variable,
        ) from None
    finally:
        if timer is not None:
            timer.cancel()


def _unreadable_variable(path) -> str | None:
    """The first variable of the NetCDF file ``path`` whose data cannot be read (its checksum
    fails), read with netCDF4 itself; None when the file does not open or every one reads."""
    try:
        import netCDF4

        handle = netCDF4.Dataset(path)
    except Exception:  # the header itself is damaged: no variable to name
        return None
    try:
        handle.set_auto_maskandscale(False)
        for name, variable in handle.variables.items():
            try:
                variable[...]
            except Exception:
                return str(name)
    finally:
        handle.close()
    return None
