"""``study``: lesion groups x animals as vmapped batches, resumable, with provenance.

See ``docs/lesions.md`` for the user's guide (grammar, CLI, folder layout, how to read the
results). The flow is :func:`plan_study` (validate everything, find the work left; nothing runs,
nothing is written) then :func:`run_study` (run the batches, write each as it finishes, assemble
``study.nc``); :func:`study` does both.
"""

from __future__ import annotations

import dataclasses
import itertools
import json
import math
import os
import shutil
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np
import xarray as xr

from neurorat._core.seeds import SeedError, check_seed, check_seeds, parse_seeds
from neurorat.environments.constants import DEFAULT_PHYSICS
from neurorat.lesion import Lesion, LesionError
from neurorat.recordings.netcdf import json_attr, provenance, save
from neurorat.runtime import interrupt as _interrupt
from neurorat.runtime.progress import NoProgressMeter, ProgressMeter, check_meter
from neurorat.studies import store
from neurorat.studies.protocols import StudyError, StudyProtocol, make_protocol

DEFAULT_SEEDS = 20
"""Seeds (animals per group) of a new study when none are given."""

MIN_LANES = 2
"""A batch has at least two lanes (XLA compiles a batch of one differently; see
:meth:`~neurorat.experiments.plus_maze.experiment.PlusMazeExperiment.run_pairs`)."""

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
    if not spec.strip():  # an empty spec is no lesion (docs/lesions.md): the sham group
        return str(Lesion()), spec
    name, sep, rest = spec.partition(":")
    if sep and "@" not in name:
        if not name.strip() or not rest.strip():
            raise StudyError(f"condition {spec!r}: expected 'name:spec' with both parts")
        return name.strip(), rest.strip()
    return spec.strip(), spec


def condition_from_settings(settings: Mapping) -> Lesion:
    """A condition given as parameter settings (``{"hippocampus.place_width": 0.25}``) as the
    :class:`Lesion` of its ``path=value`` terms (``"hippocampus.place_width=0.25"``)."""
    terms = []
    for path, value in settings.items():
        if isinstance(value, bool) or not isinstance(value, int | float | np.integer | np.floating):
            raise LesionError(
                f"parameter {path!r} of a condition must be a number, got {value!r} (a study "
                "varies scalar parameters; set others for the whole study)"
            )
        terms.append(f"{path}={float(value)!r}")
    if not terms:
        raise LesionError("a condition given as parameter settings needs at least one")
    return Lesion.parse("+".join(terms))


def normalise_conditions(conditions) -> dict[str, Lesion]:
    """Group name -> parsed :class:`Lesion` from a mapping, a list of specs or one spec. A
    spec is a lesion string, which may set parameters (``"wide:hippocampus.place_width=0.25"``,
    ``"amygdala+motor.fap_duration=0.5"``), a :class:`Lesion`, or, in a mapping, a dict of
    parameter settings (``{"wide": {"hippocampus.place_width": 0.25}}``)."""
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
            out[name] = condition_from_settings(spec) if isinstance(spec, Mapping) else (
                Lesion.parse(spec))  # fmt: skip
        except LesionError as error:
            raise LesionError(f"condition {name!r}: {error}") from None
    return out


