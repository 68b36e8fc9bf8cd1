"""Studies on a real Dask cluster (a scheduler and two worker processes, loopback only): the
same result as in-process, bit for bit, through a worker killed mid-batch and a client-side
interrupt; a bad scheduler address is refused before any work."""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import time

import pytest
import xarray as xr
from click.testing import CliRunner

distributed = pytest.importorskip("distributed")
cloudpickle = pytest.importorskip("cloudpickle")

from neurorat.cli import main  # noqa: E402
from neurorat.recordings.netcdf import load  # noqa: E402
from neurorat.runtime.cache import DEFAULT_CACHE  # noqa: E402
from neurorat.studies import StudyError, batch, study  # noqa: E402
from neurorat.studies import distributed as dist  # noqa: E402

CONDITIONS = ["sham", "stn", "dopamine=0.05"]
SEEDS = 3  # 9 runs in 5 batches of 2
PHASE_STEPS = 50
OPTIONS = {"phase_duration": PHASE_STEPS * 0.001}
CLI = ["lesion", "--protocol", "selection", "--steps-per-stage", str(PHASE_STEPS),
       "--resamples", "199", "--quiet", "--seeds", str(SEEDS), "--batch-size", "2",
       *[arg for c in CONDITIONS for arg in ("--condition", c)]]  # fmt: skip
PROVENANCE = ("command_line", "neurorat_version")


def selection_study(out, **kw):
    return study("selection", CONDITIONS, SEEDS, batch_size=2,
                 protocol_options=OPTIONS, out=out, **kw)  # fmt: skip


def without_provenance(ds: xr.Dataset) -> xr.Dataset:
    return ds.drop_attrs(deep=False).assign_attrs(
        {k: v for k, v in ds.attrs.items() if k not in PROVENANCE}
    )


def assert_same_study(got, reference):
    """Identical data, coordinates and attrs (the variables' too), provenance aside."""
    xr.testing.assert_identical(without_provenance(got), without_provenance(reference))


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    """The in-process study the distributed ones must equal."""
    out = tmp_path_factory.mktemp("local") / "study"
    selection_study(out)
    return load(out / "study.nc")


@pytest.fixture(scope="module")
def cluster():
    """One scheduler and two single-threaded worker processes on 127.0.0.1 for the module;
    the workers share the suite's JAX compilation cache."""
    cloudpickle.register_pickle_by_value(sys.modules[__name__])  # the workers run our hooks
    with pytest.MonkeyPatch.context() as env:
        env.setenv("NEURORAT_JAX_CACHE", os.environ.get("NEURORAT_JAX_CACHE") or str(DEFAULT_CACHE))
        with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                      host="127.0.0.1", dashboard_address=None) as cluster:  # fmt: skip
            yield cluster
    cloudpickle.unregister_pickle_by_value(sys.modules[__name__])


@pytest.fixture
def client(cluster):
    with distributed.Client(cluster, set_as_default=False) as client:
        client.wait_for_workers(2)
        yield client
        client.run(_restore_batches)  # undo a test's hook on the workers still alive


# Hooks run on the workers (``client.run``): they wrap the worker's ``batch._run_batch``, the
# function every batch goes through.
def _restore_batches():
    real = getattr(batch, "_real_run_batch", None)
    if real is not None:
        batch._run_batch = real


def _hook_batches(wrapper):
    real = getattr(batch, "_real_run_batch", batch._run_batch)
    batch._real_run_batch = real
    batch._run_batch = lambda *args, **kwargs: wrapper(real, *args, **kwargs)


def _die_once(marker):
    """The first batch that finishes on any worker kills that worker before returning."""

    def dying(real, *args, **kwargs):
        results = real(*args, **kwargs)
        try:
            handle = os.open(marker, os.O_CREAT | os.O_EXCL | os.O_WRONLY)
        except FileExistsError:
            return results
        os.write(handle, str(os.getpid()).encode())
        os.close(handle)
        os._exit(1)  # the batch's work is lost with its worker

    _hook_batches(dying)


def _slow(seconds):
    def slow(real, *args, **kwargs):
        time.sleep(seconds)
        return real(*args, **kwargs)

    _hook_batches(slow)


