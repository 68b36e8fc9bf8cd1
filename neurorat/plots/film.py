"""The rat's run as a film: the maze from above and the brain's selection, frame by frame.

:func:`film` draws a plus-maze recording (``neurorat run``'s ``recording.nc``) as a matplotlib
``FuncAnimation``; :func:`write_film` writes it with matplotlib's own writers: GIF (pillow),
HTML (the ``jshtml`` writer: one self-contained page with the frames and a player) or MP4
(ffmpeg, taken from the ``imageio-ffmpeg`` wheel). Each frame shows

- the maze (walls, the four panels lit or grey, landmarks, the centre lamp) and the rat: its
  body and heading, its field of view (a wedge of +-160 deg, the eyes' half field
  :data:`~neurorat.environments.vision.HALF_FIELD`) and its three whiskers (left, right, front,
  drawn red as far as they touch, ``sensor_whiskers``), its path so far;
- the place cells recruited so far, each at the place where it was recruited (the true
  position at ``place_recruited_at``), its size its firing (``place_cells``), its colour the
  value learnt for it so far (``learnt_place_value``);
- beside the maze, the dorsal and ventral GPi outputs as bars (low: the channel dis-inhibited,
  selected) and the motor mode, with the stage and the time.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import matplotlib
import matplotlib.artist

matplotlib.use("Agg")  # noqa: E402 (films are written to files)
import matplotlib.pyplot as plt
import numpy as np
from matplotlib import animation
from matplotlib.patches import Circle, Wedge

FORMATS = (".gif", ".html", ".mp4")
"""The film formats :func:`write_film` writes."""

NEEDED = ("x", "y", "yaw", "lit", "dorsal.gpi", "ventral.gpi", "mode", "stage")
"""The recording's variables a film needs (a full plus-maze recording holds them)."""

WHISKER_BEARINGS = (math.radians(60.0), math.radians(-60.0), 0.0)
"""The directions the left, right and front whiskers are drawn in (rat frame)."""

FPS = 20
"""Frames per second: one control step of 50 ms per frame plays in real time."""


class FilmError(ValueError):
    """The recording or the options cannot make a film; the message says why."""


def check_recording(ds, start=None, stop=None):
    """The steps ``(first, last + 1)`` of ``ds`` between ``start`` and ``stop`` seconds (the
    whole recording by default); raises :class:`FilmError` for a recording without the
    variables a film needs (:data:`NEEDED`) or a window outside it."""
    missing = [v for v in NEEDED if v not in ds.variables]
    if missing:
        raise FilmError(
            "not a full plus-maze recording (neurorat run ... --out; missing "
            + ", ".join(missing)
            + ")"
        )
    time = np.asarray(ds.time.values, float)
    first = 0 if start is None else int(np.searchsorted(time, float(start), "left"))
    last = len(time) if stop is None else int(np.searchsorted(time, float(stop), "right"))
    if start is not None and stop is not None and not float(start) < float(stop):
        raise FilmError(f"--from {start:g} must be before --to {stop:g}")
    if last <= first:
        raise FilmError(
            f"no step of the recording lies in {start if start is not None else time[0]:g} .. "
            f"{stop if stop is not None else time[-1]:g} s (it runs {time[0]:g} .. "
            f"{time[-1]:g} s)"
        )
    return first, last


