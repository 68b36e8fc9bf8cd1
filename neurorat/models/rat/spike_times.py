"""Spike times within the control step of a spiking rat (``brain.spike_record = "times"``).

A spiking rat steps its circuit 500 times per control step (0.1 ms, :data:`~neurorat.models.
spiking_basal_ganglia.SPIKING_DT`) but records once per control step; ``<pool>_spikes`` counts
each neuron's spikes over the step. With ``spike_record = "times"`` it also records
``<pool>_spike_steps``: for each neuron the circuit steps (0 .. substeps - 1 from the control
step's start) at which it spiked, in :func:`spike_slots` slots (``-1``: no spike), as many as a
neuron can fire in one control step given its refractory period, so no spike is lost. A spike
recorded at circuit step ``k`` of the control step that ends at ``t`` happened at
``t - control_dt + (k + 1) dt`` (the end of its circuit step), which is the time NWB's
``Units`` table holds (:mod:`neurorat.exchange.nwb`).
"""

from __future__ import annotations

import math

import numpy as np

from neurorat.recordings.schema import Dim, Variable

NO_SPIKE = -1
"""The value of an unused slot of ``<pool>_spike_steps``."""

SLOT_DIM = "spike_slot"
"""The dim of a neuron's spikes within one control step."""


def spike_slots(refractory: float, substeps: int, dt: float) -> int:
    """The most spikes a neuron with ``refractory`` seconds of refractory period can fire in
    ``substeps`` circuit steps of ``dt``: after a spike it is held at reset while its
    refractory time left is above 0, so two spikes are at least ``round(refractory / dt)``
    steps apart (one step less is allowed for rounding, to be safe)."""
    gap = max(int(round(float(refractory) / float(dt))) - 1, 1)
    return min(int(substeps), math.ceil(int(substeps) / gap))


def timed_trains(circuit, steps=()) -> dict[str, tuple[tuple[str, ...], float]]:
    """Each spike train a spiking rat counts over the control step, with the dims of its
    neurons and its refractory period (s): every spiking pool of ``circuit`` (``dorsal.gpi``:
    its unit dim and ``neuron``) and every spike count ``<name>_spikes`` that an area's step
    records of the neurons it observes (``neurons``, a :class:`~neurorat.populations.LIF`: the
    hippocampus's ``place_cells``, over ``cell``)."""
    out = {
        name: ((spec.dim, "neuron"), float(spec.population.refractory))
        for name, spec in circuit.populations.items()
        if getattr(spec, "spiking", False) and getattr(spec.population, "neurons", None)
    }
    for step in steps:
        refractory = getattr(getattr(step, "neurons", None), "refractory", None)
        if refractory is None:
            continue
        for v in step.records():
            if v.name.endswith("_spikes") and v.source == f"brain.{v.name}":
                out[v.name[: -len("_spikes")]] = (tuple(v.dims[1:]), float(refractory))
    return out


def empty_slots(spikes_shape, slots: int):
    """Every slot of a pool's neurons unused."""
    import jax.numpy as jnp  # here: the declarations below import without JAX

    return jnp.full((*spikes_shape, slots), NO_SPIKE, jnp.int16)


def record_spikes(slots, spiked, count, step):
    """``slots`` with circuit ``step`` written into slot ``count`` of each neuron that
    ``spiked`` (``count``: its spikes so far in this control step)."""
    import jax.numpy as jnp

    index = jnp.arange(slots.shape[-1])
    hit = spiked[..., None] & (index == count[..., None].astype(jnp.int32))
    return jnp.where(hit, jnp.asarray(step, jnp.int16), slots)


def slot_count(trains, substeps: int, dt: float) -> int:
    """The slots of ``<name>_spike_steps`` for the :func:`timed_trains` ``trains``:
    :func:`spike_slots` of the shortest refractory period (one size for all, the dim
    :data:`SLOT_DIM`)."""
    return max((spike_slots(r, substeps, dt) for _, r in trains.values()), default=1)


def spike_time_records(trains, substeps: int, dt: float) -> tuple[Variable, ...]:
    """The variables ``<name>_spike_steps`` of the :func:`timed_trains` ``trains``."""
    slots = slot_count(trains, substeps, dt)
    return tuple(
        Variable(
            f"{name}_spike_steps",
            ("time", *dims, SLOT_DIM),
            "",
            f"circuit steps ({dt * 1e3:g} ms, from 0 at the control step's start) of each "
            f"neuron's spikes in the control step ({slots} slots; {NO_SPIKE}: none)",
            "int16",
            f"brain.{name}_spike_steps",
        )  # fmt: skip
        for name, (dims, _) in trains.items()
    )


SLOT_DIM_DECLARATION = Dim(SLOT_DIM, "a neuron's spikes within one control step (slots)")
"""The declaration of :data:`SLOT_DIM` (its size is the run's :func:`slot_count`)."""


def spike_times(steps: np.ndarray, time: np.ndarray, control_dt: float, dt: float) -> list:
    """The spike times (s) of each neuron from its ``<pool>_spike_steps`` ``steps`` over
    ``(time, neurons..., slots)``: one sorted array per neuron, neurons flattened in order."""
    steps = np.asarray(steps)
    flat = steps.reshape(steps.shape[0], -1, steps.shape[-1])
    start = np.asarray(time, float) - float(control_dt)
    out = []
    for n in range(flat.shape[1]):
        t, k = np.nonzero(flat[:, n, :] != NO_SPIKE)
        out.append(np.sort(start[t] + (flat[t, n, k].astype(float) + 1.0) * float(dt)))
    return out
