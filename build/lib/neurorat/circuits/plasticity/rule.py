"""The interface every learning rule follows, and the registry of rules by name.

A learning rule is a small frozen pytree dataclass (its parameters, e.g. a learning rate, are
leaves: changing them never recompiles, and a study can vmap over them) with one method::

    update(weights, pre, post, modulator, dt, trace) -> (weights, trace)

called once per circuit step for each plastic projection, after the populations have been
updated:

* ``weights`` ``(target, source)``: the projection's learnt weights before the step;
* ``pre`` ``(source,)``: the source's output the projection read this step;
* ``post`` ``(target,)``: the target's output at the end of the step;
* ``modulator``: the output of the projection's ``modulator`` (an input or population of the
  circuit, e.g. ``reward``) read this step, shape ``(1,)`` or ``(target,)``; ``None`` for a rule
  that does not use one (``uses_modulator = False``);
* ``dt``: the step in seconds; ``trace``: the rule's own state (an eligibility trace), ``()``
  for a rule without one (see :meth:`LearningRule.initial_trace`).

The circuit then applies the ``learning(<projection>)`` lesion gain ``g`` of the step to the
change: ``weights + g * (new - weights)``, so learning can be switched off or scaled in a window
whatever the rule; the trace always takes the rule's new value.

To add a rule, write one file with a subclass decorated by
:func:`neurorat._pytree.pytree_dataclass` (see :mod:`~neurorat.circuits.plasticity.hebbian`):
subclasses register themselves by class name, so circuits using them serialise to JSON.
"""

from __future__ import annotations

import numbers

import jax.numpy as jnp
import numpy as np

RULES: dict[str, type] = {}
"""Every learning rule class by name (filled as subclasses of :class:`LearningRule` are
defined)."""


class LearningRule:
    """Base of the learning rules: see the module docstring for the interface."""

    uses_modulator = False
    """Whether the rule reads a third factor (the projection must then name a ``modulator``)."""

    def __init_subclass__(cls, **kwargs):
        super().__init_subclass__(**kwargs)
        RULES[cls.__name__] = cls

    def initial_trace(self, weights):
        """The rule's own state at t = 0 for ``weights`` (default: none, ``()``)."""
        return ()

    def update(self, weights, pre, post, modulator, dt, trace):
        """The weights and trace after one step (see the module docstring)."""
        raise NotImplementedError

    def check(self, projection, n_source: int, n_target: int) -> str | None:
        """A reason the rule cannot act on ``projection`` (a
        :class:`~neurorat.circuits.Projection`), or ``None``; called when it is connected."""
        return None


def relaxation(rate, dt):
    """``(1 - exp(-rate dt)) / rate``: what a unit drive held over one step of ``dt`` adds to a
    variable decaying at ``rate`` (``dt`` when ``rate`` is 0). Exact, as the populations'
    zero-order-hold update."""
    positive = rate > 0
    safe = jnp.where(positive, rate, 1.0)
    return jnp.where(positive, -jnp.expm1(-safe * dt) / safe, dt)


def check_rate(rule: str, name: str, value, *, positive: bool = False) -> None:
    """A rule parameter must be finite and non-negative (``positive``: above zero); only
    concrete numbers are checked (traced values pass)."""
    if not isinstance(value, numbers.Real | np.ndarray):
        return
    v = np.asarray(value, dtype=float)
    bad = ~np.isfinite(v) | (v <= 0 if positive else v < 0)
    if np.any(bad):
        need = "positive" if positive else "non-negative"
        raise ValueError(f"{rule} {name} must be finite and {need}, got {value!r}")


def outer(post, pre):
    """``post pre^T``, the Hebbian coincidence term ``(target, source)``."""
    return jnp.outer(post, pre)
