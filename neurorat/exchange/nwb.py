"""NWB export of recordings: one NWB 2 file per run (condition x seed) of a neurorat recording.

``to_nwb(ds, out)`` writes a recording Dataset (``neurorat run``'s ``recording.nc``,
``neurorat selection``'s ``selection.nc``, ``neurorat.simulate`` output, a batched plus-maze
recording or a lesion study made with ``record=True``); ``export_nwb(path, out)`` reads the
NetCDF first. Each file holds (layout in ``docs/recordings.md``, "NWB export"):

* ``acquisition`` (the simulated signals, where NWB readers such as neo's ``NWBIO`` look): one
  ``TimeSeries`` per circuit population (rates over ``time``; unit dims such as ``channel`` or
  ``cell`` are the columns, their labels in ``comments``; the population's area, model type and
  circuit in ``description``) and per recorded spike train, the rat's true pose (the
  ``SpatialSeries`` ``position`` and ``heading``, maze frame) and every variable the environment, task or sensors give
  (wheel commands, lights, touches, reward, sensors);
* ``stimulus``: the circuit inputs that were recorded (e.g. the selection experiment's
  ``salience``);
* ``processing["behavior"]``: the brain's derived read-outs (selected channels, motor mode,
  clean selection, path integration, the learnt place values: what the brain computed from its
  populations, declared with source ``brain.*``);
* ``units``: the spikes of every recorded spike train (``<population>_spikes``), one unit per
  neuron, with spike times (at the end of the step in which each spike fell: exact for a
  circuit run at its spiking step, to the control step, 50 ms, for a rat, whose recording holds
  spike counts per control step; the table's ``resolution`` says which), the unit's
  population, channel and neuron;
* ``epochs``: the stages (plus maze) or phases (selection experiment); ``intervals`` ``lights``
  and ``touches`` (per arm); ``events`` ``rewards`` and ``centre_entries``;
* ``analysis``: what is not over time (the final place map; a study's per-run metrics);
* metadata: the lesion in ``surgery``; ``session_id`` ``<experiment>_<condition>_seed<seed>``
  (unique per experiment, condition and seed); for a rat a ``subject`` (a simulated *Rattus
  norvegicus*, ``subject_id`` ``rat-<condition>-seed<seed>``); a circuit experiment (the
  selection experiment, ``simulate``) has no animal and so no subject; the lesion, seed,
  parameters and every attr of the source (provenance included) as JSON in ``notes``.

Samples are the ends of control steps (``time`` of the NetCDF): a series starts at
``time[0]`` with rate ``1 / dt``; an interval covering steps ``a..b`` runs from the start of
step ``a`` (``time[a] - dt``) to the end of step ``b`` (``time[b]``); an event at step ``i`` is at
``time[i]``.
"""

from __future__ import annotations

import datetime
import functools
import itertools
import json
import os
import re
import uuid
import warnings
from pathlib import Path

import numpy as np
import xarray as xr

from neurorat._core.atomic import atomic_path
from neurorat.errors import ExportError

PREFIX = "rec_"
RATE_UNIT = "dimensionless rate"
LIF_RATE_UNIT = "filtered spike rate (spikes/s times the population's rate_gain)"
MODULES = {
    "behavior": "the brain's derived read-outs: selected channels, motor mode, clean selection, "
    "path integration, learnt place values (what the brain computed from its populations)",
}
FRAME = "maze frame: metres, origin at the maze centre, x east, y north"
HEADING_FRAME = "maze frame: radians counter-clockwise from +x (east), in (-pi, pi]"


#: unit and description of the plus-maze variables that are not circuit populations, from their
#: declaration (a recording's own ``units`` / ``long_name`` attrs come first).
@functools.cache
def task_variables() -> dict[str, tuple[str, str]]:
    """Name -> (units, meaning) of every variable a plus-maze run records: the task's and those
    the default brain's areas declare."""
    from neurorat.experiments.plus_maze.records import default_plus_maze_schema

    return {v.name: (v.units, v.meaning) for v in default_plus_maze_schema().variables}


