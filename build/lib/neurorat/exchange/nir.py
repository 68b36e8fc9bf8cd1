"""NIR export of spiking circuits: the Neuromorphic Intermediate Representation (``nir``).

``to_nir(circuit, "bg.nir", lesion=None)`` writes a circuit whose populations are all
:class:`~neurorat.populations.LIFPool` (``basal_ganglia(..., neurons="lif")``) as one
``nir.NIRGraph`` (HDF5, :func:`nir.write`); :func:`nir_graph` gives the graph itself. Every
channel's pool becomes explicit neurons and every projection an explicit neuron-to-neuron
weight matrix (``docs/spiking.md``, "NIR export"):

- ``<input>``: a ``nir.Input`` of the input's size (e.g. ``salience``, one value per channel);
- ``<population>``: a ``nir.LIF`` of ``units x neurons`` neurons in unit-major order (neuron
  ``i`` of channel ``c`` is entry ``c * neurons + i``) with ``tau = tau_m``, ``r = 1``,
  ``v_leak = 0``, ``v_threshold`` and ``v_reset`` of the pool, so that ``tau_m dv/dt = -v + J``;
- ``<population>.synapse``: a ``nir.LI`` with ``tau = tau_rate``, ``r = 1``, ``v_leak = 0``:
  ``tau_rate dr/dt = -r + spikes``, the filtered rate each neuron projects with;
- ``<projection>`` (``"stn->gpi"``): a ``nir.Linear`` (or ``nir.Affine``) from the source's
  synapse (or the input) to the target's neurons, weight
  ``diag(gain_t) (W x D_s)`` (:func:`neuron_weights`): the projection's channel weights ``W``
  (its pattern expanded, modulation at the circuit parameters in use, lesion gains applied)
  between the target's tuning gains and the source's decoders. The first projection into
  each population is an ``Affine`` whose bias is the neurons' bias currents;
- ``<population>.decode`` -> ``<population>.rate``: a ``nir.Linear`` of the decoders into a
  ``nir.Output``: the decoded channel output neurorat records.

What NIR cannot hold is refused with :class:`NIRError` before anything is written (rate
populations, plastic projections, lesions with a time window) or is left out and listed in the
graph's metadata ``not_expressed`` (JSON text, as ``neurorat``): the refractory period, the initial potentials, current
noise, the circuit parameters as parameters (dopamine is baked into the weights), and the
channel structure (kept only as the ``neurorat`` metadata: sizes, unit dims and coords).
"""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np

from neurorat._atomic import atomic_path

NOT_EXPRESSED = (
    "refractory period (NIR's LIF has none; neurorat holds v at reset for `refractory` s)",
    "initial membrane potentials (initial_v)",
    "current noise",
    "circuit parameters such as dopamine (baked into the weights at their values in use)",
    "lesion time windows (only whole-run lesions are exported, as gains on the weights)",
    "the channel structure (pools are flat neuron vectors; see metadata 'neurorat')",
)
"""What a neurorat spiking circuit holds that the NIR graph does not."""


class NIRError(ValueError):
    """The circuit (or the lesion applied at export) cannot be written as a NIR graph."""


def to_nir(circuit, path, *, lesion=None) -> Path:
    """Write ``circuit`` (with ``lesion`` applied) as a NIR graph file ``path`` (``.nir``,
    HDF5) atomically; returns the path. See the module docstring for the layout."""
    import nir

    graph = nir_graph(circuit, lesion=lesion)
    path = Path(path)
    with atomic_path(path) as tmp:
        nir.write(tmp, graph)
    return path


def nir_graph(circuit, *, lesion=None):
    """The ``nir.NIRGraph`` of a spiking circuit (see the module docstring)."""
    import nir

    d, gains, values = _checked(circuit, lesion)
    nodes, edges = {}, []
    for name, spec in d.inputs.items():
        nodes[name] = nir.Input(input_type={"input": np.array([spec.size])})
    for name, spec in d.populations.items():
        pool = spec.population
        size = pool.n * pool.neurons
        nodes[name] = nir.LIF(
            tau=np.full(size, pool.tau_m, np.float32),
            r=np.ones(size, np.float32),
            v_leak=np.zeros(size, np.float32),
            v_threshold=np.full(size, pool.threshold, np.float32),
            v_reset=np.full(size, pool.reset, np.float32),
        )
        nodes[f"{name}.synapse"] = nir.LI(
            tau=np.full(size, pool.tau_rate, np.float32),
            r=np.ones(size, np.float32),
            v_leak=np.zeros(size, np.float32),
        )
        edges.append((name, f"{name}.synapse"))
        decoders = pool.decoder_matrix() * np.float32(gains[name])
        nodes[f"{name}.decode"] = nir.Linear(weight=decoders.astype(np.float32))
        nodes[f"{name}.rate"] = nir.Output(output_type={"output": np.array([pool.n])})
        edges += [(f"{name}.synapse", f"{name}.decode"), (f"{name}.decode", f"{name}.rate")]
    biased = set()
    for p in d.projection_specs:
        weight = _neuron_weights(d, p, gains, values)
        if p.target in biased:
            nodes[p.name] = nir.Linear(weight=weight)
        else:
            bias = np.asarray(d.populations[p.target].population.bias, np.float32).ravel()
            nodes[p.name] = nir.Affine(weight=weight, bias=bias)
            biased.add(p.target)
        source = p.source if p.source in d.inputs else f"{p.source}.synapse"
        edges += [(source, p.name), (p.name, p.target)]
    for name in d.populations:
        if name not in biased:
            raise NIRError(
                f"population {name!r} receives no projection: its neurons' bias currents have "
                "no NIR edge to ride on"
            )
    metadata = {
        "neurorat": json.dumps(
            {
                "circuit": d.name,
                "lesion": str(_resolved(d, lesion).lesion),
                "parameters": values,
                "populations": {
                    n: {
                        "units": s.n,
                        "neurons": s.population.neurons,
                        "dim": s.dim,
                        "coords": list(s.coords) if s.coords is not None else None,
                        "area": s.area,
                    }  # fmt: skip
                    for n, s in d.populations.items()
                },
                "order": "unit-major: neuron i of unit c is entry c * neurons + i",
            }
        ),
        "not_expressed": json.dumps(list(NOT_EXPRESSED)),
    }
    return nir.NIRGraph(nodes=nodes, edges=edges, metadata=metadata)


