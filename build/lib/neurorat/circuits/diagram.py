"""Circuit diagrams: the graph of a :class:`~neurorat.circuits.Circuit` drawn with matplotlib.

:func:`plot_circuit` (also ``circuit.plot()``) draws inputs (squares) and populations (circles,
area growing with the unit count) grouped into their brain areas, laid out left to right in the
direction data flows; excitatory projections end in arrow heads, inhibitory ones in flat bars,
and the line style says how units connect (one-to-one, diffuse, lateral, matrix). A lesion in
the grammar of :mod:`neurorat.lesion` greys out what it silences, so the seed paper's fig. 1 is
drawn from the code that runs.

The layout is deterministic: every area is a box; boxes sit in columns (inputs first, then the
areas in data-flow order; areas that work in parallel share a column), and inside a box the
populations are layered by the longest feed-forward path within the area.
"""

from __future__ import annotations

import math
from collections.abc import Mapping

import numpy as np

from neurorat.circuits.description import as_description, learning_target
from neurorat.circuits.resolution import resolve_lesion

LAYOUTS = ("areas", "spring")
"""Layouts :func:`plot_circuit` knows."""

KNOWN_AREA_COLUMNS = {
    # The rat's brain (Koene et al., fig. 1): sensory processing, hippocampus and amygdala work
    # in parallel on the sensory input; both basal ganglia select from their output.
    "sensory": 0,
    "parahippocampus": 0,
    "hippocampus": 1,
    "amygdala": 1,
    "dorsal_basal_ganglia": 2,
    "ventral_basal_ganglia": 2,
}
"""Default column of the rat brain's areas (used when every area of a circuit is listed)."""

COLOURS = {
    "excitatory": "#1b7837",
    "inhibitory": "#b2182b",
    "mixed": "#6a3d9a",
    "lesioned": "#b8b8b8",
    "input": "#fdf0c2",
    "input_edge": "#9a7b0a",
    "population": "#d6e6f5",
    "population_edge": "#2b5d8a",
}
"""Colours of the diagram's elements."""

LINESTYLES = {
    "one_to_one": "solid",
    "all_to_all": "dashed",
    "all_but_self": "dotted",
    "matrix": "dashdot",
}
"""Line style per projection pattern."""

PATTERN_LABELS = {
    "one_to_one": "one-to-one",
    "all_to_all": "diffuse (all-to-all)",
    "all_but_self": "lateral (all but self)",
    "matrix": "matrix",
}

_AREA_FILLS = ("#f4f4f9", "#f3f8f1", "#fbf4ef", "#f2f6fa", "#f9f2f7", "#f5f5ee")
_DX = 1.7  # horizontal distance between layers inside an area
_DY = 1.25  # vertical distance between stacked nodes
_PAD = 0.55  # padding of an area box around its nodes
_TITLE = 0.45  # room for an area's title above its nodes
_LABEL = 0.5  # room for the labels under the lowest nodes of a box
_COLUMN_GAP = 1.6
_BOX_GAP = 0.7


def node_radius(n: int) -> float:
    """Radius (data units) of a node with ``n`` units: grows with ``log2(n)``."""
    return min(0.42, 0.17 + 0.03 * math.log2(max(int(n), 1)))


