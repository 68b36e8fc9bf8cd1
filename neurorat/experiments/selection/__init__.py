"""The basal ganglia selection experiments: the standard five-phase schedule and the two-channel
efficiency sweep (:mod:`.experiment`), their spiking read-outs (:mod:`.spiking`) and figures
(:mod:`.plots`)."""

from neurorat._core.lazy import lazy_attributes

_NAMES = ("efficiency_sweep", "format_phase_table", "phase_table", "selection_schema",
          "standard_experiment", "standard_schedule", "RECORDING", "PHASES", "PHASE_DURATION",
          "SWEEP_STEP")  # fmt: skip
__getattr__, __dir__, __all__ = lazy_attributes(
    __name__,
    {
        **dict.fromkeys(_NAMES, "neurorat.experiments.selection.experiment"),
        "plot_selection": "neurorat.experiments.selection.plots",
        "plot_sweep": "neurorat.experiments.selection.plots",
        "spiking_experiment": "neurorat.experiments.selection.spiking",
        "spiking_sweep": "neurorat.experiments.selection.spiking",
        "phase_means": "neurorat.experiments.selection.spiking",
    },
    modules=("experiment", "plots", "spiking"),
)
