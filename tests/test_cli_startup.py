"""The command line's start-up: a bad NEURORAT_JAX_CACHE never breaks ``--help`` or ``--version``
and is a usage error where a command needs the cache; a warm cache prints no XLA log; a signal
during the imports is one ``interrupted:`` line. Real processes, real signals."""

from __future__ import annotations

import os
import re
import signal
import subprocess
import sys
import time

import pytest
from click.testing import CliRunner

from neurorat.cli import main

CLI = "import sys; from neurorat.cli import main; main(sys.argv[1:], prog_name='neurorat')"
XLA_LOG = re.compile(r"^[IWEF]\d{4} \d\d:\d\d:\d\d", re.M)  # absl's C++ log lines


def environ(**extra):
    env = {k: v for k, v in os.environ.items() if k not in ("TF_CPP_MIN_LOG_LEVEL",)}
    env.update(MPLBACKEND="Agg", **extra)
    return env


def neurorat(*args, env=None, timeout=300):
    return subprocess.run([sys.executable, "-c", CLI, *map(str, args)], capture_output=True,
                          text=True, env=env or environ(), timeout=timeout)  # fmt: skip


@pytest.fixture
def bad_caches(tmp_path):
    a_file = tmp_path / "a_file"
    a_file.write_text("x")
    return [a_file, a_file / "sub", "/proc/neurorat-x"]


def test_help_and_version_ignore_a_bad_cache_variable(bad_caches):
    for bad in bad_caches:
        for args in (["--help"], ["--version"]):
            result = neurorat(*args, env=environ(NEURORAT_JAX_CACHE=str(bad)), timeout=120)
            assert result.returncode == 0, (bad, result.stderr)
            assert "Traceback" not in result.stderr


def test_a_bad_cache_variable_is_a_usage_error_before_anything_is_written(tmp_path, bad_caches):
    for bad in bad_caches:
        out = tmp_path / "maze"
        result = CliRunner().invoke(main, ["maze", "--out", str(out)],
                                    env={"NEURORAT_JAX_CACHE": str(bad)})  # fmt: skip
        assert result.exit_code == 2, result.output
        assert "Traceback" not in result.output
        errors = [line for line in result.output.splitlines() if line.startswith("Error:")]
        assert len(errors) == 1 and f"NEURORAT_JAX_CACHE={bad}" in errors[0], result.output
        assert not out.exists()


def test_importing_the_command_line_changes_no_variable():
    probe = ("import os; before = dict(os.environ); import neurorat.cli; "
             "print(sorted(k for k in set(before) | set(os.environ) "
             "if before.get(k) != os.environ.get(k)))")  # fmt: skip
    result = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True,
                            env=environ(), timeout=120)  # fmt: skip
    assert result.returncode == 0 and result.stdout.strip() == "[]", result.stdout + result.stderr


def test_a_warm_cache_prints_no_xla_log(tmp_path):
    cache = tmp_path / "cache"
    env = environ(NEURORAT_JAX_CACHE=str(cache))
    for i in range(2):  # the second run loads its programs from the cache
        result = neurorat("selection", "--out", tmp_path / f"s{i}", env=env)
        assert result.returncode == 0, result.stderr
    assert XLA_LOG.findall(result.stderr) == [], result.stderr[:2000]
    assert "SIGILL" not in result.stderr
    # compiled programs are kept per kind of machine
    assert [p.name for p in cache.iterdir() if p.name.startswith("xla-")], list(cache.iterdir())


def test_programs_are_kept_per_kind_of_machine(tmp_path, monkeypatch):
    from neurorat.runtime import cache as _jax_setup

    a = _jax_setup.programs_folder(tmp_path)
    monkeypatch.setattr(_jax_setup, "machine", lambda: "another")
    assert _jax_setup.programs_folder(tmp_path) != a


def _catches(pid: int, signum: int) -> bool:
    try:
        with open(f"/proc/{pid}/status") as handle:
            for line in handle:
                if line.startswith("SigCgt:"):
                    return bool(int(line.split()[1], 16) >> (signum - 1) & 1)
    except OSError:
        pass
    return False


@pytest.mark.skipif(not os.path.exists("/proc/self/status"), reason="needs Linux /proc")
@pytest.mark.parametrize(
    "signum, delay",
    [(signal.SIGINT, 0.0), (signal.SIGINT, 0.6), (signal.SIGTERM, 0.0), (signal.SIGTERM, 1.2)],
)
def test_a_signal_during_start_up_is_one_line(tmp_path, signum, delay):
    """From the moment the command line handles signals (it catches SIGTERM), through the
    imports of JAX and the command, a signal stops it with one line and 128 + signal."""
    out = tmp_path / "run"
    env = environ(NEURORAT_JAX_CACHE=str(tmp_path / "cache"))
    process = subprocess.Popen(
        [sys.executable, "-c", CLI, "run", "plus-maze", "--steps-per-stage", "200", "--out",
         str(out)], stdout=subprocess.PIPE, stderr=subprocess.STDOUT, env=env,
    )  # fmt: skip
    deadline = time.monotonic() + 120
    while not _catches(process.pid, signal.SIGTERM):
        assert process.poll() is None, process.communicate()[0]
        assert time.monotonic() < deadline, "the command line never handled signals"
        time.sleep(0.002)
    time.sleep(delay)
    process.send_signal(signum)
    text = process.communicate(timeout=300)[0].decode(errors="replace")
    assert process.returncode == 128 + signum, text
    assert len([line for line in text.splitlines() if line.startswith("interrupted:")]) == 1, text
    assert "Traceback" not in text and "Exception ignored" not in text, text
    assert not out.exists() or sorted(p.name for p in out.iterdir()) == ["neurorat.json"]
