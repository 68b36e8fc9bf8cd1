"""``study``: lesion groups x animals as vmapped batches, resumable, with provenance.

See ``docs/lesions.md`` for the user's guide (grammar, CLI, folder layout, how to read the
results). The flow is :func:`plan_study` (validate everything, find the work left; nothing runs,
nothing is written) then :func:`run_study` (run the batches, write each as it finishes, assemble
``study.nc``); :func:`study` does both.
"""

from __future__ import annotations

import dataclasses
import json
import math
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np
import xarray as xr

from neurorat.lesion import Lesion, LesionError
from neurorat.recording import json_attr, provenance, save
from neurorat.studies import store
from neurorat.studies.protocols import StudyError, StudyProtocol, make_protocol

MIN_LANES = 2
"""A batch has at least two lanes (XLA compiles a batch of one differently; see
:meth:`~neurorat.experiments.plus_maze.PlusMazeExperiment.run_pairs`)."""

RATES = {
    # rat-steps (one run advanced by one control step) per second in vmapped batches of 16 after
    # the compile, on the 2-core development CPU (benchmarks/bench_study.py, kinematic);
    # used only for the printed estimate.
    ("plus_maze", "kinematic"): 22000.0,
    ("plus_maze", "brax"): 130.0,  # 16 lanes x 200 steps: 24 s after a ~90 s compile
    # circuit steps per second of the vmapped selection experiment
    ("selection", "none"): 2.0e6,
}
COMPILE_SECONDS = {
    ("plus_maze", "kinematic"): 30.0,
    ("plus_maze", "brax"): 90.0,
    ("selection", "none"): 2.0,
}


def split_condition(spec) -> tuple[str, object]:
    """``"name:spec"`` -> ``(name, spec)``; a plain spec (or a :class:`Lesion`) names itself.

    A ``':'`` before any ``'@'`` separates a group name from the spec (``"no-amy:amygdala"``);
    the colon of a time window (``"stn@1:2"``) does not.
    """
    if isinstance(spec, Lesion):
        return str(spec), spec
    if not isinstance(spec, str):
        raise StudyError(f"a condition is a lesion string or a Lesion, got {type(spec).__name__}")
    name, sep, rest = spec.partition(":")
    if sep and "@" not in name:
        if not name.strip() or not rest.strip():
            raise StudyError(f"condition {spec!r}: expected 'name:spec' with both parts")
        return name.strip(), rest.strip()
    return spec.strip(), spec


def normalise_conditions(conditions) -> dict[str, Lesion]:
    """Group name -> parsed :class:`Lesion` from a mapping, a list of specs or one spec."""
    if isinstance(conditions, str | Lesion):
        conditions = [conditions]
    if isinstance(conditions, Mapping):
        items = [(str(k).strip(), v) for k, v in conditions.items()]
    elif isinstance(conditions, Sequence):
        items = [split_condition(c) for c in conditions]
    else:
        raise StudyError(
            "conditions must map group names to lesions, or be a list of lesion specs, got "
            f"{type(conditions).__name__}"
        )
    if not items:
        raise StudyError("a study needs at least one condition (e.g. ['sham', 'stn'])")
    out = {}
    for name, spec in items:
        if not name:
            raise StudyError(f"condition {spec!r} has an empty name")
        if name in out:
            raise StudyError(f"condition name {name!r} is given twice")
        try:
            out[name] = Lesion.parse(spec)
        except LesionError as error:
            raise LesionError(f"condition {name!r}: {error}") from None
    return out


