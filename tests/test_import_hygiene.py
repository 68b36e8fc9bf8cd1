"""``import neurorat`` changes nothing in the process and writes nothing; subpackages are lazy."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from importlib import metadata

PROBE = r"""
import json, os, sys
before = dict(os.environ)
import neurorat as nr
after_import = {
    "jax": "jax" in sys.modules,
    "brax": "brax" in sys.modules,
    "env_changed": sorted(k for k in set(before) | set(os.environ)
                          if before.get(k) != os.environ.get(k)),
    "stdout": type(sys.stdout).__name__,
    "version": nr.__version__,
}
env_module = nr.environments
import jax
after_import["cache_dir"] = jax.config.jax_compilation_cache_dir
after_import["plus_maze"] = env_module.PlusMaze.__name__
import neurorat.experiments.selection.experiment  # imports the simulation module before nr.simulate
after_import["simulate_callable"] = callable(nr.simulate)
print("RESULT" + json.dumps(after_import))
"""


def _probe(tmp_path, **env):
    home = tmp_path / "home"
    home.mkdir()
    environ = {k: v for k, v in os.environ.items() if k != "NEURORAT_JAX_CACHE"}
    environ.update(HOME=str(home), **env)
    environ.pop("TF_CPP_MIN_LOG_LEVEL", None)
    result = subprocess.run([sys.executable, "-c", PROBE], capture_output=True, text=True,
                            env=environ, timeout=120)  # fmt: skip
    assert result.returncode == 0, result.stderr
    line = next(x for x in result.stdout.splitlines() if x.startswith("RESULT"))
    return json.loads(line[len("RESULT") :]), home, result


def test_import_changes_nothing_and_writes_nothing(tmp_path):
    found, home, result = _probe(tmp_path)
    assert not found["jax"] and not found["brax"], "import neurorat must not load JAX or Brax"
    assert found["env_changed"] == []
    assert found["stdout"] == "TextIOWrapper"
    assert found["cache_dir"] in (None, "")
    assert list(home.iterdir()) == [], "import neurorat wrote into the home folder"
    assert found["version"] == metadata.version("neurorat")


def test_subpackages_load_lazily_and_names_stay_functions(tmp_path):
    found, _, result = _probe(tmp_path)
    assert found["plus_maze"] == "PlusMaze"
    assert found["simulate_callable"], "nr.simulate must stay the function"
    assert "Failed to import warp" not in result.stdout


def test_cache_variable_is_not_read_at_import(tmp_path):
    """Importing neurorat never touches the cache, even with NEURORAT_JAX_CACHE set (a bad
    value must not break ``import neurorat``); a program switches it on explicitly."""
    cache = tmp_path / "cache"
    found, _, _ = _probe(tmp_path, NEURORAT_JAX_CACHE=str(cache))
    assert not found["jax"] and found["env_changed"] == []
    assert found["cache_dir"] in (None, "") and not cache.exists()
    a_file = tmp_path / "a_file"
    a_file.write_text("x")
    for i, bad in enumerate((a_file, a_file / "sub", "/proc/neurorat-x")):
        where = tmp_path / f"probe{i}"
        where.mkdir()
        found, _, _ = _probe(where, NEURORAT_JAX_CACHE=str(bad))
        assert not found["jax"] and found["cache_dir"] in (None, "")


def test_enable_compilation_cache_reads_the_variable(tmp_path, monkeypatch):
    import jax

    from neurorat.runtime import cache as _jax_setup

    before = jax.config.jax_compilation_cache_dir
    cache = tmp_path / "cache"
    monkeypatch.setenv("NEURORAT_JAX_CACHE", str(cache))
    try:
        assert _jax_setup.enable_compilation_cache() == cache
        programs = cache / f"xla-{_jax_setup.machine()}"
        assert jax.config.jax_compilation_cache_dir == str(programs) and programs.is_dir()
        assert _jax_setup.exported_folder() == cache / "exported"
    finally:
        jax.config.update("jax_compilation_cache_dir", before)
