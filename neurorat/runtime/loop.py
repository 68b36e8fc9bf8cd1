"""The one place a run happens: a :class:`Program` (a step and how it is batched) scanned over
time by :func:`run`, in compiled chunks, over lanes.

Every run of the library goes through :func:`run`: ``simulate`` (:mod:`.simulate`), the
selection experiments and their sweeps, the plus-maze closed loop and the studies' batches built
on it, and the brain's resting-level calibration. :func:`run` owns what they share:

- the chunks (:func:`~neurorat.runtime.chunks.scan_in_chunks`): a progress meter moves, a
  signal stops the run between chunks, each chunk's outputs leave the device as it finishes;
- the kernels (:class:`~neurorat.runtime.kernels.KernelRunner`): a small loop compiles into one
  CPU kernel, the same results without XLA's per-step scheduling cost;
- the export cache (:class:`~neurorat.runtime.export.ExportedProgram`): a program whose tracing
  is slow is kept on disk, so a later process neither traces nor lowers it;
- the lanes (:mod:`~neurorat.runtime.lanes`): a batch stacked on the host runs in equal groups,
  side by side on a thread per core;
- what is kept (:class:`~neurorat.runtime.recording.Recording`): every ``every``-th step, in
  memory or spilled to disk chunk by chunk (:mod:`~neurorat.runtime.spool`).

A program's step is ``step(params, carry, k, inputs, prepared) -> (carry, outputs)``: ``k`` is
the step's index in the run (0-based), ``inputs`` this step's slice of the run's time-varying
inputs (a dict, empty without any), ``prepared`` what the program's ``prepare(params, carry)``
computed once at the start of the chunk (``None`` without one), and ``outputs`` a dict of the
arrays to record.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Mapping
from concurrent.futures import ThreadPoolExecutor

import jax
import jax.numpy as jnp
import numpy as np

from neurorat.runtime import cache
from neurorat.runtime.chunks import scan_in_chunks
from neurorat.runtime.cores import cores
from neurorat.runtime.export import ExportedProgram
from neurorat.runtime.kernels import SMALL_LOOP_BYTES, KernelRunner
from neurorat.runtime.lanes import HostLanes
from neurorat.runtime.progress import ProgressMeter, check_meter
from neurorat.runtime.recording import Recording
from neurorat.runtime.spool import concatenate_on_disk, spill


@dataclasses.dataclass(frozen=True)
class Batch:
    """One ``jax.vmap`` of a program: the batched axis of its ``params``, ``carry`` and
    ``inputs`` (``None``: shared by every lane; a pytree prefix, as ``jax.vmap``'s ``in_axes``,
    where parts differ). The carry is batched: every lane's state is its own."""

    params: object = 0
    carry: object = 0
    inputs: object = None


LANES = (Batch(0, 0, None),)
"""One flat axis of lanes over parameters and state (a study's (condition, seed) pairs)."""


@dataclasses.dataclass(frozen=True, eq=False)
class Program:
    """A step to scan and how it is batched and compiled (see the module docstring).

    ``batch``: the vmaps around the scan, innermost first. ``outputs_axis``: where each vmap
    puts its lanes in the outputs: ``0`` before time (records ``(lanes..., time, ...)``) or
    ``1`` after it (records ``(time, lanes..., ...)``, as a scan stacks them, which spares a
    transpose of a whole recording). ``kernel``: the loop may run as one CPU kernel when its
    carry holds fewer than ``kernel_bytes`` bytes. ``export``: a fingerprint of everything the
    traced program depends on besides neurorat's sources and its arguments
    (:func:`~neurorat.runtime.export.fingerprint`): the program is kept on disk under it (with
    the default runtime, where the persistent compilation cache is on). A program is compiled
    once in a process, when first run; keep the object to reuse it.
    """

    step: Callable
    name: str = "run"
    prepare: Callable | None = None
    batch: tuple[Batch, ...] = ()
    outputs_axis: int = 1
    kernel: bool = True
    kernel_bytes: int = SMALL_LOOP_BYTES
    export: str | None = None

    def __post_init__(self):
        if self.outputs_axis not in (0, 1):
            raise ValueError(f"outputs_axis is 0 or 1, got {self.outputs_axis!r}")
        object.__setattr__(self, "batch", tuple(self.batch))

    @property
    def time_axis(self) -> int:
        """The time axis of the records."""
        return 0 if self.outputs_axis == 1 else len(self.batch)

    def chunk(self, params, carry, xs):
        """The chunk function: ``prepare``, then the scan of ``step`` over ``xs`` (``{"step":
        indices, "inputs": {name: values}}``), inside the program's vmaps."""

        def scan(params, carry, xs):
            prepared = None if self.prepare is None else self.prepare(params, carry)

            def body(c, x):
                return self.step(params, c, x["step"], x["inputs"], prepared)

            return jax.lax.scan(body, carry, xs)

        fn = scan
        for b in self.batch:
            fn = jax.vmap(
                fn,
                in_axes=(b.params, b.carry, {"step": None, "inputs": b.inputs}),
                out_axes=(b.carry, self.outputs_axis),
            )
        return fn(params, carry, xs)


