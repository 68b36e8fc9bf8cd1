"""The rat's brain (Koene et al.): sensory processing, parahippocampus, hippocampus, amygdala,
dorsal and ventral basal ganglia and motor processing, as one pure step function."""

from neurorat.agent.brain import (
    FIXED_ACTIONS,
    ORIENTING,
    BrainConfig,
    BrainParams,
    BrainState,
    RatBrain,
    brain_circuit,
)
from neurorat.agent.sensory import SECTORS

__all__ = [
    "FIXED_ACTIONS",
    "ORIENTING",
    "SECTORS",
    "BrainConfig",
    "BrainParams",
    "BrainState",
    "RatBrain",
    "brain_circuit",
]