def film(ds, start=None, stop=None, *, every: int = 1, on_frame=None):
    """The ``FuncAnimation`` of ``ds`` from ``start`` to ``stop`` seconds, one frame every
    ``every`` control steps; ``on_frame(k)`` is called as frame ``k`` is drawn (a writer may
    draw a frame twice). Returns ``(animation, figure, frames)``."""
    from neurorat.environments.maze import Maze
    from neurorat.environments.plot import plot_maze
    from neurorat.environments.vision import HALF_FIELD

    first, last = check_recording(ds, start, stop)
    steps = np.arange(first, last, max(int(every), 1))
    x, y, yaw = (np.asarray(ds[v].values, float) for v in ("x", "y", "yaw"))
    lit = np.asarray(ds.lit.values, bool)
    whiskers = (np.asarray(ds.sensor_whiskers.values, float) if "sensor_whiskers" in ds
                else np.zeros((len(x), 3)))  # fmt: skip
    dorsal, ventral = np.asarray(ds["dorsal.gpi"].values), np.asarray(ds["ventral.gpi"].values)
    mode = np.asarray(ds["mode"].values, int)
    labels = json.loads(ds.attrs.get("mode_labels", "[]")) or [str(m) for m in range(4)]
    stage = np.asarray(ds.stage.values).astype(str)
    time = np.asarray(ds.time.values, float)
    cells = np.asarray(ds.place_cells.values, float) if "place_cells" in ds else None
    values = np.asarray(ds.learnt_place_value.values, float) if "learnt_place_value" in ds else None
    recruited = (np.asarray(ds.place_recruited_at.values, int) if "place_recruited_at" in ds
                 else None)  # fmt: skip

    maze = Maze()
    fig = plt.figure(figsize=(9.6, 5.4), dpi=80)
    grid = fig.add_gridspec(3, 2, width_ratios=(1.25, 1), hspace=0.6, wspace=0.25)
    ax = fig.add_subplot(grid[:, 0])
    plot_maze(maze, ax)
    ax.get_legend().remove()
    ax.set_title("")
    panels = [line for line in ax.lines if line.get_linewidth() == 6][:4]
    colours = [line.get_color() for line in panels]
    path = ax.plot([], [], color="tab:blue", lw=0.8, alpha=0.6)[0]
    radius = maze.robot.body_radius
    body = Circle((0, 0), radius, fc="0.85", ec="k", zorder=5)
    ax.add_patch(body)
    view = Wedge((0, 0), 0.45, 0, 0, fc="gold", alpha=0.18, zorder=4)
    ax.add_patch(view)
    heading = ax.plot([], [], "k-", lw=1.5, zorder=6)[0]
    whisker_lines = [ax.plot([], [], "-", lw=1.2, zorder=6)[0] for _ in WHISKER_BEARINGS]
    scatter = None
    if cells is not None and recruited is not None:
        where = np.clip(recruited, 0, len(x) - 1)
        places = np.stack([x[where], y[where]], axis=1)
        scatter = ax.scatter(places[:, 0], places[:, 1], s=np.zeros(len(places)),
                             c=np.zeros(len(places)), cmap="viridis", vmin=0.0,
                             vmax=max(float(np.nanmax(values)) if values is not None else 1.0,
                                      1e-6), edgecolors="k", linewidths=0.3,
                             zorder=3)  # fmt: skip
        fig.colorbar(scatter, ax=ax, shrink=0.5, label="learnt place value")
    title = ax.set_title("", fontsize=10)

    def bars(row, data, names, label):
        axis = fig.add_subplot(grid[row, 1])
        drawn = axis.bar(range(data.shape[1]), data[steps[0]], color="tab:purple")
        axis.set_ylim(0, max(float(np.nanmax(data)), 0.05) * 1.1)
        axis.set_xticks(range(data.shape[1]), names, rotation=30, ha="right", fontsize=7)
        axis.set_title(label, fontsize=9)
        return drawn

    dorsal_bars = bars(0, dorsal, list(ds.dorsal_channel.values), "dorsal GPi (low: selected)")
    ventral_bars = bars(1, ventral, list(ds.ventral_channel.values), "ventral GPi (low: selected)")
    info = fig.add_subplot(grid[2, 1])
    info.axis("off")
    mode_text = info.text(0.0, 0.7, "", fontsize=11)
    time_text = info.text(0.0, 0.25, "", fontsize=10)

    def draw(k):
        i = steps[k]
        path.set_data(x[first : i + 1], y[first : i + 1])
        body.center = (x[i], y[i])
        view.set_center((x[i], y[i]))
        view.set_theta1(math.degrees(yaw[i] - HALF_FIELD))
        view.set_theta2(math.degrees(yaw[i] + HALF_FIELD))
        heading.set_data([x[i], x[i] + 1.6 * radius * math.cos(yaw[i])],
                         [y[i], y[i] + 1.6 * radius * math.sin(yaw[i])])  # fmt: skip
        reach = radius + maze.robot.whisker_reach
        for line, bearing, touch in zip(whisker_lines, WHISKER_BEARINGS, whiskers[i], strict=True):
            angle = yaw[i] + bearing
            line.set_data([x[i], x[i] + reach * math.cos(angle)],
                          [y[i], y[i] + reach * math.sin(angle)])  # fmt: skip
            line.set_color("red" if touch > 0 else "0.3")
        for line, colour, on in zip(panels, colours, lit[i], strict=True):
            line.set_color(colour if on else (0.6, 0.6, 0.6, 1.0))
        if scatter is not None:
            known = recruited >= 0
            known &= recruited <= i
            scatter.set_sizes(np.where(known, 8 + 120 * np.clip(cells[i], 0, 1), 0))
            if values is not None:
                scatter.set_array(values[i])
        for drawn, heights in ((dorsal_bars, dorsal[i]), (ventral_bars, ventral[i])):
            for patch, h in zip(drawn, heights, strict=True):
                patch.set_height(h)
        label = labels[mode[i]] if 0 <= mode[i] < len(labels) else str(mode[i])
        mode_text.set_text(f"motor mode: {label}")
        time_text.set_text(f"stage {stage[i]}, t = {time[i]:.2f} s (step {i})")
        title.set_text(f"{stage[i]}  t = {time[i]:.2f} s")
        if on_frame is not None:
            on_frame(k)
        return []

    dynamic = [path, body, view, heading, *whisker_lines, *panels, title, mode_text, time_text,
               *dorsal_bars, *ventral_bars] + ([scatter] if scatter is not None else [])  # fmt: skip
    _freeze_background(fig, dynamic)
    anim = animation.FuncAnimation(fig, draw, frames=len(steps), interval=1000 / FPS, blit=False)
    return anim, fig, len(steps)