@dataclasses.dataclass
class _Compiled:
    """A program's compiled chunk function and the chunk shapes its lane groups have run."""

    call: Callable
    shapes: set = dataclasses.field(default_factory=set)


def compiled(program: Program) -> Callable:
    """The compiled chunk function of ``program`` (made when first asked for, then reused):
    exported to disk (:class:`~neurorat.runtime.export.ExportedProgram`) when the program says
    so, else a :class:`~neurorat.runtime.kernels.KernelRunner`."""
    return _compiled(program).call


def _compiled(program: Program) -> _Compiled:
    # Kept on the program itself, so it lives and dies with it. (A weak-keyed table would
    # never let a program go: its compiled form refers back to it, through ``program.chunk``.)
    found = program.__dict__.get("_compiled")
    if found is None:
        if program.export is not None:
            call = ExportedProgram(
                jax.jit(program.chunk), name=program.name, config=program.export,
                folder=cache.exported_folder(), carry_argument=1,
            )  # fmt: skip
        else:
            call = KernelRunner(
                program.chunk, carry_argument=1, allowed=program.kernel,
                max_bytes=program.kernel_bytes,
            )  # fmt: skip
        found = _Compiled(call)
        object.__setattr__(program, "_compiled", found)
    return found


def run(
    program: Program,
    params,
    carry,
    steps: int,
    *,
    inputs: Mapping | None = None,
    inputs_time_axis: int = 0,
    recording: Recording | None = None,
    meter: ProgressMeter | None = None,
    groups: int = 1,
    what: str | None = None,
    note: Callable[[int], str] | None = None,
    spool=None,
    chunk_steps: int | None = None,
    watch: Callable | None = None,
):
    """Run ``program`` for ``steps`` steps from ``carry`` with ``params``; returns the final
    carry and the records (name -> NumPy array, the chunks joined along time; with ``spool``, a
    folder, lazy dask arrays reading the chunks spilled there as they finished).

    ``inputs``: time-varying inputs (name -> array with time on axis ``inputs_time_axis``),
    sliced chunk by chunk. ``recording``: every how many steps to keep and how many steps a
    chunk holds (:class:`~neurorat.runtime.recording.Recording`). ``meter`` shows the progress
    (``what`` labels it, ``note(stop)`` says where the run is). ``groups``: with ``params`` and
    ``carry`` given as :class:`~neurorat.runtime.lanes.HostLanes` (lanes first, one flat lane
    axis, records lanes first), the lanes run in that many equal groups, each a compiled call of
    its own, side by side on as many threads as there are cores (a one-kernel call runs on one
    core, and each lane's results do not depend on the others in its batch); a chunk length not
    run before starts with its first group alone, so that its program compiles (or loads) once,
    not on every thread at the same time. The final carry of grouped lanes is a pytree with the
    lanes first. ``chunk_steps``: the program's own chunk length where the recording gives
    none. ``watch(begin, stop, carries, records)`` looks at each chunk as it finishes (the
    carries of every group of lanes, the records kept) and may stop the run by raising
    (:class:`~neurorat.runtime.finite.FiniteWatch`: a lane's state turned non-finite)."""
    recording = Recording() if recording is None else recording
    meter = check_meter(meter)
    steps = int(steps)
    if steps < 1:
        raise ValueError(f"a run needs at least one step, got {steps}")
    chunks = _Chunks(_compiled(program), program, params, carry, groups, dict(inputs or {}),
                     inputs_time_axis, recording.every)  # fmt: skip
    keep = None if spool is None else (lambda begin, _, out: spill(spool, begin, out))
    try:
        carries, pieces = scan_in_chunks(
            chunks, chunks.carries, steps, recording.chunk(steps, _shows(meter), chunk_steps),
            meter=meter, what=what or program.name, note=note, keep=keep, watch=watch,
        )  # fmt: skip
    finally:
        chunks.close()
    join = np.concatenate if spool is None else concatenate_on_disk
    records = {k: join([p[k] for p in pieces], axis=program.time_axis) for k in pieces[0]}
    final = carries[0] if len(carries) == 1 else jax.tree.map(
        lambda *xs: jnp.concatenate(xs), *carries)  # fmt: skip
    return final, records