def normalise_seeds(seeds) -> Sequence[int]:
    """A count ``n`` -> ``range(n)``; text ``"20"``, ``"1000-1099"`` or ``"3,5,8"`` -> what
    :func:`neurorat._core.seeds.parse_seeds` makes of it; a ``range`` -> itself (bounds checked,
    never expanded, so a huge count costs nothing here); another sequence -> a list of its
    distinct ints. Every seed must lie in ``[0, MAX_SEED]`` (:func:`neurorat._core.seeds.check_seed`:
    a larger seed would wrap to the same animal as a smaller one)."""
    if isinstance(seeds, bool | np.bool_):
        raise StudyError(f"seeds must be a count or a list of integers, got {seeds!r}")
    if isinstance(seeds, str):
        try:
            return parse_seeds(seeds)
        except SeedError as error:
            raise StudyError(str(error)) from None
    if isinstance(seeds, int | np.integer):
        seeds = range(max(int(seeds), 0))
    elif not isinstance(seeds, range):
        try:
            seeds = list(seeds)
        except TypeError:
            raise StudyError(
                f"seeds must be a count or a list of integers, got {seeds!r}"
            ) from None
    if len(seeds) == 0:
        raise StudyError("a study needs at least one seed (animal per group), got none")
    try:
        if isinstance(seeds, range):
            check_seed(seeds[0], "the first seed")
            check_seed(seeds[-1], "the last seed")
            return seeds
        return check_seeds(seeds)
    except SeedError as error:
        raise StudyError(str(error)) from None


@dataclasses.dataclass
class StudyPlan:
    """A validated study and the work left to do (see :func:`plan_study`).

    The runs are the distinct ``lesions`` x ``seeds``; nothing is built per run until its batch
    comes (:meth:`batches`), so planning a huge study costs nothing and can be refused by
    :meth:`check_resources` before any work.
    """

    protocol: StudyProtocol
    conditions: dict[str, Lesion]
    seeds: Sequence[int]
    batch_size: int
    record: bool
    out: Path | None
    lesions: list[Lesion]
    done: frozenset
    n_done: int
    control: str
    control_is_sham: bool
    manifest: dict

    @property
    def n_runs(self) -> int:
        """Distinct (lesion, seed) runs the study needs (done or not)."""
        return len(self.lesions) * len(self.seeds)

    @property
    def n_cells(self) -> int:
        """Condition x seed cells of the assembled study (conditions may share runs)."""
        return len(self.conditions) * len(self.seeds)

    @property
    def n_todo(self) -> int:
        """Runs left to simulate."""
        return self.n_runs - self.n_done

    def pairs(self):
        """The ``(lesion, seed)`` runs left to do, in order, generated one by one."""
        for lesion in self.lesions:
            key = store.lesion_key(lesion)
            for seed in self.seeds:
                if (key, seed) not in self.done:
                    yield lesion, seed

    def batches(self):
        """The runs left, as lists of at most ``batch_size`` pairs, generated batch by batch."""
        pairs = self.pairs()
        while batch := list(itertools.islice(pairs, self.batch_size)):
            yield batch

    @property
    def lanes(self) -> int:
        """Runs per vmapped batch (padded with copies up to at least two)."""
        return max(MIN_LANES, min(self.batch_size, max(1, self.n_todo)))

    @property
    def n_batches(self) -> int:
        """Batches left to run."""
        return math.ceil(self.n_todo / self.batch_size)

    @property
    def steps_left(self) -> int:
        """Rat-steps (runs x steps per run) left to simulate, padding included."""
        return self.n_batches * self.lanes * self.protocol.steps_per_run

    def estimate_seconds(self) -> float:
        """Rough wall time of the work left, from measured rates (:data:`RATES`)."""
        if not self.n_todo:
            return 0.0
        key = (self.protocol.name, self.protocol.physics)
        rate = RATES.get(key, 1000.0) / self.protocol.cost_factor
        return COMPILE_SECONDS.get(key, 0.0) + self.steps_left / rate

    @property
    def run_bytes(self) -> int:
        """Bytes one run takes in a batch file, in study.nc and in memory (its recording too)."""
        p = self.protocol
        return p.run_bytes + (p.steps_per_run * p.recording_bytes_per_step if self.record else 0)

    def estimate_disk(self) -> int:
        """Bytes the study will add to ``out``: the batches left and the assembled study.nc."""
        if self.out is None:
            return 0
        return (self.n_todo + self.n_cells) * self.run_bytes

    def estimate_memory(self) -> int:
        """Bytes held at once at the peak: one batch in flight, then, while assembling, every
        finished run (read back from the batches) and the assembled study."""
        batch = self.lanes * self.protocol.lane_bytes(self.record)
        return batch + (self.n_runs + self.n_cells) * self.run_bytes

    def resource_problems(self, extra_memory: int = 0, extra_what: str = "") -> list[str]:
        """What the study needs beyond the available memory or the free disk, one phrase each
        (none: it fits). ``extra_memory``: bytes the caller holds on top, for ``extra_what``."""
        problems = []
        memory, available = self.estimate_memory() + extra_memory, available_memory()
        if available is not None and memory > available:
            part = f", {_size(extra_memory)} of it for {extra_what}" if extra_what else ""
            problems.append(
                f"about {_size(memory)} of memory{part} (available: {_size(available)})"
            )
        disk = self.estimate_disk()
        free = free_disk(self.out) if self.out is not None else None
        if free is not None and disk > free:
            problems.append(f"about {_size(disk)} of disk in {self.out} (free: {_size(free)})")
        return problems

    def refusal(self, problems) -> str:
        """The one-line message refusing this study for ``problems``."""
        return (
            f"refusing the study: {len(self.conditions)} conditions x {len(self.seeds):,} seeds "
            f"({self.n_todo:,} runs to do) need " + "; and ".join(problems) + ". Use fewer seeds "
            "or conditions" + (", or do not record the runs" if self.record else "")
        )

    def check_resources(self, extra_memory: int = 0, extra_what: str = "") -> None:
        """Raise :class:`StudyError` when the study would not fit in memory or on disk."""
        problems = self.resource_problems(extra_memory, extra_what)
        if problems:
            raise StudyError(self.refusal(problems))

    def describe(self) -> str:
        """A few lines of what will run, for printing before the study starts."""
        p = self.protocol
        lines = [
            f"{p.name} study on {p.physics} physics: {len(self.conditions)} conditions x "
            f"{len(self.seeds):,} seeds = {self.n_cells:,} runs of "
            f"{p.steps_per_run} steps ({p.duration:g} s simulated each)"
            + (f", {self.n_runs:,} distinct" if self.n_runs < self.n_cells else ""),
            "conditions: " + ", ".join(
                f"{name} = {lesion}" if name != str(lesion) else name
                for name, lesion in self.conditions.items()
            ),
            f"seeds: {_seed_text(self.seeds)}",
        ]  # fmt: skip
        if self.n_done:
            lines.append(f"resuming {self.out}: {self.n_done:,} runs already done")
        if self.n_todo:
            lines.append(
                f"to run: {self.n_todo:,} runs in {self.n_batches:,} batches of {self.lanes} "
                f"(vmapped), {self.steps_left:,} rat-steps, about "
                f"{_duration(self.estimate_seconds())} on a 2-core CPU"
            )
        else:
            lines.append("nothing to run: every run is done; assembling the result")
        needs = f"needs about {_size(self.estimate_memory())} of memory"
        if self.out is not None:
            needs += f" and {_size(self.estimate_disk())} of disk"
        if self.record:
            needs += f" (recording every run: about {_size(self.run_bytes)} each)"
        lines.append(needs)
        if not self.control_is_sham:
            lines.append(
                f"no sham condition: the first condition, {self.control!r}, is the control"
            )
        return "\n".join(lines)


