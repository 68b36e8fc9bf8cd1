"""NIR export of spiking circuits: the Neuromorphic Intermediate Representation (``nir``),
in nodes that snnTorch (``snntorch.import_nir.import_from_nir``) and Norse
(``norse.torch.from_nir``) both map.

``to_nir(circuit, "bg.nir", lesion=None)`` writes a circuit whose populations are all
:class:`~neurorat.populations.LIFPool` (``basal_ganglia(..., neurons="lif")``) as one
``nir.NIRGraph`` (HDF5, :func:`nir.write`); :func:`nir_graph` gives the graph itself. Every
channel's pool becomes explicit neurons and every projection an explicit neuron-to-neuron
weight matrix (``docs/spiking.md``, "NIR export"):

- ``<input>`` (``salience``): a ``nir.Input`` of the input's size (the first input; NIR graphs
  that nirtorch builds take one input);
- ``<population>``: a ``nir.CubaLIF`` of ``units x neurons`` neurons in unit-major order
  (neuron ``i`` of channel ``c`` is entry ``c * neurons + i``): its membrane is neurorat's
  (``tau_mem = tau_m``, ``v_threshold``, ``v_reset``, ``v_leak = 0``), its synapse filters
  everything that reaches the neurons with ``tau_syn`` (:func:`synaptic_time_constants`:
  neurorat's spike filter ``tau_rate`` for a population that receives only spikes, one step for
  one that receives only the circuit input, which neurorat adds to the current at once, and a
  quarter of ``tau_rate`` for one that receives both), with ``r = tau_mem / dt`` and ``w_in =
  tau_syn / dt``, the scaling snnTorch's importer requires (it refuses other values);
- ``<source>_to_<target>`` per projection (``stn_to_gpi``): a ``nir.Linear`` (the first one into
  each population a ``nir.Affine`` whose bias carries the neurons' bias currents) of weight
  ``scale x diag(gain_t) (W x D_s)`` (:func:`neuron_weights`: the projection's channel weights
  between the target's tuning gains and the source's decoders);
- ``<population>_readout`` per population, a ``nir.Linear`` placing its spikes in a slice of
  one vector, summed by ``readout`` (an identity ``nir.Linear``) into the one ``nir.Output``
  ``spikes``: every population's spikes, in the order of metadata ``populations``.

**Spike amplitude.** A spike on an edge is a pulse of amplitude 1 lasting one time step ``dt``
(metadata ``dt``, 1e-4 s: :data:`~neurorat.models.spiking_basal_ganglia.SPIKING_DT`), its
area ``dt``, not NIR's Dirac delta of area 1: that is what snnTorch's and Norse's modules emit
and receive (0 or 1 per step). The weights are scaled for it: with the synapse and membrane
above, a constant input ``x`` drives the membrane with ``r w_in x``, so the weights from the
input and the biases carry ``scale = dt^2 / (tau_m tau_syn)``, and the spike edges carry
``scale = dt / (tau_m tau_syn)`` (a spike's area dt times the filter's 1 / tau_syn), so that a
neuron receives neurorat's current ``gain (W x D r) + bias`` in the steady state. A simulator taking spikes as Dirac
deltas must multiply the spike edges' weights by ``dt``. Metadata ``spike_amplitude`` says so.

What NIR cannot hold is refused with :class:`NIRError` before anything is written (rate
populations, plastic projections, lesions with a time window, more than one input) or left
out and listed in the metadata ``not_expressed`` (JSON text, as ``neurorat``): the refractory
period, the initial potentials, current noise, the circuit parameters as parameters (dopamine
is baked into the weights), the channel structure (kept only as the ``neurorat`` metadata),
and the separate paths of a population that receives both a circuit input and spikes
(neurorat adds the input to the current at once and filters the spikes with ``tau_rate``; its
CubaLIF filters both with the one ``tau_syn``), and the bias's action from the first step (in
a CubaLIF the bias too passes the synapse, which starts at 0).

Why one output: nirtorch 2.6 (which both importers use to build their modules) adds an
``Output`` node only when it is the last one left in its work queue, so with two ``Output``
nodes each waits for the other and building the module never ends (``docs/spiking.md`` gives
the two-node graph that shows it).
"""

from __future__ import annotations

import dataclasses
import json
import re
from pathlib import Path

import numpy as np

from neurorat._core.atomic import atomic_path
from neurorat.errors import NIRError