class _Chunks:
    """The chunks of one run: each call ``(carries, begin, stop) -> (carries, records)`` runs
    the steps ``[begin, stop)`` of every group of lanes (:func:`run`'s docstring), on a thread
    pool when there are several groups, and keeps every ``every``-th step of the records."""

    def __init__(self, compiled_: _Compiled, program: Program, params, carry, groups: int,
                 inputs: dict, inputs_time_axis: int, every: int):  # fmt: skip
        hosted = isinstance(carry, HostLanes)
        if groups > 1 and (not hosted or program.outputs_axis != 0 or len(program.batch) != 1):
            raise ValueError("groups of lanes need HostLanes and a program over one axis of lanes")
        self.compiled, self.groups, self.every = compiled_, groups, every
        self.inputs, self.inputs_time_axis = inputs, inputs_time_axis
        self.time_axis = program.time_axis
        if hosted:  # each group's lanes go to the device as they are needed
            self.size = carry.lanes // groups
            lanes = [slice(g * self.size, (g + 1) * self.size) for g in range(groups)]
            self.params = [params.device_tree(s) for s in lanes]
            self.carries = [carry.device_tree(s) for s in lanes]
        else:
            self.size, self.params, self.carries = None, [params], [carry]
        workers = min(groups, cores())
        self.pool = ThreadPoolExecutor(workers) if workers > 1 else None

    def group(self, g, carry, xs):
        """Run group ``g``'s lanes over the steps of ``xs``; its records on the host."""
        carry, out = self.compiled.call(self.params[g], carry, xs)
        out = jax.tree.map(np.asarray, out)
        if self.every > 1:
            axis, every = self.time_axis, self.every
            out = {k: np.take(v, np.arange(every - 1, v.shape[axis], every), axis=axis)
                   for k, v in out.items()}  # fmt: skip
        return carry, out

    def __call__(self, carries, begin, stop):
        xs = {
            "step": jnp.arange(begin, stop, dtype=jnp.int32),
            "inputs": {k: jax.lax.slice_in_dim(v, begin, stop, axis=self.inputs_time_axis)
                       for k, v in self.inputs.items()},
        }  # fmt: skip
        if self.pool is None:
            results = [self.group(g, c, xs) for g, c in enumerate(carries)]
        else:  # a chunk length not run before: its first group alone compiles the program
            shape = (self.size, stop - begin)
            first = [] if shape in self.compiled.shapes else [self.group(0, carries[0], xs)]
            self.compiled.shapes.add(shape)
            rest = range(len(first), self.groups)
            results = first + list(
                self.pool.map(self.group, rest, carries[len(first) :], [xs] * len(rest))
            )
        outs = [out for _, out in results]
        joined = outs[0] if len(outs) == 1 else jax.tree.map(lambda *x: np.concatenate(x), *outs)
        return [c for c, _ in results], joined

    def close(self) -> None:
        """Stop the thread pool."""
        if self.pool is not None:
            self.pool.shutdown()


def _shows(meter) -> bool:
    """Whether ``meter`` shows anything (a run then moves in chunks by default)."""
    from neurorat.runtime.progress import NoProgressMeter

    return not isinstance(meter, NoProgressMeter)
