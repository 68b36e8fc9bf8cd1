"""The compiler: a circuit description and a time step ``dt`` in, its compiled form out.

:func:`compile_circuit` gives a :class:`CompiledCircuit`: the pure step
``(params, state, inputs) -> (state, outputs)``, the parameters pytree (:meth:`~CompiledCircuit.
params`, with a lesion resolved into its gain table) and the initial state
(:meth:`~CompiledCircuit.initial_state`). The compiled form is cached here, keyed on the
(hashable) description and ``dt``, never inside the description. Running it is the runtime's
job (:func:`neurorat.simulate`, :mod:`neurorat.runtime`).

One step, in order: every input and population output is read (times its lesion gain); every
projection adds its contribution to its target's drive (its gain and parameter modulation
applied; a plastic projection reads its learnt weights from the state; a ``"stored"`` one adds
nothing); every population is
updated; then every plastic projection's learning rule updates its weights from the source's
output read this step (``pre``), the target's new output (``post``) and its modulator, the
change scaled by the ``learning(<projection>)`` gain.
"""

from __future__ import annotations

import dataclasses
import functools
import math
from collections.abc import Mapping

import jax
import jax.numpy as jnp
import numpy as np

from neurorat._core.modules import pytree_dataclass
from neurorat._core.names import unknown_name_message
from neurorat.circuits.description import CircuitDescription, as_description, learning_target
from neurorat.circuits.projection import gaussian_match, project
from neurorat.errors import CircuitError

CACHE_SIZE = 64
"""How many compiled circuits (description, dt) the compiler keeps."""

WEIGHTS_PREFIX = "weights:"
"""Outputs ``weights:<projection>`` are the learnt weights of a plastic projection."""


@pytree_dataclass
class CircuitParams:
    """Every array a compiled circuit reads: populations (their time constants, thresholds),
    projection weights (for a plastic projection: its initial weights), circuit parameters,
    the learning rules' parameters and the lesion gain table.

    ``lesion_table`` has shape ``(n_targets, K, 3)``: for each lesion target (in the order of
    :attr:`~neurorat.circuits.CircuitDescription.lesion_targets`) ``K`` entries ``(gain,
    start, stop)``; the gain applied at time ``t`` is the product of the gains whose window
    holds ``t``.
    """

    populations: dict
    weights: dict
    parameters: dict
    lesion_table: jax.Array
    rules: dict = dataclasses.field(default_factory=dict)


@pytree_dataclass
class CircuitState:
    """Per-population state, the learnt weights and learning traces of the plastic
    projections, the step counter and the noise key."""

    populations: dict
    step: jax.Array
    key: jax.Array
    weights: dict = dataclasses.field(default_factory=dict)
    traces: dict = dataclasses.field(default_factory=dict)