def graph_bytes(circuit, neurons: int) -> int:
    """Memory the NIR graph of ``circuit`` takes when each of its units is a pool of
    ``neurons`` LIF neurons (``circuit`` may be the rate form: only its sizes and projections
    are read): every projection's dense ``(target neurons, source neurons)`` float32 matrix
    (twice: the matrix and the product it is made of) and each pool's decoders. Computed from
    the sizes alone, before anything is built, so that an export that cannot fit is refused
    at once."""
    from neurorat.circuits import as_description

    d = as_description(circuit)

    def size(name):  # neurons of a population, entries of an input
        return d.inputs[name].size if name in d.inputs else d.populations[name].n * neurons

    total = 0
    for p in d.projection_specs:
        total += 2 * 4 * size(p.target) * size(p.source)
    for spec in d.populations.values():
        total += 4 * spec.n * spec.n * neurons  # the decoder matrix (n, n * neurons)
    return total


def neuron_weights(circuit, projection: str, *, lesion=None) -> np.ndarray:
    """The neuron-level weight matrix of ``projection`` in a spiking circuit, as written to
    NIR: ``(target neurons, source neurons)`` (``(target neurons, input size)`` from an input),
    ``diag(gain_t) (W x D_s)`` with ``W`` the channel weights at the circuit parameters in use
    and lesion gains applied, ``D_s`` the source pools' decoders."""
    d, gains, values = _checked(circuit, lesion)
    if projection not in d.projections:
        from neurorat._names import unknown_name_message

        raise NIRError(unknown_name_message("projection", projection, d.projections))
    return _neuron_weights(d, d.projections[projection], gains, values)


def _neuron_weights(d, p, gains, values) -> np.ndarray:
    from neurorat.circuits.projection import full_matrix

    target = d.populations[p.target].population
    n_source = d.inputs[p.source].size if p.source in d.inputs else d.populations[p.source].n
    w = full_matrix(p.pattern, np.asarray(p.weight, np.float32), target.n, n_source)
    factor = np.float32(gains[p.name]) * np.float32(gains[p.source])
    for parameter, k in p.modulation:
        factor = factor * (np.float32(1.0) + np.float32(k) * np.float32(values[parameter]))
    w = w * factor
    if p.source in d.populations:
        w = w @ d.populations[p.source].population.decoder_matrix()
    return (target.input_matrix() @ w).astype(np.float32)


def _resolved(d, lesion):
    from neurorat.circuits import resolve_lesion

    return resolve_lesion(lesion, d)


def _checked(circuit, lesion):
    """``(description, gains by lesion target, parameter values)``, refusing what NIR cannot
    hold."""
    from neurorat.circuits import as_description
    from neurorat.populations import LIFPool

    d = as_description(circuit)
    for name, spec in d.populations.items():
        if not isinstance(spec.population, LIFPool):
            raise NIRError(
                f"population {name!r} is a {type(spec.population).__name__}: the NIR export "
                "writes spiking pools (LIFPool) only; build the circuit with neurons='lif'"
            )
    for p in d.projection_specs:
        if p.plastic or p.transfer != "linear":
            what = "is plastic" if p.plastic else f"reads its source by {p.transfer}"
            raise NIRError(f"projection {p.name!r} {what}: NIR holds fixed linear weights only")
    resolved = _resolved(d, lesion)  # unknown names: LesionError with the nearest name
    for term in resolved.lesion.terms:
        if term.has_window:
            whole_run = dataclasses.replace(term, start=None, stop=None, unit="s")
            raise NIRError(
                f"lesion term {str(term)!r} has a time window: a NIR graph is one static model, "
                f"so it holds only lesions that last the whole run (e.g. {str(whole_run)!r})"
            )
    lesioned = resolved.gains()
    gains = {name: float(lesioned.get(name, 1.0)) for name in d.lesion_targets}
    return d, gains, resolved.parameter_values()
