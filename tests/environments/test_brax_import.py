"""Brax (and MuJoCo, MJX) is imported only for Brax physics: a kinematic rat, its brain and the
plus-maze experiment load none of it (a second of start-up), and the Brax rat still works."""

from __future__ import annotations

import json
import subprocess
import sys

HEAVY = ("brax", "mujoco", "mujoco.mjx", "trimesh")

KINEMATIC = r"""
import json, sys
import jax
import neurorat
from neurorat.experiments.plus_maze.experiment import PlusMazeExperiment, PlusMazeProtocol
from neurorat.environments import PlusMaze, State

exp = PlusMazeExperiment("kinematic", protocol=PlusMazeProtocol(2, 2, 2))
env_state, brain_state = exp.initial(0)
moved = jax.jit(exp.env.step)(env_state, jax.numpy.ones(2))
print("RESULT" + json.dumps({
    "loaded": [m for m in HEAVY if m in sys.modules],
    "state": type(moved).__module__ + "." + type(moved).__name__,
}))
from neurorat.environments import RLWrapper  # the probe sees Brax once it is imported
print("RESULT" + json.dumps({"loaded": [m for m in HEAVY if m in sys.modules]}))
"""


def _results():
    code = f"HEAVY = {HEAVY!r}\n" + KINEMATIC
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                            timeout=300)  # fmt: skip
    assert result.returncode == 0, result.stderr
    return [
        json.loads(line[len("RESULT") :])
        for line in result.stdout.splitlines()
        if line.startswith("RESULT")
    ]


def test_a_kinematic_rat_loads_no_brax_and_the_rl_wrappers_do():
    kinematic, wrappers = _results()
    assert kinematic["loaded"] == [], f"a kinematic run imported {kinematic['loaded']}"
    assert kinematic["state"] == "neurorat.environments.base.State"
    assert "brax" in wrappers["loaded"] and "mujoco" in wrappers["loaded"]
