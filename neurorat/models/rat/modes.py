"""The motor modes of the rat's brain (Koene et al., sec. 2.1), declared once: what drives the
wheels at a control step, as recorded (``mode``). Imports nothing heavy, so declarations and the
command line read it without JAX."""

from __future__ import annotations

import enum


class MotorMode(enum.IntEnum):
    """What drives the wheels at a control step (Koene et al., sec. 2.1); the recorded ``mode``.

    ``FIXED_ACTION``: a dorsal fixed action pattern; ``ORIENTING``: a ventral orienting
    movement; ``STOPPED``: no clean selection, the wheels stop while restlessness builds up;
    ``RANDOM_TURN``: restlessness reached its threshold, a random turn is under way.
    """

    FIXED_ACTION = 0
    ORIENTING = 1
    STOPPED = 2
    RANDOM_TURN = 3

    @property
    def label(self) -> str:
        """The mode's name as recorded (``"fixed_action"``, ``"orienting"``, ...)."""
        return self.name.lower()


#: Labels of the motor modes, indexed by the recorded ``mode`` value.
MODE_LABELS = tuple(mode.label for mode in MotorMode)