def test_a_distributed_study_equals_the_in_process_one(reference, cluster, tmp_path,
                                                       monkeypatch):  # fmt: skip
    # the batches must run on the workers: here, in the client, they would fail
    monkeypatch.setattr(batch, "_run_batch", lambda *a, **k: pytest.fail("ran a batch locally"))
    out = tmp_path / "study"
    returned = selection_study(out, scheduler=cluster)  # a cluster object: its own client
    assert len(list((out / "batches").glob("batch-*.nc"))) == 5
    assert_same_study(load(out / "study.nc"), reference)
    assert_same_study(returned, reference)
    # in memory (no out) and with the recordings as well
    monkeypatch.undo()
    local = selection_study(None, record=True)
    monkeypatch.setattr(batch, "_run_batch", lambda *a, **k: pytest.fail("ran a batch locally"))
    recorded = selection_study(None, scheduler=cluster, record=True)
    assert recorded["rec_gpi"].dims == ("condition", "seed", "time", "channel")
    assert_same_study(recorded, local)


def test_the_cli_runs_on_a_scheduler_address(reference, cluster, tmp_path, monkeypatch):
    monkeypatch.setattr(batch, "_run_batch", lambda *a, **k: pytest.fail("ran a batch locally"))
    out = tmp_path / "study"
    result = CliRunner().invoke(main, [*CLI, "--scheduler", cluster.scheduler_address,
                                       "--out", str(out)])  # fmt: skip
    assert result.exit_code == 0, result.output
    assert "to run: 9 runs in 5 batches" in result.output
    assert_same_study(load(out / "study.nc"), reference)
    assert (out / "summary.csv").exists() and (out / "study.png").exists()


def _free_port() -> int:
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return sock.getsockname()[1]


@pytest.mark.parametrize(
    "address, words",
    [
        ("tcp://127.0.0.1:PORT", ["cannot reach the Dask scheduler at 'tcp://127.0.0.1:", "1 s"]),
        ("banana", ["bad scheduler address 'banana'", "missing port", "tcp://127.0.0.1:8786"]),
        ("foo://host:1", ["unknown address scheme 'foo'"]),
    ],
)
def test_a_bad_scheduler_is_a_usage_error_before_any_work(address, words, tmp_path,
                                                          monkeypatch):  # fmt: skip
    monkeypatch.setattr(batch, "_run_batch", lambda *a, **k: pytest.fail("ran a batch"))
    monkeypatch.setattr(dist, "CONNECT_TIMEOUT", 1.0)
    out = tmp_path / "never"
    address = address.replace("PORT", str(_free_port()))
    result = CliRunner().invoke(main, [*CLI, "--scheduler", address, "--out", str(out)])
    assert result.exit_code == 2, result.output
    assert "Traceback" not in result.output and "to run:" not in result.output
    errors = [line for line in result.output.splitlines() if line.startswith("Error:")]
    assert len(errors) == 1 and "'--scheduler'" in errors[0], result.output
    for word in words:
        assert word in errors[0], result.output
    assert not out.exists()
    with pytest.raises(StudyError, match="scheduler must be a Dask scheduler address"):
        selection_study(None, scheduler=8786)


def test_without_distributed_installed_the_scheduler_is_refused(tmp_path, monkeypatch):
    monkeypatch.setitem(sys.modules, "distributed", None)  # import distributed fails
    out = tmp_path / "never"
    result = CliRunner().invoke(main, [*CLI, "--scheduler", "tcp://127.0.0.1:8786",
                                       "--out", str(out)])  # fmt: skip
    assert result.exit_code == 2 and "Traceback" not in result.output, result.output
    assert "pip install 'neurorat[distributed]'" in result.output and not out.exists()


def test_a_worker_killed_mid_batch_does_not_change_the_study(reference, client, tmp_path):
    marker = tmp_path / "killed"
    client.run(_die_once, str(marker))
    out = tmp_path / "study"
    assert_same_study(selection_study(out, scheduler=client), reference)
    killed = int(marker.read_text())  # a worker did die, in a batch, and was replaced
    assert killed not in client.run(os.getpid).values()
    assert len(list((out / "batches").glob("batch-*.nc"))) == 5