def normalise_seeds(seeds) -> list[int]:
    """A count ``n`` -> ``[0, ..., n - 1]``; a sequence -> its (distinct, non-negative) ints."""
    if isinstance(seeds, bool | np.bool_):
        raise StudyError(f"seeds must be a count or a list of integers, got {seeds!r}")
    if isinstance(seeds, int | np.integer):
        if seeds < 1:
            raise StudyError(f"a study needs at least one seed (animal per group), got {seeds}")
        return list(range(int(seeds)))
    try:
        values = list(seeds)
    except TypeError:
        raise StudyError(f"seeds must be a count or a list of integers, got {seeds!r}") from None
    if not values:
        raise StudyError("a study needs at least one seed (animal per group), got an empty list")
    out = []
    for s in values:
        if isinstance(s, bool | np.bool_) or not isinstance(s, int | np.integer) or s < 0:
            raise StudyError(f"seeds must be non-negative integers, got {s!r}")
        if int(s) in out:
            raise StudyError(f"seed {int(s)} is given twice")
        out.append(int(s))
    return out


@dataclasses.dataclass
class StudyPlan:
    """A validated study and the work left to do (see :func:`plan_study`)."""

    protocol: StudyProtocol
    conditions: dict[str, Lesion]
    seeds: list[int]
    batch_size: int
    record: bool
    out: Path | None
    todo: list[tuple[Lesion, int]]
    n_done: int
    control: str
    control_is_sham: bool
    manifest: dict

    @property
    def n_runs(self) -> int:
        """Distinct (lesion, seed) runs the study needs (done or not)."""
        return self.n_done + len(self.todo)

    @property
    def lanes(self) -> int:
        """Runs per vmapped batch (padded with copies up to at least two)."""
        return max(MIN_LANES, min(self.batch_size, max(1, len(self.todo))))

    @property
    def n_batches(self) -> int:
        """Batches left to run."""
        return math.ceil(len(self.todo) / self.batch_size) if self.todo else 0

    @property
    def steps_left(self) -> int:
        """Rat-steps (runs x steps per run) left to simulate, padding included."""
        return self.n_batches * self.lanes * self.protocol.steps_per_run

    def estimate_seconds(self) -> float:
        """Rough wall time of the work left, from measured rates (:data:`RATES`)."""
        if not self.todo:
            return 0.0
        key = (self.protocol.name, self.protocol.physics)
        return COMPILE_SECONDS.get(key, 0.0) + self.steps_left / RATES.get(key, 1000.0)

    def describe(self) -> str:
        """A few lines of what will run, for printing before the study starts."""
        p = self.protocol
        lines = [
            f"{p.name} study on {p.physics} physics: {len(self.conditions)} conditions x "
            f"{len(self.seeds)} seeds = {len(self.conditions) * len(self.seeds)} runs of "
            f"{p.steps_per_run} steps ({p.duration:g} s simulated each)"
            + (f", {self.n_runs} distinct" if self.n_runs < len(self.conditions) * len(self.seeds)
               else ""),
            "conditions: " + ", ".join(
                f"{name} = {lesion}" if name != str(lesion) else name
                for name, lesion in self.conditions.items()
            ),
        ]  # fmt: skip
        if self.n_done:
            lines.append(f"resuming {self.out}: {self.n_done} runs already done")
        if self.todo:
            lines.append(
                f"to run: {len(self.todo)} runs in {self.n_batches} batches of {self.lanes} "
                f"(vmapped), {self.steps_left:,} rat-steps, about "
                f"{_duration(self.estimate_seconds())} on a 2-core CPU"
            )
        else:
            lines.append("nothing to run: every run is done; assembling the result")
        if self.record:
            size = self.n_runs * p.steps_per_run * p.recording_bytes_per_step / 1e6
            lines.append(f"recording every run: about {size:,.0f} MB in memory and in study.nc")
        if not self.control_is_sham:
            lines.append(
                f"no sham condition: the first condition, {self.control!r}, is the control"
            )
        return "\n".join(lines)


def _duration(seconds: float) -> str:
    if seconds < 90:
        return f"{seconds:.0f} s"
    if seconds < 5400:
        return f"{seconds / 60:.0f} min"
    return f"{seconds / 3600:.1f} h"


