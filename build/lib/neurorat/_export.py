"""Traced programs kept on disk (``jax.export``), so a later process neither traces nor lowers them.

JAX's persistent compilation cache (:mod:`neurorat._jax_setup`) spares a second process the
compile of a program, but not the tracing and lowering it needs to find the program's cache key:
for the recorded plus-maze closed loop that was 1.5-2 s of CPU in every start-up
(``docs/benchmarks.md``). :func:`exported_runner` keeps the traced program itself: the first
process exports it (``jax.export``, StableHLO) into the cache folder, a later one reads it back
and calls it; its compile is then found in the persistent cache as usual. The results are those
of the traced program bit for bit (``tests/test_export.py``; the whole protocol in
``docs/benchmarks.md``, "Start-up").

A stale program is the danger: a file is used only under a key that changes with everything the
traced program depends on: the bytes of every neurorat source file; the versions of Python, JAX,
jaxlib and the packages whose versions can change what tracing makes (:data:`_PACKAGES`); the
backend and its devices; the JAX settings that change what tracing makes (64-bit mode, the
PRNG); the caller's configuration (:func:`fingerprint`: for the plus maze its physics,
protocol, brain configuration, module parameters, maze and rewards); and the arguments' tree
structure, shapes and dtypes. A configuration that cannot be fingerprinted (an object with no
stable description) is not exported. A file that cannot be read, is not an export or does not
fit the arguments is traced again and written anew (atomically,
:func:`neurorat._atomic.atomic_path`). Programs are kept only where the persistent cache is on
(:func:`neurorat._jax_setup.exported_folder`), and only the :data:`KEEP` most recently used of
each name: every edit of a source file makes new keys, and the old files would pile up.
"""

from __future__ import annotations

import dataclasses
import enum
import functools
import hashlib
import importlib.util
import os
import platform
from collections.abc import Callable, Mapping
from pathlib import Path

import jax
import numpy as np

from neurorat._atomic import atomic_path

SUFFIX = ".jaxexport"

KEEP = 16
"""How many exported programs of one name (e.g. ``plus-maze-recorded``) the folder keeps: those
most recently written or read (a program read back is touched); older ones are removed when a
new one is written."""

_JAX_SETTINGS = (
    "jax_enable_x64",
    "jax_default_prng_impl",
    "jax_threefry_partitionable",
    "jax_default_matmul_precision",
    "jax_numpy_dtype_promotion",
)
"""JAX settings that change what tracing a function makes, so they are part of the key."""


_SERIALISABLE = importlib.util.find_spec("flatbuffers") is not None
"""``jax.export`` serialises with ``flatbuffers`` (a dependency of neurorat): without it every
program is traced, as before."""


class Unstable(TypeError):
    """A configuration holds an object with no stable description (its ``repr`` names a memory
    address), so no key could find its program again in another process."""


@functools.cache
def source_fingerprint() -> str:
    """SHA-256 over the relative path and bytes of every ``.py`` file of the neurorat package
    (read once a process: ~100 small files)."""
    root = Path(__file__).resolve().parent
    digest = hashlib.sha256()
    for path in sorted(root.rglob("*.py")):
        digest.update(path.relative_to(root).as_posix().encode() + b"\0")
        digest.update(path.read_bytes() + b"\0")
    return digest.hexdigest()


