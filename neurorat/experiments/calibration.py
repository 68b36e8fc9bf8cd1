"""The brain's calibration: the resting GPi output of its basal ganglia loops at zero salience.

The motor area selects a channel when its GPi output falls below a fraction of its resting level
(dis-inhibition, Gurney, Prescott & Redgrave 2001), so a brain needs its loops' resting levels
before it runs. They are computed here, through the runtime (as any run is), from the loops its
configuration builds (:func:`~neurorat.models.rat.basal_ganglia.loop_circuit`), and given to the
brain (``RatBrain(..., resting=resting_levels(config))``), not computed when a brain is built.
"""

from __future__ import annotations

import functools

import jax
import numpy as np

from neurorat.circuits import compile_circuit
from neurorat.models.rat.basal_ganglia import TUNING_SEEDS, loop_circuit
from neurorat.models.rat.brain import RestingLevels
from neurorat.models.rat.config import BrainConfig, circuit_substeps
from neurorat.models.spiking_basal_ganglia import SPIKING_DT
from neurorat.runtime.loop import run
from neurorat.runtime.recording import Recording
from neurorat.runtime.simulation import circuit_program, simulate

REST_DURATION = 2.0
"""Seconds of zero salience the resting GPi output is computed over (50 time constants of the
40 ms units); a spiking loop's rest is the mean over the last :data:`REST_WINDOW` of them."""

REST_WINDOW = 1.0
"""Seconds at the end of the rest over which a spiking GPi is averaged: 25 time constants of
its 40 ms synapse, so the threshold is not one sample of a fluctuating rate."""


@functools.lru_cache(maxsize=16)
def resting_levels(config: BrainConfig | None = None) -> RestingLevels:
    """Resting GPi output of the dorsal (4) and ventral (9) basal ganglia of a brain built with
    ``config`` (default ``BrainConfig()``), at zero salience.

    A rate loop's rest is its GPi output after :data:`REST_DURATION` seconds of zero salience
    at the brain's circuit step (noise seed 0), the value
    :func:`~neurorat.analysis.selection.resting_level` reads from a simulation of the loop (the
    same bits, ``tests/experiments/test_calibration.py``); a spiking loop's is its mean decoded
    rate over the last :data:`REST_WINDOW` seconds, at the spiking step. Cached: one
    calibration per configuration in a process."""
    config = BrainConfig() if config is None else config
    loops = [loop_circuit(config, loop) for loop in TUNING_SEEDS]
    if config.neurons != "rate":
        dorsal, ventral = (_spiking_rest(bg) for bg in loops)
    else:
        dt = config.control_dt / circuit_substeps(config)
        dorsal, ventral = (_rate_rest(bg, dt) for bg in loops)
    return RestingLevels(dorsal, ventral)


def _rate_rest(bg, dt: float) -> np.ndarray:
    """The final GPi output of the rate circuit ``bg`` after :data:`REST_DURATION` seconds of
    zero salience at step ``dt``: the runtime program :func:`~neurorat.simulate` runs, from the
    state and parameters it builds, keeping only the last step."""
    c = compile_circuit(bg, dt)
    steps = int(round(REST_DURATION / dt))
    zero = np.zeros((steps, bg.inputs["salience"].size), np.float32)
    program = circuit_program(c, ("gpi",), False, False, False, "intact")
    _, records = run(program, c.params(None), c.initial_state(jax.random.PRNGKey(0)), steps,
                     inputs={"salience": zero}, recording=Recording(every=steps))  # fmt: skip
    return np.asarray(records["gpi"][-1], np.float32)


def _spiking_rest(bg) -> np.ndarray:
    """The resting GPi output of a spiking basal ganglia: the mean decoded rate over the last
    :data:`REST_WINDOW` seconds of :data:`REST_DURATION` at zero salience, at the spiking step."""
    zero = np.zeros(bg.inputs["salience"].size, np.float32)
    ds = simulate(bg, {"salience": zero}, SPIKING_DT, duration=REST_DURATION, recording=["gpi"])
    late = ds.gpi.where(ds.time > REST_DURATION - REST_WINDOW + 1e-9, drop=True)
    return np.asarray(late.mean("time").values, np.float32)


def simulated_rest(circuit, dt: float = 0.001, duration: float = REST_DURATION):
    """The resting GPi output of a basal ganglia ``circuit``: simulated for ``duration``
    seconds at ``dt`` with zero salience, the final output (a DataArray over ``channel``)."""
    zero = np.zeros(circuit.inputs["salience"].size, np.float32)
    ds = simulate(circuit, {"salience": zero}, dt, duration=duration, recording=["gpi"])
    return ds.gpi.isel(time=-1, drop=True).rename("resting_level")


def calibrated(brain):
    """``brain`` (a :class:`~neurorat.models.rat.brain.RatBrain`) with the resting levels of
    its configuration."""
    return brain.calibrated(resting_levels(brain.config))