@functools.cache
def derived_variables() -> frozenset[str]:
    """The plus-maze variables that are the brain's derived read-outs (declared by its areas
    with a ``brain.`` source; the circuit's populations are not among them):
    ``processing["behavior"]``; the rest is ``acquisition``."""
    from neurorat.models.rat.anatomy import brain_records

    return frozenset(v.name for v in brain_records() if str(v.source).startswith("brain."))


def _pynwb():
    try:
        import pynwb
    except ImportError:
        raise ImportError(
            "NWB export needs pynwb: pip install 'neurorat[exchange]' (or pip install pynwb)"
        ) from None
    return pynwb


# ------------------------------------------------------------------------------ runs
def recording_part(ds: xr.Dataset) -> tuple[xr.Dataset, xr.Dataset | None]:
    """The recording of ``ds`` (a study's ``rec_*`` variables, prefix dropped) and, for a study,
    its per-run metrics; raises :class:`ExportError` if ``ds`` is not a neurorat recording."""
    if not isinstance(ds, xr.Dataset):
        raise ExportError(f"expected an xarray.Dataset, got {type(ds).__name__}")
    if "neurorat_version" not in ds.attrs:
        raise ExportError("not a neurorat recording (no 'neurorat_version' attr)")
    metrics = None
    if "study_protocol" in ds.attrs:
        rec = [str(v) for v in ds.data_vars if str(v).startswith(PREFIX)]
        if not rec:
            raise ExportError(
                "a lesion study made without record=True (--record): it holds per-animal "
                "metrics only, no populations over time; rerun it with --record"
            )
        metrics = ds.drop_vars(rec)
        ds = ds[rec].rename({v: v[len(PREFIX) :] for v in rec})
    if "time" not in ds.dims or not any("time" in da.dims for da in ds.data_vars.values()):
        raise ExportError("not a neurorat recording (no variable over 'time')")
    return ds, metrics


def run_dims(recording: xr.Dataset) -> list[str]:
    """The dims that tell runs apart: those before ``time`` (``condition``, ``seed``, a batch)."""
    dims: list[str] = []
    for da in recording.data_vars.values():
        if "time" in da.dims:
            for dim in da.dims[: da.dims.index("time")]:
                if dim not in dims:
                    dims.append(dim)
    return dims


def runs(ds: xr.Dataset, *, condition=None, seed=None) -> list[dict]:
    """One entry per run of ``ds``: ``{"labels", "condition", "lesion", "seed", "recording",
    "metrics", "parameters"}`` (``labels`` maps each run dim to its label; ``condition`` is
    the condition label, or the lesion of a one-condition recording). ``condition`` / ``seed``
    keep only the runs of that condition / seed; raises :class:`ExportError` naming the valid
    ones when none matches."""
    recording, metrics = recording_part(ds)
    dims = run_dims(recording)
    parameters = _json_attr(ds.attrs.get("parameters"))
    out = []
    for index in itertools.product(*(range(recording.sizes[d]) for d in dims)):
        where = dict(zip(dims, index, strict=True))
        labels = {d: _label(recording, d, i) for d, i in where.items()}
        lesion = str(labels.get("condition", ds.attrs.get("lesion", "sham")))
        if "lesion" in ds.coords and ds["lesion"].dims == ("condition",):
            lesion = str(ds["lesion"].values[where["condition"]])
        name = str(labels.get("condition", lesion))
        run_params = parameters
        if isinstance(parameters, dict) and "condition" in labels and name in parameters:
            run_params = parameters[name]
        out.append(
            {
                "labels": labels,
                "condition": name,
                "lesion": lesion,
                "seed": labels.get("seed", _json_attr(ds.attrs.get("seed"))),
                "recording": recording.isel(where),
                "metrics": None if metrics is None else metrics.isel(where),
                "parameters": run_params,
            }
        )
    for key, value in (("condition", condition), ("seed", seed)):
        if value is not None:
            valid = list(dict.fromkeys(str(run[key]) for run in out))
            if str(value) not in valid:
                from neurorat._core.names import unknown_name_message

                raise ExportError(unknown_name_message(key, str(value), valid))
            out = [run for run in out if str(run[key]) == str(value)]
    return out


def _label(ds, dim, i):
    if dim in ds.coords:
        value = ds[dim].values[i]
        return value.item() if isinstance(value, np.generic) else value
    return int(i)


