"""A study's result: the Dataset assembled from its finished runs (dims ``condition`` and
``seed``), and reading it back."""

from __future__ import annotations

import json
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import xarray as xr

from neurorat.errors import StudyError
from neurorat.recordings.netcdf import json_attr, provenance
from neurorat.studies import store

if TYPE_CHECKING:
    from neurorat.studies.plan import StudyPlan


def assemble(plan: StudyPlan, runs: dict) -> xr.Dataset:
    """The study Dataset (dims ``condition``, ``seed``) from finished runs
    ``(lesion_key, seed) -> (batch Dataset, index)``."""
    names = list(plan.conditions)
    keys = [store.lesion_key(lesion) for lesion in plan.conditions.values()]
    datasets, offsets, total = [], {}, 0
    index = np.empty((len(keys), len(plan.seeds)), np.int64)  # cell -> row of all batches' runs
    for c, (key, lesion) in enumerate(zip(keys, plan.conditions.values(), strict=True)):
        for s, seed in enumerate(plan.seeds):
            found = runs.get((key, seed))
            if found is None:
                raise StudyError(f"run {lesion} / seed {seed} is missing from the study")
            ds, i = found
            if id(ds) not in offsets:
                offsets[id(ds)] = total
                datasets.append(ds)
                total += ds.sizes["run"]
            index[c, s] = offsets[id(ds)] + i
    first_ds = datasets[0]
    data = {}
    rec_names = [v for v in first_ds.data_vars if str(v).startswith("rec_")]
    for var in first_ds.data_vars:
        if var in rec_names:
            continue
        values = np.concatenate([ds[var].values for ds in datasets])[index]
        dims = ("condition", "seed", *first_ds[var].dims[1:])
        data[var] = xr.DataArray(values, dims=dims)
        doc = plan.protocol.metric_docs.get(str(var))
        if doc is not None:
            data[var].attrs["long_name"] = doc[0]
            if doc[1]:
                data[var].attrs["units"] = doc[1]
    seeds = np.fromiter(plan.seeds, np.int64, count=len(plan.seeds))
    coords = {
        "condition": names,
        "seed": seeds,
        "lesion": ("condition", [str(lesion) for lesion in plan.conditions.values()]),
    }
    for dim, labels in plan.protocol.coords.items():
        if dim in first_ds.dims:
            coords[dim] = labels
    ds = xr.Dataset(data, coords=coords)
    if rec_names:

        def recording(key, seed):
            batch, i = runs[(key, seed)]
            return batch[rec_names].isel(run=i, drop=True)

        recordings = xr.concat(
            [
                xr.concat([recording(key, seed) for seed in plan.seeds], dim="seed",
                          coords="minimal", compat="override")
                for key in keys
            ],
            dim="condition", coords="minimal", compat="override",
        )  # fmt: skip
        recordings = recordings.drop_vars(
            [c for c in ("lesion_key", "lesion", "seed") if c in recordings.coords]
        )
        ds = xr.merge([ds, recordings], combine_attrs="override")
    p = plan.protocol
    ds.attrs = {
        "title": f"neurorat {p.name} lesion study",
        "study_protocol": p.name,
        "physics": p.physics,
        "protocol_parameters": json_attr(p.parameters()),
        "conditions": json_attr({n: str(lesion) for n, lesion in plan.conditions.items()}),
        "parameters": json_attr(
            {n: p.parameter_values(lesion) for n, lesion in plan.conditions.items()}
        ),
        "seeds": json_attr(seeds.tolist()),
        "control": plan.control,
        "control_is_sham": int(plan.control_is_sham),
        "batch_size": plan.batch_size,
        "steps_per_run": p.steps_per_run,
        "dt": p.dt,
        "record": int(plan.record),
        "metrics": json_attr([m for m in p.metric_docs if m in ds.data_vars]),
        "key_metrics": json_attr([m for m in p.key_metrics if m in ds.data_vars]),
        **provenance(),
    }
    return ds


def load_study(path) -> xr.Dataset:
    """Read a ``study.nc`` (or the folder holding it); JSON attrs stay strings (``json.loads``)."""
    from neurorat.recordings.netcdf import load

    path = Path(path)
    if path.is_dir():
        path = store.result_path(path)
    return load(path)


def study_attr(ds: xr.Dataset, name: str):
    """A JSON attr of a study Dataset, decoded (``conditions``, ``seeds``, ...)."""
    return json.loads(ds.attrs[name])
