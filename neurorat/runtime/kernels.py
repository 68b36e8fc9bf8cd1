"""Small compiled loops as one CPU kernel.

XLA's CPU runtime runs the body of a ``lax.scan`` as a graph of separate kernels ("thunks"),
one per fused group of operations, and pays for scheduling that graph on every iteration. For a
small circuit (the 6-channel GPR basal ganglia: a few hundred floating-point operations a step)
that overhead is nearly all the time: about 0.6 us a step, 20x a bare scan of the same
equations. XLA already compiles a loop whose iteration touches under 1 kB into a single kernel
(its ``SmallWhileLoopHoistingPass``); :func:`one_kernel` asks for the same for a whole jitted
function, whatever its size, by marking its call ``xla_cpu_small_call`` (and not to be inlined).
The arithmetic is the same, but the code generated for it is not always the same to the last
bit: rate and spiking populations, noise and the projections' transfers give bit-identical
results (``tests/runtime/test_kernels.py``), while a learning rule's update can differ in the last bit
(the Hebbian rule's does). :meth:`~neurorat.circuits.compiler.CompiledCircuit.runner` therefore
keeps the default runtime for circuits with plastic projections, so no result changes. Large batches
keep it too: their kernels are big enough to use both cores (:data:`SMALL_LOOP_BYTES`).

The plus-maze closed loop (:mod:`neurorat.experiments.plus_maze.experiment`) runs a study's batches as one
kernel too: its rules (recruitment, imprint, the amygdala's reward-modulated rule) give the same
results bit for bit (``benchmarks/check_closed_loop_identity.py``, ``tests/runtime/test_kernels.py``).
The emitter implements neither ``scatter`` nor ``sort``, so the loop selects with one-hot masks
instead of ``x.at[i].set`` and sorts its short vectors with :func:`argsort`.

This relies on two XLA frontend attributes that are not a public API (``_ATTRIBUTES``, set with
``jax.experimental.xla_metadata``; checked with jax 0.9.2 / jaxlib 0.9.2 by
``tests/runtime/test_kernels.py``, which fails if a pinned upgrade stops honouring them); where
the tagging API is missing, or off the CPU, the function is used as it is.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import jax

SMALL_LOOP_BYTES = 64 * 1024
"""Loops whose carried state (all lanes together) is smaller than this many bytes run as one
kernel on the CPU. Above it each operation is big enough (a batch of 1024 GPR circuits: 123 kB)
that the default runtime, which spreads a kernel over the cores, is as fast or faster (measured
with ``benchmarks/bench_basal_ganglia.py``)."""

_ATTRIBUTES = {"inlineable": "false", "xla_cpu_small_call": "true"}


def one_kernel_available() -> bool:
    """Whether calls can be tagged to compile as one kernel: on the CPU, with this JAX's
    ``jax.experimental.xla_metadata``."""
    try:
        from jax.experimental.xla_metadata import set_xla_metadata  # noqa: F401
    except ImportError:  # pragma: no cover - older or newer JAX without the tagging API
        return False
    return jax.default_backend() == "cpu"


def one_kernel(fn: Callable, static_argnames: tuple[str, ...] = ()) -> Callable:
    """``fn`` (a pure function of arrays) jitted so that XLA compiles it into one CPU kernel.

    The result is a jitted function with the same signature and results as
    ``jax.jit(fn, static_argnames=static_argnames)`` (static arguments are passed by keyword).
    Where calls cannot be tagged (:func:`one_kernel_available`) it is that jitted function."""
    inner = jax.jit(fn, static_argnames=static_argnames)
    if not one_kernel_available():
        return inner
    from jax.experimental.xla_metadata import set_xla_metadata

    def tagged(*args, **static):
        return set_xla_metadata(inner(*args, **static), **_ATTRIBUTES)

    return jax.jit(tagged, static_argnames=static_argnames)


def carry_bytes(tree) -> int:
    """Total bytes of the arrays in ``tree`` (the state a loop carries; other leaves count 0).

    From each array's shape and dtype: reading a JAX array's ``nbytes`` costs a few
    microseconds, which a small circuit's runner would pay on every call."""
    total = 0
    for leaf in jax.tree.leaves(tree):
        dtype = getattr(leaf, "dtype", None)
        if dtype is not None:
            total += math.prod(leaf.shape) * dtype.itemsize
    return total


UNSUPPORTED_OPS = ("stablehlo.scatter", "stablehlo.sort", "stablehlo.custom_call")
"""StableHLO operations the one-kernel emitter cannot compile (jaxlib 0.9.2): a program whose
lowering holds one of them runs with the default runtime (:meth:`KernelRunner.kernel_allowed`)."""


def one_kernel_supports(lowered_text: str) -> bool:
    """Whether a lowered program (its StableHLO text, ``jax.jit(f).lower(...).as_text()``)
    holds none of :data:`UNSUPPORTED_OPS`, so the one-kernel emitter can compile it."""
    return not any(op in lowered_text for op in UNSUPPORTED_OPS)


class KernelRunner:
    """``jax.jit(fn)``, run as :func:`one_kernel` when ``allowed`` and argument
    ``carry_argument`` (the loop's carried state) holds fewer than ``max_bytes`` bytes
    (default :data:`SMALL_LOOP_BYTES`). ``static_argnames`` are passed by keyword and compile a
    program per value, as ``jax.jit``'s do.

    Whether the one-kernel emitter can compile a program is decided from the program itself,
    not from an error: the first call for each set of static arguments lowers it
    (:func:`one_kernel_supports`; ``jax.jit`` reuses that trace), and a program holding a
    ``scatter`` (the lowering of ``x.at[i].set(v)``), a ``sort`` or a custom call runs with
    the default runtime. ``default`` and ``small`` are the two jitted forms."""

    def __init__(self, fn: Callable, carry_argument: int, *, allowed: bool = True,
                 max_bytes: int = SMALL_LOOP_BYTES, static_argnames: tuple[str, ...] = ()):  # fmt: skip
        self.default = jax.jit(fn, static_argnames=static_argnames)
        self.small = one_kernel(fn, static_argnames)
        self.carry_argument = carry_argument
        self.allowed = allowed and one_kernel_available()
        self.max_bytes = max_bytes
        self._supported: dict = {}

    def __call__(self, *args, **static):
        if self.allowed and carry_bytes(args[self.carry_argument]) < self.max_bytes:
            if self.kernel_allowed(*args, **static):
                return self.small(*args, **static)
        return self.default(*args, **static)

    def kernel_allowed(self, *args, **static) -> bool:
        """Whether the program for these static arguments can run as one kernel (lowered once
        per set of static arguments: the program's operations do not change with the shapes of
        a loop's lanes)."""
        key = tuple(sorted(static.items()))
        if key not in self._supported:
            text = self.default.lower(*args, **static).as_text()
            self._supported[key] = one_kernel_supports(text)
        return self._supported[key]

    def cache_size(self) -> int:
        """Programs both forms have compiled (as a jitted function's ``_cache_size``)."""
        return self.default._cache_size() + self.small._cache_size()