NAME_BYTES = 200
"""The longest file name :func:`file_names` makes (bytes, ``.nwb`` included): file systems
allow 255, and each file is first written under a temporary name 14 bytes longer."""


def file_names(run_list: list[dict], stem: str) -> list[str]:
    """``<stem>_<condition>_seed<seed>.nwb`` for each run (``<condition>`` is the lesion of a
    single-condition recording; a batch dim adds ``_<dim><i>``), made safe (letters, digits and
    ``.=+-``), short (a part too long is cut and given a digest of its whole text, so that
    names stay distinct; at most :data:`NAME_BYTES` bytes) and unique (ignoring case: a
    repeated name gets ``-<i>``). Every name is made before any file is written."""
    names = []
    for run in run_list:
        labels = run["labels"]
        parts = [stem, run["condition"]]
        if run["seed"] is not None:
            parts.append(f"seed{run['seed']}")
        parts += [f"{d}{v}" for d, v in labels.items() if d not in ("condition", "seed")]
        names.append(_short("_".join(_safe(p) for p in parts), NAME_BYTES - len(".nwb")))
    unique, taken = [], set()
    for i, name in enumerate(names):
        candidate = name
        if names.count(name) > 1 or candidate.lower() in taken:
            candidate = _short(f"{name}-{i}", NAME_BYTES - len(".nwb"), keep_end=len(f"-{i}"))
        while candidate.lower() in taken:  # pragma: no cover - a digest collision
            candidate = _short(f"{candidate}-{i}", NAME_BYTES - len(".nwb"))
        taken.add(candidate.lower())
        unique.append(candidate)
    return [name + ".nwb" for name in unique]


def _short(name: str, most: int, keep_end: int = 0) -> str:
    """``name`` if it has at most ``most`` characters, else its start, a digest of the whole
    and its last ``keep_end`` characters (safe names are ASCII: characters are bytes)."""
    if len(name) <= most:
        return name
    import hashlib

    digest = hashlib.blake2b(name.encode(), digest_size=5).hexdigest()
    end = name[len(name) - keep_end :] if keep_end else ""
    return name[: most - len(digest) - 2 - len(end)] + "--" + digest + end


def _safe(text: str) -> str:
    return re.sub(r"[^A-Za-z0-9.=+-]+", "-", str(text)).strip("-.") or "run"


def check_paths(plan) -> None:
    """Refuse (:class:`ExportError`) a plan whose paths the file system would not take (a name
    over 255 bytes with its temporary suffix, a path over the limit) or that names one file
    twice, before any file is written."""
    seen = set()
    for _, path in plan:
        path = Path(path)
        key = str(path.absolute()).lower()
        if key in seen:
            raise ExportError(f"two runs would be written to {path}")
        seen.add(key)
        if len(os.fsencode(path.name)) + 14 > 255:
            raise ExportError(f"the file name {path.name!r} is too long (over 241 bytes)")
        if len(os.fsencode(str(path.absolute()))) >= 4096:
            raise ExportError(f"the path {str(path)[:60]}... is too long (4096 bytes or more)")