def plan_study(
    protocol: str,
    conditions,
    seeds,
    physics: str = "kinematic",
    *,
    out=None,
    batch_size: int = 16,
    record: bool = False,
    protocol_options=None,
) -> StudyPlan:
    """Validate a study and find the work left; nothing is simulated and nothing is written.

    Every check :func:`study` makes happens here: the protocol and physics names, the protocol
    options, each condition's lesion against the protocol's circuit (the nearest valid name is
    suggested) and against its duration (a window after the end would never act), the seeds,
    the batch size, and -- when ``out`` holds a study -- that it is the same study.

    Raises
    ------
    neurorat.LesionError
        A condition's lesion is malformed or names nothing in the circuit.
    neurorat.studies.StudyError
        Anything else is wrong (both are ``ValueError``).
    """
    if isinstance(batch_size, bool) or not isinstance(batch_size, int | np.integer):
        raise StudyError(f"batch_size must be a positive integer, got {batch_size!r}")
    if batch_size < 1:
        raise StudyError(f"batch_size must be at least 1, got {batch_size}")
    groups = normalise_conditions(conditions)
    seed_list = normalise_seeds(seeds)
    proto = make_protocol(protocol, physics, protocol_options)
    for name, lesion in groups.items():
        try:
            proto.validate_lesion(lesion)
        except LesionError as error:
            raise LesionError(f"condition {name!r}: {error}") from None
    sham = [name for name, lesion in groups.items() if lesion.is_sham]
    control = sham[0] if sham else next(iter(groups))
    manifest = {
        "format": store.FORMAT,
        "protocol": proto.name,
        "physics": proto.physics,
        "parameters": proto.parameters(),
        "record": bool(record),
        "conditions": {
            name: {"lesion": str(lesion), "key": store.lesion_key(lesion)}
            for name, lesion in groups.items()
        },
        "seeds": seed_list,
    }
    done = set()
    if out is not None:
        out = Path(out)
        if out.exists() and not out.is_dir():
            raise StudyError(f"--out {out} is a file, not a folder")
        existing = store.read_manifest(out) if out.is_dir() else None
        manifest = store.merge_manifest(existing, manifest, out)
        if existing is not None:
            done = store.done_keys(out)
    todo, seen, n_done = [], set(), 0
    for lesion in groups.values():
        for seed in seed_list:
            key = (store.lesion_key(lesion), seed)
            if key in seen:
                continue
            seen.add(key)
            if key in done:
                n_done += 1
            else:
                todo.append((lesion, seed))
    return StudyPlan(
        protocol=proto,
        conditions=groups,
        seeds=seed_list,
        batch_size=int(batch_size),
        record=bool(record),
        out=out,
        todo=todo,
        n_done=n_done,
        control=control,
        control_is_sham=bool(sham),
        manifest=manifest,
    )


def _run_batch(protocol: StudyProtocol, pairs, *, record: bool, progress: bool) -> list[dict]:
    """Run one batch (the seam tests patch to simulate a crash)."""
    return protocol.run_batch(pairs, record=record, progress=progress)