NOT_EXPRESSED = (
    "refractory period (NIR's LIF and CubaLIF have none; neurorat holds v at reset for "
    "`refractory` s)",
    "initial membrane potentials (initial_v)",
    "current noise",
    "circuit parameters such as dopamine (baked into the weights at their values in use)",
    "lesion time windows (only whole-run lesions are exported, as gains on the weights)",
    "the channel structure (pools are flat neuron vectors; see metadata 'neurorat')",
    "separate filters for the circuit input and the spikes of one population (neurorat adds "
    "the input to the neurons' current at once and filters the spikes with tau_rate; a "
    "CubaLIF filters both with its one tau_syn: a quarter of tau_rate where a population "
    "receives both)",
    "the bias current from the first step (it passes the CubaLIF's synapse, which starts at 0)",
)
"""What a neurorat spiking circuit holds that the NIR graph does not."""

SPIKE_AMPLITUDE = (
    "a spike is a pulse of amplitude 1 lasting one time step dt (metadata 'dt'), area dt, as "
    "snnTorch and Norse emit it (0 or 1 per step), not a Dirac delta of area 1; the spike "
    "edges' weights are scaled for it (dt / (tau_mem tau_syn)): a simulator taking spikes as "
    "Dirac deltas must multiply them by dt"
)
"""The convention the weights are written for (metadata ``spike_amplitude``)."""

OUTPUT = "spikes"
"""The graph's one ``nir.Output``: every population's spikes, in metadata ``populations``
order."""


def to_nir(circuit, path, *, lesion=None, dt: float | None = None) -> Path:
    """Write ``circuit`` (with ``lesion`` applied) as a NIR graph file ``path`` (``.nir``,
    HDF5) atomically; returns the path. See the module docstring for the layout; ``dt`` (default
    :data:`~neurorat.models.spiking_basal_ganglia.SPIKING_DT`) is the time step the weights
    are scaled for."""
    import nir

    graph = nir_graph(circuit, lesion=lesion, dt=dt)
    path = Path(path)
    with atomic_path(path) as tmp:
        nir.write(tmp, graph)
    return path


def node_name(name: str) -> str:
    """The NIR node of a population, input or projection (``"stn->gpi"`` -> ``"stn_to_gpi"``,
    ``"dorsal.stn"`` -> ``"dorsal_stn"``): letters, digits and ``_`` only, the names torch
    modules (and so both importers) accept."""
    if "->" in name:
        return "_to_".join(node_name(part) for part in name.split("->", 1))
    return re.sub(r"\W", "_", name)


