"""``neurorat export RECORDING.nc --format nwb --out FILE.nwb|DIR``: a recording as NWB files.

RECORDING is a ``recording.nc`` (``neurorat run``), a ``selection.nc`` (``neurorat
selection``), a saved ``neurorat.simulate`` result or a ``study.nc`` made with ``--record``.
Each run (condition x seed) becomes one NWB file: ``--out`` ending in ``.nwb`` takes a recording
of one run (or the run picked with ``--condition`` / ``--seed``); any other ``--out`` is a folder
that receives ``<stem>_<condition>_seed<seed>.nwb`` per run. ``--dandi DIR`` instead writes a Dandiset: the
files arranged by DANDI's own ``dandi organize`` under ``DIR`` with a ``dandiset.yaml``. The
layout of the files is in ``docs/recordings.md`` ("NWB export"). Everything is checked before
anything is written.
"""

from __future__ import annotations

from pathlib import Path

import click

from neurorat.cli._common import SEED, interruptible, kept_files, read_recording
from neurorat.cli._output import OutputPath, check_output_file, prepare_output

FORMATS = ("nwb",)
"""The formats ``--format`` may name."""


@click.command("export")
@click.argument("recording", type=click.Path(exists=True, dir_okay=False, path_type=Path))
@click.option("--format", "fmt", default="nwb", show_default=True, metavar="FORMAT",
              help="Format to write: nwb (Neurodata Without Borders 2, one file per run).")  # fmt: skip
@click.option("--out", type=OutputPath(path_type=Path), default=None,
              help="A .nwb file (a recording of one run), or a folder for one file per run.")  # fmt: skip
@click.option("--dandi", "dandiset", type=OutputPath(path_type=Path), default=None,
              metavar="DIR", help="Write the files as a DANDI-organised Dandiset in DIR "
              "(dandiset.yaml, sub-<subject>/sub-<subject>_ses-<session>_<modality>.nwb, "
              "arranged by `dandi organize`), which `dandi validate DIR` checks; a rat's "
              "recording only (DANDI arranges files by subject).")  # fmt: skip
@click.option("--condition", default=None, help="Export only this condition of a study.")
@click.option("--seed", default=None, type=SEED, help="Export only this seed of a study.")
def export(recording, fmt, out, dandiset, condition, seed):
    """Export a recording (from `neurorat run`, `neurorat selection`, `neurorat.simulate`, or a
    study run with --record) to NWB: one file per condition x seed, or with --dandi a
    DANDI-organised folder."""
    from neurorat._core.names import unknown_name_message

    if fmt.lower() not in FORMATS:
        raise click.BadParameter(
            unknown_name_message("format", fmt, FORMATS), param_hint="'--format'"
        )
    if (out is None) == (dandiset is None):
        raise click.UsageError("give exactly one of --out FILE.nwb|DIR and --dandi DIR")
    try:
        from neurorat.exchange import nwb

        nwb._pynwb()
    except ImportError as error:
        raise click.ClickException(str(error)) from None
    if dandiset is not None:
        _require_dandi()
    ds = read_recording(recording)
    target = out if out is not None else dandiset / ".neurorat-export"
    try:
        plan = nwb.plan_nwb(ds, target, stem=recording.stem, condition=condition, seed=seed)
    except nwb.ExportError as error:
        raise click.UsageError(f"cannot export {recording}: {error}") from None
    if dandiset is not None:
        if nwb.identifiers(plan[0][0], ds.attrs)["subject_id"] is None:
            raise click.BadParameter(
                f"{recording} records a circuit simulated without an animal (no subject); DANDI "
                "arranges files by subject: export it with --out instead",
                param_hint="'--dandi'",
            )
        options = {"recording": str(recording), "format": fmt.lower(), "condition": condition,
                   "seed": seed, "dandi": True}  # fmt: skip
        folder = prepare_output(dandiset, "export", options, param_hint="'--dandi'")
    elif out.suffix.lower() == ".nwb":
        check_output_file(out, (".nwb",))
        folder = out.parent
    else:
        options = {"recording": str(recording), "format": fmt.lower(), "condition": condition,
                   "seed": seed}  # fmt: skip
        folder = prepare_output(out, "export", options)
    written: list[Path] = []
    with interruptible(lambda: kept_files(folder, written)):
        for run, path in plan:
            written.append(nwb.write_nwb(run, path, ds.attrs))
        if dandiset is not None:
            from neurorat.exchange.dandi import organise

            written = organise(written, dandiset, ds.attrs)
    for path in written:
        click.echo(f"wrote {path}")


def _require_dandi() -> None:
    try:
        import dandi.organize  # noqa: F401
    except ImportError:
        raise click.ClickException(
            "--dandi needs the DANDI client: pip install 'neurorat[exchange]' (or pip install "
            "dandi)"
        ) from None
