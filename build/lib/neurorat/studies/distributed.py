"""A study's batches as Dask tasks on a ``distributed`` cluster (``study(..., scheduler=...)``,
``neurorat lesion --scheduler ADDRESS``); the user's guide is ``docs/scaling.md``.

Imported only when a scheduler is given (it needs the ``distributed`` extra). The data flow:

* the client (the process that calls :func:`neurorat.study`) plans the study and submits its
  batches, a few per worker thread at a time, each as one task (:func:`run_batch_task`);
* a task gets the plan's plain configuration (protocol name, physics, options, parameters, the
  study's lesions, lanes, ``record``) and its ``(lesion, seed)`` pairs; the worker rebuilds the
  protocol from it once per process (cached, so JAX compiles once per worker) and runs the batch
  with :func:`neurorat.studies.core.run_batch`, the function an in-process study calls;
* the task returns the batch Dataset and the client writes it atomically to
  ``OUT/batches/batch-NNNNN.nc``, as an in-process study does. The workers need no shared file
  system and never write into ``OUT``.

A task depends only on its arguments and writes nothing, so running it again gives the same
Dataset: a task whose worker dies is rescheduled by the Dask scheduler (up to
``distributed.scheduler.allowed-failures`` times), and one that raises is retried
:data:`RETRIES` times. Progress, interrupt checks and every file stay on the client; an
interrupted study cancels the batches in flight and resumes from the files like a local one.
"""

from __future__ import annotations

import collections
import json
import threading
import uuid

from neurorat.constants import DEFAULT_PHYSICS, PHYSICS
from neurorat.studies import core, store
from neurorat.studies.protocols import StudyError, make_protocol

CONNECT_TIMEOUT = 10.0
"""Seconds to wait for a scheduler address to answer before the study is refused."""
RETRIES = 2
"""Times a batch task that raised an error is retried (a lost worker is handled apart)."""
IN_FLIGHT_PER_THREAD = 2
"""Batches submitted ahead per worker thread: workers never wait for the next batch, and a huge
study is never submitted at once (its batches are planned lazily)."""
CACHED_PROTOCOLS = 4
"""Rebuilt protocols a worker process keeps (one per study configuration it has run)."""
EXAMPLE = "tcp://127.0.0.1:8786"

_protocols: collections.OrderedDict = collections.OrderedDict()
_lock = threading.Lock()


def _distributed():
    try:
        import distributed
    except ImportError:
        raise StudyError(
            "a study with a scheduler needs dask and distributed: "
            "pip install 'neurorat[distributed]'"
        ) from None
    return distributed


def connect(scheduler, timeout: float | None = None):
    """A ``distributed.Client`` for ``scheduler`` and whether the caller owns it (must close it).

    ``scheduler`` is a Dask scheduler address (``"tcp://127.0.0.1:8786"``; a bare
    ``host:port`` means TCP), a ``distributed.Client`` (used as it is) or a cluster object
    (``LocalCluster``, ``SLURMCluster``, ...). A malformed address, or one that does not answer
    within ``timeout`` seconds (default :data:`CONNECT_TIMEOUT`), raises :class:`StudyError`.
    """
    distributed = _distributed()
    if isinstance(scheduler, distributed.Client):
        return scheduler, False
    if isinstance(scheduler, distributed.deploy.Cluster):
        return distributed.Client(scheduler, set_as_default=False), True
    if not isinstance(scheduler, str) or not scheduler.strip():
        raise StudyError(
            f"scheduler must be a Dask scheduler address such as {EXAMPLE!r}, a "
            f"distributed.Client or a cluster object, got {scheduler!r}"
        )
    from distributed.comm.addressing import parse_address, parse_host_port

    address = scheduler.strip()
    try:
        scheme, location = parse_address(address)
        if scheme in ("tcp", "tls", "ws", "wss"):
            parse_host_port(location)
    except ValueError as error:
        raise StudyError(
            f"bad scheduler address {address!r}: {error} (expected e.g. {EXAMPLE!r})"
        ) from None
    timeout = CONNECT_TIMEOUT if timeout is None else timeout
    try:
        client = distributed.Client(address, timeout=timeout, set_as_default=False)
    except (OSError, ValueError, TypeError) as error:  # a timeout is an OSError
        raise StudyError(
            f"cannot reach the Dask scheduler at {address!r} within {timeout:g} s "
            f"({str(error).strip() or type(error).__name__}); is it running (dask scheduler)?"
        ) from None
    return client, True


