"""Shared test setup: a headless matplotlib and JAX's persistent compilation cache."""

import os

os.environ.setdefault("MPLBACKEND", "Agg")

from neurorat._jax_setup import enable_compilation_cache  # noqa: E402

enable_compilation_cache()