def _canonical(value) -> str:
    """A description of ``value`` that is the same in every process for equal values."""
    if value is None or isinstance(value, (bool, int, float, complex, str, bytes)):
        return f"{type(value).__name__}:{value!r}"
    if isinstance(value, enum.Enum):
        return f"enum:{type(value).__qualname__}.{value.name}"
    if isinstance(value, (np.ndarray, np.generic, jax.Array)):
        array = np.asarray(value)
        return (
            f"array:{array.dtype.str}:{array.shape}:{hashlib.sha256(array.tobytes()).hexdigest()}"
        )
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        fields = ",".join(
            f"{f.name}={_canonical(getattr(value, f.name))}" for f in dataclasses.fields(value)
        )
        return f"{type(value).__module__}.{type(value).__qualname__}({fields})"
    if isinstance(value, Mapping):
        items = sorted((_canonical(k), _canonical(v)) for k, v in value.items())
        return "{" + ",".join(f"{k}:{v}" for k, v in items) + "}"
    if isinstance(value, (list, tuple, frozenset, set)):
        items = [_canonical(x) for x in value]
        if isinstance(value, (set, frozenset)):
            items.sort()
        return f"{type(value).__name__}[" + ",".join(items) + "]"
    text = repr(value)
    name = f"{type(value).__module__}.{type(value).__qualname__}"
    if " at 0x" not in text and "object at" not in text:
        return f"{name}:{text}"
    fields = _fields(value)  # a repr naming an address: describe the object by its fields
    if fields is None:
        raise Unstable(f"no stable description of {type(value).__qualname__}: {text}")
    return f"{name}({_canonical(fields)})"


def _fields(value) -> dict | None:
    """The attributes of a plain object (its ``__dict__`` or ``__slots__``), or None."""
    if hasattr(value, "__dict__") and not callable(value):
        return dict(vars(value))
    slots = [s for cls in type(value).__mro__ for s in getattr(cls, "__slots__", ())]
    if slots and all(hasattr(value, s) for s in slots):
        return {s: getattr(value, s) for s in slots}
    return None


@functools.lru_cache(maxsize=64)
def tree_description(tree) -> str:
    """A description of the pytree structure ``tree`` that is the same in every process: node
    types and their static data (:func:`_canonical`, where ``str(tree)`` can name memory
    addresses, as MJX's contact data does), then the children."""
    data = tree.node_data()
    if data is None:
        return "*"
    kind, aux = data
    children = ",".join(tree_description(child) for child in tree.children())
    return f"{kind.__module__}.{kind.__qualname__}[{_canonical(aux)}]({children})"


def fingerprint(*parts) -> str:
    """SHA-256 of a canonical description of ``parts`` (numbers, strings, arrays by their bytes,
    dataclasses field by field, mappings, sequences): equal in every process for equal values.
    Raises :class:`Unstable` for an object whose only description is its memory address (or
    whose attributes refer back to it)."""
    try:
        text = _canonical(parts)
    except RecursionError:
        raise Unstable("a configuration whose attributes refer back to it") from None
    return hashlib.sha256(text.encode()).hexdigest()


_PACKAGES = ("jax", "jaxlib", "numpy", "scipy", "brax", "mujoco", "mujoco-mjx", "flax")
"""Packages whose version can change what tracing makes (constants computed with NumPy, the MJCF
model MuJoCo compiles for Brax physics): their installed versions are part of the key."""


@functools.cache
def _versions() -> tuple:
    from importlib import metadata

    found = []
    for name in _PACKAGES:
        try:
            found.append((name, metadata.version(name)))
        except metadata.PackageNotFoundError:
            found.append((name, None))
    return (platform.python_version(), *found)


def _environment() -> str:
    devices = [(d.platform, getattr(d, "device_kind", "")) for d in jax.devices()]
    settings = {name: str(getattr(jax.config, name, None)) for name in _JAX_SETTINGS}
    return _canonical((jax.__version__, _versions(), jax.default_backend(), devices, settings))


def _avals(leaves) -> list:
    """Shape, dtype and weak type of arrays or abstract values (``ShapedArray``)."""
    out = []
    for x in leaves:
        if not hasattr(x, "shape"):
            x = np.asarray(x)
        out.append((tuple(x.shape), str(x.dtype), bool(getattr(x, "weak_type", False))))
    return out


def program_key(name: str, config: str, args) -> str:
    """The key of the program ``name`` traced for configuration ``config`` (a
    :func:`fingerprint`) on arguments ``args``: it changes with neurorat's sources, the
    versions of JAX and the packages of :data:`_PACKAGES`, the backend and its settings, ``config`` and the arguments' structure, shapes and
    dtypes."""
    leaves, tree = jax.tree.flatten(args)
    return fingerprint(
        name, source_fingerprint(), _environment(), config, tree_description(tree), _avals(leaves)
    )


