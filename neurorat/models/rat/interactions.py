"""Brain parameters checked together where they interact, before anything is built.

Each parameter's own range (:mod:`neurorat.parameters`, ``docs/brain.md``) is one in which the
model runs. Some values are only meaningful together:

* ``brain.control_dt`` on Brax physics is a whole number of the 5 ms physics steps;
* ``brain.control_dt`` of a spiking rat (``brain.neurons=lif``) is a whole number of the
  0.1 ms spiking steps (:func:`neurorat.models.rat.config.circuit_substeps`).
* ``brain.spike_record='times'`` asks a spiking rat (``brain.neurons=lif``) for its spike
  times (:func:`neurorat.models.rat.config.check_config`).

:func:`check_together` refuses a combination that does not fit with a
:class:`~neurorat.parameters.ParameterError` naming both sides.
"""

from __future__ import annotations

import math

from neurorat.parameters import ParameterError

PHYSICS_DT = 0.005
"""Brax's physics step, s (:data:`neurorat.environments.mjcf.PHYSICS_DT`)."""


def check_together(config, physics: str | None = None) -> None:
    """Refuse a :class:`~neurorat.models.rat.config.BrainConfig` whose values do not fit together, or
    with ``physics`` (``"kinematic"`` or ``"brax"``)."""
    from neurorat.models.rat.config import check_config

    dt = float(config.control_dt)
    if physics == "brax":
        frames = round(dt / PHYSICS_DT)
        if frames < 1 or not math.isclose(frames * PHYSICS_DT, dt, rel_tol=1e-6):
            raise ParameterError(
                f"brain.control_dt = {dt:g} s with --physics brax: it must be a whole number of "
                f"Brax's {PHYSICS_DT * 1e3:g} ms physics steps (e.g. "
                f"{max(1, frames) * PHYSICS_DT:g})"
            )
    check_config(config)  # a spiking rat: a whole number of 0.1 ms steps; spike times of one
