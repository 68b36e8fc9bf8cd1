"""Recordings: what a run records, declared once (:mod:`.schema`: dims, coordinates, variables
and attrs, their units and meaning), and xarray Datasets kept as NetCDF (:mod:`.netcdf`:
``save``, ``load``, provenance)."""

from neurorat._core.lazy import lazy_attributes

__getattr__, __dir__, __all__ = lazy_attributes(
    __name__,
    {
        "Attr": "neurorat.recordings.schema",
        "Dim": "neurorat.recordings.schema",
        "Schema": "neurorat.recordings.schema",
        "Variable": "neurorat.recordings.schema",
        "load": "neurorat.recordings.netcdf",
        "save": "neurorat.recordings.netcdf",
    },
)