def test_an_interrupted_distributed_cli_study_resumes_to_the_same_result(reference, client,
                                                                        tmp_path):  # fmt: skip
    client.run(_slow, 1.0)  # batches slow enough to interrupt between them
    out, batches = tmp_path / "study", tmp_path / "study" / "batches"
    command = [sys.executable, "-c", "from neurorat.cli import main; main()", *CLI,
               "--scheduler", client.scheduler.address, "--out", str(out)]  # fmt: skip
    proc = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 120
        while not list(batches.glob("batch-*.nc")) and time.monotonic() < deadline:
            time.sleep(0.02)
        proc.send_signal(signal.SIGINT)  # on the client: a batch is written, others in flight
        _, stderr = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 130 and "Traceback" not in stderr, stderr
    assert f"interrupted: the finished batches are kept in {batches}" in stderr
    kept = len(list(batches.glob("batch-*.nc")))
    assert 1 <= kept < 5 and not (out / "study.nc").exists()
    client.run(_restore_batches)
    result = CliRunner().invoke(main, [*CLI, "--scheduler", client.scheduler.address,
                                       "--out", str(out)])  # fmt: skip
    assert result.exit_code == 0, result.output
    assert f"resuming {out}: " in result.output and "runs already done" in result.output
    assert len(list(batches.glob("batch-*.nc"))) == 5
    assert_same_study(load(out / "study.nc"), reference)


# ------------------------------------------------------ odd addresses, no workers, a lost one
NEUROCLI = "import sys; from neurorat.cli import main; main(sys.argv[1:], prog_name='neurorat')"


def _cli_process(*args, timeout=120):
    """The command line in a process of its own: what it prints at exit counts too."""
    return subprocess.run([sys.executable, "-c", NEUROCLI, *map(str, args)],
                          capture_output=True, text=True, timeout=timeout)  # fmt: skip


@pytest.fixture
def odd_server():
    """Servers on 127.0.0.1 that are not Dask schedulers: a plain HTTP server (it waits for a
    request line that never comes) and one that answers every connection like a web server."""
    import http.server
    import threading

    servers = []

    def web(answer: bytes | None):
        if answer is None:
            server = http.server.ThreadingHTTPServer(("127.0.0.1", 0),
                                                     http.server.SimpleHTTPRequestHandler)  # fmt: skip
            threading.Thread(target=server.serve_forever, daemon=True).start()
            servers.append(server.shutdown)
            return server.server_address[1]
        listener = socket.socket()
        listener.bind(("127.0.0.1", 0))
        listener.listen()
        stop = threading.Event()

        def serve():
            listener.settimeout(0.2)
            while not stop.is_set():
                try:
                    conn, _ = listener.accept()
                except OSError:
                    continue
                conn.sendall(answer)
                threading.Timer(30, conn.close).start()

        threading.Thread(target=serve, daemon=True).start()
        servers.append(lambda: (stop.set(), listener.close()))
        return listener.getsockname()[1]

    yield web
    for stop in servers:
        stop()


@pytest.mark.parametrize(
    "answer, words",
    [
        (None, ["no answer in Dask's protocol"]),
        (b"HTTP/1.1 400 Bad Request\r\nContent-Length: 0\r\n\r\n", ["not in Dask's protocol"]),
        (b"\xff" * 64, ["cannot reach the Dask scheduler"]),
    ],
)
def test_something_else_at_the_address_is_refused_within_the_timeout(odd_server, answer, words,
                                                                    tmp_path, monkeypatch):  # fmt: skip
    monkeypatch.setattr(batch, "_run_batch", lambda *a, **k: pytest.fail("ran a batch"))
    monkeypatch.setattr(dist, "CONNECT_TIMEOUT", 2.0)
    port = odd_server(answer)
    out = tmp_path / "never"
    result = CliRunner().invoke(main, [*CLI, "--scheduler", f"tcp://127.0.0.1:{port}",
                                       "--out", str(out)])  # fmt: skip
    assert result.exit_code == 2, result.output
    assert "Traceback" not in result.output and "MemoryError" not in result.output
    errors = [line for line in result.output.splitlines() if line.startswith("Error:")]
    assert len(errors) == 1 and "within 2 s" in errors[0], result.output
    for word in words:
        assert word in errors[0], result.output
    assert not out.exists()


@pytest.mark.parametrize("address", ["http://127.0.0.1:8787", "inproc://127.0.0.1/1/1",
                                     "ucx://127.0.0.1:8786", "tls://127.0.0.1:8786"])  # fmt: skip
