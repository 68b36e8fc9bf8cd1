"""Circuit diagrams: every node and projection drawn, signs and lesions visible, a readable
deterministic layout, and the ``neurorat describe`` command."""

from __future__ import annotations

import itertools

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402
from click.testing import CliRunner  # noqa: E402
from matplotlib.colors import to_hex  # noqa: E402

from neurorat.circuits.diagram import (  # noqa: E402
    COLOURS,
    circuit_layout,
    node_radius,
    plot_circuit,
)
from neurorat.circuits.resolution import resolve_lesion  # noqa: E402
from neurorat.cli import main  # noqa: E402
from neurorat.lesion import LesionError  # noqa: E402
from neurorat.models.gpr import basal_ganglia  # noqa: E402
from neurorat.models.rat.brain import brain_circuit  # noqa: E402


@pytest.fixture(autouse=True)
def _close_figures():
    yield
    plt.close("all")


@pytest.fixture(scope="module")
def rat():
    return brain_circuit()


def drawn(ax, prefix):
    return {
        p.get_gid().split(":", 1)[1]: p
        for p in ax.patches
        if (p.get_gid() or "").startswith(prefix)
    }


def test_every_node_and_projection_is_drawn(rat):
    fig, ax = plot_circuit(rat)
    assert fig is ax.figure
    nodes = drawn(ax, "node:")
    assert set(nodes) == set(rat.inputs) | set(rat.populations)
    assert set(drawn(ax, "projection:")) == set(rat.projections)
    # inputs are squares, populations circles
    assert all(type(nodes[n]).__name__ == "Rectangle" for n in rat.inputs)
    assert all(type(nodes[n]).__name__ == "Circle" for n in rat.populations)
    assert nodes["place_cells"].get_radius() > nodes["taste"].get_radius()


def test_signs_and_patterns_are_distinguished():
    bg = basal_ganglia(6)
    _, ax = plot_circuit(bg)
    arrows = drawn(ax, "projection:")
    for name, p in bg.projections.items():
        sign = p.sign(bg.weight(name))
        assert to_hex(arrows[name].get_edgecolor()) == COLOURS[sign], name
        head = type(arrows[name].get_arrowstyle()).__name__
        assert (head == "BracketB") == (sign == "inhibitory"), (name, head)
    assert arrows["stn->gpi"].get_linestyle() != arrows["gpe->gpi"].get_linestyle()
    labels = [t.get_text() for t in ax.get_legend().get_texts()]
    assert any("inhibitory" in t for t in labels) and any("diffuse" in t for t in labels)


def test_lesioned_parts_are_greyed(rat):
    _, ax = plot_circuit(rat, lesion="amygdala+dorsal.stn=0.5+vision->ventral_salience")
    nodes, arrows = drawn(ax, "node:"), drawn(ax, "projection:")
    grey = COLOURS["lesioned"]
    assert to_hex(nodes["amygdala"].get_facecolor()) == "#e6e6e6"
    assert nodes["amygdala"].get_hatch()
    assert to_hex(nodes["vision"].get_facecolor()) == COLOURS["population"]
    partial = to_hex(nodes["dorsal.stn"].get_facecolor())
    assert partial not in (COLOURS["population"], "#e6e6e6")
    assert to_hex(arrows["vision->ventral_salience"].get_edgecolor()) == grey
    assert to_hex(arrows["amygdala->ventral_salience"].get_edgecolor()) == grey  # silent source
    assert to_hex(arrows["touch->dorsal_salience"].get_edgecolor()) == COLOURS["excitatory"]
    assert "amygdala" in ax.get_title()


def test_lesion_resolution_matches_the_circuit():
    bg = basal_ganglia(6)
    resolved = resolve_lesion("stn=0.5+gpe->stn+dopamine=0.05+gpi@1:2", bg)
    gains, parameters, windowed = resolved.gains(), resolved.parameters, resolved.windowed
    assert gains == {"stn": 0.5, "gpe->stn": 0.0, "gpi": 0.0}
    assert parameters == {"dopamine": 0.05}
    assert windowed
    with pytest.raises(LesionError, match="stn"):
        plot_circuit(bg, lesion="stnn")


def test_layout_flows_left_to_right_without_overlaps(rat):
    pos, boxes = circuit_layout(rat)
    x = {k: v[0] for k, v in pos.items()}
    free = [n for n, spec in rat.inputs.items() if spec.area is None]
    assert max(x[n] for n in free) < min(x[n] for n in rat.populations)
    for a, b in [
        ("place_configuration", "place_cells"),
        ("touch", "dorsal_salience"),
        ("dorsal.striatum_d1", "dorsal.gpe"),
        ("dorsal.gpe", "dorsal.gpi"),
        ("amygdala", "ventral_salience"),
    ]:
        assert x[a] < x[b], (a, b)
    sizes = {
        **{k: v.size for k, v in rat.inputs.items()},
        **{k: v.n for k, v in rat.populations.items()},
    }
    for a, b in itertools.combinations(pos, 2):
        gap = np.hypot(pos[a][0] - pos[b][0], pos[a][1] - pos[b][1])
        assert gap > node_radius(sizes[a]) + node_radius(sizes[b]) + 0.3, (a, b)
    # every population (and input with an area) lies inside its area's box, and boxes do not
    # overlap
    placed = {**{n: s for n, s in rat.inputs.items() if s.area is not None}, **rat.populations}
    assert {"place_configuration", "stimulus_ahead"} <= set(placed)
    for name, spec in placed.items():
        x0, y0, w, h = boxes[spec.area]
        assert x0 < pos[name][0] < x0 + w and y0 < pos[name][1] < y0 + h, name
    for (a, (ax0, ay0, aw, ah)), (b, (bx0, by0, bw, bh)) in itertools.combinations(
        boxes.items(), 2
    ):
        apart = ax0 + aw <= bx0 or bx0 + bw <= ax0 or ay0 + ah <= by0 or by0 + bh <= ay0
        assert apart, (a, b)
    assert circuit_layout(rat) == (pos, boxes)  # deterministic


def test_variants_self_loops_and_custom_circuits_draw():
    from neurorat.circuits import Circuit
    from neurorat.populations import LeakyIntegrator, Ramp

    _, ax = plot_circuit(basal_ganglia(3, variant="gurney2004"))
    assert "gpe->gpe" in drawn(ax, "projection:")
    _, ax = plot_circuit(basal_ganglia(4, variant="prescott2006"), layout="spring")
    assert len(drawn(ax, "node:")) == 9
    c = Circuit("no areas")
    c.add_input("drive", 2)
    c.add_population("a", LeakyIntegrator(2, tau=0.02, output=Ramp()))
    c.add_population("b", LeakyIntegrator(2, tau=0.02, output=Ramp()))
    c.connect("drive", "a").connect("a", "b", -1.0).connect("b", "a", 0.5)
    _, ax = plot_circuit(c)
    assert set(drawn(ax, "projection:")) == {"drive->a", "a->b", "b->a"}
    with pytest.raises(ValueError, match="layout"):
        plot_circuit(c, layout="circular")


def test_describe_command_writes_png_and_prints_the_table(tmp_path):
    out = tmp_path / "bg.png"
    result = CliRunner().invoke(
        main, ["describe", "--circuit", "basal-ganglia", "--lesion", "stn", "--out", str(out)]
    )
    assert result.exit_code == 0, result.output
    assert "striatum_d1" in result.output and "stn->gpi" in result.output
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    bad = CliRunner().invoke(main, ["describe", "--circuit", "rat", "--lesion", "amygdla"])
    assert bad.exit_code == 2 and "amygdala" in bad.output
