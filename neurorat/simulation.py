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
from neurorat.circuits.circuit import Circuit, CircuitError, check_dt
from neurorat.lesion import Lesion, check_windows
from neurorat.recording import json_attr, provenance


def simulate(
    circuit: Circuit,
    inputs: Mapping[str, object] | None = None,
    dt: float = 0.001,
    *,
    duration: float | None = None,
    lesion=None,
    record: Sequence[str] | None = None,
    seed: int | Sequence[int] = 0,
    batch_dim: str | None = None,
    params=None,
    progress: bool = False,
    chunk_steps: int | None = None,
) -> xr.Dataset:
    """Simulate ``circuit`` and return its recording as an ``xarray.Dataset``.

    Parameters
    ----------
    circuit : the :class:`~neurorat.circuits.Circuit` to run.
    inputs : input name -> values: an array ``(time, size)``, or a constant ``(size,)`` or scalar
        held for ``duration``. With ``batch_dim`` every input has a leading batch axis (``(batch,
        time, size)`` or ``(batch, size)``) and the runs are vmapped. Missing inputs are zero.
    dt : time step in seconds.
    duration : run length in seconds when inputs are constants (or absent).
    lesion : a :class:`~neurorat.Lesion` or its string form; a list (or dict name -> lesion)
        runs one vmapped condition per entry, labelled by a leading ``condition`` dim (a list's
        labels are the lesion strings, so two entries that are the same lesion, such as
        ``["sham", "intact"]``, are refused: use a dict to label repeats). A window that would
        never act in the run is refused (see :func:`neurorat.lesion.check_windows`).
    record : names of populations (or inputs) to record, each once; default all.
    seed : noise seed, an integer in ``[0, 2**32 - 1]``; a sequence of distinct seeds gives a
        leading ``seed`` dim (one vmapped run per seed). Anything else (``1.5``, ``True``,
        ``2**32``, ``-1``) is refused (:class:`~neurorat._seeds.SeedError`).
    batch_dim : name of the leading batch axis of ``inputs`` (e.g. ``"trial"``).
    params : a :class:`~neurorat.circuits.CircuitParams` to use instead of the defaults
        (it holds its own lesion, so it cannot be combined with ``lesion=``).
    progress : show a progress bar (the scan runs in chunks).
    chunk_steps : steps per compiled chunk (default: the whole run, or 5000 with progress).

    Returns
    -------
    Dataset with one variable per recorded name, dims ``(condition?, seed?, batch?, time,
    <unit dim>)``, ``time`` in seconds (the end of each step), and attrs ``dt``, ``lesion``,
    ``parameters``, ``circuit`` and provenance. Spiking populations add ``<name>_spikes``.
    ``parameters`` is JSON of the circuit parameters the run actually used: the defaults with
    the lesion's parameter terms applied (``{"dopamine": 0.05}`` for ``lesion="dopamine=0.05"``),
    or those of ``params=``; with a list or dict of lesions, a dict condition label -> its
    parameters. (``structure`` keeps the circuit's definition, with its default parameters.)
    """
    dt = check_dt(dt)
    xs, n_steps, n_batch = _prepare_inputs(circuit, inputs, dt, duration, batch_dim)
    record = _prepare_record(circuit, record)
    seed, seeds = _prepare_seeds(seed)

    conditions, names = _conditions(lesion)
    if params is not None and (conditions is not None or not Lesion.parse(lesion).is_sham):
        raise ValueError(
            "give either params= or lesion=, not both: params= already holds its lesion "
            "(build it with circuit.params(lesion, dt=dt))"
        )

    if params is None:
        lesions = conditions if conditions is not None else [Lesion.parse(lesion)]
        for each in lesions:
            each.validate(circuit, dt)
            check_windows(each, n_steps * dt, dt, steps=n_steps, what="the simulation")
        entries = max(circuit.lesion_table(each, dt)[0].shape[1] for each in lesions)
        stacked = [circuit.params(each, dt=dt, entries=entries) for each in lesions]
        params = stacked[0] if conditions is None else _stack(stacked)
        used = [circuit.parameter_values(each) for each in lesions]
        used = used[0] if conditions is None else dict(zip(names, used, strict=True))
    else:
        used = {k: np.asarray(v).tolist() for k, v in params.parameters.items()}

    fn = _runner(
        circuit, dt, tuple(record), n_batch is not None, seeds is not None, conditions is not None
    )
    keys = [jax.random.PRNGKey(s) for s in (seeds or [seed])]
    init = jax.vmap(lambda k: circuit.initial_state(k))(jnp.stack(keys))
    if seeds is None:
        init = jax.tree.map(lambda a: a[0], init)
    if n_batch is not None:
        init = _broadcast(init, n_batch, axis=1 if seeds is not None else 0)
    if conditions is not None:
        init = _broadcast(init, len(conditions), axis=0)
    state = init

    time_axis = 1 if n_batch is not None else 0

    def run_chunk(s, begin, stop):
        x = {k: jax.lax.slice_in_dim(v, begin, stop, axis=time_axis) for k, v in xs.items()}
        s, out = fn(params, s, x)
        return s, {k: out[k] for k in record}

    chunk = chunk_steps or (5000 if progress else n_steps)
    state, pieces = scan_in_chunks(
        run_chunk, state, n_steps, chunk, progress=progress, desc=f"simulate {circuit.name}"
    )

    batch_dims = []
    coords: dict[str, object] = {}
    if conditions is not None:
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
    for name in record:
        values = np.concatenate([p[name] for p in pieces], axis=t_axis)
        dim, unit_coords = _unit_dim(circuit, name)
        data_vars[name] = ((*batch_dims, "time", dim), values)
        if unit_coords is not None:
            coords[dim] = list(unit_coords)
    ds = xr.Dataset(data_vars, coords=coords)
    ds.attrs.update(
        dt=dt,
        duration=n_steps * dt,
        lesion=str(Lesion.parse(lesion)) if conditions is None else json_attr(names),
        seed=seed if seeds is None else json_attr(seeds),
        circuit=circuit.name,
        structure=json_attr(circuit.to_dict()),
        parameters=json_attr(used),
        **provenance(),
    )
    return ds


