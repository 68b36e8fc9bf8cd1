"""The on-disk layout of a study: a manifest, one NetCDF file per finished batch, the result.

::

    DIR/manifest.json        the study's configuration (protocol, parameters, physics, record,
                             conditions as lesion strings, seeds); written before the first batch
    DIR/batches/batch-00000.nc ...   one file per finished batch (dim ``run``), atomic
    DIR/study.nc             the assembled result (dims ``condition``, ``seed``), atomic

Every file is written to a temporary name in the same folder and renamed into place, so a crash
(or a kill) leaves either the whole file or none of it; a stale ``.*.tmp`` file of a killed
process is removed when the study is resumed.
"""

from __future__ import annotations

import itertools
import json
import os
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import xarray as xr

from neurorat.errors import StudyError
from neurorat.recordings.netcdf import load, save, write_json
from neurorat.studies import identity

FORMAT = "neurorat-study/3"
LEGACY_FORMATS = ("neurorat-study/1", "neurorat-study/2")
"""Formats read and upgraded: ``/1`` (a condition key that left out the learning flag), ``/2``
(the current keys, no digest)."""
"""Manifest formats this version resumes (their condition keys are upgraded: see
:mod:`neurorat.studies.identity`)."""
MANIFEST = "manifest.json"
BATCHES = "batches"
RESULT = "study.nc"
FIXED = ("format", "protocol", "physics", "parameters", "record")
"""Manifest entries that must match exactly for a study to be resumed in the same folder."""


def lesion_key(lesion) -> str:
    """A run's condition identity in the store: every field of every term
    (:func:`neurorat.studies.identity.condition_key`)."""
    return identity.condition_key(lesion)


class SeedChain(Sequence):
    """Seeds as consecutive parts (``range`` objects and tuples), so the union of the seeds of
    several calls stays as small as the ranges it is made of."""

    def __init__(self, parts):
        self.parts = tuple(parts)
        self._lookup = [p if isinstance(p, range) else frozenset(p) for p in self.parts]
        self._len = sum(len(p) for p in self.parts)

    def __len__(self):
        return self._len

    def __iter__(self):
        return itertools.chain.from_iterable(self.parts)

    def __contains__(self, seed):
        return any(seed in part for part in self._lookup)

    def __getitem__(self, index):
        if isinstance(index, slice):
            return list(self)[index]
        index = range(self._len)[index]  # IndexError and negative indices as for a list
        for part in self.parts:
            if index < len(part):
                return part[index]
            index -= len(part)
        raise IndexError(index)  # pragma: no cover

    def __repr__(self):
        return f"SeedChain({list(self.parts)!r})"


def _parts(seeds) -> list:
    if isinstance(seeds, SeedChain):
        return list(seeds.parts)
    return [seeds if isinstance(seeds, range) else tuple(seeds)]


def _minus(part, other) -> list:
    """The seeds of ``part`` that are not in ``other``, as parts (ranges stay ranges)."""
    if isinstance(part, range) and part.step == 1:
        if isinstance(other, range) and other.step == 1:
            low, high = max(part.start, other.start), min(part.stop, other.stop)
            if low >= high:
                return [part]
            return [range(part.start, low), range(high, part.stop)]
        if not isinstance(other, range):  # cut the range at the listed seeds inside it
            pieces, start = [], part.start
            for seed in sorted(s for s in other if s in part):
                pieces.append(range(start, seed))
                start = seed + 1
            return [*pieces, range(start, part.stop)]
    return [tuple(s for s in part if s not in other)]


def _join(parts):
    """Parts without empty ones, neighbouring ranges and tuples merged; one part as itself (a
    ``range``, or a ``list``), several as a :class:`SeedChain`."""
    out = []
    for part in parts:
        if not len(part):
            continue
        last = out[-1] if out else None
        if (isinstance(part, range) and isinstance(last, range) and part.step == last.step == 1
                and last.stop == part.start):  # fmt: skip
            out[-1] = range(last.start, part.stop)
        elif not isinstance(part, range) and last is not None and not isinstance(last, range):
            out[-1] = last + tuple(part)
        else:
            out.append(part)
    if len(out) == 1:
        return out[0] if isinstance(out[0], range) else list(out[0])
    return SeedChain(out)


def merge_seeds(old, new):
    """``old``'s seeds, then those of ``new`` that ``old`` lacks; ranges stay ranges (a study
    grown from 20 to 40 seeds is ``range(40)``, never a list of 40 numbers)."""
    old_parts = _parts(old)
    added = []
    for part in _parts(new):
        pieces = [part]
        for other in old_parts:
            pieces = [piece for p in pieces for piece in _minus(p, other)]
        added.extend(pieces)
    return _join(old_parts + added)


