"""Lesion studies: groups of animals (conditions x seeds) run as vmapped batches, resumable.

Public API::

    study(protocol, conditions, seeds=None, physics="kinematic", *, out=None, batch_size=16,
          scheduler=None, ...)
    plan_study(...) -> StudyPlan       validate and size a study without running it (lazily)
    run_study(plan, scheduler=None)    run a plan (refused when it does not fit in memory/disk)
    load_study(path)                   read DIR/study.nc
    StudyError                         a misconfigured study or a mismatched output folder
    replication_table(ds) / format_replication(table) / REPLICATION_CONDITIONS
                                       the replication's measures with 95% CIs
                                       (neurorat.studies.replication, loaded on first use)

Seeds are a count (``20``), a ``range``, a list, or text ``"20"``, ``"1000-1099"``,
``"3,5,8"``. ``scheduler`` (a Dask scheduler address, ``distributed.Client`` or cluster) runs
the batches as Dask tasks (:mod:`neurorat.studies.distributed`, imported only then). The user's
guides are ``docs/lesions.md`` and ``docs/scaling.md``.
"""

from neurorat.errors import StudyError
from neurorat.studies.plan import StudyPlan, plan_study
from neurorat.studies.protocols import PROTOCOLS
from neurorat.studies.results import load_study, study_attr
from neurorat.studies.run import run_study, study

_REPLICATION = ("REPLICATION_CONDITIONS", "format_replication", "replication_dict",
                "replication_table")  # fmt: skip

__all__ = [
    *_REPLICATION,
    "PROTOCOLS",
    "StudyError",
    "StudyPlan",
    "load_study",
    "plan_study",
    "run_study",
    "study",
    "study_attr",
]


def __getattr__(name):
    if name in _REPLICATION:
        from neurorat.studies import replication

        return getattr(replication, name)
    raise AttributeError(f"module 'neurorat.studies' has no attribute {name!r}")