def _seed_text(seeds) -> str:
    if isinstance(seeds, range) and seeds.step == 1:
        return f"{seeds.start}..{seeds.stop - 1}"
    shown = [str(s) for s in itertools.islice(seeds, 8)]
    return ", ".join(shown) + (f", ... ({len(seeds):,} in all)" if len(seeds) > 8 else "")


def _duration(seconds: float) -> str:
    if seconds < 90:
        return f"{seconds:.0f} s"
    if seconds < 5400:
        return f"{seconds / 60:.0f} min"
    return f"{seconds / 3600:,.1f} h"


def _size(n: float) -> str:
    for unit, scale in (("TB", 1e12), ("GB", 1e9), ("MB", 1e6)):
        if n >= scale:
            return f"{n / scale:,.1f} {unit}"
    return f"{n / 1e3:.0f} kB" if n >= 1e3 else f"{n:.0f} B"


def available_memory() -> int | None:
    """Bytes of memory available to a new allocation (``MemAvailable`` of ``/proc/meminfo``,
    else the free physical pages); None when neither can be read."""
    try:
        with open("/proc/meminfo") as handle:
            for line in handle:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    try:
        return os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    except (AttributeError, OSError, ValueError):
        return None


def free_disk(path) -> int | None:
    """Free bytes on the file system that holds ``path`` (or its nearest existing parent)."""
    path = Path(path).absolute()
    for folder in (path, *path.parents):
        if folder.exists():
            try:
                return shutil.disk_usage(folder).free
            except OSError:
                return None
    return None


