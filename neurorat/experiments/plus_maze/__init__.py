"""The differentially rewarded plus-maze task in closed loop (Koene et al., sec. 4 and 5): the
experiment (:mod:`.experiment`), what a run records (:mod:`.records`), its metrics
(:mod:`.metrics`) and figures (:mod:`.plots`)."""

from neurorat._core.lazy import lazy_attributes

__getattr__, __dir__, __all__ = lazy_attributes(
    __name__,
    {
        "PlusMazeExperiment": "neurorat.experiments.plus_maze.experiment",
        "PlusMazeProtocol": "neurorat.experiments.plus_maze.experiment",
        "plus_maze_metrics": "neurorat.experiments.plus_maze.metrics",
    },
    modules=("experiment", "metrics", "plots", "records"),
)
