"""The rat's run as a film: the maze from above and the brain's selection, frame by frame.

:func:`film` draws a plus-maze recording (``neurorat run``'s ``recording.nc``) as a matplotlib
``FuncAnimation`` (for a notebook or a window); :func:`write_film` writes the same frames to a
file, drawing only what changes from one frame to the next: GIF (Pillow), HTML (matplotlib's
``HTMLWriter`` page: the frames and a player, self-contained) or MP4 (H.264 by ffmpeg, taken
from the ``imageio-ffmpeg`` wheel). matplotlib's writers draw the whole figure for every frame
(0.4 s; a whole recall stage, 3750 frames, would take half an hour), so :func:`write_film`
hands them frames it has drawn itself (``benchmarks/bench_film.py``). Each frame shows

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
import matplotlib.colors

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
    ``every`` control steps, drawn by matplotlib frame by frame (for a notebook or a window;
    :func:`write_film` writes files faster); ``on_frame(k)`` is called as frame ``k`` is drawn
    (a writer may draw a frame twice). Returns ``(animation, figure, frames)``."""
    drawing = _Drawing(ds, start, stop, every)

    def draw(k):
        drawing.update(k)
        if on_frame is not None:
            on_frame(k)
        return []

    anim = animation.FuncAnimation(
        drawing.fig, draw, frames=drawing.frames, interval=1000 / FPS, blit=False
    )
    return anim, drawing.fig, drawing.frames


