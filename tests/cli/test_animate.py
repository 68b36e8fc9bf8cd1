"""``neurorat animate``: the rat's run as a film (GIF, HTML, MP4), checked before drawing, and
the HTML film played in headless Chromium (skipped, naming it, without Chromium)."""

from __future__ import annotations

import re
import shutil
import subprocess

import numpy as np
import pytest
from click.testing import CliRunner
from PIL import Image

import neurorat.cli


@pytest.fixture(scope="module")
def recording(tmp_path_factory):
    out = tmp_path_factory.mktemp("pm") / "pm"
    args = ["run", "plus-maze", "--steps-per-stage", "60", "--out", str(out)]
    result = CliRunner().invoke(neurorat.cli.main, args)
    assert result.exit_code == 0, result.output
    return out / "recording.nc"


def animate(*args):
    return CliRunner().invoke(neurorat.cli.main, ["animate", *map(str, args)])


def test_gif_frames_follow_the_rat(recording, tmp_path):
    out = tmp_path / "run.gif"
    result = animate(recording, "--out", out, "--from", "3", "--to", "4")
    assert result.exit_code == 0, result.output
    assert "21 frames" in result.output
    with Image.open(out) as gif:
        assert gif.n_frames == 21
        frames = []
        for k in (0, 20):
            gif.seek(k)
            frames.append(np.asarray(gif.convert("RGB"), float))
    assert np.abs(frames[0] - frames[1]).mean() > 0.05  # the rat and the bars moved


def test_mp4_and_html_are_written(recording, tmp_path):
    for name in ("run.mp4", "run.html"):
        result = animate(recording, "--out", tmp_path / name, "--from", "1", "--to", "1.5")
        assert result.exit_code == 0, result.output
        assert (tmp_path / name).stat().st_size > 10_000
    page = (tmp_path / "run.html").read_text()
    assert page.count("data:image/png;base64") == 11  # 0.5 s: 10 steps, 11 frames


@pytest.mark.parametrize(
    ("args", "words"),
    [
        (["--out", "{tmp}/run.avi"], ["'.avi'", ".gif, .html, .mp4"]),
        (["--out", "{tmp}/run.gif", "--from", "50", "--to", "60"], ["no step", "50"]),
        (["--out", "{tmp}/run.gif", "--from", "3", "--to", "2"], ["--from 3 must be before"]),
        (["--out", "{tmp}/run.gif", "--from", "nan"], ["not a finite number"]),
        (["--out", "{tmp}/run.gif", "--every", "0"], ["--every"]),
    ],
)
def test_bad_input_is_one_line_and_exit_2_before_drawing(recording, tmp_path, args, words):
    result = animate(recording, *[a.format(tmp=tmp_path) for a in args])
    assert result.exit_code == 2, result.output
    for word in words:
        assert word in result.output, result.output
    assert "Traceback" not in result.output
    assert not list(tmp_path.glob("run.*"))


def test_a_recording_without_the_rat_is_refused(tmp_path):
    import neurorat as nr

    ds = nr.simulate(nr.models.basal_ganglia(3), {"salience": np.zeros((10, 3))}, 0.001)
    nr.save(ds, tmp_path / "sim.nc")
    result = animate(tmp_path / "sim.nc", "--out", tmp_path / "run.gif")
    assert result.exit_code == 2 and "not a full plus-maze recording" in result.output


PLAY = """
<script>
  /* the test's own: press Play, then write how far the player got into the title */
  setTimeout(function () {
    var name = Object.keys(window).filter(function (k) {
      return k.indexOf("anim") === 0 && window[k] && window[k].play_animation;
    })[0];
    var anim = window[name];
    anim.play_animation();
    setTimeout(function () {
      document.title = "frame " + anim.current_frame + " of " + anim.frames.length;
    }, 400);
  }, 100);
</script>
"""


def test_html_film_plays_in_headless_chromium(recording, tmp_path):
    """Chromium opens the HTML film, its player shows the first frame, and after Play it has
    moved on through the frames (the page's own JavaScript, nothing mocked)."""
    browser = shutil.which("chromium") or shutil.which("chromium-browser")
    if browser is None:
        pytest.skip("Chromium is not installed (apt-get install -y chromium)")
    out = tmp_path / "run.html"
    assert animate(recording, "--out", out, "--from", "1", "--to", "1.5").exit_code == 0
    page = tmp_path / "played.html"
    page.write_text(out.read_text() + PLAY)
    result = subprocess.run(
        [browser, "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic",
         "--no-first-run", "--disable-background-networking", "--disable-component-update",
         "--disable-sync", f"--user-data-dir={tmp_path / 'profile'}",
         "--virtual-time-budget=5000", "--dump-dom", page.as_uri()],
        capture_output=True, text=True, timeout=120,
    )  # fmt: skip
    assert result.returncode == 0, result.stderr[-2000:]
    title = re.search(r"<title>frame (\d+) of (\d+)</title>", result.stdout)
    assert title is not None, result.stdout[:500]
    played, frames = int(title.group(1)), int(title.group(2))
    assert frames == 11 and played > 0
    shown = re.search(r'<img id="_anim_img\w*"[^>]*src="data:image/png;base64', result.stdout)
    assert shown is not None  # the player put a frame into the page
