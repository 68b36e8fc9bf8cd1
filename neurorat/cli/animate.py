"""``neurorat animate REC.nc --out run.gif|.html|.mp4``: the rat's run as a film.

The maze from above with the rat (its field of view and whiskers), the lit panels, the place
cells as they fire and the values learnt for them; beside it the dorsal and ventral GPi bars and
the motor mode, frame by frame, with the stage and the time (``neurorat.plots.film``). The output
is checked before any drawing (extension, writable folder), as is the window.
"""

from __future__ import annotations

from pathlib import Path

import click

from neurorat.cli._common import Finite, interruptible, read_recording
from neurorat.cli._output import check_output_file

PROGRESS_FROM = 50
"""Films of more frames than this show a progress bar (on stderr)."""


@click.command("animate")
@click.argument("recording", type=click.Path(exists=True, dir_okay=False, path_type=Path))
@click.option("--out", type=click.Path(path_type=Path), required=True,
              help="The film: .gif (pillow), .html (a page that plays itself) or .mp4 "
              "(ffmpeg from imageio-ffmpeg).")  # fmt: skip
@click.option("--from", "start", type=Finite(min=0.0), default=None, metavar="SECONDS",
              help="Start of the window (s of the recording's time; default: its start).")  # fmt: skip
@click.option("--to", "stop", type=Finite(min=0.0), default=None, metavar="SECONDS",
              help="End of the window (s; default: the recording's end).")  # fmt: skip
@click.option("--every", type=click.IntRange(min=1), default=1, show_default=True,
              help="Draw one frame every N control steps (the film stays in real time).")  # fmt: skip
@click.option("--progress/--no-progress", default=True, show_default=True,
              help=f"Show a progress bar for films of more than {PROGRESS_FROM} frames.")  # fmt: skip
def animate(recording, out, start, stop, every, progress):
    """Draw a plus-maze recording (neurorat run ... --out DIR: DIR/recording.nc) as a film."""
    from neurorat.plots.film import FORMATS, FilmError, check_recording, write_film

    check_output_file(out, FORMATS)
    ds = read_recording(recording)
    try:
        first, last = check_recording(ds, start, stop)
    except FilmError as error:
        raise click.BadParameter(str(error), param_hint="RECORDING / --from / --to") from None
    frames = len(range(first, last, every))
    meter = None
    if progress and frames > PROGRESS_FROM:
        from neurorat.runtime.progress import TqdmProgressMeter

        meter = TqdmProgressMeter()
    with interruptible(lambda: f"no film was written ({out} is written when complete)"):
        write_film(ds, out, start, stop, every=every, meter=meter)
    click.echo(f"wrote {out} ({frames} frames, {ds.time.values[first]:.2f}-"
               f"{ds.time.values[last - 1]:.2f} s)")  # fmt: skip