def exported_runner(
    fn: Callable, *, name: str, config: str | None, folder: Path | None, carry_argument: int
) -> Callable:
    """``fn`` (a jitted function ``fn(*args) -> (carry, outputs)``) called through a program
    exported to ``folder`` under :func:`program_key`, when ``folder`` and ``config`` are given;
    otherwise ``fn`` itself. ``carry`` must have the tree structure of argument
    ``carry_argument``; ``outputs`` must be made of dicts, lists and tuples of arrays (what
    ``jax.export`` can serialise). The returned function has attributes ``key(*args)`` (the
    file's key, None when nothing is exported) and ``loaded`` (how many programs were read back
    from files, not traced)."""
    memo: dict = {}
    state = {"loaded": 0}

    def key(*args):
        if folder is None or config is None or not _SERIALISABLE:
            return None
        try:
            return program_key(name, config, args)
        except (Unstable, RecursionError):  # a structure with no stable description: traced
            return None

    def run(*args):
        k = key(*args)
        if k is None:
            return fn(*args)
        leaves, tree = jax.tree.flatten(args)
        carry_tree = jax.tree.structure(args[carry_argument])
        if k not in memo:
            memo[k] = _load_or_export(fn, Path(folder), name, k, tree, carry_tree, leaves, state)
        call = memo[k]
        if call is None:  # this program could not be exported: traced as before
            return fn(*args)
        # an exported program's results are committed to the device: commit its arguments too,
        # so the first call and those on its own results are one compiled program, not two
        carry, outputs = call(*jax.device_put(leaves, jax.devices()[0]))
        return jax.tree.unflatten(carry_tree, carry), outputs

    run.key = key
    run.loaded = lambda: state["loaded"]
    return run


def _load_or_export(fn, folder: Path, name: str, key: str, tree, carry_tree, leaves, state):
    from jax import export

    path = folder / f"{name}-{key}{SUFFIX}"
    try:
        exported = export.deserialize(bytearray(path.read_bytes()))
        # (an export keeps no weak types; the key holds the arguments' own)
        if [a[:2] for a in _avals(exported.in_avals)] == [a[:2] for a in _avals(leaves)]:
            state["loaded"] += 1
            _touch(path)
            return jax.jit(exported.call)
    except Exception:  # noqa: BLE001 - missing, corrupt, truncated or foreign: trace anew
        pass

    def flat(*xs):
        carry, outputs = fn(*jax.tree.unflatten(tree, xs))
        if jax.tree.structure(carry) != carry_tree:
            raise TypeError("the carry's structure changed")
        return jax.tree.leaves(carry), outputs

    try:
        exported = export.export(jax.jit(flat))(*leaves)
        data = exported.serialize()
    except Exception:  # noqa: BLE001 - jax.export cannot express it (or flatbuffers is missing)
        return None
    try:
        with atomic_path(path) as tmp:
            tmp.write_bytes(data)
        prune(folder, name)
    except OSError:  # a read-only cache: use the export in this process only
        pass
    return jax.jit(exported.call)


def _touch(path: Path) -> None:
    try:
        os.utime(path)
    except OSError:  # a read-only cache
        pass


def prune(folder: Path, name: str, keep: int | None = None) -> list[Path]:
    """Remove all but the ``keep`` (default :data:`KEEP`) most recently used exported programs
    of ``name`` in ``folder``; returns those removed. Another process may be removing them too, or reading
    one: a file gone before it is read is traced again."""

    def used(path):
        try:
            return path.stat().st_mtime
        except OSError:
            return float("-inf")

    keep = KEEP if keep is None else keep

    def of_name(path):  # "<name>-<key>.jaxexport", the key one hexadecimal word
        key = path.name[len(name) + 1 : -len(SUFFIX)]
        return key.isalnum() and all(c in "0123456789abcdef" for c in key)

    found = [path for path in Path(folder).glob(f"{name}-*{SUFFIX}") if of_name(path)]
    files = sorted(found, key=used, reverse=True)
    removed = []
    for old in files[keep:]:
        try:
            old.unlink()
            removed.append(old)
        except OSError:
            pass
    return removed