def circuit_layout(circuit, area_columns: Mapping[str, int] | None = None):
    """Node positions and area boxes of the ``"areas"`` layout.

    Returns ``(positions, boxes)``: ``positions`` maps every input and population to ``(x, y)``
    (inputs with an area inside its box, the others in a column before the areas);
    ``boxes`` maps each area (``None`` for populations without one) to
    ``(x0, y0, width, height)``. ``area_columns`` optionally fixes the column of each area
    (0 is the first column after the inputs).
    """
    placed_in_areas = {
        **{name: spec for name, spec in circuit.inputs.items() if spec.area is not None},
        **circuit.populations,
    }
    free_inputs = [name for name, spec in circuit.inputs.items() if spec.area is None]
    projections = list(circuit.projections.values())
    order = {name: i for i, name in enumerate(placed_in_areas)}
    groups: dict = {}
    for name, spec in placed_in_areas.items():
        groups.setdefault(spec.area, []).append(name)
    group_of = {name: spec.area for name, spec in placed_in_areas.items()}
    columns = _area_columns(groups, group_of, projections, area_columns)

    # Inside each area: layers by the longest path over forward (circuit-order) edges.
    sizes = {}
    local = {}
    for area, members in groups.items():
        layer = {m: 0 for m in members}
        for m in members:  # members are in circuit order, so one pass settles the layers
            for p in projections:
                if p.target == m and group_of.get(p.source, object()) == area:
                    if order[p.source] < order[m]:
                        layer[m] = max(layer[m], layer[p.source] + 1)
        n_layers = max(layer.values()) + 1
        by_layer = [[m for m in members if layer[m] == k] for k in range(n_layers)]
        height = max(len(b) for b in by_layer)
        for k, names in enumerate(by_layer):
            for j, m in enumerate(names):
                y = ((len(names) - 1) / 2 - j) * _DY
                local[m] = (k * _DX, y)
        width = (n_layers - 1) * _DX
        title_width = 0.0 if area is None else 0.15 * len(str(area)) - 2 * _PAD + 0.3
        if title_width > width:  # a wide title: widen the box and centre the nodes
            for m in members:
                local[m] = (local[m][0] + (title_width - width) / 2, local[m][1])
            width = title_width
        sizes[area] = (width, (height - 1) * _DY)

    # Columns of boxes, each column centred on y = 0.
    n_columns = max(columns.values()) + 1 if columns else 0
    x = _DX + _COLUMN_GAP  # column 0 of areas starts after the inputs
    boxes = {}
    positions = {}
    for c in range(n_columns):
        in_column = [a for a in groups if columns[a] == c]
        if not in_column:
            continue
        col_width = max(sizes[a][0] for a in in_column)
        heights = [
            sizes[a][1] + 2 * _PAD + _LABEL + (_TITLE if a is not None else 0) for a in in_column
        ]
        total = sum(heights) + _BOX_GAP * (len(in_column) - 1)
        top = total / 2
        for area, h in zip(in_column, heights, strict=True):
            w, inner = sizes[area]
            x0 = x + (col_width - w) / 2 - _PAD
            boxes[area] = (x0, top - h, w + 2 * _PAD, h)
            centre_y = top - h + _PAD + _LABEL + inner / 2
            for m in groups[area]:
                lx, ly = local[m]
                positions[m] = (x0 + _PAD + lx, centre_y + ly)
            top -= h + _BOX_GAP
        x += col_width + 2 * _PAD + _COLUMN_GAP

    # Inputs in column -1, each level with the mean of its targets, then spread apart.
    wanted = []
    for name in free_inputs:
        ys = [positions[p.target][1] for p in projections if p.source == name]
        wanted.append((float(np.mean(ys)) if ys else 0.0, name))
    placed = _spread([y for y, _ in wanted], _DY)
    for (_, name), y in zip(wanted, placed, strict=True):
        positions[name] = (0.0, y)
    return positions, boxes