@dataclasses.dataclass(frozen=True, eq=False)
class CompiledCircuit:
    """A description compiled for one time step ``dt`` (from :func:`compile_circuit`).

    ``step(params, state, inputs) -> (state, outputs)`` is pure and not jitted (compose it with
    ``jax.jit``, ``jax.vmap`` and ``jax.lax.scan``): ``inputs`` maps input names to arrays of
    their size (missing inputs are zero); ``outputs`` maps every input and population name to
    its (lesioned) output, ``"<name>_spikes"`` for spiking populations, and
    ``"weights:<projection>"`` to the learnt weights of each plastic projection after the step.
    ``targets`` are the lesion targets in table order; ``index`` maps each to its row.
    ``step(params, state, inputs, gains)`` takes this step's lesion gains (one per target, from
    :func:`lesion_gains`) from a caller that has computed them ahead.
    """

    description: CircuitDescription
    dt: float
    step: object
    targets: tuple[str, ...]
    index: Mapping[str, int]

    def params(self, lesion=None, *, entries: int | None = None, **parameters) -> CircuitParams:
        """The :class:`CircuitParams` pytree: the description's values, a ``lesion`` (any
        form :func:`~neurorat.circuits.resolve_lesion` takes; a resolved one is used as it is,
        its windows in steps counting the steps it was resolved for, which may differ from
        ``dt``: the rat's brain counts control steps) and circuit parameter overrides (e.g.
        ``dopamine=0.1``). ``entries`` sizes the gain table (to stack the params of several
        lesions)."""
        from neurorat.circuits.resolution import (
            ResolvedLesion,
            intact,
            parameter_names,
            resolve_lesion,
        )

        if lesion is None:  # intact: nothing to resolve
            resolved = intact(self.description, self.dt)
        elif isinstance(lesion, ResolvedLesion):  # resolved once already: used as it is
            resolved = lesion.reused(self.description)
        else:
            resolved = resolve_lesion(lesion, self.description, self.dt)
        d = self.description
        values = resolved.parameter_values()
        for key, value in parameters.items():
            names = parameter_names(d, key)  # 'dopamine' sets every included loop's own
            if not names:
                raise CircuitError(unknown_name_message("parameter", key, values))
            values.update(dict.fromkeys(names, float(value)))
        return CircuitParams(
            populations={s.name: s.population for s in d.population_specs},
            weights={p.name: jnp.asarray(p.weight) for p in d.projection_specs},
            parameters={k: jnp.asarray(v, jnp.float32) for k, v in values.items()},
            lesion_table=jnp.asarray(resolved.table(entries)),
            rules={p.name: p.rule for p in d.projection_specs if p.plastic},
        )

    def initial_state(self, key=None, params: CircuitParams | None = None) -> CircuitState:
        """State at t = 0 (every population's own initial state, the plastic projections'
        initial weights and traces) with noise key ``key``."""
        d = self.description
        if params is None:
            populations = {s.name: s.population for s in d.population_specs}
            weights = {name: jnp.asarray(p.weight) for name, p in d.plastic.items()}
            rules = {name: p.rule for name, p in d.plastic.items()}
        else:
            populations = params.populations
            weights = {name: params.weights[name] for name in d.plastic}
            rules = params.rules
        key = jax.random.PRNGKey(0) if key is None else key
        return CircuitState(
            populations={k: p.initial_state() for k, p in populations.items()},
            step=jnp.zeros((), jnp.int32),
            key=key,
            weights=weights,
            traces={name: rules[name].initial_trace(w) for name, w in weights.items()},
        )


def compile_circuit(circuit, dt: float) -> CompiledCircuit:
    """Compile ``circuit`` (a description or a builder) for time step ``dt`` seconds.

    The result is cached on ``(description, dt)`` (the :data:`CACHE_SIZE` most recently used):
    compiling an equal description again (the same circuit built twice) returns the same
    :class:`CompiledCircuit`, so its step and jitted runners are reused."""
    return _compiled_circuit(as_description(circuit), check_dt(dt))


@functools.lru_cache(maxsize=CACHE_SIZE)
def _compiled_circuit(d: CircuitDescription, dt: float) -> CompiledCircuit:
    targets = d.lesion_targets
    index = {name: i for i, name in enumerate(targets)}
    return CompiledCircuit(d, dt, _make_step(d, dt, index), targets, index)


def check_dt(dt) -> float:
    """``dt`` must be a positive finite number of seconds."""
    try:
        value = float(dt)
    except (TypeError, ValueError):
        raise ValueError(f"dt must be a positive number of seconds, got {dt!r}") from None
    if not math.isfinite(value) or value <= 0:
        raise ValueError(f"dt must be a positive number of seconds, got {dt!r}")
    return value


def lesion_gains(table: jax.Array, t: jax.Array) -> jax.Array:
    """Gain per lesion target at time ``t`` from a ``(n_targets, K, 3)`` table."""
    gain, start, stop = table[..., 0], table[..., 1], table[..., 2]
    active = (t >= start) & (t < stop)
    return jnp.prod(jnp.where(active, gain, 1.0), axis=-1)


GAINS_AT = ("step", "chunk", "intact")
"""Where a runner computes the lesion gains (:func:`gains_at`)."""


def gains_at(table) -> str:
    """Where the lesion gains of a (concrete) ``(..., n_targets, K, 3)`` gain table need to be
    computed: ``"step"`` (some entry has a time window, or the table is traced), ``"chunk"``
    (no time windows: every entry holds from -inf to inf, so the gains are the same at every
    step) or ``"intact"`` (no windows and every gain 1: an intact circuit)."""
    try:
        table = np.asarray(table)
    except jax.errors.TracerArrayConversionError:
        return "step"
    if not (table[..., 1:] == _ALWAYS).all():  # one comparison: this runs before every chunk
        return "step"
    return "intact" if (table[..., 0] == 1.0).all() else "chunk"


