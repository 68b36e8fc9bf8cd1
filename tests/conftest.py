"""Shared test setup: a headless matplotlib, a quiet XLA log, a compilation cache of the
session's own, and the compiled programs released after every test module.

The suite compiles thousands of different programs in one process. Each holds its machine code
in a few memory mappings, and JAX and neurorat keep programs for reuse, so the process's
mappings grew steadily (32,000 at 38% of the suite) until they reached the kernel's limit
(``vm.max_map_count``, 65530): XLA's next allocation then failed and the process crashed, with
a segmentation fault in the persistent cache's loader twice and an abort once, always late in
the suite. After every module the programs are released
(:func:`neurorat.runtime.memory.release_compiled_programs`), and the summary prints the peak.

JAX's persistent compilation cache is on, in a folder new to the session
(``NEURORAT_JAX_CACHE``, set here unless it already is), shared by the test processes
(pytest-xdist's workers inherit the variable) and by the commands the tests start as
subprocesses, and removed at the end: a program compiled once, by whichever test, is read back
by the next test that builds it, and no test depends on what an earlier session left in a
user's cache.
"""

import os
import shutil
import tempfile

os.environ.setdefault("MPLBACKEND", "Agg")
os.environ.setdefault("TF_CPP_MIN_LOG_LEVEL", "3")
if "NEURORAT_JAX_CACHE" not in os.environ:
    os.environ["NEURORAT_JAX_CACHE"] = tempfile.mkdtemp(prefix="neurorat-test-cache-")
    _SESSION_CACHE = os.environ["NEURORAT_JAX_CACHE"]  # made here: removed at the end
else:
    _SESSION_CACHE = None

import pytest  # noqa: E402

from neurorat.runtime.cache import enable_compilation_cache  # noqa: E402
from neurorat.runtime.memory import (  # noqa: E402
    memory_maps,
    memory_maps_limit,
    release_compiled_programs,
)

enable_compilation_cache()

_PEAK = {"maps": 0, "module": None}


@pytest.fixture(autouse=True, scope="module")
def _release_programs_after_the_module(request):
    """Release the module's compiled programs once its tests have run (see the module
    docstring), noting the peak of the process's memory mappings."""
    yield
    maps = memory_maps()
    if maps is not None and maps > _PEAK["maps"]:
        _PEAK.update(maps=maps, module=request.node.nodeid)
    release_compiled_programs()


@pytest.fixture
def no_run(monkeypatch):
    """Fail the test if a study's batch runs, a fit evaluates a candidate or a plus-maze closed
    loop is built: for input that a command must refuse before computing anything."""
    from neurorat.experiments.plus_maze import experiment
    from neurorat.fit import search
    from neurorat.studies import batch

    def boom(*args, **kwargs):
        raise AssertionError("the command started computing despite bad input")

    monkeypatch.setattr(batch, "_run_batch", boom)
    monkeypatch.setattr(search, "_evaluate", boom)
    monkeypatch.setattr(experiment, "PlusMazeExperiment", boom)


def pytest_sessionfinish(session):
    """On a pytest-xdist worker, hand the peak to the controller, which prints the summary."""
    output = getattr(session.config, "workeroutput", None)
    if output is not None and _PEAK["module"] is not None:
        output["memory_maps_peak"] = (_PEAK["maps"], _PEAK["module"])


@pytest.hookimpl(optionalhook=True)
def pytest_testnodedown(node, error):
    """(pytest-xdist, on the controller) keep the highest of the workers' peaks."""
    maps, module = getattr(node, "workeroutput", {}).get("memory_maps_peak", (0, None))
    if module is not None and maps > _PEAK["maps"]:
        _PEAK.update(maps=maps, module=module)


def pytest_terminal_summary(terminalreporter):
    if _PEAK["module"] is not None:
        terminalreporter.write_line(
            f"memory mappings: peak {_PEAK['maps']} (after {_PEAK['module']}) of the "
            f"{memory_maps_limit()} a process may hold"
        )


def pytest_unconfigure(config):
    """The process that made the session's cache folder removes it (not an xdist worker)."""
    if _SESSION_CACHE is not None and not hasattr(config, "workerinput"):
        shutil.rmtree(_SESSION_CACHE, ignore_errors=True)
