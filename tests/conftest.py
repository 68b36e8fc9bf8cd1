"""Shared test setup: a headless matplotlib, a quiet XLA log and JAX's persistent compilation
cache (the suite is a program of its own: it switches the cache on, as the CLI does)."""

import os

os.environ.setdefault("MPLBACKEND", "Agg")
os.environ.setdefault("TF_CPP_MIN_LOG_LEVEL", "3")

from neurorat.runtime.cache import enable_compilation_cache  # noqa: E402

enable_compilation_cache()