_ALWAYS = np.array([-np.inf, np.inf], np.float32)
"""The window ``(start, stop)`` of a gain that holds at every time."""


def _make_step(d: CircuitDescription, dt: float, index: Mapping[str, int]):
    inputs = d.input_specs
    populations = d.population_specs
    projections = d.projection_specs
    plastic = tuple(p for p in projections if p.plastic)
    sizes = {s.name: s.n for s in populations}
    noisy = tuple(_has_noise(s.population) for s in populations)

    def step(params: CircuitParams, state: CircuitState, external: Mapping[str, jax.Array],
             gains: jax.Array | None = None):  # fmt: skip
        if gains is None:  # given: the gains of this step, computed ahead by the caller
            t = (state.step + 1).astype(jnp.float32) * dt
            gains = lesion_gains(params.lesion_table, t)
        pops = params.populations
        values = {}
        for spec in inputs:
            x = external.get(spec.name)
            x = jnp.zeros((spec.size,), jnp.float32) if x is None else jnp.asarray(x, jnp.float32)
            values[spec.name] = gains[index[spec.name]] * x
        outputs = {spec.name: values[spec.name] for spec in inputs}
        for spec in populations:
            values[spec.name] = gains[index[spec.name]] * pops[spec.name].output(
                state.populations[spec.name]
            )
        drive = {spec.name: jnp.zeros((spec.n,), jnp.float32) for spec in populations}
        for p in projections:
            if p.transfer == "stored":  # a memory read by an area: it drives nothing
                continue
            w = state.weights[p.name] if p.plastic else params.weights[p.name]
            if p.transfer == "linear":  # the gain and modulation scale the weight
                w = w * gains[index[p.name]]
                for parameter, coefficient in p.modulation:
                    w = w * (1.0 + coefficient * params.parameters[parameter])
                contribution = project(p.pattern, w, values[p.source], sizes[p.target])
            else:  # they scale the matched output; a rule that stores the patterns (Recruitment)
                # carries the width in the parameters, so it may change run by run
                rule = params.rules.get(p.name)
                width = getattr(rule, "width", p.width)
                contribution = gains[index[p.name]] * gaussian_match(w, values[p.source], width)
                for parameter, coefficient in p.modulation:
                    contribution = contribution * (1.0 + coefficient * params.parameters[parameter])
            drive[p.target] = drive[p.target] + contribution
        if any(noisy):
            key, *keys = jax.random.split(state.key, len(populations) + 1)
        else:  # no noise to draw: the key is kept (splitting it costs a hash per step and lane)
            key, keys = state.key, [None] * len(populations)
        new_states = {}
        for spec, k, has_noise in zip(populations, keys, noisy, strict=True):
            pop = pops[spec.name]
            s = pop.update(
                state.populations[spec.name], drive[spec.name], dt, k if has_noise else None
            )
            new_states[spec.name] = s
            outputs[spec.name] = gains[index[spec.name]] * pop.output(s)
            if spec.spiking:
                outputs[f"{spec.name}_spikes"] = gains[index[spec.name]] * s.spikes
        weights, traces = dict(state.weights), dict(state.traces)
        for p in plastic:
            modulator = None if p.modulator is None else values[p.modulator]
            w = state.weights[p.name]
            learnt, traces[p.name] = params.rules[p.name].update(
                w, values[p.source], outputs[p.target], modulator, dt, state.traces[p.name]
            )
            g = gains[index[learning_target(p.name)]]  # intact (1): the rule's weights exactly
            weights[p.name] = jnp.where(g == 1.0, learnt, w + g * (learnt - w))
            outputs[WEIGHTS_PREFIX + p.name] = weights[p.name]
        return CircuitState(new_states, state.step + 1, key, weights, traces), outputs

    return step


def _has_noise(pop) -> bool:
    """Noise is drawn only for populations built with non-zero ``noise``."""
    return bool(np.any(np.asarray(getattr(pop, "noise", 0.0)) != 0))