# ------------------------------------------------------------------------------ one file
def nwb_file(run: dict, source_attrs: dict):
    """The ``pynwb.NWBFile`` of one run (an entry of :func:`runs`), in memory."""
    pynwb = _pynwb()
    from pynwb.file import Subject

    rec = run["recording"]
    attrs = {k: _json_attr(v) for k, v in source_attrs.items()}
    kind = _kind(attrs)
    condition = run["labels"].get("condition")
    ids = identifiers(run, attrs)
    notes = {
        "lesion": run["lesion"],
        "condition": condition,
        "seed": run["seed"],
        "run": run["labels"],
        "parameters": run["parameters"],
        "source_attrs": attrs,
        "time_convention": "samples at the end of each step; intervals from the start of "
        "their first step to the end of their last; session_start_time is the export time",
    }
    subject = None
    if ids["subject_id"] is not None:
        subject = Subject(
            subject_id=ids["subject_id"],
            species="Rattus norvegicus",
            sex="U",
            age="P0D",
            description=f"a simulated rat (the neurorat model of a rat; condition "
            f"{run['condition']!r}, seed {run['seed']}), not an animal: it has no sex, and "
            "exists (naive) from the start of the run",
        )
    nwb = pynwb.NWBFile(
        session_description=f"neurorat {kind}: lesion {run['lesion']!r}, seed {run['seed']}"
        + (f", condition {condition!r}" if condition is not None else ""),
        identifier=str(uuid.uuid4()),
        session_start_time=datetime.datetime.now(datetime.UTC),
        session_id=ids["session_id"],
        experiment_description=f"neurorat {kind} (simulation; physics "
        f"{attrs.get('physics', 'none')})"
        + ("" if subject is not None else "; a circuit simulated without an animal: no subject"),
        surgery=f"simulated lesion: {run['lesion']}",
        notes=json.dumps(notes, sort_keys=True, default=str),
        source_script=f"neurorat {attrs.get('neurorat_version', '?')}: "
        f"{attrs.get('command_line', '-')}",
        source_script_file_name="neurorat",
        was_generated_by=[["neurorat", str(attrs.get("neurorat_version", "?"))]],
        # no `keywords`: neo 0.14.6's NWBIO cannot read them with hdmf 6 (it passes hdmf's
        # StrDataset on as a neo annotation and stops)
        subject=subject,
    )
    timing = _timing(rec, attrs)
    structure = circuit_structure(attrs)
    pops, inputs = structure.get("populations", {}), structure.get("inputs", {})
    timed = [str(v) for v, da in rec.data_vars.items() if "time" in da.dims]
    pose = [v for v in ("x", "y", "yaw") if v in timed]
    for name in timed:
        if name.endswith("_spike_steps"):  # the spikes' circuit steps: their times in Units
            continue
        da = rec[name]
        base = name[: -len("_spikes")] if name.endswith("_spikes") else name
        if base in pops:
            spec = pops[base]
            what = "spikes (0/1 per step) of" if base != name else "output of"
            desc = (
                f"{what} the {spec.get('type', '')} population {base!r}, area "
                f"{spec.get('area') or 'none'}, {spec.get('n', '?')} units, circuit "
                f"{structure.get('name', '?')!r}"
            )
            rate = LIF_RATE_UNIT if spec.get("type") == "LIF" else RATE_UNIT
            unit = da.attrs.get("units", "spikes per step" if base != name else rate)
            nwb.add_acquisition(_series(name, da, timing, desc, unit))
        elif name in inputs:
            desc = f"circuit input {name!r} ({inputs[name]} units) of {structure.get('name')!r}"
            unit = da.attrs.get("units", RATE_UNIT)
            nwb.add_stimulus(_series(name, da, timing, desc, unit))
        elif name not in pose or len(pose) < 3:
            unit, desc = task_variables().get(name, ("", f"recorded variable {name!r}"))
            desc, unit = da.attrs.get("long_name", desc), da.attrs.get("units", unit) or "n.a."
            series = _series(name, da, timing, desc, unit)
            if name in derived_variables():
                _module(nwb, "behavior").add(series)
            else:
                nwb.add_acquisition(series)
    if len(pose) == 3:
        _add_pose(nwb, rec, timing)
    _add_units(nwb, rec, timing, pops)
    _add_epochs(nwb, rec, attrs, timing)
    _add_task_events(nwb, rec, timing)
    _add_tables(nwb, rec, run["metrics"])
    return nwb


def identifiers(run: dict, source_attrs: dict) -> dict:
    """``{"session_id", "subject_id"}`` of one run: the session
    ``<experiment>_<condition>_seed<seed>`` (``plus-maze``, ``selection``, ``simulation``, a
    study's protocol; a batch dim adds ``_<dim><i>``), unique per experiment, condition and
    seed; the subject ``rat-<condition>-seed<seed>`` for a rat, ``None`` for a circuit
    experiment (no animal)."""
    attrs = {k: _json_attr(v) for k, v in source_attrs.items()}
    rat = _is_rat(attrs)
    experiment = _experiment(attrs)
    extra = [f"{d}{v}" for d, v in run["labels"].items() if d not in ("condition", "seed")]
    parts = [run["condition"], f"seed{run['seed']}", *extra]
    session = "_".join([experiment, *(_safe(p) for p in parts)])
    subject = "-".join(["rat", *(_safe(p) for p in parts)]) if rat else None
    return {"session_id": session, "subject_id": subject}