class _Drawing:
    """The figure of a film and its artists; :meth:`update` sets them to frame ``k`` and
    :meth:`image` draws frame ``k`` as an RGB array.

    :meth:`image` draws only what changes: the static picture (walls, landmarks, axes, tick
    labels, colour bar) is drawn once and copied back into each frame (the Agg renderer's
    ``restore_region``, matplotlib's blitting primitive), matplotlib's Agg renderer draws the
    changing lines, patches and place cells onto it (``draw_artist``), and the bars and the
    three lines of text are painted into the picture directly (numpy, Pillow with matplotlib's
    own font): matplotlib 3.11 lays out and rasterises a text's glyphs anew for every draw
    (about 8 ms a line), and a full figure draw also lays out every axis' ticks (0.14 s)."""

    def __init__(self, ds, start, stop, every):
        from neurorat.environments.maze import Maze
        from neurorat.environments.plot import plot_maze

        first, last = check_recording(ds, start, stop)
        self.first = first
        self.steps = np.arange(first, last, max(int(every), 1))
        self.frames = len(self.steps)
        self.x, self.y, self.yaw = (np.asarray(ds[v].values, float) for v in ("x", "y", "yaw"))
        self.lit = np.asarray(ds.lit.values, bool)
        self.whiskers = (np.asarray(ds.sensor_whiskers.values, float)
                         if "sensor_whiskers" in ds else np.zeros((len(self.x), 3)))  # fmt: skip
        self.dorsal = np.asarray(ds["dorsal.gpi"].values)
        self.ventral = np.asarray(ds["ventral.gpi"].values)
        self.mode = np.asarray(ds["mode"].values, int)
        self.labels = json.loads(ds.attrs.get("mode_labels", "[]")) or [str(m) for m in range(4)]
        self.stage = np.asarray(ds.stage.values).astype(str)
        self.time = np.asarray(ds.time.values, float)
        self.cells = np.asarray(ds.place_cells.values, float) if "place_cells" in ds else None
        self.values = (np.asarray(ds.learnt_place_value.values, float)
                       if "learnt_place_value" in ds else None)  # fmt: skip
        self.recruited = (np.asarray(ds.place_recruited_at.values, int)
                          if "place_recruited_at" in ds else None)  # fmt: skip

        self.maze = maze = Maze()
        self.fig = fig = plt.figure(figsize=(9.6, 5.4), dpi=80)
        # hspace: room between the bar panels for the rotated channel names
        grid = fig.add_gridspec(3, 2, width_ratios=(1.25, 1), hspace=1.0, wspace=0.25)
        ax = fig.add_subplot(grid[:, 0])
        plot_maze(maze, ax)
        ax.get_legend().remove()
        ax.set_title("")
        from matplotlib.collections import LineCollection

        panels = [line for line in ax.lines if line.get_linewidth() == 6][:4]
        self.colours = [matplotlib.colors.to_rgba(line.get_color()) for line in panels]
        for line in panels:  # one collection draws the four panels at once
            line.remove()
        self.panels = LineCollection([line.get_xydata() for line in panels], linewidths=6,
                                     colors=self.colours, capstyle=panels[0].get_solid_capstyle(),
                                     zorder=panels[0].get_zorder())  # fmt: skip
        ax.add_collection(self.panels)
        self.path = ax.plot([], [], color="tab:blue", lw=0.8, alpha=0.6)[0]
        self.radius = maze.robot.body_radius
        self.body = Circle((0, 0), self.radius, fc="0.85", ec="k", zorder=5)
        ax.add_patch(self.body)
        self.view = Wedge((0, 0), 0.45, 0, 0, fc="gold", alpha=0.18, zorder=4)
        ax.add_patch(self.view)
        # the heading (black) and the whiskers (grey, red while touching) in one collection
        self.heading = LineCollection(np.zeros((1 + len(WHISKER_BEARINGS), 2, 2)), zorder=6,
                                      linewidths=[1.5] + [1.2] * len(WHISKER_BEARINGS))  # fmt: skip
        ax.add_collection(self.heading)
        self.scatter = None
        if self.cells is not None and self.recruited is not None:
            where = np.clip(self.recruited, 0, len(self.x) - 1)
            places = np.stack([self.x[where], self.y[where]], axis=1)
            top = float(np.nanmax(self.values)) if self.values is not None else 1.0
            self.scatter = ax.scatter(places[:, 0], places[:, 1], s=np.zeros(len(places)),
                                      c=np.zeros(len(places)), cmap="viridis", vmin=0.0,
                                      vmax=max(top, 1e-6), edgecolors="k", linewidths=0.3,
                                      zorder=3)  # fmt: skip
            fig.colorbar(self.scatter, ax=ax, shrink=0.5, label="learnt place value")
        self.title = ax.set_title("", fontsize=10)

        def bars(row, data, names, label):
            axis = fig.add_subplot(grid[row, 1])
            drawn = axis.bar(range(data.shape[1]), data[self.steps[0]], color="tab:purple")
            axis.set_ylim(0, max(float(np.nanmax(data)), 0.05) * 1.1)
            axis.set_xticks(range(data.shape[1]), names, rotation=30, ha="right", fontsize=7)
            axis.set_title(label, fontsize=9)
            return drawn

        self.dorsal_bars = bars(0, self.dorsal, list(ds.dorsal_channel.values),
                                "dorsal GPi (low: selected)")  # fmt: skip
        self.ventral_bars = bars(1, self.ventral, list(ds.ventral_channel.values),
                                 "ventral GPi (low: selected)")  # fmt: skip
        info = fig.add_subplot(grid[2, 1])
        info.axis("off")
        self.mode_text = info.text(0.0, 0.7, "", fontsize=11)
        self.time_text = info.text(0.0, 0.25, "", fontsize=10)
        self.texts = [self.title, self.mode_text, self.time_text]
        self.drawn = [self.path, self.view, self.body, self.heading, self.panels] + (
            [self.scatter] if self.scatter is not None else [])  # fmt: skip
        self.drawn.sort(key=lambda a: a.get_zorder())
        self._background = None

    # ----------------------------------------------------------------------- frame k
    def update(self, k):
        """Set every changing artist to frame ``k``."""
        from neurorat.environments.vision import HALF_FIELD

        i = self.steps[k]
        x, y, yaw, radius = self.x, self.y, self.yaw, self.radius
        self.path.set_data(x[self.first : i + 1], y[self.first : i + 1])
        self.body.center = (x[i], y[i])
        self.view.set_center((x[i], y[i]))
        self.view.set_theta1(math.degrees(yaw[i] - HALF_FIELD))
        self.view.set_theta2(math.degrees(yaw[i] + HALF_FIELD))
        reach = radius + self.maze.robot.whisker_reach
        segments = [[(x[i], y[i]), (x[i] + 1.6 * radius * math.cos(yaw[i]),
                                    y[i] + 1.6 * radius * math.sin(yaw[i]))]]  # fmt: skip
        colours = ["k"]
        for bearing, touch in zip(WHISKER_BEARINGS, self.whiskers[i], strict=True):
            angle = yaw[i] + bearing
            segments.append([(x[i], y[i]), (x[i] + reach * math.cos(angle),
                                            y[i] + reach * math.sin(angle))])  # fmt: skip
            colours.append("red" if touch > 0 else "0.3")
        self.heading.set_segments(segments)
        self.heading.set_colors(colours)
        self.panels.set_colors([colour if on else (0.6, 0.6, 0.6, 1.0)
                                for colour, on in zip(self.colours, self.lit[i], strict=True)])  # fmt: skip
        if self.scatter is not None:
            known = (self.recruited >= 0) & (self.recruited <= i)
            self.scatter.set_sizes(np.where(known, 8 + 120 * np.clip(self.cells[i], 0, 1), 0))
            if self.values is not None:
                self.scatter.set_array(self.values[i])
        for drawn, heights in ((self.dorsal_bars, self.dorsal[i]),
                               (self.ventral_bars, self.ventral[i])):  # fmt: skip
            for patch, h in zip(drawn, heights, strict=True):
                patch.set_height(h)
        mode = self.mode[i]
        label = self.labels[mode] if 0 <= mode < len(self.labels) else str(mode)
        self.mode_text.set_text(f"motor mode: {label}")
        self.time_text.set_text(f"stage {self.stage[i]}, t = {self.time[i]:.2f} s (step {i})")
        self.title.set_text(f"{self.stage[i]}  t = {self.time[i]:.2f} s")

    def image(self, k) -> np.ndarray:
        """Frame ``k`` as an ``(height, width, 4)`` uint8 RGBA array."""
        canvas = self.fig.canvas
        if self._background is None:
            self._prepare()
        self.update(k)
        canvas.restore_region(self._background)
        for artist in self.drawn:
            artist.axes.draw_artist(artist)
        frame = np.array(canvas.buffer_rgba())
        for heights, (columns, zero, per_unit, bottom, top, colour) in self._bars:
            rows = np.clip(np.round(zero - per_unit * heights[self.steps[k]]), top, bottom)
            for (x0, x1), row in zip(columns, rows.astype(int), strict=True):
                frame[min(row, zero) : max(row, zero), x0:x1, :3] = colour
        return self._paint_texts(frame)

    def _prepare(self):
        """Draw the static picture once (every changing artist hidden) and keep it; fix the
        fonts and places of the texts and the pixel columns of the bars."""
        from matplotlib import font_manager
        from PIL import ImageFont

        changing = [*self.drawn, *self.texts, *self.dorsal_bars, *self.ventral_bars]
        for artist in changing:
            artist.set_visible(False)
        canvas = self.fig.canvas
        canvas.draw()
        self._background = canvas.copy_from_bbox(self.fig.bbox)
        for artist in self.drawn:
            artist.set_visible(True)
        height = int(canvas.get_width_height()[1])
        scale = self.fig.dpi / 72.0
        self._fonts = []
        for text in self.texts:
            font = ImageFont.truetype(font_manager.findfont(text.get_fontproperties()),
                                      round(text.get_fontsize() * scale))  # fmt: skip
            x, y = text.get_transform().transform(text.get_position())
            anchor = {"left": "l", "center": "m", "right": "r"}[text.get_horizontalalignment()]
            colour = tuple(int(round(255 * c)) for c in matplotlib.colors.to_rgb(text.get_color()))
            self._fonts.append((font, (x, height - y), anchor + "s", colour))
        self._bars = []
        for data, bars in ((self.dorsal, self.dorsal_bars), (self.ventral, self.ventral_bars)):
            axis = bars.patches[0].axes
            to_pixels = axis.transData.transform
            columns = [tuple(int(round(v)) for v in to_pixels([(p.get_x(), 0.0),
                       (p.get_x() + p.get_width(), 0.0)])[:, 0]) for p in bars.patches]  # fmt: skip
            (_, zero), (_, one) = to_pixels([(0.0, 0.0), (0.0, 1.0)])
            box = axis.get_window_extent()
            colour = np.round(255 * np.asarray(matplotlib.colors.to_rgb(
                bars.patches[0].get_facecolor())))  # fmt: skip
            self._bars.append((data, (columns, int(round(height - zero)), one - zero,
                                      int(round(height - box.y0)), int(round(height - box.y1)),
                                      colour)))  # fmt: skip

    def _paint_texts(self, frame):
        from PIL import Image, ImageDraw

        picture = Image.fromarray(frame, "RGBA")
        draw = ImageDraw.Draw(picture)
        for text, (font, place, anchor, colour) in zip(self.texts, self._fonts, strict=True):
            draw.text(place, text.get_text(), font=font, fill=colour, anchor=anchor)
        return np.asarray(picture)


