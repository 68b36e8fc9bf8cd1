"""The named values of the plus-maze task, each defined once (Koene et al., sec. 2.1, 4 and 5).

Physics backends, protocol stages, arms, rewards and motor modes are read from here by the
environment, the brain, the experiment, the recordings, the studies, the plots and the command
line. The module imports nothing heavy (no JAX, no Brax), so the CLI can build its options from
it before anything is loaded.
"""

from __future__ import annotations

import enum

from neurorat._names import unknown_name_message

#: Physics backends of the plus maze: exact differential-drive kinematics in pure JAX, or a
#: Brax (MJX) rigid-body model of the rat robot.
PHYSICS = ("kinematic", "brax")
#: The physics every entry point uses unless told otherwise (the library, the experiment
#: classes, studies and the CLI; ``make run`` asks for Brax explicitly). Kinematics is exact for
#: a differential drive on a flat floor and about 100x faster than Brax.
DEFAULT_PHYSICS = "kinematic"

#: The three stages of the plus-maze protocol, in order (Koene et al., sec. 4): the untrained
#: pre-training test, guided training, and the recall test.
PRETRAINING, TRAINING, RECALL = "pretraining", "training", "recall"
STAGES = (PRETRAINING, TRAINING, RECALL)

#: Compass names of the arms, in arm order (arm 0 points east, +x; arm 1 north, +y; ...).
ARM_NAMES = ("east", "north", "west", "south")

#: Reward magnitude of each arm in arm order (the seed paper's 7, 5, 3, 1; Koene et al., sec. 4).
#: The experiment permutes them over the arms per seed.
DEFAULT_REWARDS = (7.0, 5.0, 3.0, 1.0)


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


def check_physics(physics) -> str:
    """``physics`` if it names a backend of :data:`PHYSICS`, else a ``ValueError`` naming the
    nearest backend."""
    if not isinstance(physics, str) or physics not in PHYSICS:
        raise ValueError(unknown_name_message("physics", str(physics), PHYSICS))
    return physics