def run_study(plan: StudyPlan, *, progress: bool = True) -> xr.Dataset:
    """Run the batches of ``plan``, writing each as it finishes (with ``plan.out``), and return
    (and write) the assembled study. See :func:`study`."""
    proto = plan.protocol
    proto.prepare(plan.conditions.values())
    metric_names = list(proto.metric_docs)
    memory = {}
    if plan.out is not None:
        store.ensure_folder(plan.out)
        store.remove_stale_temporaries(plan.out)
        store.write_manifest(plan.out, plan.manifest)
    bar = None
    if progress and plan.todo:
        from tqdm.auto import tqdm

        bar = tqdm(total=len(plan.todo), desc=f"{proto.name} study", unit="run")
    lanes = plan.lanes
    inner = progress and proto.physics == "brax"  # batches are minutes long: show their steps
    try:
        for b in range(plan.n_batches):
            pairs = plan.todo[b * plan.batch_size : (b + 1) * plan.batch_size]
            padded = pairs + [pairs[-1]] * (lanes - len(pairs))
            results = _run_batch(proto, padded, record=plan.record, progress=inner)[: len(pairs)]
            batch = store.batch_dataset(pairs, results, metric_names)
            if plan.out is not None:
                store.write_batch(plan.out, batch)
            else:
                for i, (lesion, seed) in enumerate(pairs):
                    memory[(store.lesion_key(lesion), seed)] = (batch, i)
            if bar is not None:
                bar.set_postfix_str(f"batch {b + 1}/{plan.n_batches}")
                bar.update(len(pairs))
    finally:
        if bar is not None:
            bar.close()
    runs = store.read_batches(plan.out) if plan.out is not None else memory
    ds = assemble(plan, runs)
    if plan.out is not None:
        save(ds, store.result_path(plan.out))
    return ds


def assemble(plan: StudyPlan, runs: dict) -> xr.Dataset:
    """The study Dataset (dims ``condition``, ``seed``) from finished runs
    ``(lesion_key, seed) -> (batch Dataset, index)``."""
    names = list(plan.conditions)
    cells = []
    for lesion in plan.conditions.values():
        row = []
        for seed in plan.seeds:
            key = (store.lesion_key(lesion), seed)
            if key not in runs:
                raise StudyError(f"run {lesion} / seed {seed} is missing from the study")
            row.append(runs[key])
        cells.append(row)
    first_ds = cells[0][0][0]
    data = {}
    rec_names = [v for v in first_ds.data_vars if str(v).startswith("rec_")]
    for var in first_ds.data_vars:
        if var in rec_names:
            continue
        values = np.stack([np.stack([ds[var].values[i] for ds, i in row]) for row in cells])
        dims = ("condition", "seed", *first_ds[var].dims[1:])
        data[var] = xr.DataArray(values, dims=dims)
        doc = plan.protocol.metric_docs.get(str(var))
        if doc is not None:
            data[var].attrs["long_name"] = doc[0]
            if doc[1]:
                data[var].attrs["units"] = doc[1]
    coords = {
        "condition": names,
        "seed": np.asarray(plan.seeds, np.int64),
        "lesion": ("condition", [str(lesion) for lesion in plan.conditions.values()]),
    }
    for dim, labels in plan.protocol.coords.items():
        if dim in first_ds.dims:
            coords[dim] = labels
    ds = xr.Dataset(data, coords=coords)
    if rec_names:
        recordings = xr.concat(
            [
                xr.concat(
                    [b[rec_names].isel(run=i, drop=True) for b, i in row],
                    dim="seed", coords="minimal", compat="override",
                )
                for row in cells
            ],
            dim="condition", coords="minimal", compat="override",
        )  # fmt: skip
        recordings = recordings.drop_vars(
            [c for c in ("lesion_key", "lesion", "seed") if c in recordings.coords]
        )
        ds = xr.merge([ds, recordings], combine_attrs="override")
    p = plan.protocol
    ds.attrs = {
        "title": f"neurorat {p.name} lesion study",
        "study_protocol": p.name,
        "physics": p.physics,
        "protocol_parameters": json_attr(p.parameters()),
        "conditions": json_attr({n: str(lesion) for n, lesion in plan.conditions.items()}),
        "seeds": json_attr(plan.seeds),
        "control": plan.control,
        "control_is_sham": int(plan.control_is_sham),
        "batch_size": plan.batch_size,
        "steps_per_run": p.steps_per_run,
        "dt": p.dt,
        "record": int(plan.record),
        "metrics": json_attr([m for m in p.metric_docs if m in ds.data_vars]),
        "key_metrics": json_attr([m for m in p.key_metrics if m in ds.data_vars]),
        **provenance(),
    }
    return ds