def _is_rat(attrs) -> bool:
    return ("physics" in attrs and "brain" in attrs) or attrs.get("study_protocol") == "plus_maze"


def _experiment(attrs) -> str:
    if "study_protocol" in attrs:
        return _safe(str(attrs["study_protocol"]).replace("_", "-"))
    if "experiment" in attrs or "phases" in attrs:
        return "selection"
    if _is_rat(attrs):
        return "plus-maze"
    return "simulation"


def _kind(attrs) -> str:
    if "study_protocol" in attrs:
        return f"{attrs['study_protocol']} lesion study run"
    if "experiment" in attrs or "phases" in attrs:
        return "selection experiment"
    if "physics" in attrs and "brain" in attrs:
        return "plus-maze recording"
    return f"simulation of {attrs.get('circuit', 'a circuit')}"


def circuit_structure(attrs: dict) -> dict:
    """The circuit description (``Circuit.to_dict()``) of a recording, from its ``structure``
    attr, else rebuilt from its ``brain`` config (plus maze) or study protocol parameters;
    ``{}`` when neither is there."""
    if isinstance(attrs.get("structure"), dict):
        return attrs["structure"]
    brain = attrs.get("brain")
    params = attrs.get("protocol_parameters") or {}
    if brain is None and attrs.get("study_protocol") == "plus_maze":
        brain = params.get("brain")
    if isinstance(brain, dict):
        from neurorat.models.rat.brain import BrainConfig, brain_circuit

        # A plus-maze recording holds the task's variables, not the circuit's inputs (its
        # ``reward`` is the task's, not the brain's input of that name).
        return brain_circuit(BrainConfig(**brain)).to_dict() | {"inputs": {}}
    if attrs.get("study_protocol") == "selection" and params:
        from neurorat.models.gpr import basal_ganglia

        return basal_ganglia(params["n_channels"], params["dopamine"], params["variant"]).to_dict()
    return {}


def _module(nwb, name):
    if name not in nwb.processing:
        nwb.create_processing_module(name, MODULES[name])
    return nwb.processing[name]


def _timing(rec, attrs) -> dict:
    time = np.asarray(rec["time"].values, float)
    dt = float(attrs.get("dt") or (np.diff(time[:2])[0] if time.size > 1 else 1.0))
    regular = time.size < 2 or np.allclose(np.diff(time), dt, rtol=1e-6, atol=1e-9)
    return {"time": time, "dt": dt, "regular": bool(regular)}


def _timekw(timing) -> dict:
    if timing["regular"]:
        return {"starting_time": float(timing["time"][0]), "rate": 1.0 / timing["dt"]}
    return {"timestamps": timing["time"]}


def _series(name, da, timing, description, unit):
    from pynwb import TimeSeries

    da = da.transpose("time", ...)
    data = np.asarray(da.values)
    if data.dtype == bool:
        data = data.astype(np.uint8)
    comments = "; ".join(_axis_labels(da, axis) for axis in range(1, da.ndim))
    return TimeSeries(
        name=name,
        data=data,
        unit=unit,
        description=description,
        comments=comments or "no comments",
        **_timekw(timing),
    )


def _axis_labels(da, axis) -> str:
    dim = da.dims[axis]
    return f"columns along axis {axis} ({dim}): {_dim_labels(da, dim)}"


def _dim_labels(da, dim) -> str:
    if dim in da.coords:
        return ", ".join(str(v) for v in da[dim].values)
    return f"0..{da.sizes[dim] - 1} (unlabelled)"