def plan_study(
    protocol: str,
    conditions,
    seeds=None,
    physics: str = DEFAULT_PHYSICS,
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
    the batch size, and -- when ``out`` holds a study -- that it is the same study. ``seeds``
    None: the seeds of the study in ``out`` when it holds one, else :data:`DEFAULT_SEEDS`.
    Planning is lazy (no per-run object is made), so even a huge study is planned at once; see
    :meth:`StudyPlan.check_resources`.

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
    existing = None
    if out is not None:
        out = Path(out)
        if out.exists() and not out.is_dir():
            raise StudyError(f"--out {out} is a file, not a folder")
        store.check_outputs(out)
        existing = store.read_manifest(out) if out.is_dir() else None
    if seeds is None and existing is not None:
        seed_list = store.decode_seeds(existing.get("seeds"), out / store.MANIFEST)
    else:
        seed_list = normalise_seeds(DEFAULT_SEEDS if seeds is None else seeds)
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
            name: {
                "lesion": str(lesion),
                "key": store.lesion_key(lesion),
                "parameters": proto.settings(lesion),
            }
            for name, lesion in groups.items()
        },  # fmt: skip
        "seeds": store.encode_seeds(seed_list),
    }
    done = frozenset()
    if out is not None:
        manifest = store.merge_manifest(existing, manifest, out)
        if existing is not None:
            done = frozenset(store.done_keys(out))
    lesions = list({store.lesion_key(lesion): lesion for lesion in groups.values()}.values())
    keys = {store.lesion_key(lesion) for lesion in lesions}
    member = seed_list if isinstance(seed_list, range | store.SeedChain) else set(seed_list)
    n_done = sum(1 for key, seed in done if key in keys and seed in member)
    return StudyPlan(
        protocol=proto,
        conditions=groups,
        seeds=seed_list,
        batch_size=int(batch_size),
        record=bool(record),
        out=out,
        lesions=lesions,
        done=done,
        n_done=n_done,
        control=control,
        control_is_sham=bool(sham),
        manifest=manifest,
    )


def _run_batch(protocol: StudyProtocol, pairs, *, record: bool, meter) -> list[dict]:
    """Run one batch (the seam tests patch to simulate a crash)."""
    return protocol.run_batch(pairs, record=record, meter=meter)


def run_batch(protocol: StudyProtocol, pairs, lanes: int, *, record: bool,
              meter: ProgressMeter | None = None) -> xr.Dataset:  # fmt: skip
    """One batch of a study as its batch Dataset (what ``batches/batch-NNNNN.nc`` holds):
    ``pairs`` of ``(Lesion, seed)`` padded with copies of the last to ``lanes``, run as one
    vmapped program. In-process studies and every Dask worker
    (:mod:`neurorat.studies.distributed`) run a batch through this one function; it depends
    only on its arguments, so a batch run again (a retried task) gives the same Dataset."""
    padded = list(pairs) + [pairs[-1]] * (lanes - len(pairs))
    results = _run_batch(protocol, padded, record=record, meter=meter)[: len(pairs)]
    return store.batch_dataset(pairs, results, list(protocol.metric_docs))