def encode_seeds(seeds):
    """The JSON form of a study's seeds: a ``range`` is ``{"start": a, "stop": b}`` (``b``
    excluded, as in Python; ``"step"`` when it is not 1), a list is a list of ints, and a
    :class:`SeedChain` is a list of its parts (ints and ranges)."""

    def one(part):
        if isinstance(part, range):
            out = {"start": part.start, "stop": part.stop}
            return out if part.step == 1 else {**out, "step": part.step}
        return [int(s) for s in part]

    if isinstance(seeds, SeedChain):
        encoded = [one(p) for p in seeds.parts]
        return [x for e in encoded for x in (e if isinstance(e, list) else [e])]
    return one(seeds)


def decode_seeds(value, where="") -> Sequence[int]:
    """The seeds :func:`encode_seeds` wrote (a plain list, as older manifests have, included)."""

    def bad():
        return StudyError(f"cannot read the seeds of {where or 'a manifest'}: {value!r}")

    def one(item):
        if isinstance(item, dict):
            try:
                return range(int(item["start"]), int(item["stop"]), int(item.get("step", 1)))
            except (KeyError, TypeError, ValueError):
                raise bad() from None
        if isinstance(item, bool) or not isinstance(item, int):
            raise bad()
        return (item,)

    if isinstance(value, dict):
        seeds = one(value)
    elif isinstance(value, list):
        seeds = _join([one(item) for item in value])
    else:
        raise bad()
    if not len(seeds):
        raise bad()
    return seeds


def read_manifest(out: Path) -> dict | None:
    """The manifest of the study in ``out``, or None when there is none."""
    path = Path(out) / MANIFEST
    if not path.exists():
        if (Path(out) / BATCHES).is_dir() and any((Path(out) / BATCHES).glob("*.nc")):
            raise StudyError(
                f"{out} has batch files but no {MANIFEST}: it is not a study folder this "
                "version can resume; use a new output folder"
            )
        return None
    try:
        with open(path) as handle:
            manifest = json.load(handle)
    except (OSError, ValueError) as error:
        raise StudyError(f"cannot read {path}: {error}") from None
    if not isinstance(manifest, dict) or manifest.get("format") not in (FORMAT, *LEGACY_FORMATS):
        found = manifest.get("format") if isinstance(manifest, dict) else type(manifest).__name__
        raise StudyError(
            f"{path} is not a neurorat study manifest (format {found!r}, "
            f"expected {FORMAT!r}); use a new output folder"
        )
    from neurorat.studies.schema import validate_manifest

    validate_manifest(manifest, path, keys=manifest["format"] != LEGACY_FORMATS[0])
    digest = manifest.pop(DIGEST, None)
    if manifest["format"] == FORMAT and digest != manifest_digest(manifest):
        raise StudyError(  # valid as it reads, but not what this version wrote
            f"{path} is damaged or was edited by hand: its digest does not match what it holds. "
            "Restore it, or use a new output folder"
        )
    if manifest["format"] in LEGACY_FORMATS:
        manifest = _upgrade_manifest(manifest, path)
    return manifest


def _upgrade_manifest(manifest: dict, path: Path) -> dict:
    """A legacy manifest in the current format: a ``/1`` manifest's condition keys rebuilt as
    :func:`lesion_key` makes them (a ``/2`` manifest's are current already)."""
    if manifest["format"] != LEGACY_FORMATS[0]:
        return {**manifest, "format": FORMAT}
    conditions = manifest.get("conditions")
    if not isinstance(conditions, dict):
        raise StudyError(f"cannot read the conditions of {path}: {conditions!r}")
    upgraded = {}
    for name, entry in conditions.items():
        try:
            key = identity.upgrade_legacy_key(entry["key"], entry["lesion"])
        except (KeyError, TypeError, ValueError) as error:
            raise StudyError(f"cannot read condition {name!r} of {path}: {error}") from None
        upgraded[name] = {**entry, "key": key}
    return {**manifest, "format": FORMAT, "conditions": upgraded}


def run_keys(ds: xr.Dataset) -> list[str]:
    """The condition keys of a batch file's runs; a batch written before
    :data:`~neurorat.studies.identity.IDENTITY` has its legacy keys upgraded (from its
    ``lesion`` coordinate)."""
    keys = [str(k) for k in ds.lesion_key.values]
    if ds.attrs.get("condition_identity") == identity.IDENTITY:
        return keys
    return [identity.upgrade_legacy_key(key, str(text))
            for key, text in zip(keys, ds.lesion.values, strict=True)]  # fmt: skip