def study(
    protocol: str,
    conditions,
    seeds,
    physics: str = "kinematic",
    *,
    out=None,
    batch_size: int = 16,
    progress: bool = True,
    record: bool = False,
    protocol_options=None,
) -> xr.Dataset:
    """Run a lesion study: every condition x seed, as vmapped batches, one compile.

    Parameters
    ----------
    protocol : ``"plus_maze"`` (or ``"plus-maze"``), the closed-loop replication, or
        ``"selection"``, the five-phase basal ganglia experiment.
    conditions : a mapping group name -> lesion (a :class:`~neurorat.Lesion` or its string form;
        ``"sham"`` / ``"intact"`` is no lesion), or a list of lesion strings, each named by
        itself or written ``"name:spec"`` (``"no-amy:amygdala"``). Grammar: ``docs/lesions.md``.
    seeds : a count ``n`` (seeds ``0 .. n-1``) or a sequence of distinct non-negative ints; the
        same seeds (animals: start orientation, reward mapping, noise) in every group.
    physics : ``"kinematic"`` (fast, the default) or ``"brax"`` (about 100x slower) for the plus
        maze; ignored by ``selection`` (recorded as ``"none"``).
    out : a folder to make the study resumable (see below); ``None`` keeps it in memory.
    batch_size : runs per vmapped batch (memory grows linearly with it; 16 kinematic plus-maze
        runs take about 30 MB without ``record``).
    progress : show a progress bar over runs.
    record : also return every run's recording, variables ``rec_<name>`` over (``condition``,
        ``seed``, ``time``, ...). A full plus-maze recording is about 11 MB per run (10,250
        control steps), so 6 conditions x 20 seeds hold about 1.3 GB in memory and on disk.
    protocol_options : the protocol's parameters: for ``plus_maze`` the
        :class:`~neurorat.experiments.plus_maze.PlusMazeProtocol` fields (``pretraining``,
        ``training``, ``recall`` in control steps, ``pretraining_rewards``); for ``selection``
        ``variant``, ``n_channels``, ``dopamine``, ``dt``, ``phase_duration``.

    Returns
    -------
    xarray.Dataset with dims ``condition`` (the group names; coord ``lesion`` holds each group's
    lesion string) and ``seed``: one scalar variable per metric (``long_name`` and ``units``
    attrs), a few per-run arrays (``recall_order`` over ``visit``, ``arm_reward`` over ``arm``)
    and, with ``record``, the recordings. Attrs: ``study_protocol``, ``physics``,
    ``protocol_parameters`` (JSON), ``conditions`` (JSON name -> lesion string), ``seeds``,
    ``control``, ``metrics``, ``key_metrics``, ``neurorat_version``, ``command_line``.

    Resuming
    --------
    With ``out``, ``out/manifest.json`` records the configuration, each finished batch is written
    atomically to ``out/batches/``, and ``out/study.nc`` is written at the end. Calling again with
    the same ``out`` runs only the condition/seed pairs not yet done. More seeds or more
    conditions may be added; a different protocol, protocol parameter, physics or ``record``
    setting, or an existing condition name bound to a different lesion, is refused with a
    :class:`StudyError` before anything runs.

    Everything is validated before any simulation starts (see :func:`plan_study`).
    """
    plan = plan_study(
        protocol, conditions, seeds, physics, out=out, batch_size=batch_size, record=record,
        protocol_options=protocol_options,
    )  # fmt: skip
    return run_study(plan, progress=progress)


def load_study(path) -> xr.Dataset:
    """Read a ``study.nc`` (or the folder holding it); JSON attrs stay strings (``json.loads``)."""
    from neurorat.recording import load

    path = Path(path)
    if path.is_dir():
        path = store.result_path(path)
    return load(path)


def study_attr(ds: xr.Dataset, name: str):
    """A JSON attr of a study Dataset, decoded (``conditions``, ``seeds``, ...)."""
    return json.loads(ds.attrs[name])
