"""The scripts in examples/ run with small sizes and write what they say they write."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest
import xarray as xr

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


def run_example(name: str, out: Path, timeout: float = 240) -> str:
    """Run ``examples/<name>`` with ``--small`` in a subprocess; returns its stdout."""
    from neurorat.runtime.cache import DEFAULT_CACHE

    # The examples are programs of their own: the variable opts them into the cache.
    env = {**os.environ, "MPLBACKEND": "Agg", "TF_CPP_MIN_LOG_LEVEL": "3"}
    env.setdefault("NEURORAT_JAX_CACHE", str(DEFAULT_CACHE))
    result = subprocess.run(
        [sys.executable, str(EXAMPLES / name), "--small", "--out", str(out)],
        capture_output=True,
        text=True,
        timeout=timeout,
        env=env,
    )
    assert result.returncode == 0, result.stdout + result.stderr
    return result.stdout


def test_custom_circuit(tmp_path):
    stdout = run_example("custom_circuit.py", tmp_path)
    assert "Circuit 'mini basal ganglia'" in stdout
    ds = xr.open_dataset(tmp_path / "custom_circuit.nc")
    assert list(ds.condition.values) == ["sham", "stn", "striatum=0.5", "striatum->striatum"]
    ahead = ds.gpi.sel(channel="ahead").isel(time=-1)
    assert float(ahead.sel(condition="striatum=0.5")) > float(ahead.sel(condition="sham"))
    for figure in ("gpi.png", "circuit.png"):
        assert (tmp_path / figure).stat().st_size > 10_000


def test_basal_ganglia_lesion_sweep(tmp_path):
    stdout = run_example("basal_ganglia_lesion_sweep.py", tmp_path)
    assert (tmp_path / "efficiency.png").stat().st_size > 10_000
    rows = [line.split() for line in stdout.splitlines() if "efficiency c1" in line]
    assert len(rows) == 8  # 4 STN gains + 4 dopamine levels
    # with no dopamine (and 0.3 s phases) nothing is selected; with the most, channel 2 is
    no_da = next(r for r in rows if r[0] == "dopamine=0")
    full_da = next(r for r in rows if r[0] == "dopamine=1")
    assert float(no_da[-1]) < float(full_da[-1])


@pytest.mark.slow
def test_plus_maze_lesion_study(tmp_path):
    stdout = run_example("plus_maze_lesion_study.py", tmp_path)
    assert "3 groups x 2 rats" in stdout
    ds = xr.open_dataset(tmp_path / "study.nc")
    assert dict(ds.sizes)["condition"] == 3 and dict(ds.sizes)["seed"] == 2
    assert (tmp_path / "study.png").stat().st_size > 5_000


@pytest.mark.slow
def test_ppo_plus_maze(tmp_path):
    """``--small`` (seed 0, 200,000 environment steps, ~2.5 min on 2 cores) learns: over the
    same 64 evaluation episodes the trained policy collects more reward than a uniformly
    random one, with 95% intervals apart (measured: 3.75 [3.19, 4.31] against 0.00)."""
    import re

    stdout = run_example("ppo_plus_maze.py", tmp_path, timeout=600)
    assert (tmp_path / "ppo_plus_maze.png").stat().st_size > 10_000
    assert "PPO after" in stdout and "brain, recall stage" in stdout
    number = r"(-?[\d.]+)"
    interval = rf"{number} \[{number}, {number}\]"
    found = {
        name: [float(v) for v in m.groups()]
        for name, *_ in [("reward",), ("rewarded_visits",)]
        if (m := re.search(rf"{name}: PPO {interval}, random {interval}", stdout))
    }
    assert set(found) == {"reward", "rewarded_visits"}, stdout
    ppo_mean, ppo_low, _, random_mean, _, random_high = found["reward"]
    assert ppo_low > random_high and ppo_mean > random_mean + 1.0, found
    assert found["rewarded_visits"][1] > found["rewarded_visits"][5]