def _local_batches(plan: StudyPlan, meter: ProgressMeter):
    """``(pairs, batch Dataset)`` of each batch left, run one after another in this process."""
    shows = not isinstance(meter, NoProgressMeter)
    inner = meter if shows and plan.protocol.physics == "brax" else None  # minutes per batch
    for pairs in plan.batches():
        _interrupt.check()
        yield pairs, run_batch(plan.protocol, pairs, plan.lanes, record=plan.record,
                               meter=inner)  # fmt: skip


def run_study(plan: StudyPlan, *, meter: ProgressMeter | None = None,
              scheduler=None) -> xr.Dataset:  # fmt: skip
    """Run the batches of ``plan``, writing each as it finishes (with ``plan.out``), and return
    (and write) the assembled study. See :func:`study`.

    Refuses (:class:`StudyError`, before any work) a study that would not fit in memory or on
    disk, and -- with ``scheduler`` -- a Dask scheduler that cannot be reached. Between batches
    it calls :func:`neurorat.runtime.interrupt.check`, so inside :func:`neurorat.runtime.interrupt.handling`
    one SIGINT or SIGTERM stops it at the next chunk of the batch in flight (finished batches
    stay on disk)
    even when the signal's exception was swallowed.

    ``scheduler``: run the batches as Dask tasks (a scheduler address such as
    ``"tcp://127.0.0.1:8786"``, a ``distributed.Client`` or a cluster object such as
    ``LocalCluster`` or dask-jobqueue's ``SLURMCluster``); this process still writes every
    batch file and ``study.nc``, so the result is the same, bit for bit, and resumes alike.
    See :mod:`neurorat.studies.distributed` and ``docs/scaling.md``."""
    plan.check_resources()
    client = owned = None
    if scheduler is not None:
        from neurorat.studies import distributed

        client, owned = distributed.connect(scheduler)
    try:
        with store.writing(plan.out):  # one writer per folder (a second is refused at once)
            return _run(plan, check_meter(meter), client)
    finally:
        if owned:
            client.close()


def _run(plan: StudyPlan, meter: ProgressMeter, client) -> xr.Dataset:
    """:func:`run_study` once checked: batches in this process, or on ``client``'s cluster."""
    proto = plan.protocol
    if plan.out is not None:
        store.ensure_folder(plan.out)
    proto.prepare(plan.conditions.values())
    memory = {}
    if plan.out is not None:
        store.remove_stale_temporaries(plan.out)
        store.write_manifest(plan.out, store.current_manifest(plan.out, plan.manifest))
    bar = meter.start(plan.n_todo, f"{proto.name} study", unit="run")
    if client is None:
        finished = _local_batches(plan, meter)
    else:
        from neurorat.studies import distributed

        finished = distributed.run_batches(plan, client)
    try:
        for b, (pairs, batch) in enumerate(finished):
            if plan.out is not None:
                store.write_batch(plan.out, batch)
            else:
                for i, (lesion, seed) in enumerate(pairs):
                    memory[(store.lesion_key(lesion), seed)] = (batch, i)
            bar.update(len(pairs), f"batch {b + 1}/{plan.n_batches}")
            _interrupt.check()
    finally:
        finished.close()  # a distributed run cancels the batches still in flight
        bar.close()
    runs = store.read_batches(plan.out) if plan.out is not None else memory
    ds = assemble(plan, runs)
    _interrupt.check()
    if plan.out is not None:
        save(ds, store.result_path(plan.out))
    return ds


