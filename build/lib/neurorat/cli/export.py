"""``neurorat export RECORDING.nc --format nwb --out FILE.nwb|DIR``: a recording as NWB files.

RECORDING is a ``recording.nc`` (``neurorat run``), a ``selection.nc`` (``neurorat
selection``), a saved ``neurorat.simulate`` result or a ``study.nc`` made with ``--record``.
Each run (condition x seed) becomes one NWB file: ``--out`` ending in ``.nwb`` takes a recording
of one run (or the run picked with ``--condition`` / ``--seed``); any other ``--out`` is a folder
that receives ``<stem>_<condition>_seed<seed>.nwb`` per run. The layout of the files is in
``docs/recordings.md`` ("NWB export"). Everything is checked before anything is written.
"""

from __future__ import annotations

from pathlib import Path

import click

from neurorat.cli._common import SEED, interruptible, kept_files
from neurorat.cli._output import OutputPath, check_output_file, prepare_output

FORMATS = ("nwb",)
"""The formats ``--format`` may name."""


@click.command("export")
@click.argument("recording", type=click.Path(exists=True, dir_okay=False, path_type=Path))
@click.option("--format", "fmt", default="nwb", show_default=True, metavar="FORMAT",
              help="Format to write: nwb (Neurodata Without Borders 2, one file per run).")  # fmt: skip
@click.option("--out", type=OutputPath(path_type=Path), required=True,
              help="A .nwb file (a recording of one run), or a folder for one file per run.")  # fmt: skip
@click.option("--condition", default=None, help="Export only this condition of a study.")
@click.option("--seed", default=None, type=SEED, help="Export only this seed of a study.")
def export(recording, fmt, out, condition, seed):
    """Export a recording (from `neurorat run`, `neurorat selection`, `neurorat.simulate`, or a
    study run with --record) to NWB: one file per condition x seed."""
    from neurorat._names import unknown_name_message

    if fmt.lower() not in FORMATS:
        raise click.BadParameter(
            unknown_name_message("format", fmt, FORMATS), param_hint="'--format'"
        )
    try:
        from neurorat.exchange import nwb

        nwb._pynwb()
    except ImportError as error:
        raise click.ClickException(str(error)) from None
    from neurorat.recording import load

    try:
        ds = load(recording)
    except Exception as error:  # any unreadable file is a usage error
        raise click.BadParameter(
            f"cannot read {recording} as a NetCDF recording: {error}", param_hint="RECORDING"
        ) from None
    try:
        plan = nwb.plan_nwb(ds, out, stem=recording.stem, condition=condition, seed=seed)
    except nwb.ExportError as error:
        raise click.UsageError(f"cannot export {recording}: {error}") from None
    if out.suffix.lower() == ".nwb":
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
    for path in written:
        click.echo(f"wrote {path}")
