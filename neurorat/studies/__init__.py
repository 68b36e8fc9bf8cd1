"""Lesion studies: groups of animals (conditions x seeds) run as vmapped batches, resumable.

Public API::

    study(protocol, conditions, seeds, physics="kinematic", *, out=None, batch_size=16, ...)
    plan_study(...) -> StudyPlan       validate and size a study without running it
    run_study(plan)                    run a plan
    load_study(path)                   read DIR/study.nc
    StudyError                         a misconfigured study or a mismatched output folder

The user's guide is ``docs/lesions.md``.
"""

from neurorat.studies.core import (
    StudyPlan,
    load_study,
    plan_study,
    run_study,
    study,
    study_attr,
)
from neurorat.studies.protocols import PROTOCOLS, StudyError

__all__ = [
    "PROTOCOLS",
    "StudyError",
    "StudyPlan",
    "load_study",
    "plan_study",
    "run_study",
    "study",
    "study_attr",
]