def _runner(circuit, dt, record, batched_inputs, batched_seeds, batched_conditions):
    """The jitted chunk runner, cached on the circuit so repeated simulations reuse it."""
    key = (
        "simulate",
        dt,
        circuit._version,
        record,
        batched_inputs,
        batched_seeds,
        batched_conditions,
    )
    if key in circuit._compiled:
        return circuit._compiled[key]
    step = circuit.compile(dt)

    def run_chunk(p, state, x):
        def body(s, xt):
            xt = {k: v for k, v in xt.items() if k != "_step"}
            s, out = step(p, s, xt)
            return s, {k: out[k] for k in record}

        return jax.lax.scan(body, state, x)

    fn = run_chunk
    if batched_inputs:
        fn = jax.vmap(fn, in_axes=(None, 0, 0))
    if batched_seeds:
        fn = jax.vmap(fn, in_axes=(None, 0, None))
    if batched_conditions:
        fn = jax.vmap(fn, in_axes=(0, 0, None))
    circuit._compiled[key] = jax.jit(fn)
    return circuit._compiled[key]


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
    if record is None:
        return list(circuit.populations) + spiking
    if isinstance(record, str):
        record = [record]
    out = []
    for name in record:
        if name not in available and name not in spiking:
            raise CircuitError(unknown_name_message("population", name, available + spiking))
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


def _conditions(lesion):
    if isinstance(lesion, Mapping):
        if not lesion:
            raise ValueError("the lesion mapping is empty")
        return [Lesion.parse(v) for v in lesion.values()], [str(k) for k in lesion]
    if isinstance(lesion, list | tuple):
        if not lesion:
            raise ValueError("the list of lesions is empty")
        parsed = [Lesion.parse(v) for v in lesion]
        names = [str(v) for v in parsed]
        for i, name in enumerate(names):
            if name in names[:i]:
                j = names.index(name)
                raise ValueError(
                    f"lesions {str(lesion[j])!r} and {str(lesion[i])!r} (entries {j} and {i}) are the same "
                    f"lesion {name!r}: give each condition once, or a dict name -> lesion to "
                    "label repeats"
                )
        return parsed, names
    return None, None


def _stack(trees):
    return jax.tree.map(lambda *xs: jnp.stack(xs), *trees)


def _broadcast(tree, n, axis):
    return jax.tree.map(lambda a: jnp.repeat(jnp.expand_dims(a, axis), n, axis=axis), tree)


def _unit_dim(circuit, name):
    base = (
        name[: -len("_spikes")] if name.endswith("_spikes") and name not in circuit.inputs else name
    )
    spec = circuit.populations.get(base) or circuit.inputs.get(base)
    return spec.dim, spec.coords
