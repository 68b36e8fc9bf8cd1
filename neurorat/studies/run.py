"""``study`` and ``run_study``: lesion groups x animals as vmapped batches, resumable, with
provenance.

See ``docs/lesions.md`` for the user's guide (grammar, CLI, folder layout, how to read the
results). The flow is :func:`~neurorat.studies.plan.plan_study` (validate everything, find the
work left; nothing runs, nothing is written) then :func:`run_study` (run the batches, write each
as it finishes, assemble ``study.nc``); :func:`study` does both.
"""

from __future__ import annotations

import xarray as xr

from neurorat.environments.constants import DEFAULT_PHYSICS
from neurorat.recordings.netcdf import save
from neurorat.runtime import interrupt as _interrupt
from neurorat.runtime.progress import NoProgressMeter, ProgressMeter, check_meter
from neurorat.studies import batch as batches
from neurorat.studies import store
from neurorat.studies.plan import StudyPlan, plan_study
from neurorat.studies.results import assemble


def _local_batches(plan: StudyPlan, meter: ProgressMeter):
    """``(pairs, batch Dataset)`` of each batch left, run one after another in this process."""
    shows = not isinstance(meter, NoProgressMeter)
    inner = meter if shows and plan.protocol.physics == "brax" else None  # minutes per batch
    for pairs in plan.batches():
        _interrupt.check()
        yield pairs, batches.run_batch(plan.protocol, pairs, plan.lanes, record=plan.record,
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
    parameters=None,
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
    parameters : settings added to every condition, a mapping path -> number
        (``{"amygdala.learning_rate": 0.8}``) or a string of ``path=value`` terms (what
        ``neurorat lesion --params`` passes); the control is still the condition that sets
        nothing else (``"sham"``), and a condition that sets one of them too is refused.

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
        protocol_options=protocol_options, parameters=parameters,
    )  # fmt: skip
    return run_study(plan, meter=meter, scheduler=scheduler)