def nir_graph(circuit, *, lesion=None, dt: float | None = None, tau_syn=None):
    """The ``nir.NIRGraph`` of a spiking circuit (see the module docstring)."""
    import nir

    from neurorat.circuits.compiler import check_dt
    from neurorat.models.spiking_basal_ganglia import SPIKING_DT

    dt = check_dt(SPIKING_DT if dt is None else dt)
    d, gains, values = _checked(circuit, lesion)
    if len(d.inputs) != 1:
        raise NIRError(
            f"the circuit has {len(d.inputs)} inputs ({', '.join(d.inputs) or 'none'}): a NIR "
            "graph that snnTorch and Norse build takes exactly one input"
        )
    names = [*d.inputs, *d.populations, *d.projections]
    ids = {name: node_name(name) for name in names}
    if len(set(ids.values())) != len(ids):
        raise NIRError(
            "two names of the circuit become the same NIR node name: " + ", ".join(names)
        )
    nodes, edges = {}, []
    (input_name,) = d.inputs
    nodes[ids[input_name]] = nir.Input(input_type={"input": np.array([d.inputs[input_name].size])})
    offsets, total = {}, 0
    taus = synaptic_time_constants(d, dt) | dict(tau_syn or {})
    for name, spec in d.populations.items():
        pool = spec.population
        size = pool.n * pool.neurons
        nodes[ids[name]] = nir.CubaLIF(
            tau_syn=np.full(size, taus[name], np.float32),
            tau_mem=np.full(size, pool.tau_m, np.float32),
            r=np.full(size, pool.tau_m / dt, np.float32),
            v_leak=np.zeros(size, np.float32),
            v_threshold=np.full(size, pool.threshold, np.float32),
            v_reset=np.full(size, pool.reset, np.float32),
            w_in=np.full(size, taus[name] / dt, np.float32),
        )
        offsets[name] = (total, size)
        total += size
    biased = set()
    for p in d.projection_specs:
        target = d.populations[p.target].population
        from_input = p.source in d.inputs
        scale = dt / (target.tau_m * taus[p.target]) * (dt if from_input else 1.0)
        weight = (_neuron_weights(d, p, gains, values) * np.float32(scale)).astype(np.float32)
        if p.target in biased:
            nodes[ids[p.name]] = nir.Linear(weight=weight)
        else:
            bias = np.asarray(target.bias, np.float32).ravel()
            bias_scale = dt * dt / (target.tau_m * taus[p.target])
            nodes[ids[p.name]] = nir.Affine(
                weight=weight, bias=(bias * np.float32(bias_scale)).astype(np.float32)
            )
            biased.add(p.target)
        edges += [(ids[p.source], ids[p.name]), (ids[p.name], ids[p.target])]
    for name in d.populations:
        if name not in biased:
            raise NIRError(
                f"population {name!r} receives no projection: its neurons' bias currents have "
                "no NIR edge to ride on"
            )
    for name, (start, size) in offsets.items():
        place = np.zeros((total, size), np.float32)
        place[start : start + size] = np.eye(size, dtype=np.float32)
        nodes[f"{ids[name]}_readout"] = nir.Linear(weight=place)
        edges += [(ids[name], f"{ids[name]}_readout"), (f"{ids[name]}_readout", "readout")]
    nodes["readout"] = nir.Linear(weight=np.eye(total, dtype=np.float32))
    nodes[OUTPUT] = nir.Output(output_type={"output": np.array([total])})
    edges.append(("readout", OUTPUT))
    metadata = {
        "neurorat": json.dumps(
            {
                "circuit": d.name,
                "lesion": str(_resolved(d, lesion).lesion),
                "parameters": values,
                "dt": dt,
                "input": ids[input_name],
                "output": OUTPUT,
                "populations": {
                    n: {
                        "node": ids[n],
                        "units": s.n,
                        "neurons": s.population.neurons,
                        "dim": s.dim,
                        "coords": list(s.coords) if s.coords is not None else None,
                        "area": s.area,
                        "output_slice": list(offsets[n]),
                        "decoders": np.asarray(s.population.decoders, np.float64).tolist(),
                        "tau_rate": float(s.population.tau_rate),
                    }  # fmt: skip
                    for n, s in d.populations.items()
                },
                "projections": {p.name: ids[p.name] for p in d.projection_specs},
                "order": "unit-major: neuron i of unit c is entry c * neurons + i",
                "decoding": "a population's channel output is sum_i decoders[c][i] r_i, r_i the "
                "neuron's spikes filtered with tau_rate dr/dt = -r + spikes (spikes/s)",
            }
        ),
        "dt": dt,
        "spike_amplitude": SPIKE_AMPLITUDE,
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


MIXED_SYNAPSE = 0.25
"""``tau_syn`` of a population that receives both a circuit input and spikes, as a fraction of
its ``tau_rate`` (10 ms for the GPR pools' 40 ms; see :func:`synaptic_time_constants`)."""


def synaptic_time_constants(circuit, dt: float) -> dict[str, float]:
    """Each population's ``tau_syn`` in the graph. A ``nir.CubaLIF`` filters everything that
    reaches its neurons through one synapse, where neurorat filters spikes (``tau_rate``) and
    adds a circuit input and the bias to the neurons' current at once. So a population that
    receives only spikes keeps ``tau_rate``, one that receives only circuit inputs gets one step
    ``dt`` (a synapse of one step passes its input on unfiltered), and one that receives both (the
    GPR STN: salience and GPe) gets :data:`MIXED_SYNAPSE` ``x tau_rate``, which trades the delay
    of the input against the smoothing of the spikes (measured: docs/spiking.md)."""
    d = circuit
    spikes = {p.target for p in d.projection_specs if p.source in d.populations}
    inputs = {p.target for p in d.projection_specs if p.source in d.inputs}
    out = {}
    for name, spec in d.populations.items():
        tau = float(spec.population.tau_rate)
        if name not in spikes:
            out[name] = float(dt)
        elif name in inputs:
            out[name] = MIXED_SYNAPSE * tau
        else:
            out[name] = tau
    return out


def neuron_weights(circuit, projection: str, *, lesion=None) -> np.ndarray:
    """The neuron-level weight matrix of ``projection`` in a spiking circuit, as written to
    NIR: ``(target neurons, source neurons)`` (``(target neurons, input size)`` from an input),
    ``diag(gain_t) (W x D_s)`` with ``W`` the channel weights at the circuit parameters in use
    and lesion gains applied, ``D_s`` the source pools' decoders."""
    d, gains, values = _checked(circuit, lesion)
    if projection not in d.projections:
        from neurorat._core.names import unknown_name_message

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
        if p.plastic or p.transfer != "linear" or p.pattern == "max":
            what = "is plastic" if p.plastic else f"reads its source by {p.transfer}"
            what = "reads the largest of its source's outputs" if p.pattern == "max" else what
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
