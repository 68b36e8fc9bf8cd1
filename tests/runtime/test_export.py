"""Traced programs kept on disk (neurorat.runtime.export): the same results bit for bit, a key that
changes with what the program depends on, and a bad file traced again."""

from __future__ import annotations

import os

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from neurorat.environments import protocol
from neurorat.experiments.plus_maze.experiment import PlusMazeExperiment, PlusMazeProtocol
from neurorat.runtime import cache
from neurorat.runtime import export as _export
from neurorat.runtime.export import (
    ExportedProgram,
    Unstable,
    fingerprint,
    program_key,
    tree_description,
)
from neurorat.runtime.loop import compiled
from neurorat.runtime.recording import Recording


def _loop(params, carry, ks):
    def body(c, k):
        x = c["x"] * params + jnp.sin(k.astype(jnp.float32)) * 1e-3
        return {"x": x, "n": c["n"] + 1}, {"x": x, "twice": 2 * x}

    return jax.lax.scan(body, carry, ks)


def _arguments(n=3):
    carry = {"x": jnp.linspace(0.1, 0.9, n), "n": jnp.zeros((), jnp.int32)}
    return jnp.float32(0.999), carry, jnp.arange(50, dtype=jnp.int32)


def _runner(folder, config="config"):
    return ExportedProgram(
        jax.jit(_loop), name="test-loop", config=config, folder=folder, carry_argument=1
    )


def _same(a, b):
    la, lb = jax.tree.leaves(a), jax.tree.leaves(b)
    assert jax.tree.structure(a) == jax.tree.structure(b)
    return all(np.array_equal(np.asarray(x), np.asarray(y)) for x, y in zip(la, lb, strict=True))


def test_an_exported_program_gives_the_traced_results_and_is_read_back(tmp_path):
    args = _arguments()
    traced = jax.jit(_loop)(*args)
    first = _runner(tmp_path)
    assert _same(first(*args), traced)
    assert first.loaded == 0
    assert len(list(tmp_path.glob(f"test-loop-*{_export.SUFFIX}"))) == 1
    again = _runner(tmp_path)  # as a later process: nothing traced in memory
    assert _same(again(*args), traced)
    assert again.loaded == 1


def test_the_key_changes_with_configuration_shapes_and_dtypes(tmp_path):
    args = _arguments()
    key = _runner(tmp_path).key(*args)
    assert key == _runner(tmp_path).key(*_arguments())
    assert key != _runner(tmp_path, config="other").key(*args)
    assert key != _runner(tmp_path).key(*_arguments(n=4))
    p, carry, ks = args
    assert key != _runner(tmp_path).key(p, carry, ks.astype(jnp.int16))
    assert key != _runner(tmp_path).key(p, {"x": carry["x"], "m": carry["n"]}, ks)  # tree
    assert program_key("a", "c", args) != program_key("b", "c", args)


def test_the_key_changes_with_the_sources_and_versions(tmp_path, monkeypatch):
    args = _arguments()
    key = program_key("test-loop", "config", args)
    monkeypatch.setattr(_export, "source_fingerprint", lambda: "edited")
    edited = program_key("test-loop", "config", args)
    assert edited != key
    monkeypatch.setattr(_export, "_versions", lambda: ("3.11", ("numpy", "0.0")))
    assert program_key("test-loop", "config", args) != edited  # another package version


def test_a_corrupt_or_foreign_file_is_traced_again(tmp_path):
    args = _arguments()
    traced = jax.jit(_loop)(*args)
    runner = _runner(tmp_path)
    path = tmp_path / f"test-loop-{runner.key(*args)}{_export.SUFFIX}"
    path.write_bytes(b"not an exported program")
    assert _same(runner(*args), traced)
    assert runner.loaded == 0
    assert _runner(tmp_path)(*args) is not None and path.read_bytes() != b"not an exported program"
    # a damaged file (one byte of its payload changed) fails its checksum: traced again
    data = bytearray(path.read_bytes())
    data[-100] ^= 0xFF
    path.write_bytes(bytes(data))
    again = _runner(tmp_path)
    assert _same(again(*args), traced) and again.loaded == 0


def test_without_a_folder_or_a_configuration_nothing_is_exported(tmp_path):
    args = _arguments()
    for runner in (_runner(None), _runner(tmp_path, config=None)):
        assert runner.key(*args) is None
        assert _same(runner(*args), jax.jit(_loop)(*args))
    assert list(tmp_path.iterdir()) == []


def test_fingerprint_describes_values_not_objects():
    assert fingerprint(PlusMazeProtocol(), np.arange(3)) == fingerprint(
        PlusMazeProtocol(), np.arange(3)
    )
    assert fingerprint(PlusMazeProtocol()) != fingerprint(PlusMazeProtocol(recall=10))
    assert fingerprint(np.arange(3)) != fingerprint(np.arange(3.0))
    assert fingerprint({"a": 1, "b": 2}) == fingerprint({"b": 2, "a": 1})
    with pytest.raises(Unstable, match="object"):
        fingerprint(object())


SHORT = PlusMazeProtocol(20, 20, 20)


def _key(experiment):
    return experiment._fingerprint(experiment.recorded(Recording()))


