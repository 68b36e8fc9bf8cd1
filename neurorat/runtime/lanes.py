"""The lanes of a batch: runs vmapped side by side, stacked on the host, run in equal groups.

A batch always has at least :data:`MIN_LANES` lanes (padded with copies of the last), because
XLA compiles a batch of one differently: with two or more lanes every run gives bit-identical
results whatever else is in its batch, so a study equals its runs done alone. For the same
reason a batch on the CPU can run in equal groups (:func:`lane_groups`), side by side on a
thread per core (:func:`neurorat.runtime.cores.cores`).
"""

from __future__ import annotations

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np

from neurorat.runtime.cores import cores

MIN_LANES = 2
"""The fewest lanes a batch runs with (a batch of one compiles differently)."""

ONE_KERNEL_LANES = 64
"""The most lanes one group holds on the CPU: a group is one kernel
(:func:`neurorat.runtime.kernels.one_kernel`) on one core, and a kernel over 256 lanes no
longer fits the cache and runs at under half the speed of one over 64
(``docs/benchmarks.md``)."""


def lane_groups(lanes: int) -> int:
    """How many equal groups a batch of ``lanes`` lanes runs in on the CPU: enough that none
    holds more than :data:`ONE_KERNEL_LANES`, and one per core (each group is a one-kernel call
    on one core) as long as each keeps at least :data:`MIN_LANES` lanes, rounded up to a
    multiple of the cores so that they share the groups evenly."""
    needed = -(-lanes // ONE_KERNEL_LANES)
    side_by_side = max(1, min(cores(), lanes // MIN_LANES))
    return max(1, side_by_side * -(-needed // side_by_side))


def padded_lanes(n: int, groups: int = 1) -> int:
    """Lanes of a batch of ``n`` runs in ``groups`` equal groups: at least :data:`MIN_LANES`,
    a multiple of ``groups``."""
    return max(MIN_LANES, groups * -(-n // groups))


def _host(x) -> np.ndarray:
    """``x`` as a NumPy array of the dtype JAX gives it (a Python float becomes float32)."""
    return np.asarray(jnp.asarray(x))


@dataclasses.dataclass(frozen=True)
class HostLanes:
    """A pytree's leaves stacked on the host, lanes first, with its structure: a batch's
    parameters or states before they go to the device, group by group (kept as flat NumPy
    leaves, so that no pytree node is rebuilt around NumPy arrays: some check those). The
    arrays are strongly typed on the device: a weakly typed float32 parameter becomes a float32
    one, which gives the same results bit for bit (the brain computes in float32;
    ``benchmarks/check_identity.py``)."""

    treedef: object
    leaves: tuple

    @classmethod
    def stack(cls, trees) -> HostLanes:
        """Equal-structured ``trees`` stacked leaf by leaf (the values of ``jnp.stack``)."""
        flat = [jax.tree_util.tree_flatten(tree) for tree in trees]
        treedef = flat[0][1]
        leaves = tuple(np.stack([_host(f[0][i]) for f in flat]) for i in range(len(flat[0][0])))
        return cls(treedef, leaves)

    @property
    def lanes(self) -> int:
        """How many lanes."""
        return self.leaves[0].shape[0]

    def take(self, index) -> HostLanes:
        """The lanes ``index`` (a sequence of lane indices), in that order."""
        index = np.asarray(index)
        return HostLanes(self.treedef, tuple(x[index] for x in self.leaves))

    def device_tree(self, lanes: slice = slice(None)):
        """The pytree of the lanes ``lanes``, its leaves on the device."""
        leaves = jax.device_put([x[lanes] for x in self.leaves])
        return jax.tree_util.tree_unflatten(self.treedef, leaves)