def _add_pose(nwb, rec, timing):
    from pynwb.behavior import SpatialSeries

    xy = np.stack([rec["x"].values, rec["y"].values], axis=1)
    position = SpatialSeries(
        name="position", data=xy, unit="meters", reference_frame=FRAME,
        description="true position of the rat (x, y)", **_timekw(timing),
    )  # fmt: skip
    heading = SpatialSeries(
        name="heading", data=np.asarray(rec["yaw"].values), unit="radians",
        reference_frame=HEADING_FRAME, description="true heading (yaw) of the rat",
        **_timekw(timing),
    )  # fmt: skip
    # The SpatialSeries themselves, not in Position / CompassDirection containers: neo's NWBIO
    # reads every object of acquisition as a TimeSeries (a container stops it).
    nwb.add_acquisition(position)
    nwb.add_acquisition(heading)


def _add_units(nwb, rec, timing, pops):
    """One unit per neuron of every recorded spike train (``<population>_spikes`` over
    ``time`` and its unit and neuron dims). Its spike times: where the recording holds each
    spike's circuit step (``<population>_spike_steps``, a spiking rat with ``brain.spike_record
    = "times"``), the end of that circuit step (0.1 ms); otherwise the end of each recorded step
    with a spike (a count ``n > 1`` in one step gives ``n`` spikes at that time). The column
    ``time_resolution`` gives each unit's, the table's ``resolution`` the coarsest."""
    trains = [
        str(v)
        for v, da in rec.data_vars.items()
        if str(v).endswith("_spikes") and "time" in da.dims and str(v)[: -len("_spikes")] in pops
    ]
    if not trains:
        return
    from pynwb.misc import Units

    from neurorat.models.rat.spike_times import spike_times
    from neurorat.models.spiking_basal_ganglia import SPIKING_DT

    time, dt = timing["time"], float(timing["dt"])
    timed = {name for name in trains if f"{name[: -len('_spikes')]}_spike_steps" in rec}
    coarsest = dt if set(trains) - timed else SPIKING_DT
    nwb.units = Units(
        name="units",
        description="the recorded spikes, one unit per neuron; a spike's time is the end of the "
        f"step it fell in: the circuit step ({SPIKING_DT:g} s) where the recording holds it, the "
        f"recorded step ({dt:g} s) otherwise (column time_resolution)",
        resolution=float(coarsest),
    )
    nwb.add_unit_column(name="population", description="the circuit population of the neuron")
    nwb.add_unit_column(name="unit_label", description="the population's unit (channel, cell)")
    nwb.add_unit_column(name="neuron", description="the neuron's index in its unit's pool")
    nwb.add_unit_column(name="time_resolution", description="the precision of its spike times (s)")
    for name in trains:
        da = rec[name].transpose("time", ...)
        counts = np.ceil(np.clip(np.nan_to_num(np.asarray(da.values, float)), 0, None))
        counts = counts.reshape(counts.shape[0], -1).astype(np.int64)
        others = [d for d in da.dims if d != "time"]
        labels = [
            np.asarray(da[d].values) if d in da.coords else np.arange(da.sizes[d]) for d in others
        ]
        grid = np.stack(np.meshgrid(*labels, indexing="ij"), -1).reshape(-1, len(others))
        exact = None
        if name in timed:
            steps = rec[f"{name[: -len('_spikes')]}_spike_steps"].transpose("time", *others, ...)
            exact = spike_times(steps.values, time, dt, SPIKING_DT)
        for column in range(counts.shape[1]):
            if exact is not None:
                times = exact[column]
            else:
                times = time[np.repeat(np.arange(counts.shape[0]), counts[:, column])]
            label = grid[column]
            unit = str(label[0]) if len(label) else "0"
            neuron = int(label[-1]) if len(label) > 1 else 0
            nwb.add_unit(
                spike_times=times,
                obs_intervals=[[float(time[0] - dt), float(time[-1])]],
                population=name[: -len("_spikes")],
                unit_label=unit,
                neuron=neuron,
                time_resolution=SPIKING_DT if exact is not None else dt,
            )


def _segments(flag: np.ndarray):
    """(first, last) step of each run of True in ``flag``."""
    padded = np.concatenate([[False], flag.astype(bool), [False]])
    edges = np.flatnonzero(np.diff(padded.astype(np.int8)))
    return list(zip(edges[::2], edges[1::2] - 1, strict=True))