def plot_circuit(
    circuit,
    ax=None,
    lesion=None,
    layout: str = "areas",
    *,
    area_columns: Mapping[str, int] | None = None,
    title: str | None = None,
    legend: bool = True,
    fontsize: float = 8.0,
):
    """Draw ``circuit`` as a graph of its inputs, populations and projections.

    Parameters
    ----------
    circuit : the :class:`~neurorat.circuits.Circuit` to draw.
    ax : a matplotlib ``Axes`` to draw into; a new figure sized to the circuit when ``None``.
    lesion : a lesion (string grammar of :mod:`neurorat.lesion`, a ``Lesion`` or a resolved
        one, see :func:`~neurorat.circuits.resolve_lesion`): silenced populations and inputs
        are grey and hatched, partly lesioned ones are marked with their gain (e.g. ``x0.5``),
        cut projections and the projections of silenced sources are grey. Windows are drawn as
        if active. Parameter settings (``dopamine=0.05``) are written under the title. Plastic
        projections are marked ``Δw`` at their middle (``Δw✕`` when their learning is stopped,
        ``Δw×g`` when it is scaled).
    layout : ``"areas"`` (areas as boxes in data-flow order, the default) or ``"spring"``
        (networkx's force-directed layout with a fixed seed).
    area_columns : for ``"areas"``, the column of each area (0 is the first after the inputs);
        by default areas are placed by data flow.
    title : the title (default: the circuit's name and the lesion).
    legend : draw the legend under the diagram.
    fontsize : size of the node labels.

    Returns
    -------
    ``(fig, ax)``. Every node patch has the gid ``"node:<name>"`` and every projection arrow
    ``"projection:<name>"``, so a figure can be inspected (or styled) after drawing.
    """
    import matplotlib.pyplot as plt
    from matplotlib.patches import Circle, FancyBboxPatch, Rectangle

    if layout not in LAYOUTS:
        from neurorat._names import unknown_name_message

        raise ValueError(unknown_name_message("layout", layout, LAYOUTS))
    circuit = as_description(circuit)
    resolved = resolve_lesion(lesion, circuit)
    gains, parameters, windowed = resolved.gains(), resolved.parameters, resolved.windowed
    if layout == "areas":
        positions, boxes = circuit_layout(circuit, area_columns)
    else:
        positions, boxes = _spring_layout(circuit), {}

    xs = np.array([p[0] for p in positions.values()])
    ys = np.array([p[1] for p in positions.values()])
    x_lo, x_hi = xs.min() - 0.9, xs.max() + 0.9
    y_lo, y_hi = ys.min() - 0.9, ys.max() + 0.9
    for x0, y0, w, h in boxes.values():
        x_lo, x_hi = min(x_lo, x0 - 0.2), max(x_hi, x0 + w + 0.2)
        y_lo, y_hi = min(y_lo, y0 - 0.2), max(y_hi, y0 + h + 0.2)
    if ax is None:
        scale = 0.78
        width = max(8.5, (x_hi - x_lo) * scale)
        height = max(3.5, (y_hi - y_lo) * scale + (1.3 if legend else 0.4))
        fig, ax = plt.subplots(figsize=(width, height), layout="constrained")
    else:
        fig = ax.figure

    # Area boxes.
    for i, (area, (x0, y0, w, h)) in enumerate(boxes.items()):
        if area is None:
            continue
        silent = all(gains.get(m, 1.0) == 0.0 for m in circuit.areas.get(area, ()))
        ax.add_patch(
            FancyBboxPatch(
                (x0, y0),
                w,
                h,
                boxstyle="round,pad=0,rounding_size=0.25",
                facecolor=_AREA_FILLS[i % len(_AREA_FILLS)],
                edgecolor="#9a9a9a",
                linewidth=0.8,
                zorder=0,
            )
        )
        ax.text(
            x0 + w / 2,
            y0 + h - 0.12,
            area.replace("_", " "),
            ha="center",
            va="top",
            fontsize=fontsize + 1,
            fontweight="bold",
            color="#888888" if silent else "#404040",
            zorder=1,
        )

    # Nodes.
    patches = {}
    prefix_free = {name: _short_name(name, circuit) for name in positions}
    for name, spec in circuit.inputs.items():
        x, y = positions[name]
        r = node_radius(spec.size)
        gain = gains.get(name, 1.0)
        face, edge = _node_colours("input", gain)
        patch = Rectangle(
            (x - r, y - r), 2 * r, 2 * r, facecolor=face, edgecolor=edge, linewidth=1.2, zorder=3
        )
        if gain == 0.0:
            patch.set_hatch("////")
        patch.set_gid(f"node:{name}")
        ax.add_patch(patch)
        patches[name] = patch
        _node_label(ax, x, y, r, prefix_free[name], spec.size, gain, fontsize)
    for name, spec in circuit.populations.items():
        x, y = positions[name]
        r = node_radius(spec.n)
        gain = gains.get(name, 1.0)
        face, edge = _node_colours("population", gain)
        patch = Circle((x, y), r, facecolor=face, edgecolor=edge, linewidth=1.4, zorder=3)
        if gain == 0.0:
            patch.set_hatch("////")
        patch.set_gid(f"node:{name}")
        ax.add_patch(patch)
        patches[name] = patch
        _node_label(ax, x, y, r, prefix_free[name], spec.n, gain, fontsize)

    # Projections.
    signs_seen, patterns_seen, cut_seen = set(), set(), False
    pairs: dict = {}
    for p in circuit.projections.values():
        pairs.setdefault((p.source, p.target), []).append(p.name)
    for p in circuit.projections.values():
        w = p.weight
        sign = p.sign()
        signs_seen.add(sign)
        patterns_seen.add(p.pattern)
        gain = gains.get(p.name, 1.0)
        source_gain = gains.get(p.source, 1.0)
        dead = gain == 0.0 or source_gain == 0.0 or gains.get(p.target, 1.0) == 0.0
        cut_seen = cut_seen or gain < 1.0 or dead
        colour = COLOURS["lesioned"] if dead else COLOURS[sign]
        k = pairs[(p.source, p.target)].index(p.name)
        rad = _curvature(p, k, positions, pairs)
        lw = 0.7 + 0.45 * min(float(np.max(np.abs(w))), 2.0)
        _draw_projection(
            ax, p, positions, patches, sign, colour, lw, rad, alpha=0.55 if dead else 0.95
        )
        if p.plastic:
            learning = gains.get(learning_target(p.name), 1.0)
            mark = "" if learning == 1.0 else "\u2715" if learning == 0.0 else f"\u00d7{learning:g}"
            mx, my = _arc_midpoint(positions[p.source], positions[p.target], rad)
            ax.text(mx, my - 0.22, "\u0394w" + mark, ha="center", va="top", fontsize=fontsize - 1,
                    color="#555555", zorder=5)  # fmt: skip
        if gain < 1.0:
            mx, my = _arc_midpoint(positions[p.source], positions[p.target], rad)
            text = "\u2715" if gain == 0.0 else f"\u00d7{gain:g}"
            ax.text(
                mx,
                my,
                text,
                ha="center",
                va="center",
                fontsize=fontsize + (2 if gain == 0.0 else 0),
                color="#555555",
                zorder=5,
                bbox={"boxstyle": "round,pad=0.1", "fc": "white", "ec": "none", "alpha": 0.8},
            )

    ax.set_xlim(x_lo, x_hi)
    ax.set_ylim(y_lo, y_hi)
    ax.set_aspect("equal")
    ax.axis("off")
    if title is None:
        title = circuit.name if resolved.is_sham else f"{circuit.name} \u2014 lesion: {resolved}"
        if windowed:
            title += " (windows shown as active)"
        if parameters:
            title += "\nparameters set by the lesion: " + ", ".join(
                f"{k} = {v:g}" for k, v in parameters.items()
            )
    ax.set_title(title, fontsize=fontsize + 3)
    if legend:
        handles = _legend_handles(signs_seen, patterns_seen, circuit, bool(gains), cut_seen)
        ax.legend(
            handles=handles,
            loc="upper center",
            bbox_to_anchor=(0.5, 0.0),
            ncol=min(6, math.ceil(len(handles) / 2)),
            fontsize=fontsize,
            frameon=False,
            handlelength=3.2,
        )
    return fig, ax