def _normal(value):
    return json.loads(json.dumps(value, sort_keys=True))


def _differences(old, new, where=""):
    if isinstance(old, dict) and isinstance(new, dict):
        out = []
        for key in sorted(set(old) | set(new)):
            sub = f"{where}.{key}" if where else str(key)
            if key not in old:
                out.append(f"{sub} (new: {new[key]!r})")
            elif key not in new:
                out.append(f"{sub} (was {old[key]!r}, now absent)")
            else:
                out.extend(_differences(old[key], new[key], sub))
        return out
    return [] if old == new else [f"{where}: {old!r} -> {new!r}"]


def merge_manifest(existing: dict | None, new: dict, out: Path) -> dict:
    """The manifest after adding ``new``'s conditions and seeds to ``existing``; raises
    :class:`StudyError` when the protocol, its parameters, the physics or ``record`` differ, or
    when a condition name is reused for a different lesion."""
    new = _normal(new)
    if existing is None:
        return new
    existing = _normal(existing)
    diffs = []
    for key in FIXED:
        diffs.extend(_differences(existing.get(key), new.get(key), key))
    if diffs:
        raise StudyError(
            f"{out} holds a different study ({Path(out) / MANIFEST}); refusing to mix results. "
            "Changed: " + "; ".join(diffs) + ". Use a new output folder (or delete this one to "
            "start over)."
        )
    conditions = dict(existing["conditions"])
    for name, entry in new["conditions"].items():
        old = conditions.get(name)
        if old is not None and old["key"] != entry["key"]:
            raise StudyError(
                f"condition {name!r} was {old['lesion']!r} in {Path(out) / MANIFEST} and is now "
                f"{entry['lesion']!r}; give the new condition another name, or use a new output "
                "folder"
            )
        conditions[name] = entry
    where = Path(out) / MANIFEST
    seeds = merge_seeds(decode_seeds(existing["seeds"], where), decode_seeds(new["seeds"], where))
    return {**existing, "conditions": conditions, "seeds": encode_seeds(seeds)}


def writing(out):
    """The lock of the study folder ``out`` for the block (:func:`neurorat._core.lock.folder_lock`;
    a no-op without ``out``): a second writer is refused at once with :class:`StudyError`
    naming the process that holds it."""
    import contextlib

    from neurorat._core.lock import FolderBusy, folder_lock

    if out is None:
        return contextlib.nullcontext()

    @contextlib.contextmanager
    def held():
        try:
            lock = folder_lock(out, "study")
            lock.__enter__()
        except FolderBusy as error:
            raise StudyError(str(error)) from None
        try:
            yield
        finally:
            lock.__exit__(None, None, None)

    return held()


def current_manifest(out: Path, planned: dict) -> dict:
    """``planned`` (a plan's manifest) merged with the manifest in ``out`` as it is now, read
    under the folder's lock: entries another study added since the plan was made are kept."""
    return merge_manifest(read_manifest(out), planned, out)


DIGEST = "digest"
"""The manifest's entry holding :func:`manifest_digest` of the rest."""


def manifest_digest(manifest: dict) -> str:
    """The SHA-256 of ``manifest`` (without its digest) as canonical JSON: a manifest whose
    bytes were damaged, or edited, no longer matches it."""
    import hashlib

    from neurorat.recordings.netcdf import strict_json

    body = {k: v for k, v in manifest.items() if k != DIGEST}
    text = json.dumps(strict_json(body), sort_keys=True, separators=(",", ":"), allow_nan=False)
    return "sha256:" + hashlib.sha256(text.encode()).hexdigest()


def write_manifest(out: Path, manifest: dict) -> Path:
    """Write the manifest atomically, with its digest (:func:`manifest_digest`), which
    :func:`read_manifest` checks."""
    body = {k: v for k, v in manifest.items() if k != DIGEST}
    return write_json({**body, DIGEST: manifest_digest(body)}, Path(out) / MANIFEST)


def remove_stale_temporaries(out: Path) -> list[Path]:
    """Delete temp files a killed process left in ``out`` and ``out/batches``."""
    removed = []
    for folder in (Path(out), Path(out) / BATCHES):
        if folder.is_dir():
            for path in folder.glob(".*.tmp"):
                path.unlink(missing_ok=True)
                removed.append(path)
    return removed


def batch_files(out: Path) -> list[Path]:
    """Finished batch files, in the order they were written."""
    folder = Path(out) / BATCHES
    return sorted(folder.glob("batch-*.nc")) if folder.is_dir() else []