def _add_epochs(nwb, rec, attrs, timing):
    time, dt = timing["time"], timing["dt"]
    for coord in ("stage", "phase"):
        if coord not in rec.coords or rec[coord].dims != ("time",):
            continue
        values = np.asarray(rec[coord].values)
        names = attrs.get("phases") if coord == "phase" else None
        nwb.add_epoch_column(name=coord, description=f"the {coord} of the protocol")
        change = np.flatnonzero(values[1:] != values[:-1]) + 1
        for a, b in zip(np.r_[0, change], np.r_[change, len(values)] - 1, strict=True):
            value = values[a].item()
            tag = f"{coord} {value}" if coord == "phase" else str(value)
            if isinstance(names, list) and isinstance(value, int) and 0 < value <= len(names):
                tag += f" ({names[value - 1]})"
            tags = [tag]  # one tag per epoch: neo's NWBIO reads the tags as the epochs' labels
            nwb.add_epoch(start_time=time[a] - dt, stop_time=time[b], tags=tags, **{coord: value})
        return


def _add_task_events(nwb, rec, timing):
    from pynwb.epoch import TimeIntervals
    from pynwb.event import EventsTable

    time, dt = timing["time"], timing["dt"]
    arms = [str(a) for a in rec["arm"].values] if "arm" in rec.coords else []
    for var, name, what in (("lit", "lights", "an arm light is lit"),
                            ("touching", "touches", "the rat touches an arm's end wall")):  # fmt: skip
        if var not in rec or rec[var].dims != ("time", "arm"):
            continue
        rows = sorted(
            (time[a] - dt, time[b], arm)
            for j, arm in enumerate(arms)
            for a, b in _segments(rec[var].values[:, j])
        )
        if not rows:
            continue
        table = TimeIntervals(name=name, description=f"intervals in which {what} (per arm)")
        table.add_column(name="arm", description="the arm (east, north, west, south)")
        for start, stop, arm in rows:
            table.add_row(start_time=float(start), stop_time=float(stop), arm=arm)
        nwb.add_time_intervals(table)
    events = []
    if "reward" in rec and rec["reward"].dims == ("time",):
        steps = np.flatnonzero(rec["reward"].values > 0)
        touched = rec["touching"].values if "touching" in rec else None
        table = EventsTable(name="rewards", description="reward delivered by the task (at the "
                            "end of the step that delivered it)")  # fmt: skip
        table.add_column(name="amount", description="reward delivered")
        table.add_column(name="arm", description="the arm touched when it was delivered")
        for i in steps:
            arm = [a for j, a in enumerate(arms) if touched is not None and touched[i, j]]
            table.add_row(timestamp=float(time[i]), amount=float(rec["reward"].values[i]),
                          arm=arm[0] if arm else "none")  # fmt: skip
        events.append(table)
    if "centre_entered" in rec and rec["centre_entered"].dims == ("time",):
        table = EventsTable(name="centre_entries",
                            description="the rat entered the maze centre (end of the step)")  # fmt: skip
        for i in np.flatnonzero(rec["centre_entered"].values):
            table.add_row(timestamp=float(time[i]))
        events.append(table)
    for table in events:
        if len(table):
            nwb.add_events_table(table)


def _add_tables(nwb, rec, metrics):
    """What is not over time, one table per leading dim (``cell``: the final place map) and
    a one-row ``metrics`` table of a study run's scalar metrics, into ``analysis``."""
    from hdmf.common import DynamicTable, VectorData

    tables: dict[str, list] = {}
    for source in (rec, metrics):
        for name, da in source.data_vars.items() if source is not None else ():
            if "time" not in da.dims:
                tables.setdefault(da.dims[0] if da.ndim else "metrics", []).append((str(name), da))
    for table_name, columns in tables.items():
        cols = []
        for name, da in columns:
            values = np.asarray(da.values)[None] if da.ndim == 0 else np.asarray(da.values)
            unit, desc = task_variables().get(name, ("", name))
            unit, desc = da.attrs.get("units", unit), da.attrs.get("long_name", desc)
            labels = "; ".join(_axis_labels(da, axis) for axis in range(1, da.ndim))
            text = desc + (f" ({unit})" if unit else "") + (f"; {labels}" if labels else "")
            data = values.astype(np.uint8) if values.dtype == bool else values
            cols.append(VectorData(name=name, description=text, data=data))
        if table_name == "metrics":
            description = "the scalar metrics of this lesion-study run (one row)"
        else:
            description = f"one row per {table_name}: {_dim_labels(columns[0][1], table_name)}"
        nwb.add_analysis(DynamicTable(name=table_name, description=description, columns=cols))