def test_schemes_it_cannot_use_are_one_line_and_nothing_after(address, tmp_path):
    result = _cli_process(*CLI, "--scheduler", address, "--out", tmp_path / "never")
    assert result.returncode == 2, result.stderr
    errors = [line for line in result.stderr.splitlines() if line.startswith("Error:")]
    assert len(errors) == 1 and address in errors[0], result.stderr
    assert "Exception ignored" not in result.stderr and "Traceback" not in result.stderr
    assert not (tmp_path / "never").exists()


def test_a_scheduler_without_workers_is_waited_for_visibly_then_refused(tmp_path, monkeypatch):
    monkeypatch.setattr(batch, "_run_batch", lambda *a, **k: pytest.fail("ran a batch"))
    port = _free_port()
    empty = subprocess.Popen([sys.executable, "-m", "distributed.cli.dask_scheduler", "--host",
                              "127.0.0.1", "--port", str(port), "--no-dashboard"],
                             stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)  # fmt: skip
    out = tmp_path / "never"
    try:
        deadline = time.monotonic() + 60
        while True:  # until the scheduler listens
            with socket.socket() as probe:
                if probe.connect_ex(("127.0.0.1", port)) == 0:
                    break
            assert time.monotonic() < deadline and empty.poll() is None
            time.sleep(0.1)
        result = CliRunner().invoke(main, [*CLI, "--scheduler", f"tcp://127.0.0.1:{port}",
                                           "--scheduler-timeout", "2", "--out", str(out)])  # fmt: skip
    finally:
        empty.kill()
        empty.wait()
    assert result.exit_code == 2, result.output
    assert "has no worker yet: waiting up to 2 s" in result.output
    errors = [line for line in result.output.splitlines() if line.startswith("Error:")]
    assert len(errors) == 1 and "none joined within 2 s" in errors[0], result.output
    assert not out.exists()


@pytest.mark.slow
def test_a_scheduler_killed_mid_study_is_one_line_and_the_study_resumes_here(reference,
                                                                           tmp_path):  # fmt: skip
    """The scheduler dies with batches in flight: one line, the finished batches are kept, and
    the same study run here (no --scheduler) resumes to the in-process result."""
    dask = [sys.executable, "-m", "distributed.cli.dask_scheduler"]
    port = _free_port()
    address = f"tcp://127.0.0.1:{port}"
    env = {**os.environ, "NEURORAT_CORES": "1"}
    scheduler = subprocess.Popen([*dask, "--host", "127.0.0.1", "--port", str(port),
                                  "--no-dashboard"], stdout=subprocess.DEVNULL,
                                 stderr=subprocess.DEVNULL, env=env)  # fmt: skip
    worker = subprocess.Popen([sys.executable, "-m", "distributed.cli.dask_worker", address,
                               "--nthreads", "1", "--no-dashboard"], stdout=subprocess.DEVNULL,
                              stderr=subprocess.DEVNULL, env=env)  # fmt: skip
    out, batches = tmp_path / "study", tmp_path / "study" / "batches"
    try:
        command = [sys.executable, "-c", NEUROCLI, *CLI, "--scheduler", address,
                   "--scheduler-timeout", "120", "--out", str(out)]  # fmt: skip
        proc = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                text=True)  # fmt: skip
        deadline = time.monotonic() + 300
        while not list(batches.glob("batch-*.nc")):
            assert proc.poll() is None and time.monotonic() < deadline, proc.communicate()
            time.sleep(0.02)
        scheduler.kill()
        _, stderr = proc.communicate(timeout=300)
    finally:
        for process in (scheduler, worker):
            process.kill()
            process.wait()
    kept = len(list(batches.glob("batch-*.nc")))
    if kept == 5:
        pytest.skip("the study finished before the scheduler was killed")
    assert proc.returncode == 2, stderr
    assert "Traceback" not in stderr and "Exception ignored" not in stderr, stderr
    errors = [line for line in stderr.splitlines() if line.startswith("Error:")]
    assert len(errors) == 1 and "lost the Dask scheduler" in errors[0], stderr
    assert "finished batches are kept" in errors[0]
    result = CliRunner().invoke(main, [*CLI, "--out", str(out)])  # here, no scheduler
    assert result.exit_code == 0, result.output
    assert "runs already done" in result.output
    assert_same_study(load(out / "study.nc"), reference)
