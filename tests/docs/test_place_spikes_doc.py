"""docs/spiking.md's place-cell spikes: the figure its script makes is committed and shown."""

from pathlib import Path

DOCS = Path(__file__).resolve().parents[2] / "docs"


def test_the_place_cell_spike_maps_figure_is_committed_and_shown():
    figure = DOCS / "images" / "spiking_place_maps.png"
    assert figure.stat().st_size > 10_000
    text = (DOCS / "spiking.md").read_text()
    assert "(images/spiking_place_maps.png)" in text
    assert "docs/scripts/place_cell_spike_maps.py" in text
    assert (DOCS / "scripts" / "place_cell_spike_maps.py").is_file()