# ---------------------------------------------------------------------- internals
def _area_columns(groups, group_of, projections, area_columns):
    """Column of each area: given, known (the rat brain), or by data flow."""
    if area_columns is not None:
        missing = [a for a in groups if a not in area_columns]
        if missing:
            raise ValueError(f"area_columns lacks the areas {missing}; give every area a column")
        return {a: int(area_columns[a]) for a in groups}
    if all(a in KNOWN_AREA_COLUMNS for a in groups):
        return {a: KNOWN_AREA_COLUMNS[a] for a in groups}
    rank = {a: i for i, a in enumerate(groups)}
    column = dict.fromkeys(groups, 0)
    for a in groups:  # areas in first-appearance order: forward edges settle in one pass
        for p in projections:
            src = group_of.get(p.source, object())
            if group_of.get(p.target) == a and src in rank and rank[src] < rank[a]:
                column[a] = max(column[a], column[src] + 1)
    return column


def _spread(wanted, gap):
    """Positions as close to ``wanted`` as possible but at least ``gap`` apart (order kept
    by wanted value, ties by index)."""
    if not wanted:
        return []
    order = sorted(range(len(wanted)), key=lambda i: (-wanted[i], i))
    placed = [0.0] * len(wanted)
    prev = math.inf
    for i in order:
        y = min(wanted[i], prev - gap)
        placed[i] = y
        prev = y
    shift = (np.mean(wanted) - np.mean(placed)) if wanted else 0.0
    return [y + shift for y in placed]


