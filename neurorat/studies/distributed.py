"""A study's batches as Dask tasks on a ``distributed`` cluster (``study(..., scheduler=...)``,
``neurorat lesion --scheduler ADDRESS``); the user's guide is ``docs/scaling.md``.

Imported only when a scheduler is given (it needs the ``distributed`` extra). The data flow:

* the client (the process that calls :func:`neurorat.study`) plans the study and submits its
  batches, a few per worker thread at a time, each as one task (:func:`run_batch_task`);
* a task gets the plan's plain configuration (protocol name, physics, options, parameters, the
  study's lesions, lanes, ``record``) and its ``(lesion, seed)`` pairs; the worker rebuilds the
  protocol from it once per process (cached, so JAX compiles once per worker) and runs the batch
  with :func:`neurorat.studies.batch.run_batch`, the function an in-process study calls;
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
from typing import TYPE_CHECKING

from neurorat.environments.constants import DEFAULT_PHYSICS, PHYSICS
from neurorat.errors import StudyError
from neurorat.studies import batch, store
from neurorat.studies.protocols import make_protocol

if TYPE_CHECKING:
    from neurorat.studies.plan import StudyPlan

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


SCHEMES = ("tcp", "ws", "wss")
"""Address schemes ``--scheduler`` takes; the others are refused with the reason (before any
client is made, so nothing is left to fail later)."""
OTHER_SCHEMES = {
    "http": "a web address (the scheduler's dashboard?); give the scheduler's own address, "
    "tcp://HOST:8786",
    "https": "a web address; give the scheduler's own address, tcp://HOST:8786",
    "inproc": "an address inside one process; pass that process's cluster or Client to "
    "neurorat.study(..., scheduler=...) instead",
    "ucx": "a UCX address, which needs ucx-py and a cluster set up for it; pass its Client to "
    "neurorat.study(..., scheduler=...) instead",
    "tls": "a TLS address, which needs the cluster's certificates; pass a Client made with "
    "them to neurorat.study(..., scheduler=...) instead",
}
WORKER_TIMEOUT = 60.0
"""Seconds to wait for a first worker to join a scheduler that has none (``--scheduler-timeout``)."""


def connect(scheduler, timeout: float | None = None, *, workers_timeout: float | None = None,
            notify=None, quiet: bool = False):  # fmt: skip
    """A ``distributed.Client`` for ``scheduler`` and whether the caller owns it (must close it).

    ``scheduler`` is a Dask scheduler address (``"tcp://127.0.0.1:8786"``; a bare
    ``host:port`` means TCP), a ``distributed.Client`` (used as it is) or a cluster object
    (``LocalCluster``, ``SLURMCluster``, ...). Refused with :class:`StudyError`, before any work:
    a malformed address or a scheme it cannot use (:data:`OTHER_SCHEMES`); an address that does
    not answer as a Dask scheduler within ``timeout`` seconds (default
    :data:`CONNECT_TIMEOUT`: nothing answers, or something else does, such as a web server;
    checked by a bounded handshake of Dask's own protocol before any client is made); and a
    scheduler that has no worker and gets none within ``workers_timeout`` seconds (default
    :data:`WORKER_TIMEOUT`; ``notify(text)`` is told that it waits). ``quiet``: Dask's client
    logs no errors (every failed reconnection to a lost scheduler comes with a traceback; the
    command line reports a lost scheduler in one line instead).
    """
    distributed = _distributed()
    if quiet:
        import logging

        for name in ("distributed.client", "distributed.comm", "distributed.core"):
            logging.getLogger(name).setLevel(logging.CRITICAL)
    workers_timeout = WORKER_TIMEOUT if workers_timeout is None else float(workers_timeout)
    if isinstance(scheduler, distributed.Client):
        _await_workers(scheduler, str(scheduler.scheduler.address), workers_timeout, notify)
        return scheduler, False
    if isinstance(scheduler, distributed.deploy.Cluster):
        client = distributed.Client(scheduler, set_as_default=False)
        _await_workers(client, str(scheduler.scheduler_address), workers_timeout, notify,
                       owned=True)  # fmt: skip
        return client, True
    if not isinstance(scheduler, str) or not scheduler.strip():
        raise StudyError(
            f"scheduler must be a Dask scheduler address such as {EXAMPLE!r}, a "
            f"distributed.Client or a cluster object, got {scheduler!r}"
        )
    from distributed.comm.addressing import parse_address, parse_host_port

    address = scheduler.strip()
    scheme = address.split("://", 1)[0].lower() if "://" in address else "tcp"
    if scheme in OTHER_SCHEMES:
        raise StudyError(f"scheduler address {address!r} is {OTHER_SCHEMES[scheme]}")
    try:
        scheme, location = parse_address(address)
        if scheme in ("tcp", "ws", "wss"):
            parse_host_port(location)
        if scheme not in SCHEMES:
            raise ValueError(f"unknown address scheme {scheme!r} (known: {', '.join(SCHEMES)})")
    except ValueError as error:
        raise StudyError(
            f"bad scheduler address {address!r}: {error} (expected e.g. {EXAMPLE!r})"
        ) from None
    timeout = CONNECT_TIMEOUT if timeout is None else timeout
    _probe(address, timeout)
    try:
        client = distributed.Client(address, timeout=timeout, set_as_default=False)
    except (OSError, ValueError, TypeError) as error:  # a timeout is an OSError
        raise StudyError(
            f"cannot reach the Dask scheduler at {address!r} within {timeout:g} s "
            f"({_one_line(error) or type(error).__name__}); is it running (dask scheduler)?"
        ) from None
    _await_workers(client, address, workers_timeout, notify, owned=True)
    return client, True


def _probe(address: str, timeout: float) -> None:
    """Check, within ``timeout`` seconds in all, that a Dask scheduler answers at ``address``:
    Dask's own handshake, then its ``identity``; raises :class:`StudyError` otherwise. Nothing
    is left behind (no client whose clean-up fails later)."""
    import asyncio

    from distributed.comm import connect as comm_connect

    async def ask():
        comm = await comm_connect(address, timeout=timeout)
        try:
            await comm.write({"op": "identity", "reply": True})
            return await comm.read()
        finally:
            comm.abort()

    def refusal(why: str) -> StudyError:
        return StudyError(
            f"cannot reach the Dask scheduler at {address!r} within {timeout:g} s ({why}); is it "
            "running (dask scheduler)?"
        )

    try:
        identity = asyncio.run(asyncio.wait_for(ask(), timeout))
    except TimeoutError:
        raise refusal("no answer in Dask's protocol: nothing is there, or something else "
                      "that does not speak it") from None  # fmt: skip
    except MemoryError:
        raise refusal("something answers there, but not in Dask's protocol (its first bytes "
                      "read as an impossible message size)") from None  # fmt: skip
    except (OSError, ValueError, TypeError, EOFError, RuntimeError) as error:
        raise refusal(_one_line(error) or type(error).__name__) from None
    except Exception as error:  # a garbled answer fails inside Dask's decoders in many ways
        raise refusal(f"an answer that is not Dask's: {type(error).__name__}: "
                      f"{_one_line(error)}") from None  # fmt: skip
    kind = identity.get("type") if isinstance(identity, dict) else None
    if kind != "Scheduler":
        raise refusal(f"it answers as a Dask {kind or 'peer'}, not a scheduler")


def _await_workers(client, address: str, timeout: float, notify, *, owned=False) -> None:
    """Wait up to ``timeout`` seconds for a first worker when the scheduler has none (telling
    ``notify``); a :class:`StudyError` when none joins."""
    try:
        if client.nthreads():
            return
        if notify is not None:
            notify(f"the Dask scheduler at {address} has no worker yet: waiting up to "
                   f"{timeout:g} s for one (--scheduler-timeout)")  # fmt: skip
        client.wait_for_workers(1, timeout=timeout)
    except (TimeoutError, OSError) as error:
        if owned:
            close_quietly(client)
        raise StudyError(
            f"the Dask scheduler at {address} has no worker, and none joined within {timeout:g} "
            f"s ({type(error).__name__}); start workers (dask worker {address}) or give "
            "--scheduler-timeout more seconds"
        ) from None


def _one_line(error) -> str:
    return " ".join(str(error).split())


def close_quietly(client, timeout: float = 5.0) -> None:
    """Close ``client`` within ``timeout`` seconds, whatever state its scheduler is in (gone,
    killed): nothing is printed later by its clean-up."""
    import contextlib

    with contextlib.suppress(Exception):
        client.close(timeout=timeout)


def task_spec(plan: StudyPlan) -> dict:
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
    from neurorat.runtime.cache import CacheError, chosen, enable_compilation_cache

    if chosen():
        try:
            enable_compilation_cache()
        except CacheError:
            pass


def run_batch_task(spec: dict, pairs: list):
    """The Dask task: one batch of the study, on a worker; returns its batch Dataset."""
    return batch.run_batch(worker_protocol(spec), pairs, spec["lanes"], record=spec["record"])


def run_batches(plan: StudyPlan, client):
    """Run the batches of ``plan`` left to do as tasks on ``client``'s cluster; yield
    ``(pairs, batch Dataset)`` as each finishes (in any order). Closing the generator cancels
    the batches still in flight."""
    distributed = _distributed()
    spec = task_spec(plan)
    session = uuid.uuid4().hex[:8]
    lost = (distributed.CancelledError, distributed.comm.CommClosedError, OSError, TimeoutError)
    todo = enumerate(plan.batches())
    pending = {}
    finished = distributed.as_completed(loop=client.loop)

    def top_up():
        try:
            _top_up()
        except lost as error:
            raise StudyError(
                f"lost the Dask scheduler ({type(error).__name__}: "
                f"{_one_line(error) or 'its connection closed'}): the finished batches are "
                "kept; rerun the same command to resume (without --scheduler it runs here)"
            ) from None

    def _top_up():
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
            except lost as error:
                raise StudyError(
                    f"lost the Dask scheduler during batch {b} ({type(error).__name__}: "
                    f"{_one_line(error) or 'its connection closed'}): the finished batches "
                    "are kept; rerun the same command to resume (without --scheduler it runs "
                    "here)"
                ) from None
            top_up()
            yield pairs, batch
    finally:
        if pending:
            import contextlib

            with contextlib.suppress(Exception):  # a scheduler that is gone cancels nothing
                client.cancel(list(pending), asynchronous=False)
