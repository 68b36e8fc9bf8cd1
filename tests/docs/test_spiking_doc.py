"""The python blocks of docs/spiking.md run as written, and the page's figures are committed."""

import re
from pathlib import Path

import numpy as np

DOCS = Path(__file__).resolve().parents[2] / "docs"


def test_spiking_page_example_runs():
    text = (DOCS / "spiking.md").read_text()
    blocks = re.findall(r"^```python\n(.*?)^```", text, flags=re.S | re.M)
    assert blocks, "docs/spiking.md has no python example"
    namespace: dict = {}
    for block in blocks:
        exec(compile(block, "docs/spiking.md", "exec"), namespace)
    assert namespace["ds"].gpi_spikes.dims == ("time", "channel", "neuron")
    np.testing.assert_array_equal(namespace["table"].selected.values, [-1, 1, 2, -1, 2])
    # the spiking rat's block: both loops are pools, stepping 500 times per control step
    assert namespace["circuit"].populations["dorsal.gpi"].population.neurons == 20
    assert namespace["circuit_substeps"](namespace["config"]) == 500


def test_spiking_figures_are_committed_shown_and_drawn():
    # each figure decodes as an image of a plot (many colours, not a blank canvas) and the
    # page shows it
    import matplotlib.image

    page = (DOCS / "spiking.md").read_text()
    for name in ("spiking_convergence.png", "spiking_selection.png", "spiking_rat_raster.png",
                 "spiking_rat_peth.png"):  # fmt: skip
        image = matplotlib.image.imread(DOCS / "images" / name)
        assert image.ndim == 3 and min(image.shape[:2]) >= 200, name
        pixels = image[..., :3].reshape(-1, 3)
        assert len(np.unique(np.round(pixels * 255), axis=0)) > 50, name  # drawn, not blank
        assert pixels.std() > 0.05, name
        assert f"images/{name}" in page, name
