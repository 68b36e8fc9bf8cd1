"""``simulate``: run a circuit for a duration in one ``jax.lax.scan`` and record it."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

import jax
import jax.numpy as jnp
import numpy as np
import xarray as xr

from neurorat._chunks import scan_in_chunks
from neurorat._names import unknown_name_message
from neurorat._seeds import SeedError, check_seed, check_seeds
from neurorat.circuits.compiler import WEIGHTS_PREFIX, check_dt, compile_circuit
from neurorat.circuits.description import as_description
from neurorat.circuits.errors import CircuitError
from neurorat.circuits.resolution import ResolvedLesion, resolve_lesion
from neurorat.lesion import Lesion, LesionError
from neurorat.recording import json_attr, provenance


def simulate(
    circuit,
    inputs: Mapping[str, object] | None = None,
    dt: float = 0.001,
    *,
    duration: float | None = None,
    lesion=None,
    conditions=None,
    record: Sequence[str] | None = None,
    seed: int | Sequence[int] = 0,
    batch_dim: str | None = None,
    params=None,
    progress: bool = False,
    chunk_steps: int | None = None,
) -> xr.Dataset:
    """Simulate ``circuit`` and return its recording as an ``xarray.Dataset``.

    Every lesion is resolved against the circuit once, before anything is compiled: unknown
    names, gains outside [0, 1], a target twice at overlapping times and windows that would
    never act in the run are refused (:class:`~neurorat.LesionError`).

    Parameters
    ----------
    circuit : the circuit to run: a :class:`~neurorat.circuits.CircuitDescription` or a
        :class:`~neurorat.circuits.Circuit` builder. It is compiled once per ``dt`` and the
        compiled program is cached by the compiler (:func:`~neurorat.circuits.compile_circuit`).
    inputs : input name -> values: an array ``(time, size)``, or a constant ``(size,)`` or scalar
        held for ``duration``. With ``batch_dim`` every input has a leading batch axis (``(batch,
        time, size)`` or ``(batch, size)``) and the runs are vmapped. Missing inputs are zero.
    dt : time step in seconds.
    duration : run length in seconds when inputs are constants (or absent).
    lesion : ONE lesion for the run: a string of the grammar (``"stn"``, ``"gpe->stn@1:2"``,
        ``"learning(a->b)@0:1"``, see ``docs/lesions.md``), a :class:`~neurorat.Lesion` or a
        :class:`~neurorat.circuits.ResolvedLesion`. A single lesion never adds a dim; a list or
        dict given here is refused (use ``conditions``).
    conditions : a batch of lesions, run as one vmapped program with a leading ``condition``
        dim: a list (each entry labelled by its lesion string; two entries that are the same
        lesion, such as ``["sham", "intact"]``, are refused) or a dict label -> lesion (labels
        may repeat a lesion). Give ``lesion`` or ``conditions``, not both.
    record : what to record, each name once: populations (and inputs), ``<name>_spikes`` of a
        spiking population, and ``weights:<projection>`` for the learnt weights of a plastic
        projection (dims ``time``, target unit dim, source unit dim; the source's dim gets a
        ``_source`` suffix when both are the same). Default: every population (and spike train),
        no weights.
    seed : noise seed, an integer in ``[0, 2**32 - 1]``; a sequence of distinct seeds gives a
        leading ``seed`` dim (one vmapped run per seed). Anything else (``1.5``, ``True``,
        ``2**32``, ``-1``) is refused (:class:`~neurorat._seeds.SeedError`).
    batch_dim : name of the leading batch axis of ``inputs`` (e.g. ``"trial"``).
    params : a :class:`~neurorat.circuits.CircuitParams` to use instead of the defaults (from
        ``compile_circuit(circuit, dt).params(...)``; it holds its own lesion, so it cannot be
        combined with ``lesion=`` or ``conditions=``).
    progress : show a progress bar (the scan runs in chunks).
    chunk_steps : steps per compiled chunk (default: the whole run, or 5000 with progress).

    Returns
    -------
    Dataset with one variable per recorded name, dims ``(condition?, seed?, batch?, time,
    <unit dims>)``, ``time`` in seconds (the end of each step), and attrs ``dt``, ``lesion``
    (the lesion string; with ``conditions``, JSON of the condition labels), ``parameters``,
    ``circuit``, ``structure`` and provenance. ``parameters`` is JSON of the circuit parameters
    the run actually used: the defaults with the lesion's parameter terms applied
    (``{"dopamine": 0.05}`` for ``lesion="dopamine=0.05"``), or those of ``params=``; with
    ``conditions``, a dict condition label -> its parameters. (``structure`` keeps the
    circuit's definition, with its default parameters.)
    """
    description = as_description(circuit)
    dt = check_dt(dt)
    xs, n_steps, n_batch = _prepare_inputs(description, inputs, dt, duration, batch_dim)
    record = _prepare_record(description, record)
    seed, seeds = _prepare_seeds(seed)
    batch, names = _conditions(lesion, conditions)
    if params is not None and (batch is not None or lesion is not None):
        raise ValueError(
            "give either params= or lesion=/conditions=, not both: params= already holds its "
            "lesion (build it with compile_circuit(circuit, dt).params(lesion))"
        )

    compiled = compile_circuit(description, dt)
    if params is None:
        lesions = batch if batch is not None else [lesion]
        resolved = [
            resolve_lesion(each, description, dt, steps=n_steps, what="the simulation")
            for each in lesions
        ]
        entries = max(r.entries for r in resolved)
        stacked = [compiled.params(r, entries=entries) for r in resolved]
        params = stacked[0] if batch is None else _stack(stacked)
        used = [r.parameter_values() for r in resolved]
        used = used[0] if batch is None else dict(zip(names, used, strict=True))
        label = str(resolved[0]) if batch is None else json_attr(names)
    else:
        used = {k: np.asarray(v).tolist() for k, v in params.parameters.items()}
        label = str(Lesion())

    fn = _runner(compiled, tuple(record), n_batch is not None, seeds is not None, batch is not None)
    keys = [jax.random.PRNGKey(s) for s in (seeds or [seed])]
    init = jax.vmap(lambda k: compiled.initial_state(k))(jnp.stack(keys))
    if seeds is None:
        init = jax.tree.map(lambda a: a[0], init)
    if n_batch is not None:
        init = _broadcast(init, n_batch, axis=1 if seeds is not None else 0)
    if batch is not None:
        init = _broadcast(init, len(batch), axis=0)
    state = init

    time_axis = 1 if n_batch is not None else 0

    def run_chunk(s, begin, stop):
        x = {k: jax.lax.slice_in_dim(v, begin, stop, axis=time_axis) for k, v in xs.items()}
        s, out = fn(params, s, x)
        return s, {k: out[k] for k in record}

    chunk = chunk_steps or (5000 if progress else n_steps)
    state, pieces = scan_in_chunks(
        run_chunk, state, n_steps, chunk, progress=progress, desc=f"simulate {description.name}"
    )

    batch_dims = []
    coords: dict[str, object] = {}
    if batch is not None:
        batch_dims.append("condition")
        coords["condition"] = names
    if seeds is not None:
        batch_dims.append("seed")
        coords["seed"] = seeds
    if n_batch is not None:
        batch_dims.append(batch_dim)
        coords[batch_dim] = np.arange(n_batch)
    t_axis = len(batch_dims)
    coords["time"] = ("time", (np.arange(n_steps) + 1) * dt, {"units": "s"})
    data_vars = {}
    for name in record:  # the runner keeps time first: move it behind the batch dims (a view)
        values = np.moveaxis(np.concatenate([p[name] for p in pieces], axis=0), 0, t_axis)
        unit_dims = _unit_dims(description, name)
        data_vars[name] = ((*batch_dims, "time", *(dim for dim, _ in unit_dims)), values)
        for dim, unit_coords in unit_dims:
            if unit_coords is not None:
                coords[dim] = list(unit_coords)
    ds = xr.Dataset(data_vars, coords=coords)
    ds.attrs.update(
        dt=dt,
        duration=n_steps * dt,
        lesion=label,
        seed=seed if seeds is None else json_attr(seeds),
        circuit=description.name,
        structure=json_attr(description.to_dict()),
        parameters=json_attr(used),
        **provenance(),
    )
    return ds


def _runner(compiled, record, batched_inputs, batched_seeds, batched_conditions):
    """The jitted chunk runner, cached by the compiler so repeated simulations reuse it."""
    return compiled.runner(record, batched_inputs, batched_seeds, batched_conditions)


def _prepare_inputs(circuit, inputs, dt, duration, batch_dim):
    inputs = dict(inputs or {})
    specs = circuit.inputs
    for name in inputs:
        if name not in specs:
            raise CircuitError(unknown_name_message("input", name, specs))
    lead = 1 if batch_dim is not None else 0
    if batch_dim is not None and not isinstance(batch_dim, str):
        raise ValueError(f"batch_dim must be a dim name such as 'trial', got {batch_dim!r}")
    steps = None
    if duration is not None:
        duration = float(duration)
        if not math.isfinite(duration) or duration <= 0:
            raise ValueError(f"duration must be a positive number of seconds, got {duration!r}")
        steps = int(round(duration / dt))
        if steps < 1:
            raise ValueError(f"duration {duration} s is shorter than one step of dt = {dt} s")
    arrays, n_batch = {}, None
    for name, value in inputs.items():
        a = np.asarray(value, dtype=np.float32)
        if not np.all(np.isfinite(a)):
            raise ValueError(f"input {name!r} contains NaN or infinite values")
        size = specs[name].size
        if lead and a.ndim == 0:
            raise ValueError(f"with batch_dim={batch_dim!r}, input {name!r} needs a batch axis")
        if lead:
            if n_batch is not None and a.shape[0] != n_batch:
                raise ValueError(
                    f"input {name!r} has batch size {a.shape[0]}, others have {n_batch}"
                )
            n_batch = a.shape[0]
        core = a.shape[lead:]
        if core in ((), (size,)) or (size == 1 and core == (1,)):
            if steps is None:
                raise ValueError(
                    f"input {name!r} is constant; give duration= (seconds) or an array "
                    f"of shape (time, {size})"
                )
            a = np.broadcast_to(a.reshape(a.shape[:lead] + (1, -1)), a.shape[:lead] + (steps, size))
        elif len(core) == 2 and core[1] == size:
            if steps is not None and core[0] != steps:
                raise ValueError(
                    f"input {name!r} has {core[0]} time steps but duration {duration} s at "
                    f"dt {dt} s is {steps} steps"
                )
            steps = core[0] if steps is None else steps
        else:
            raise ValueError(
                f"input {name!r} must have shape (time, {size}), ({size},) or scalar"
                + (f" after the batch axis {batch_dim!r}" if lead else "")
                + f"; got {a.shape}"
            )
        arrays[name] = a
    if steps is None:
        raise ValueError("give duration= (seconds) or time-varying inputs")
    for name, a in arrays.items():
        if a.shape[lead] != steps:
            raise ValueError(f"input {name!r} has {a.shape[lead]} steps, expected {steps}")
    if batch_dim is not None and n_batch is None:
        raise ValueError(f"batch_dim={batch_dim!r} given but no inputs to batch over")
    xs = {k: jnp.asarray(v) for k, v in arrays.items()}
    # A step counter gives the scan its length even when no input is given.
    counter = np.arange(steps, dtype=np.int32)
    xs["_step"] = jnp.asarray(counter if batch_dim is None else np.tile(counter, (n_batch, 1)))
    return xs, steps, n_batch


def _prepare_record(circuit, record):
    available = list(circuit.populations) + list(circuit.inputs)
    spiking = [f"{n}_spikes" for n, s in circuit.populations.items() if s.spiking]
    weights = [WEIGHTS_PREFIX + n for n in circuit.plastic]
    if record is None:
        return list(circuit.populations) + spiking
    if isinstance(record, str):
        record = [record]
    out = []
    for name in record:
        if name not in available and name not in spiking and name not in weights:
            if isinstance(name, str) and name.startswith(WEIGHTS_PREFIX):
                kind, valid = "plastic projection weights", weights
            else:
                kind, valid = "population", available + spiking
            raise CircuitError(unknown_name_message(kind, str(name), valid))
        if name in out:
            raise ValueError(f"record names {name!r} twice: give each population once")
        out.append(name)
    return out


def _prepare_seeds(seed):
    """``(seed, None)`` for one seed, ``(None, seeds)`` for a sequence; checked (never wraps)."""
    if isinstance(seed, list | tuple | range | np.ndarray) and np.ndim(seed) == 1:
        if len(seed) == 0:
            raise SeedError("seed must be an integer or a non-empty sequence of integers")
        return None, check_seeds(seed)
    return check_seed(seed), None


def _conditions(lesion, conditions):
    """``(lesions, labels)`` of a batch of conditions, or ``(None, None)`` for one run."""
    if conditions is None:
        if isinstance(lesion, list | tuple | Mapping):
            raise LesionError(
                f"lesion= takes one lesion, got a {type(lesion).__name__}: give a batch as "
                "conditions=[...] (labelled by the lesion strings) or conditions={label: "
                "lesion}; each adds a 'condition' dim"
            )
        return None, None
    if lesion is not None:
        raise ValueError(
            "give lesion= (one run) or conditions= (a batch of lesions), not both; combine "
            "terms with '+' inside each condition"
        )
    if isinstance(conditions, Mapping):
        if not conditions:
            raise ValueError("the conditions mapping is empty")
        return list(conditions.values()), [str(k) for k in conditions]
    if isinstance(conditions, str | Lesion | ResolvedLesion) or not isinstance(
        conditions, list | tuple
    ):
        raise ValueError(
            "conditions= is a list of lesions or a dict label -> lesion, got "
            f"{type(conditions).__name__} (give one lesion as lesion=)"
        )
    if not conditions:
        raise ValueError("the list of conditions is empty")
    parsed = [c if isinstance(c, ResolvedLesion) else Lesion.parse(c) for c in conditions]
    names = [str(v) for v in parsed]
    for i, name in enumerate(names):
        if name in names[:i]:
            j = names.index(name)
            raise ValueError(
                f"lesions {str(conditions[j])!r} and {str(conditions[i])!r} (entries {j} and {i}) "
                f"are the same lesion {name!r}: give each condition once, or a dict label -> "
                "lesion to label repeats"
            )
    return parsed, names


def _stack(trees):
    return jax.tree.map(lambda *xs: jnp.stack(xs), *trees)


def _broadcast(tree, n, axis):
    return jax.tree.map(lambda a: jnp.repeat(jnp.expand_dims(a, axis), n, axis=axis), tree)


def _unit_dims(circuit, name):
    """``[(dim, coords), ...]`` of a recorded name's units (two for weights: target, source)."""
    if name.startswith(WEIGHTS_PREFIX):
        p = circuit.projections[name[len(WEIGHTS_PREFIX) :]]
        target, source = _unit_dims(circuit, p.target)[0], _unit_dims(circuit, p.source)[0]
        if source[0] == target[0]:
            source = (f"{source[0]}_source", source[1])
        return [target, source]
    base = (
        name[: -len("_spikes")] if name.endswith("_spikes") and name not in circuit.inputs else name
    )
    spec = circuit.populations.get(base) or circuit.inputs.get(base)
    neurons = getattr(getattr(spec, "population", None), "neurons", None)
    if name != base and neurons is not None:  # a pool's spikes: one train per neuron
        return [(spec.dim, spec.coords), ("neuron", None)]
    return [(spec.dim, spec.coords)]