def _spring_layout(circuit):
    import networkx as nx

    g = nx.Graph(circuit.graph())
    return {k: (float(v[0]) * 6, float(v[1]) * 6) for k, v in nx.spring_layout(g, seed=0).items()}


def _short_name(name, circuit):
    """``dorsal.gpi`` is drawn as ``gpi`` inside its area box."""
    spec = circuit.populations.get(name)
    if spec is not None and spec.area is not None and "." in name:
        return name.rsplit(".", 1)[1]
    return name


def _node_colours(kind, gain):
    if gain == 0.0:
        return "#e6e6e6", "#a0a0a0"
    face, edge = COLOURS[kind], COLOURS[f"{kind}_edge"]
    if gain < 1.0:
        return _blend(face, "#e6e6e6", 1.0 - gain), edge
    return face, edge


def _blend(a, b, t):
    from matplotlib.colors import to_hex, to_rgb

    ca, cb = np.array(to_rgb(a)), np.array(to_rgb(b))
    return to_hex((1 - t) * ca + t * cb)


def _node_label(ax, x, y, r, name, n, gain, fontsize):
    colour = "#8c8c8c" if gain == 0.0 else "#1a1a1a"
    label = name.replace("_", " ") if len(name) > 12 else name
    if len(label) > 12 and " " in label:
        head, tail = label.split(" ", 1)
        label = f"{head}\n{tail}"
    extra = "  silenced" if gain == 0.0 else (f"  \u00d7{gain:g}" if gain < 1.0 else "")
    ax.text(
        x,
        y - r - 0.06,
        f"{label}\n({n}){extra}",
        ha="center",
        va="top",
        fontsize=fontsize,
        color=colour,
        zorder=6,
        linespacing=0.95,
    )


def _curvature(p, k, positions, pairs):
    """Bend of a projection: straight unless it runs back, has a reverse twin, shares its
    endpoints with another projection, or skips over nodes lying on its straight line."""
    (x1, y1), (x2, y2) = positions[p.source], positions[p.target]
    rad = 0.0
    if (p.target, p.source) in pairs:
        rad = 0.22
    elif x2 < x1 - 1e-6:
        rad = 0.3
    elif abs(x2 - x1) < 0.5 * abs(y2 - y1):  # steep: bend it clear of the labels under nodes
        rad = 0.2
    else:
        for name, (x, y) in positions.items():
            if name in (p.source, p.target):
                continue
            if _near_segment((x, y), (x1, y1), (x2, y2), 0.45):
                rad = 0.25
                break
    return rad + 0.18 * k


def _near_segment(point, a, b, tolerance):
    a, b, q = np.asarray(a), np.asarray(b), np.asarray(point)
    d = b - a
    length2 = float(d @ d)
    if length2 == 0:
        return False
    t = float((q - a) @ d) / length2
    if not 0.05 < t < 0.95:
        return False
    return float(np.linalg.norm(a + t * d - q)) < tolerance