class _Background(matplotlib.artist.Artist):
    """The static part of a frame, drawn once and copied back into each new frame (the Agg
    renderer's ``restore_region``, matplotlib's blitting primitive)."""

    def __init__(self, region):
        super().__init__()
        self.region = region
        self.set_zorder(-100)

    def draw(self, renderer):
        renderer.restore_region(self.region)


def _freeze_background(fig, dynamic) -> None:
    """Draw everything that does not change (walls, landmarks, axes, tick labels, colour bar)
    once, hide it, and copy that picture into every frame before the artists that change are
    drawn: a full redraw spends most of its time rasterising the same text again."""
    for artist in dynamic:
        artist.set_visible(False)
    fig.canvas.draw()
    region = fig.canvas.copy_from_bbox(fig.bbox)
    keep = {id(a) for a in dynamic}
    for ax in fig.axes:
        ax.set_axis_off()
        ax.patch.set_visible(False)
        for artist in [*ax.lines, *ax.patches, *ax.texts, *ax.collections, *ax.images]:
            if id(artist) not in keep:
                artist.set_visible(False)
        if ax.title is not None and id(ax.title) not in keep:
            ax.title.set_visible(False)
    fig.patch.set_visible(False)
    fig.add_artist(_Background(region))
    for artist in dynamic:
        artist.set_visible(True)


def write_film(ds, out, start=None, stop=None, *, every: int = 1, meter=None) -> Path:
    """Write the film of ``ds`` (see :func:`film`) to ``out`` (``.gif``, ``.html`` or ``.mp4``)
    at :data:`FPS` frames per second divided by ``every`` (real time); returns ``out``.
    ``meter`` (a progress meter, :mod:`neurorat.runtime.progress`) shows the frames drawn. The
    file appears only when complete (written next to it, then moved)."""
    from neurorat._core.atomic import atomic_path

    out = Path(out)
    suffix = out.suffix.lower()
    if suffix not in FORMATS:
        raise FilmError(f"{str(out)!r} has extension {suffix!r}; expected one of {FORMATS}")
    frames = len(range(*check_recording(ds, start, stop), max(int(every), 1)))
    progress = None if meter is None else meter.start(frames, out.name, unit="frame")
    drawn = [0]

    def on_frame(k):
        if progress is not None and k >= drawn[0]:
            progress.update(k + 1 - drawn[0])
            drawn[0] = k + 1

    anim, fig, _ = film(ds, start, stop, every=every, on_frame=on_frame)
    fps = max(FPS / max(int(every), 1), 1.0)
    try:
        if suffix == ".gif":
            writer = animation.PillowWriter(fps=fps)
        elif suffix == ".html":
            writer = animation.HTMLWriter(fps=fps, embed_frames=True, default_mode="once")
        else:
            import imageio_ffmpeg

            matplotlib.rcParams["animation.ffmpeg_path"] = imageio_ffmpeg.get_ffmpeg_exe()
            writer = animation.FFMpegWriter(fps=fps, codec="libx264",
                                            extra_args=["-pix_fmt", "yuv420p"])  # fmt: skip
        with atomic_path(out) as tmp:
            target = tmp.with_suffix(suffix)
            anim.save(str(target), writer=writer)
            target.replace(tmp)
    finally:
        plt.close(fig)
        if progress is not None:
            progress.close()
    return out