def write_film(ds, out, start=None, stop=None, *, every: int = 1, meter=None) -> Path:
    """Write the film of ``ds`` (see :func:`film`) to ``out`` (``.gif``, ``.html`` or ``.mp4``),
    one frame every ``every`` control steps (default: every step) at :data:`FPS` frames per
    second divided by ``every``: real time; returns ``out``. ``meter`` (a progress meter,
    :mod:`neurorat.runtime.progress`) shows the frames drawn. The file appears only when
    complete (written next to it, then moved). MP4 is encoded by ffmpeg (the ``imageio-ffmpeg``
    wheel) in its own process while the frames are drawn; a GIF holds every frame in memory
    until it is written (about 0.3 MB a frame), so long films are better written as MP4."""
    from neurorat._core.atomic import atomic_path

    out = Path(out)
    suffix = out.suffix.lower()
    if suffix not in FORMATS:
        raise FilmError(f"{str(out)!r} has extension {suffix!r}; expected one of {FORMATS}")
    frames = len(range(*check_recording(ds, start, stop), max(int(every), 1)))
    progress = None if meter is None else meter.start(frames, out.name, unit="frame")
    drawing = _Drawing(ds, start, stop, every)
    fps = max(FPS / max(int(every), 1), 1.0)
    try:
        with atomic_path(out) as tmp:
            target = tmp.with_suffix(suffix)
            sink = {".gif": _GIFSink, ".html": _HTMLSink, ".mp4": _MP4Sink}[suffix]
            with sink(target, drawing.fig, fps) as write:
                for k in range(drawing.frames):
                    write(drawing.image(k))
                    if progress is not None:
                        progress.update(1)
            target.replace(tmp)
    finally:
        plt.close(drawing.fig)
        if progress is not None:
            progress.close()
    return out