def _arc_midpoint(a, b, rad):
    """Midpoint of matplotlib's ``arc3`` quadratic curve from ``a`` to ``b``."""
    (x1, y1), (x2, y2) = a, b
    cx = (x1 + x2) / 2 + rad * (y2 - y1)
    cy = (y1 + y2) / 2 - rad * (x2 - x1)
    return 0.25 * x1 + 0.5 * cx + 0.25 * x2, 0.25 * y1 + 0.5 * cy + 0.25 * y2


def _arrowstyle(sign):
    from matplotlib.patches import ArrowStyle

    if sign == "inhibitory":
        return ArrowStyle("-[", widthB=0.5, lengthB=0.0)
    return ArrowStyle("-|>", head_length=0.5, head_width=0.25)


def _draw_projection(ax, p, positions, patches, sign, colour, lw, rad, alpha):
    from matplotlib.patches import FancyArrowPatch

    a, b = positions[p.source], positions[p.target]
    style = _arrowstyle(sign)
    common = {
        "arrowstyle": style,
        "color": colour,
        "linewidth": lw,
        "linestyle": LINESTYLES[p.pattern],
        "mutation_scale": 11,
        "alpha": alpha,
        "zorder": 2,
    }
    if p.source == p.target:  # lateral projection onto the same population: a loop on top
        r = patches[p.source].get_radius() if hasattr(patches[p.source], "get_radius") else 0.2
        x, y = a
        arrow = FancyArrowPatch(
            (x - 0.55 * r, y + 0.85 * r),
            (x + 0.55 * r, y + 0.85 * r),
            connectionstyle="arc3,rad=-2.6",
            shrinkA=0,
            shrinkB=0,
            **common,
        )
    else:
        arrow = FancyArrowPatch(
            a,
            b,
            connectionstyle=f"arc3,rad={rad:.3f}",
            patchA=patches[p.source],
            patchB=patches[p.target],
            shrinkA=1.0,
            shrinkB=2.0,
            **common,
        )
    arrow.set_gid(f"projection:{p.name}")
    ax.add_patch(arrow)
    return arrow


def _legend_handles(signs, patterns, circuit, lesioned, cut):
    from matplotlib.lines import Line2D

    handles = []
    if circuit.inputs:
        handles.append(
            Line2D(
                [],
                [],
                marker="s",
                linestyle="none",
                markersize=9,
                markerfacecolor=COLOURS["input"],
                markeredgecolor=COLOURS["input_edge"],
                label="input",
            )
        )
    handles.append(
        Line2D(
            [],
            [],
            marker="o",
            linestyle="none",
            markersize=10,
            markerfacecolor=COLOURS["population"],
            markeredgecolor=COLOURS["population_edge"],
            label="population (n units)",
        )
    )
    for sign, label in (
        ("excitatory", "excitatory \u2192"),
        ("inhibitory", "inhibitory \u22a3"),
        ("mixed", "mixed sign"),
    ):
        if sign in signs:
            handles.append(Line2D([], [], color=COLOURS[sign], linewidth=2, label=label))
    for pattern in LINESTYLES:
        if pattern in patterns:
            handles.append(
                Line2D(
                    [],
                    [],
                    color="#555555",
                    linewidth=1.4,
                    linestyle=LINESTYLES[pattern],
                    label=PATTERN_LABELS[pattern],
                )
            )
    if lesioned:
        handles.append(
            Line2D(
                [],
                [],
                marker="o",
                linestyle="none",
                markersize=10,
                markerfacecolor="#e6e6e6",
                markeredgecolor="#a0a0a0",
                label="lesioned (\u00d7 gain)",
            )
        )
    if cut:
        handles.append(
            Line2D([], [], color=COLOURS["lesioned"], linewidth=2, label="cut / silent projection")
        )
    return handles