def assemble(plan: StudyPlan, runs: dict) -> xr.Dataset:
    """The study Dataset (dims ``condition``, ``seed``) from finished runs
    ``(lesion_key, seed) -> (batch Dataset, index)``."""
    names = list(plan.conditions)
    keys = [store.lesion_key(lesion) for lesion in plan.conditions.values()]
    datasets, offsets, total = [], {}, 0
    index = np.empty((len(keys), len(plan.seeds)), np.int64)  # cell -> row of all batches' runs
    for c, (key, lesion) in enumerate(zip(keys, plan.conditions.values(), strict=True)):
        for s, seed in enumerate(plan.seeds):
            found = runs.get((key, seed))
            if found is None:
                raise StudyError(f"run {lesion} / seed {seed} is missing from the study")
            ds, i = found
            if id(ds) not in offsets:
                offsets[id(ds)] = total
                datasets.append(ds)
                total += ds.sizes["run"]
            index[c, s] = offsets[id(ds)] + i
    first_ds = datasets[0]
    data = {}
    rec_names = [v for v in first_ds.data_vars if str(v).startswith("rec_")]
    for var in first_ds.data_vars:
        if var in rec_names:
            continue
        values = np.concatenate([ds[var].values for ds in datasets])[index]
        dims = ("condition", "seed", *first_ds[var].dims[1:])
        data[var] = xr.DataArray(values, dims=dims)
        doc = plan.protocol.metric_docs.get(str(var))
        if doc is not None:
            data[var].attrs["long_name"] = doc[0]
            if doc[1]:
                data[var].attrs["units"] = doc[1]
    seeds = np.fromiter(plan.seeds, np.int64, count=len(plan.seeds))
    coords = {
        "condition": names,
        "seed": seeds,
        "lesion": ("condition", [str(lesion) for lesion in plan.conditions.values()]),
    }
    for dim, labels in plan.protocol.coords.items():
        if dim in first_ds.dims:
            coords[dim] = labels
    ds = xr.Dataset(data, coords=coords)
    if rec_names:

        def recording(key, seed):
            batch, i = runs[(key, seed)]
            return batch[rec_names].isel(run=i, drop=True)

        recordings = xr.concat(
            [
                xr.concat([recording(key, seed) for seed in plan.seeds], dim="seed",
                          coords="minimal", compat="override")
                for key in keys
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
        "parameters": json_attr(
            {n: p.parameter_values(lesion) for n, lesion in plan.conditions.items()}
        ),
        "seeds": json_attr(seeds.tolist()),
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
    seeds=None,
    physics: str = DEFAULT_PHYSICS,
    *,
    out=None,
    batch_size: int = 16,
    meter: ProgressMeter | None = None,
    record: bool = False,
    protocol_options=None,
    scheduler=None,
) -> xr.Dataset:
    """Run a lesion study: every condition x seed, as vmapped batches, one compile.

    Parameters
    ----------
    protocol : ``"plus_maze"`` (or ``"plus-maze"``), the closed-loop replication, or
        ``"selection"``, the five-phase basal ganglia experiment.
    conditions : a mapping group name -> lesion (a :class:`~neurorat.Lesion` or its string form;
        ``"sham"`` / ``"intact"`` is no lesion), or a list of lesion strings, each named by
        itself or written ``"name:spec"`` (``"no-amy:amygdala"``). Grammar: ``docs/lesions.md``.
        A condition may set parameters, alone or with lesion terms: ``"path=value"`` terms
        (``"wide:hippocampus.place_width=0.25+amygdala"``), or in a mapping a dict of settings
        (``{"wide": {"hippocampus.place_width": 0.25}}``). Every condition runs in the same
        vmapped program (one compile), so a static parameter (``brain.*``,
        ``hippocampus.capacity``: it changes array shapes) is refused; run one study per value.
    seeds : a count ``n`` (seeds ``0 .. n-1``), a ``range``, a sequence of distinct ints, or
        the same as text: ``"20"``, ``"1000-1099"`` (both ends included), ``"3,5,8"``; every
        seed in ``[0, 2**32 - 1]``. The same seeds (animals: start orientation, reward mapping,
        noise) in every group. ``None``: the seeds of the study in ``out`` when resuming one,
        else 20.
    physics : ``"kinematic"`` (fast, the default) or ``"brax"`` (about 100x slower) for the plus
        maze; ignored by ``selection`` (recorded as ``"none"``).
    out : a folder to make the study resumable (see below); ``None`` keeps it in memory.
    batch_size : runs per vmapped batch (memory grows linearly with it; 16 kinematic plus-maze
        runs take about 60 MB without ``record``).
    meter : a progress meter over runs (:class:`~neurorat.runtime.TqdmProgressMeter`: a bar;
        default none).
    record : also return every run's recording, variables ``rec_<name>`` over (``condition``,
        ``seed``, ``time``, ...). A full plus-maze recording is about 11 MB per run (10,250
        control steps), so 6 conditions x 20 seeds hold about 1.3 GB in memory and on disk.
    protocol_options : the protocol's parameters: for ``plus_maze`` the
        :class:`~neurorat.experiments.plus_maze.experiment.PlusMazeProtocol` fields (``pretraining``,
        ``training``, ``recall`` in control steps, ``pretraining_rewards``); for ``selection``
        ``variant``, ``n_channels``, ``dopamine``, ``dt``, ``phase_duration``.
    scheduler : run the batches as tasks on a Dask ``distributed`` cluster, one vmapped batch
        per task (needs the ``distributed`` extra: ``pip install 'neurorat[distributed]'``): a
        scheduler address (``"tcp://127.0.0.1:8786"``), a ``distributed.Client``, or a cluster
        object (``LocalCluster``, dask-jobqueue's ``SLURMCluster`` / ``PBSCluster``). This
        process plans the study, writes every batch file and assembles the result, so it equals
        the in-process study bit for bit and resumes the same way; a task whose worker dies is
        run again elsewhere. An address that does not answer within
        :data:`neurorat.studies.distributed.CONNECT_TIMEOUT` seconds is refused
        (:class:`StudyError`) before any work. See ``docs/scaling.md``.

    Returns
    -------
    xarray.Dataset with dims ``condition`` (the group names; coord ``lesion`` holds each group's
    lesion string) and ``seed``: one scalar variable per metric (``long_name`` and ``units``
    attrs), a few per-run arrays (``recall_order`` over ``visit``, ``arm_reward`` over ``arm``)
    and, with ``record``, the recordings. Attrs: ``study_protocol``, ``physics``,
    ``protocol_parameters`` (JSON), ``conditions`` (JSON name -> lesion string),
    ``parameters`` (JSON name -> every parameter the condition's runs used), ``seeds``,
    ``control``, ``metrics``, ``key_metrics``, ``neurorat_version``, ``command_line``.

    Resuming
    --------
    With ``out``, ``out/manifest.json`` records the configuration, each finished batch is written
    atomically to ``out/batches/``, and ``out/study.nc`` is written at the end. Calling again with
    the same ``out`` runs only the condition/seed pairs not yet done. More seeds or more
    conditions may be added; a different protocol, protocol parameter, physics or ``record``
    setting, or an existing condition name bound to a different lesion, is refused with a
    :class:`StudyError` before anything runs. The manifest stores seed ranges compactly
    (``{"start": 0, "stop": 20}``).

    Everything is validated before any simulation starts (see :func:`plan_study`), and a study
    whose estimated memory or disk exceeds what is available is refused with the estimates
    (:meth:`StudyPlan.check_resources`). Inside :func:`neurorat.runtime.interrupt.handling` a SIGINT
    or SIGTERM stops the study at the next chunk of the batch in flight; the finished batches are
    kept.
    """
    plan = plan_study(
        protocol, conditions, seeds, physics, out=out, batch_size=batch_size, record=record,
        protocol_options=protocol_options,
    )  # fmt: skip
    return run_study(plan, meter=meter, scheduler=scheduler)


def load_study(path) -> xr.Dataset:
    """Read a ``study.nc`` (or the folder holding it); JSON attrs stay strings (``json.loads``)."""
    from neurorat.recordings.netcdf import load

    path = Path(path)
    if path.is_dir():
        path = store.result_path(path)
    return load(path)


def study_attr(ds: xr.Dataset, name: str):
    """A JSON attr of a study Dataset, decoded (``conditions``, ``seeds``, ...)."""
    return json.loads(ds.attrs[name])
