"""Model content built from circuits, apart from the framework that builds and runs it (as Nengo
keeps ``nengo/networks`` apart from ``nengo/builder``): the basal ganglia of Gurney, Prescott &
Redgrave (2001) and its variants (:mod:`.basal_ganglia`), their spiking form
(:mod:`.spiking_basal_ganglia`), and the rat's brain of Koene et al. (:mod:`.rat`, one file per
area)."""

from neurorat._core.lazy import lazy_attributes

__getattr__, __dir__, __all__ = lazy_attributes(
    __name__,
    {
        "VARIANTS": "neurorat.models.gpr",
        "basal_ganglia": "neurorat.models.gpr",
        "spiking_circuit": "neurorat.models.spiking_basal_ganglia",
        "BrainConfig": "neurorat.models.rat",
        "RatBrain": "neurorat.models.rat",
        "brain_circuit": "neurorat.models.rat",
    },
    modules=("rat",),
)