def _json_attr(value):
    if isinstance(value, str) and value[:1] in "[{":
        try:
            return json.loads(value)
        except ValueError:
            return value
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, np.ndarray):
        return value.tolist()
    return value


# ------------------------------------------------------------------------------ writing
def plan_nwb(
    ds: xr.Dataset, out, *, stem: str = "recording", condition=None, seed=None
) -> list[tuple[dict, Path]]:
    """The runs of ``ds`` (see :func:`runs`) paired with the NWB file each goes to; checks
    everything and writes nothing. ``out`` ending in ``.nwb`` is one file (``ds`` must hold
    one run, or ``condition`` / ``seed`` must pick one); otherwise it is a folder that receives
    ``<stem>_<condition>_seed<seed>.nwb`` per run (see :func:`file_names`)."""
    run_list = runs(ds, condition=condition, seed=seed)
    out = Path(out)
    if out.suffix and out.suffix.lower() != ".nwb" and not out.is_dir():
        raise ExportError(
            f"{str(out)!r} has extension {out.suffix!r}; expected a .nwb file, or a "
            "folder (a new folder's name without an extension) for one file per run"
        )
    if out.suffix.lower() != ".nwb":
        plan = list(zip(run_list, [out / n for n in file_names(run_list, stem)], strict=True))
        check_paths(plan)
        return plan
    if len(run_list) != 1:
        raise ExportError(
            f"the recording holds {len(run_list)} runs ({_describe_runs(run_list)}); give a "
            "folder to receive one file per run, or pick one run by condition and seed"
        )
    return [(run_list[0], out)]


def write_nwb(run: dict, path, source_attrs: dict) -> Path:
    """Write one run (an entry of :func:`runs`) to the NWB file ``path``, atomically."""
    pynwb = _pynwb()
    nwb = nwb_file(run, source_attrs)
    with atomic_path(path) as tmp, warnings.catch_warnings():
        warnings.filterwarnings("ignore", "The file path provided", UserWarning)  # the .tmp name
        with pynwb.NWBHDF5IO(str(tmp), "w") as io:
            io.write(nwb)
    return Path(path)


def to_nwb(
    ds: xr.Dataset, out, *, stem: str = "recording", condition=None, seed=None
) -> list[Path]:
    """Write each run of ``ds`` (a neurorat recording Dataset, or a study made with
    ``record=True``) as an NWB file; return the paths written.

    ``out`` ending in ``.nwb`` is one file (``ds`` must hold one run, or ``condition`` /
    ``seed`` must pick one); otherwise it is a folder that receives
    ``<stem>_<condition>_seed<seed>.nwb`` per run. Everything is checked before anything is
    written (:func:`plan_nwb`); each file is written atomically. Raises :class:`ExportError`
    for a Dataset that is not a neurorat recording or a bad ``condition`` / ``seed``, and
    ImportError without ``pynwb``.
    """
    _pynwb()
    plan = plan_nwb(ds, out, stem=stem, condition=condition, seed=seed)
    return [write_nwb(run, path, ds.attrs) for run, path in plan]


def _describe_runs(run_list) -> str:
    dims = list(run_list[0]["labels"])
    return " x ".join(dims) if dims else "one run"


def export_nwb(recording: str | os.PathLike, out, **options) -> list[Path]:
    """Read a recording NetCDF (``recording.nc``, ``selection.nc``, ``study.nc`` with
    ``--record``) and write its runs as NWB files with :func:`to_nwb` (file stem: the
    NetCDF's); return the paths written."""
    from neurorat.recordings.netcdf import load

    path = Path(recording)
    if not path.is_file():
        raise FileNotFoundError(f"no recording file {str(path)!r}")
    try:
        ds = load(path)
    except Exception as error:
        raise ExportError(f"cannot read {path} as NetCDF: {error}") from None
    return to_nwb(ds, out, stem=options.pop("stem", path.stem), **options)
