"""A sort-free ``argsort`` for short vectors inside a one-kernel loop."""

from __future__ import annotations

import jax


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
