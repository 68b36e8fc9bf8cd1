"""Recruit-on-novelty: store a presynaptic pattern that matches nothing stored."""

from __future__ import annotations

import jax.numpy as jnp

from neurorat._pytree import pytree_dataclass
from neurorat.circuits.plasticity.rule import LearningRule, check_rate
from neurorat.circuits.projection import gaussian_match


@pytree_dataclass
class Recruitment(LearningRule):
    """Store the presynaptic pattern in the first free row when it is novel: when the best
    Gaussian match of ``pre`` over the stored rows, ``max_i exp(-|pre - W_i|^2 / (2 width^2))``,
    is below ``threshold``, ``pre`` is written into the first all-zero row (a new cell is
    recruited). Nothing is stored when every row is taken or when ``pre`` is all zeros (no
    pattern). This is the place-cell recruitment of Koene et al. (sec. 2.1), the rule of
    :func:`neurorat.agent.hippocampus.map_place`.

    The weights are the stored patterns, so the projection reads them with the
    ``"gaussian_match"`` transfer of the same ``width`` (checked when it is connected).

    Attributes
    ----------
    threshold : recruit when the best match is below this (in (0, 1]).
    width : tuning width of the match, in the units of the source's output.
    """

    threshold: float = 0.45
    width: float = 0.15

    def __post_init__(self):
        check_rate("Recruitment", "threshold", self.threshold, positive=True)
        check_rate("Recruitment", "width", self.width, positive=True)

    def update(self, weights, pre, post, modulator, dt, trace):
        """Store ``pre`` in the first free row if it is novel; no trace."""
        match = gaussian_match(weights, pre, self.width)
        free = ~jnp.any(weights != 0, axis=-1)
        novel = jnp.any(pre != 0) & (jnp.max(match) < self.threshold) & jnp.any(free)
        slot = jnp.arange(weights.shape[0]) == jnp.argmax(free)  # the first free row
        stored = jnp.where(slot[:, None], pre.astype(weights.dtype)[None, :], weights)
        return jnp.where(novel, stored, weights), trace

    def check(self, projection, n_source: int, n_target: int) -> str | None:
        """The projection must read its stored patterns with a Gaussian match of this width."""
        if projection.transfer != "gaussian_match" or projection.width != self.width:
            return (
                f"a Recruitment rule stores patterns that the projection must read with "
                f"transfer='gaussian_match' and width={self.width:g} (the rule's width); got "
                f"transfer={projection.transfer!r}, width={projection.width!r}"
            )
        return None