def task_spec(plan: core.StudyPlan) -> dict:
    """The plain configuration a worker rebuilds the plan's protocol from (picklable)."""
    p = plan.protocol
    return {
        "protocol": p.name,
        "physics": p.physics if p.physics in PHYSICS else DEFAULT_PHYSICS,  # selection ignores it
        "options": dict(getattr(p, "options", {}) or {}),
        "parameters": p.parameters(),
        "lesions": list(plan.conditions.values()),
        "lanes": plan.lanes,
        "record": plan.record,
    }


def worker_protocol(spec: dict):
    """The protocol ``spec`` describes, built and prepared once per worker process."""
    key = json.dumps(
        [spec["protocol"], spec["physics"], spec["options"],
         [store.lesion_key(lesion) for lesion in spec["lesions"]]],
        sort_keys=True, default=str,
    )  # fmt: skip
    with _lock:
        protocol = _protocols.get(key)
        if protocol is None:
            _worker_cache()
            protocol = make_protocol(spec["protocol"], spec["physics"], spec["options"])
            built, sent = store._normal(protocol.parameters()), store._normal(spec["parameters"])
            if built != sent:
                raise StudyError(
                    f"this worker builds the {spec['protocol']} protocol with other parameters "
                    "than the client's (is another neurorat version installed on the worker?)"
                )
            protocol.prepare(spec["lesions"])
            _protocols[key] = protocol
            while len(_protocols) > CACHED_PROTOCOLS:
                _protocols.popitem(last=False)
        else:
            _protocols.move_to_end(key)
    return protocol


def _worker_cache() -> None:
    """On a worker whose environment names a cache folder (``NEURORAT_JAX_CACHE``), switch
    JAX's persistent cache on before the first compile (importing neurorat never does); an
    unusable folder only costs time."""
    from neurorat._jax_setup import CacheError, chosen, enable_compilation_cache

    if chosen():
        try:
            enable_compilation_cache()
        except CacheError:
            pass


def run_batch_task(spec: dict, pairs: list):
    """The Dask task: one batch of the study, on a worker; returns its batch Dataset."""
    return core.run_batch(worker_protocol(spec), pairs, spec["lanes"], record=spec["record"])


def run_batches(plan: core.StudyPlan, client):
    """Run the batches of ``plan`` left to do as tasks on ``client``'s cluster; yield
    ``(pairs, batch Dataset)`` as each finishes (in any order). Closing the generator cancels
    the batches still in flight."""
    distributed = _distributed()
    spec = task_spec(plan)
    session = uuid.uuid4().hex[:8]
    todo = enumerate(plan.batches())
    pending = {}
    finished = distributed.as_completed(loop=client.loop)

    def top_up():
        window = max(2, IN_FLIGHT_PER_THREAD * sum(client.nthreads().values()))
        while len(pending) < window:
            b, pairs = next(todo, (None, None))
            if pairs is None:
                return
            future = client.submit(run_batch_task, spec, pairs, key=f"neurorat-batch-{session}-"
                                   f"{b:05d}", retries=RETRIES, pure=False)  # fmt: skip
            pending[future] = (b, pairs)
            finished.add(future)

    try:
        top_up()
        for future in finished:
            b, pairs = pending.pop(future)
            try:
                batch = future.result()
            except distributed.KilledWorker as error:
                raise StudyError(
                    f"batch {b} of the study killed every worker that ran it ({error}); "
                    "do the workers have enough memory for --batch-size runs?"
                ) from None
            top_up()
            yield pairs, batch
    finally:
        if pending:
            client.cancel(list(pending))
