"""The rat's brain (Koene et al.): sensory processing, parahippocampus, hippocampus, amygdala,
dorsal and ventral basal ganglia and motor processing, as one pure step function. Names load on
first use (:mod:`.modes` imports without JAX)."""

from neurorat._core.lazy import lazy_attributes

__getattr__, __dir__, __all__ = lazy_attributes(
    __name__,
    {
        **dict.fromkeys(
            (
                "FIXED_ACTIONS",
                "ORIENTING",
                "BrainConfig",
                "BrainParams",
                "BrainState",
                "RatBrain",
                "brain_circuit",
            ),
            "neurorat.models.rat.brain",
        ),  # fmt: skip
        "SECTORS": "neurorat.models.rat.sensory",
        "MotorMode": "neurorat.models.rat.modes",
        "MODE_LABELS": "neurorat.models.rat.modes",
    },
    modules=("amygdala", "brain", "hippocampus", "modes", "motor", "parahippocampus", "sensory"),
)
