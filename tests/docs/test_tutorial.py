"""Every ```python block of docs/tutorial.md runs, in order and in one namespace, and gives the
results the text claims (the tutorial cannot drift from the code)."""

from __future__ import annotations

import re
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import numpy as np  # noqa: E402
import pytest  # noqa: E402

TUTORIAL = Path(__file__).resolve().parents[2] / "docs" / "tutorial.md"


def python_blocks(text: str) -> list[str]:
    """The bodies of the ```python fenced blocks of a Markdown text, in order."""
    return re.findall(r"^```python\n(.*?)^```", text, flags=re.S | re.M)


@pytest.fixture(scope="module")
def namespace(tmp_path_factory):
    import os

    blocks = python_blocks(TUTORIAL.read_text())
    assert len(blocks) >= 6, "the tutorial lost its code blocks"
    cwd = os.getcwd()
    os.chdir(tmp_path_factory.mktemp("tutorial"))
    try:
        ns: dict = {"__name__": "tutorial"}
        for i, block in enumerate(blocks):
            try:
                exec(compile(block, f"{TUTORIAL}:block{i + 1}", "exec"), ns)
            except Exception as error:  # pragma: no cover - the message says which block
                raise AssertionError(f"tutorial block {i + 1} failed:\n{block}") from error
        ns["_cwd"] = Path.cwd()
        yield ns
    finally:
        os.chdir(cwd)


def test_the_circuit_is_built_as_described(namespace):
    c = namespace["c"]
    assert set(c.populations) == {"striatum", "stn", "gpi"}
    assert set(c.areas) == {"striatum", "subthalamus", "output"}
    assert c.projections["striatum->striatum"].pattern == "all_but_self"
    assert "stn->gpi" in namespace["text"]


def test_the_most_salient_channel_is_selected(namespace):
    settled = namespace["settled"]
    assert settled.dims == ("channel",)
    assert settled.idxmin().item() == "ahead"
    assert float(settled.sel(channel="ahead")) < 0.5 * float(settled.sel(channel="left"))


def test_the_recording_round_trips(namespace):
    back = namespace["back"]
    assert list(back.data_vars) == ["gpi"]
    assert back.gpi.dims == ("time", "channel") and back.sizes["time"] == 500
    assert back.attrs["dt"] == 0.001
    assert (namespace["_cwd"] / "mini.nc").exists()


def test_the_lesions_do_what_the_text_says(namespace):
    late = namespace["late"]
    assert list(late.condition.values) == namespace["lesions"]
    ahead = late.sel(channel="ahead")
    left = late.sel(channel="left")
    sham = float(ahead.sel(condition="sham"))
    no_stn = late.sel(condition="stn")
    assert float(no_stn.sel(channel="ahead")) == 0.0
    assert (no_stn < late.sel(condition="sham")).all()
    assert float(ahead.sel(condition="striatum=0.5")) > sham + 0.1
    assert float(ahead.sel(condition="stn->gpi@0.2:0.4")) == pytest.approx(sham, abs=0.02)
    mid = namespace["study"].gpi.sel(channel="ahead").sel(time=0.35, method="nearest")
    assert float(mid.sel(condition="stn->gpi@0.2:0.4")) < float(mid.sel(condition="sham")) - 0.1
    assert float(left.sel(condition="striatum->striatum")) < float(left.sel(condition="sham"))


def test_the_figures_are_written(namespace):
    for name in ("gpi_ahead.png", "mini_circuit.png"):
        assert (namespace["_cwd"] / name).stat().st_size > 10_000
    assert {"place_cells", "amygdala", "ventral.gpi"} <= set(namespace["brain"].populations)


def test_one_lesion_adds_no_dim(namespace):
    one = namespace["one"]
    assert one.gpi.dims == ("time", "channel")
    np.testing.assert_array_equal(
        one.gpi.values, namespace["study"].gpi.sel(condition="stn").values
    )


def test_the_description_round_trips_and_compiles(namespace):
    assert namespace["same"] == namespace["d"]
    assert float(namespace["out"]["gpi"][1]) == pytest.approx(0.0, abs=1e-6)  # stn silenced


def test_the_association_is_learnt_and_held_in_the_window(namespace):
    w = namespace["learnt"]["weights:cue->choice"]
    final = w.isel(time=-1).sel(condition="sham")
    assert float(final.sel(option="go", channel="ahead")) > 0.1
    others = final.where((final.option != "go") | (final.channel != "ahead"), 0.0)
    assert float(abs(others).max()) == 0.0
    off = w.sel(condition="learning(cue->choice)@0.5:1.5", option="go", channel="ahead")
    inside = off.sel(time=slice(0.501, 1.499)).values
    assert np.all(inside == inside[0]) and inside[0] > 0
    assert float(off.isel(time=-1)) > inside[0]
