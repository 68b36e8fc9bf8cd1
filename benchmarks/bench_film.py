"""Benchmark of ``neurorat animate``: the film of a whole recall stage at the default frame rate.

The default film has one frame per control step (50 ms) played at 20 frames per second: real
time (``neurorat.plots.film.FPS``, ``--every 1``). Three measurements on one plus-maze recording
(``neurorat run plus-maze --seed 1000 --out pm1000``; the recall stage is 3750 control steps):

1. baseline, the same first ``--window`` frames of the recall stage drawn the way matplotlib
   writes an animation (``film()``'s ``FuncAnimation`` saved with matplotlib's ``FFMpegWriter``:
   the figure drawn in full for every frame) and written by ``write_film`` (the static picture
   drawn once, only what changes drawn per frame): seconds per frame and their ratio;
2. the whole recall stage written by ``write_film`` as MP4 at the default frame rate (wall
   time, frames per second);
3. optionally (``--formats``) a 10 s window as GIF and HTML.

    .venv/bin/python benchmarks/bench_film.py pm1000/recording.nc [--window 100]
                                              [--formats mp4,gif,html]
"""

from __future__ import annotations

import argparse
import os
import platform
import tempfile
import time
from pathlib import Path

import numpy as np


def cpu_model() -> str:
    """The processor's name (``/proc/cpuinfo`` on Linux), else the platform's machine type."""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def recall_window(ds):
    """``(start, stop)`` seconds of the recording's recall stage."""
    stage = np.asarray(ds.stage.values).astype(str)
    steps = np.flatnonzero(stage == "recall")
    if not len(steps):
        raise SystemExit("the recording has no recall stage")
    time_ = np.asarray(ds.time.values, float)
    return float(time_[steps[0]]), float(time_[steps[-1]]), len(steps)


def matplotlib_way(ds, start, stop, out):
    """The film written as matplotlib writes an animation: a full figure draw per frame."""
    import imageio_ffmpeg
    import matplotlib
    import matplotlib.pyplot as plt
    from matplotlib import animation

    from neurorat.plots.film import FPS, film

    anim, fig, frames = film(ds, start, stop)
    matplotlib.rcParams["animation.ffmpeg_path"] = imageio_ffmpeg.get_ffmpeg_exe()
    writer = animation.FFMpegWriter(fps=FPS, codec="libx264", extra_args=["-pix_fmt", "yuv420p"])
    began = time.perf_counter()
    anim.save(str(out), writer=writer)
    seconds = time.perf_counter() - began
    plt.close(fig)
    return seconds, frames


def timed_write(ds, start, stop, out, every=1):
    from neurorat.plots.film import write_film

    began = time.perf_counter()
    write_film(ds, out, start, stop, every=every)
    return time.perf_counter() - began


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("recording", type=Path)
    parser.add_argument("--window", type=int, default=100, help="frames of the baseline")
    parser.add_argument("--formats", default="mp4", help="comma-separated: mp4,gif,html")
    args = parser.parse_args()

    import neurorat as nr

    ds = nr.load(args.recording)
    start, stop, steps = recall_window(ds)
    dt = float(ds.attrs.get("dt", 0.05))
    print(f"machine: {cpu_model()}, {os.cpu_count()} cores, "
          f"load average {os.getloadavg()[0]:.2f} at start")  # fmt: skip
    print(f"recording: {args.recording} (recall stage {start:.2f}-{stop:.2f} s, {steps} steps)")
    with tempfile.TemporaryDirectory() as folder:
        folder = Path(folder)
        window_stop = start + (args.window - 1) * dt + dt / 2
        base, frames = matplotlib_way(ds, start, window_stop, folder / "base.mp4")
        fast = timed_write(ds, start, window_stop, folder / "fast.mp4")
        print(f"{frames} frames, matplotlib's way (full figure draw per frame): "
              f"{base / frames * 1e3:.1f} ms/frame")  # fmt: skip
        print(f"{frames} frames, write_film: {fast / frames * 1e3:.1f} ms/frame "
              f"({base / fast:.1f}x faster)")  # fmt: skip
        for fmt in args.formats.split(","):
            if fmt == "mp4":
                seconds = timed_write(ds, start, stop, folder / "recall.mp4")
                size = (folder / "recall.mp4").stat().st_size / 1e6
                print(f"whole recall stage, MP4, {steps} frames at 20 fps (every control step): "
                      f"{seconds:.1f} s wall ({steps / seconds:.0f} frames/s, {size:.1f} MB)")  # fmt: skip
            else:
                ten = start + 10.0
                seconds = timed_write(ds, start, ten, folder / f"ten.{fmt}")
                size = (folder / f"ten.{fmt}").stat().st_size / 1e6
                n = int(round(10.0 / dt)) + 1
                print(f"10 s window, {fmt.upper()}, {n} frames: {seconds:.1f} s wall "
                      f"({size:.1f} MB)")  # fmt: skip
    print(f"load average {os.getloadavg()[0]:.2f} at the end")


if __name__ == "__main__":
    main()
