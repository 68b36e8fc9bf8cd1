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
results (``tests/test_kernels.py``), while a learning rule's update can differ in the last bit
(the Hebbian rule's does). :meth:`~neurorat.circuits.compiler.CompiledCircuit.runner` therefore
keeps the default runtime for circuits with plastic projections, so no result changes. Large batches
keep it too: their kernels are big enough to use both cores (:data:`SMALL_LOOP_BYTES`).

The plus-maze closed loop (:mod:`neurorat.experiments.plus_maze`) runs a study's batches as one
kernel too: its rules (recruitment, imprint, the amygdala's reward-modulated rule) give the same
results bit for bit (``benchmarks/check_closed_loop_identity.py``, ``tests/test_kernels.py``).
The emitter implements neither ``scatter`` nor ``sort``, so the loop selects with one-hot masks
instead of ``x.at[i].set`` and sorts its short vectors with :func:`argsort`.

This relies on two XLA frontend attributes that are not a public API (checked with jax 0.9.2 /
jaxlib 0.9.2); where they are unavailable, or off the CPU, the function is used as it is.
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


def one_kernel(fn: Callable, static_argnames: tuple[str, ...] = ()) -> Callable:
    """``fn`` (a pure function of arrays) jitted so that XLA compiles it into one CPU kernel.

    The result is a jitted function with the same signature and results as
    ``jax.jit(fn, static_argnames=static_argnames)`` (static arguments are passed by keyword).
    Off the CPU, or where this JAX cannot tag calls, it is that jitted function."""
    inner = jax.jit(fn, static_argnames=static_argnames)
    try:
        from jax.experimental.xla_metadata import set_xla_metadata
    except ImportError:  # pragma: no cover - older or newer JAX without the tagging API
        return inner
    if jax.default_backend() != "cpu":
        return inner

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


def loop_runner(
    fn: Callable,
    carry_argument: int,
    *,
    allowed: bool = True,
    max_bytes: int = SMALL_LOOP_BYTES,
    static_argnames: tuple[str, ...] = (),
) -> Callable:
    """``jax.jit(fn)``, run as :func:`one_kernel` when ``allowed`` and argument
    ``carry_argument`` (the loop's carried state) holds fewer than ``max_bytes`` bytes
    (default :data:`SMALL_LOOP_BYTES`). ``static_argnames`` are passed by keyword and compile
    a program per value, as ``jax.jit``'s do. The jitted forms are attributes ``default`` and
    ``small``; ``_cache_size()`` counts the programs both have compiled, as a jitted
    function's does.

    A program the one-kernel emitter cannot compile (it has no ``scatter``, the lowering of
    ``x.at[i].set(v)``, for example) runs with the default runtime from then on."""
    default = jax.jit(fn, static_argnames=static_argnames)
    small = one_kernel(fn, static_argnames)
    state = {"allowed": allowed}

    def run(*args, **static):
        if state["allowed"] and carry_bytes(args[carry_argument]) < max_bytes:
            try:
                return small(*args, **static)
            except jax.errors.JaxRuntimeError as error:
                if "UNIMPLEMENTED" not in str(error):
                    raise
                state["allowed"] = False
        return default(*args, **static)

    run.default, run.small = default, small
    run._cache_size = lambda: default._cache_size() + small._cache_size()  # as a jitted function's
    return run


def argsort(x: jax.Array) -> jax.Array:
    """``jnp.argsort(x)`` (stable, ascending) of a short 1-d vector without a ``sort``.

    XLA's one-kernel emitter cannot call its sort routine, so the closed loop's few small sorts
    (four panels by direction, nine sectors by salience, four arms by reward) are written as
    ranks: each element's rank is the number of elements before it in the sort's order (smaller,
    or equal and earlier), and the result places each index at its rank. The order is the one
    ``lax.sort`` uses for floats: -0.0 equals 0.0 and every NaN equals every other NaN and comes
    after +inf. Its cost grows as ``len(x) ** 2``; the indices are identical to
    ``jnp.argsort``'s."""
    import jax.numpy as jnp

    x = jnp.asarray(x)
    if x.ndim != 1:
        raise ValueError(f"argsort sorts a 1-d vector; got shape {x.shape}")
    a, b = x[:, None], x[None, :]
    if jnp.issubdtype(x.dtype, jnp.floating):
        before = (b < a) | (jnp.isnan(a) & ~jnp.isnan(b))
        equal = (b == a) | (jnp.isnan(a) & jnp.isnan(b))
    else:
        before, equal = b < a, b == a
    n = x.shape[0]
    earlier = jnp.arange(n)[None, :] < jnp.arange(n)[:, None]
    rank = jnp.sum(before | (equal & earlier), axis=1)
    return jnp.sum(
        jnp.where(rank[None, :] == jnp.arange(n)[:, None], jnp.arange(n)[None, :], 0), axis=1
    )