def test_the_plus_maze_configuration_changes_the_key_and_its_parameter_values_do_not():
    base = _key(PlusMazeExperiment("kinematic", protocol=SHORT))
    assert base is not None
    assert base == _key(PlusMazeExperiment("kinematic", protocol=SHORT))
    assert base != _key(PlusMazeExperiment("kinematic"))  # protocol
    # a brain parameter's value is an argument of the program (a traced leaf): the same key,
    # so a fit trying thousands of values reads one exported program
    changed = PlusMazeExperiment(
        "kinematic", protocol=SHORT, parameters={"motor.fap_duration": 0.5}
    )
    assert base == _key(changed)
    small = PlusMazeExperiment("kinematic", protocol=SHORT, parameters={"brain.capacity": 64})
    assert base != _key(small)  # the brain's configuration (its structure)
    maze = protocol.maze_for_brain()
    wider = type(maze)(**{**maze.__dict__, "arm_width": 0.5})
    assert base != _key(PlusMazeExperiment("kinematic", protocol=SHORT, maze=wider))
    metrics = PlusMazeExperiment("kinematic", protocol=SHORT)
    assert base != metrics._fingerprint(metrics.recorded(Recording(variables="metrics")))


@pytest.mark.slow  # compiles the closed loop twice (traced and exported)
def test_a_recorded_run_through_an_exported_program_equals_the_traced_one(tmp_path, monkeypatch):
    def recorded(folder):
        monkeypatch.setattr(cache, "exported_folder", lambda: folder)
        experiment = PlusMazeExperiment("kinematic", protocol=SHORT)
        ds = experiment.run(3, "amygdala", recording=Recording(chunk_steps=25))
        program = experiment.program(experiment.recorded(Recording()))
        return ds, compiled(program).loaded

    traced, _ = recorded(None)
    exported, loaded = recorded(tmp_path)
    assert loaded == 0 and list(tmp_path.iterdir())
    read_back, loaded = recorded(tmp_path)
    assert loaded == 2  # the chunks of 25 and of 10 steps
    for ds in (exported, read_back):
        assert set(ds.data_vars) == set(traced.data_vars)
        for name in traced.data_vars:
            assert np.array_equal(ds[name].values, traced[name].values, equal_nan=True), name


class _Wrapped:
    """Static pytree data whose repr names its address (as MJX's contact data's arrays)."""

    __slots__ = ("array",)

    def __init__(self, array):
        self.array = array

    def __hash__(self):
        return hash(self.array.tobytes())

    def __eq__(self, other):
        if not isinstance(other, _Wrapped):
            return NotImplemented
        return np.array_equal(self.array, other.array)


@jax.tree_util.register_pytree_node_class
class _Node:
    def __init__(self, x, meta):
        self.x, self.meta = x, meta

    def tree_flatten(self):
        return (self.x,), self.meta

    @classmethod
    def tree_unflatten(cls, meta, children):
        return cls(children[0], meta)


def test_a_tree_is_described_by_its_static_values_not_their_addresses():
    def tree(values):
        return jax.tree.structure(_Node(jnp.zeros(2), _Wrapped(np.asarray(values))))

    assert " at 0x" in str(tree([1, 2]))  # what str() of the structure would put in the key
    assert tree_description(tree([1, 2])) == tree_description(tree([1, 2]))
    assert tree_description(tree([1, 2])) != tree_description(tree([1, 3]))
    with pytest.raises(Unstable):
        tree_description(jax.tree.structure(_Node(jnp.zeros(2), lambda: None)))
    args = _arguments()
    runner = _runner("unused")
    unstable = (args[0], _Node(args[1], lambda: None), args[2])
    assert runner.key(*unstable) is None  # traced, never exported


def test_only_the_most_recently_used_programs_of_a_name_are_kept(tmp_path, monkeypatch):
    # old exports (other sources, other configurations) would pile up: a new one prunes them
    monkeypatch.setattr(_export, "KEEP", 3)
    for i in range(5):
        old = tmp_path / f"test-loop-{i:064x}{_export.SUFFIX}"
        old.write_bytes(b"old")
        os.utime(old, (1000 + i, 1000 + i))
    other = tmp_path / f"other-{0:064x}{_export.SUFFIX}"
    other.write_bytes(b"another program's")
    os.utime(other, (1, 1))
    args = _arguments()
    _runner(tmp_path)(*args)  # writes a new one, keeps the 2 newest old ones
    kept = sorted(p.name for p in tmp_path.glob(f"test-loop-*{_export.SUFFIX}"))
    new = f"test-loop-{_runner(tmp_path).key(*args)}{_export.SUFFIX}"
    assert kept == sorted([new, f"test-loop-{3:064x}{_export.SUFFIX}",
                           f"test-loop-{4:064x}{_export.SUFFIX}"])  # fmt: skip
    assert other.exists()  # another name is left alone
    # a program read back counts as used: it survives the next prune
    path = tmp_path / new
    os.utime(path, (10, 10))
    assert _runner(tmp_path)(*args) is not None and path.stat().st_mtime > 10
    assert _export.prune(tmp_path, "test-loop", keep=1) != [] and path.exists()


def test_pruning_one_name_leaves_a_longer_name_alone(tmp_path):
    longer = tmp_path / f"test-loop-brax-{0:064x}{_export.SUFFIX}"
    longer.write_bytes(b"x")
    mine = tmp_path / f"test-loop-{1:064x}{_export.SUFFIX}"
    mine.write_bytes(b"x")
    assert _export.prune(tmp_path, "test-loop", keep=0) == [mine]
    assert longer.exists()
