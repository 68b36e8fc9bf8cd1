"""One SIGINT or SIGTERM stops `neurorat run` cleanly: exit 130 or 143, one `interrupted` line,
no traceback, no half-written result (issue 10, item 8). Real processes and real signals."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time

import pytest

DEADLINE_S = 300  # a guard against a hung child, not a timing assertion

CLI = "import sys; from neurorat.cli import main; main(sys.argv[1:], prog_name='neurorat')"


def start_run(out, log):
    env = {**os.environ, "MPLBACKEND": "Agg", "TF_CPP_MIN_LOG_LEVEL": "3"}
    args = ["run", "plus-maze", "--physics", "kinematic", "--steps-per-stage", "1100"]
    with open(log, "wb") as handle:
        return subprocess.Popen(
            [sys.executable, "-c", CLI, *args, "--out", str(out)],
            stdout=handle,
            stderr=subprocess.STDOUT,
            env=env,
        )


def wait_for(process, ready):
    deadline = time.monotonic() + DEADLINE_S
    while not ready():
        if process.poll() is not None:
            pytest.fail(f"the run ended (status {process.returncode}) before the signal")
        if time.monotonic() > deadline:
            process.kill()
            pytest.fail("the run never reached the point to interrupt")
        time.sleep(0.05)


@pytest.mark.parametrize(
    "signum, point",
    [
        (signal.SIGINT, "start"),
        (signal.SIGTERM, "start"),
        # a compile and a chunk of 1025 steps take ~30 s: in the slow set
        pytest.param(signal.SIGTERM, "compile", marks=pytest.mark.slow),
        pytest.param(signal.SIGINT, "mid-run", marks=pytest.mark.slow),
    ],
)
def test_one_signal_stops_a_run_cleanly(tmp_path, signum, point):
    out, log = tmp_path / "run", tmp_path / "log"
    process = start_run(out, log)
    if point == "start":  # the output folder is ready: JAX is being imported, nothing compiled
        wait_for(process, lambda: (out / "neurorat.json").exists())
    elif point == "compile":  # the progress bar is up: the first chunk is being compiled
        wait_for(process, lambda: b"0/3300" in log.read_bytes())
    else:  # the first chunk of 1025 steps is done, two more to go
        wait_for(process, lambda: b"1025/3300" in log.read_bytes())
    process.send_signal(signum)
    try:
        status = process.wait(DEADLINE_S)
    except subprocess.TimeoutExpired:
        process.kill()
        pytest.fail("one signal did not stop the run")
    text = log.read_bytes().decode(errors="replace")
    assert status == 128 + signum, text
    lines = [line for line in text.splitlines() if line.startswith("interrupted:")]
    assert lines == [
        f"interrupted: nothing was written to {out} (results are written when the run ends)"
    ], text
    assert "Traceback" not in text and "Exception ignored" not in text
    assert sorted(p.name for p in out.iterdir()) == ["neurorat.json"]  # no partial file


GC_CALLBACK_SIGNAL = """
import gc, os, signal, time
from neurorat.runtime import interrupt as _interrupt

def callback(phase, info):  # like XLA's: a signal handled in here used to be lost
    if phase == "start":
        os.kill(os.getpid(), signal.SIG{name})

gc.callbacks.append(callback)
try:
    with _interrupt.handling():
        gc.collect()
        gc.callbacks.remove(callback)
        for _ in range(10_000):
            time.sleep(0.001)
    print("not interrupted")
except _interrupt.Interrupted as error:
    print("interrupted", error.exit_code)
"""


@pytest.mark.parametrize("name", ["INT", "TERM"])
def test_a_signal_in_a_gc_callback_is_not_lost(name):
    code = GC_CALLBACK_SIGNAL.replace("{name}", name)
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert done.stdout.split() == ["interrupted", str(128 + getattr(signal, "SIG" + name))]
    assert "Exception ignored" not in done.stderr and "Traceback" not in done.stderr, done.stderr


def test_ctrl_c_in_any_command_is_one_line_and_130(monkeypatch):
    from click.testing import CliRunner

    import neurorat.cli.describe as describe
    from neurorat.cli import main

    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(describe, "build_circuit", interrupted)
    result = CliRunner().invoke(main, ["describe"])
    assert result.exit_code == 130
    assert "interrupted: no file was left half-written" in result.output
    assert "Aborted" not in result.output and "Traceback" not in result.output
