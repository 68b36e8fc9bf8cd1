"""Shared test setup: a headless matplotlib, a quiet XLA log, and no persistent compilation
cache inside the test process.

The commands the tests start as subprocesses use JAX's persistent cache as users do (the
default folder). The test process itself neither reads nor writes it: in a process that has
already compiled hundreds of programs, loading a plus-maze loop's executable from the cache
(one written by another process) crashed XLA's CPU loader with a segmentation fault, twice,
in `jax._src.compilation_cache.get_executable_and_time` (jax 0.9.2). Commands run in-process
(click's CliRunner) still switch the cache folder on, which the cache tests check; with the
cache disabled JAX does not use it.
"""

import os

os.environ.setdefault("MPLBACKEND", "Agg")
os.environ.setdefault("TF_CPP_MIN_LOG_LEVEL", "3")

import jax  # noqa: E402

jax.config.update("jax_enable_compilation_cache", False)
