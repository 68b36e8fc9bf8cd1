"""The named values of the plus-maze task, each defined once (Koene et al., sec. 4 and 5).

Physics backends, protocol stages, arms and rewards are read from here by the environment, the
experiment, the recordings, the studies, the plots and the command line. The module imports nothing heavy (no JAX, no Brax), so the CLI can build its options from
it before anything is loaded.
"""

from __future__ import annotations

from neurorat._core.names import unknown_name_message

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


def check_physics(physics) -> str:
    """``physics`` if it names a backend of :data:`PHYSICS`, else a ``ValueError`` naming the
    nearest backend."""
    if not isinstance(physics, str) or physics not in PHYSICS:
        raise ValueError(unknown_name_message("physics", str(physics), PHYSICS))
    return physics
