"""Planar geometry primitives in pure JAX: angles, ray casts and distances to wall segments.

Segments are arrays (S, 2, 2) [segment, end, xy]. All functions are branch-free and safe for
`jax.jit` / `jax.vmap`.
"""

from __future__ import annotations

import jax.numpy as jnp


def wrap_angle(angle: jnp.ndarray) -> jnp.ndarray:
    """Wrap angles (radians) to (-pi, pi]."""
    wrapped = jnp.mod(angle + jnp.pi, 2 * jnp.pi) - jnp.pi
    return jnp.where(wrapped <= -jnp.pi, wrapped + 2 * jnp.pi, wrapped)


def cross2(a: jnp.ndarray, b: jnp.ndarray) -> jnp.ndarray:
    """z component of the cross product of planar vectors (..., 2)."""
    return a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]


def ray_segment_hits(
    origin: jnp.ndarray, delta: jnp.ndarray, segments: jnp.ndarray
) -> tuple[jnp.ndarray, jnp.ndarray]:
    """Intersections of rays ``origin + t * delta`` with segments.

    Args:
        origin: (2,) ray origin.
        delta: (R, 2) ray vectors (not necessarily unit; ``t`` is in units of ``delta``).
        segments: (S, 2, 2) segments.

    Returns:
        ``(t, hit)``, both (R, S): the ray parameter of the crossing and whether the ray line
        crosses the segment (0 <= u <= 1 along the segment, t >= 0). Parallel rays never hit.
    """
    a = segments[:, 0]  # (S, 2)
    e = segments[:, 1] - a  # (S, 2)
    d = delta[:, None, :]  # (R, 1, 2)
    denom = cross2(d, e[None])  # (R, S)
    w = a[None] - origin  # (1, S, 2)
    parallel = jnp.abs(denom) < 1e-12
    safe = jnp.where(parallel, 1.0, denom)
    t = cross2(w, e[None]) / safe
    u = cross2(w, d) / safe
    hit = (~parallel) & (t >= 0.0) & (u >= 0.0) & (u <= 1.0)
    return t, hit


def closest_points(point: jnp.ndarray, segments: jnp.ndarray) -> jnp.ndarray:
    """Closest point (S, 2) on each segment to `point` (2,)."""
    a = segments[:, 0]
    e = segments[:, 1] - a
    s = jnp.sum((point - a) * e, axis=-1) / jnp.maximum(jnp.sum(e * e, axis=-1), 1e-12)
    return a + jnp.clip(s, 0.0, 1.0)[:, None] * e


def segment_distances(point: jnp.ndarray, segments: jnp.ndarray) -> jnp.ndarray:
    """Euclidean distance (S,) from `point` (2,) to each segment."""
    return jnp.linalg.norm(point - closest_points(point, segments), axis=-1)


def heading(yaw: jnp.ndarray) -> jnp.ndarray:
    """Unit vector (..., 2) of a yaw angle."""
    return jnp.stack([jnp.cos(yaw), jnp.sin(yaw)], axis=-1)