class _MP4Sink:
    """Frames piped to ffmpeg (H.264, yuv420p), which encodes them in its own process."""

    def __init__(self, path, fig, fps):
        import imageio_ffmpeg

        width, height = (int(v) for v in fig.canvas.get_width_height())
        self._writer = imageio_ffmpeg.write_frames(
            str(path), (width, height), fps=fps, codec="libx264", macro_block_size=1,
            pix_fmt_in="rgba", pix_fmt_out="yuv420p",
        )  # fmt: skip

    def __enter__(self):
        self._writer.send(None)
        return lambda frame: self._writer.send(np.ascontiguousarray(frame))

    def __exit__(self, *error):
        self._writer.close()


class _GIFSink:
    """Frames quantised to 256 colours each (Pillow) and written as one looping GIF."""

    def __init__(self, path, fig, fps):
        self._path, self._duration, self._frames = path, 1000.0 / fps, []

    def __enter__(self):
        from PIL import Image

        def write(frame):
            self._frames.append(
                Image.fromarray(frame).quantize(256, method=Image.Quantize.FASTOCTREE)
            )

        return write

    def __exit__(self, kind, *error):
        if kind is None and self._frames:
            first, *rest = self._frames
            first.save(self._path, save_all=True, append_images=rest, duration=self._duration,
                       loop=0)  # fmt: skip


class _HTMLSink:
    """matplotlib's HTML film (its ``jshtml`` page and player, ``HTMLWriter``), each frame a
    PNG embedded in the page, with no size limit."""

    def __init__(self, path, fig, fps):
        self._writer = _FramesHTMLWriter(fps=fps, embed_frames=True, default_mode="once",
                                         embed_limit=float("inf"))  # fmt: skip
        self._path, self._fig = path, fig

    def __enter__(self):
        self._writer.setup(self._fig, self._path)
        return self._writer.add_frame

    def __exit__(self, kind, *error):
        if kind is None:
            self._writer.finish()


class _FramesHTMLWriter(animation.HTMLWriter):
    """:class:`matplotlib.animation.HTMLWriter` fed with frames already drawn (its
    ``grab_frame`` would draw the whole figure again for each)."""

    def add_frame(self, frame):
        import base64
        import io

        from PIL import Image

        buffer = io.BytesIO()
        Image.fromarray(frame, "RGBA").convert("RGB").save(buffer, format="png", compress_level=1)
        self._saved_frames.append(base64.encodebytes(buffer.getvalue()).decode("ascii"))