def batch_dataset(pairs, results, metric_names) -> xr.Dataset:
    """One batch's runs as a Dataset over ``run``: coords ``lesion_key``, ``lesion``, ``seed``;
    one variable per metric; per-run arrays; recordings (``rec_*``) when present."""
    from neurorat.studies.failures import FAILURE

    data = {}
    for name in metric_names:
        data[name] = ("run", np.asarray([r["metrics"][name] for r in results]))
    data[FAILURE] = ("run", np.asarray([str(r.get(FAILURE, "")) for r in results], dtype=object))
    for name, (dims, _) in results[0]["extra"].items():
        data[name] = (("run", *dims), np.stack([r["extra"][name][1] for r in results]))
    coords = {
        "lesion_key": ("run", [lesion_key(lesion) for lesion, _ in pairs]),
        "lesion": ("run", [str(lesion) for lesion, _ in pairs]),
        "seed": ("run", [int(seed) for _, seed in pairs]),
    }
    ds = xr.Dataset(data, coords=coords, attrs={"condition_identity": identity.IDENTITY})
    recordings = [r["recording"] for r in results]
    if recordings[0] is not None:
        rec = xr.concat(recordings, dim="run", coords="minimal", compat="override")
        ds = xr.merge([ds, rec], combine_attrs="drop_conflicts")
    return ds


def write_batch(out: Path, ds: xr.Dataset) -> Path:
    """Write a finished batch atomically as the next ``batches/batch-NNNNN.nc``."""
    folder = Path(out) / BATCHES
    folder.mkdir(parents=True, exist_ok=True)
    existing = [int(p.stem.split("-")[1]) for p in batch_files(out)]
    index = max(existing, default=-1) + 1
    return save(ds, folder / f"batch-{index:05d}.nc")


def read_batches(out: Path) -> dict:
    """Every finished run in ``out``: ``(lesion_key, seed) -> (batch Dataset, run index)``."""
    from neurorat.runtime import interrupt as _interrupt
    from neurorat.studies.failures import FAILURE

    runs = {}
    for path in batch_files(out):
        _interrupt.check()
        try:
            ds = load(path)
        except Exception as error:  # a damaged file names itself
            raise StudyError(f"cannot read batch file {path}: {error}; delete it to rerun its "
                             "runs") from None  # fmt: skip
        if FAILURE not in ds:  # written before failed runs were recorded: none failed
            ds[FAILURE] = ("run", np.full(ds.sizes["run"], "", dtype=object))
        for i, (key, seed) in enumerate(zip(run_keys(ds), ds.seed.values, strict=True)):
            runs.setdefault((key, int(seed)), (ds, i))
    return runs


def done_keys(out: Path) -> set:
    """``(lesion_key, seed)`` of the finished runs in ``out``. Every batch file is read whole,
    so that a damaged one (its checksums fail) is refused before any work, naming the file and
    the variable, not found only when the study is assembled."""
    from neurorat.recordings.netcdf import open_checked, verify
    from neurorat.runtime import interrupt as _interrupt

    keys = set()
    for path in batch_files(out):
        _interrupt.check()
        try:
            with open_checked(path) as ds:
                verify(ds, path)
                keys.update((k, int(s)) for k, s in zip(run_keys(ds), ds.seed.values,
                                                        strict=True))  # fmt: skip
        except Exception as error:
            raise StudyError(f"cannot read batch file {path}: {error}; delete it to rerun its "
                             "runs") from None  # fmt: skip
    return keys


def check_outputs(out: Path) -> None:
    """Refuse (:class:`StudyError`), before any work, a study folder where ``study.nc`` or the
    manifest is a folder, or ``batches`` a file: writing them would fail after the work."""
    out = Path(out)
    for name, folder in ((RESULT, False), (MANIFEST, False), (BATCHES, True)):
        path = out / name
        if path.exists() and path.is_dir() != folder:
            kind = "a file" if folder else "a folder"
            raise StudyError(
                f"{path} is {kind}, where the study writes {'its batches' if folder else 'a file'}"
                "; move it away first"
            )


def result_path(out: Path) -> Path:
    """Where the assembled study is written."""
    return Path(out) / RESULT


def ensure_folder(out: Path) -> Path:
    """Create ``out`` (and parents); :class:`StudyError` when it cannot be created or written."""
    out = Path(out)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as error:
        raise StudyError(f"cannot write the study into {out}: {error.strerror or error}") from None
    if not os.access(out, os.W_OK):
        raise StudyError(f"cannot write the study into {out}: permission denied")
    return out
