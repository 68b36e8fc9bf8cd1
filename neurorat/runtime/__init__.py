"""The runtime: the one place a run happens.

Every run (``simulate``, the selection experiments, the plus-maze closed loop, the studies'
batches, the brain's resting-level calibration) is a scan of a pure step over time, cut into
compiled chunks (:mod:`.chunks`: a progress meter moves, a signal stops the run between chunks,
each chunk's outputs leave the device as it finishes), over lanes of a batch (:mod:`.lanes`),
compiled as one CPU kernel where that is faster (:mod:`.kernels`), kept on disk as a traced
program where a later process should not trace it again (:mod:`.export`), with JAX's persistent
compilation cache switched on explicitly (:mod:`.cache`).
"""

from neurorat._core.lazy import lazy_attributes

__getattr__, __dir__, __all__ = lazy_attributes(
    __name__,
    {
        "enable_compilation_cache": "neurorat.runtime.cache",
        "memory_maps": "neurorat.runtime.memory",
        "NoProgressMeter": "neurorat.runtime.progress",
        "Program": "neurorat.runtime.loop",
        "Recording": "neurorat.runtime.recording",
        "release_compiled_programs": "neurorat.runtime.memory",
        "TextProgressMeter": "neurorat.runtime.progress",
        "TqdmProgressMeter": "neurorat.runtime.progress",
        "run": "neurorat.runtime.loop",
        "simulate": "neurorat.runtime.simulation",
    },
)
