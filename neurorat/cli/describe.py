"""``neurorat describe``: print a circuit's table and draw its diagram.

``neurorat describe --circuit rat --out brain.png`` draws the rat's whole brain (the seed
paper's fig. 1, generated from the code); ``--circuit basal-ganglia [--variant V]
[--channels N]`` the basal ganglia alone. ``--lesion SPEC`` (repeat it to combine terms with
'+') greys out what the lesion silences; a bad spec fails before anything is drawn.
"""

from __future__ import annotations

from pathlib import Path

import click

from neurorat.circuits.basal_ganglia import VARIANTS
from neurorat.cli._common import parse_lesions

CIRCUITS = ("rat", "basal-ganglia")


def build_circuit(name: str, variant: str = "gpr2001", channels: int = 6):
    """The circuit the command draws: ``"rat"`` (the brain of :mod:`neurorat.agent`) or
    ``"basal-ganglia"`` (:func:`~neurorat.circuits.basal_ganglia`)."""
    if name == "rat":
        from neurorat.agent.brain import BrainConfig, brain_circuit

        return brain_circuit(BrainConfig(variant=variant))
    from neurorat.circuits.basal_ganglia import basal_ganglia

    return basal_ganglia(channels, variant=variant)


@click.command()
@click.option(
    "--circuit",
    "circuit_name",
    type=click.Choice(CIRCUITS),
    default="rat",
    show_default=True,
    help="the rat's whole brain, or the basal ganglia alone",
)
@click.option(
    "--variant",
    type=click.Choice(VARIANTS),
    default="gpr2001",
    show_default=True,
    help="basal ganglia model variant",
)
@click.option(
    "--channels",
    default=6,
    show_default=True,
    type=click.IntRange(min=1),
    help="action channels (basal-ganglia only)",
)
@click.option(
    "--lesion",
    "lesions",
    multiple=True,
    help="lesion to grey out, e.g. 'stn', 'gpe->stn', 'dorsal.stn=0.5' (repeatable)",
)
@click.option(
    "--out",
    type=click.Path(dir_okay=False, path_type=Path),
    default=None,
    help="write the diagram to this image file (PNG, SVG or PDF by extension)",
)
@click.option("--dpi", default=150, show_default=True, type=click.IntRange(min=30))
def describe(circuit_name, variant, channels, lesions, out, dpi):
    """Print a circuit's inputs, populations and projections and draw its diagram."""
    circuit = build_circuit(circuit_name, variant, channels)
    lesion = parse_lesions(lesions, circuit)
    circuit.describe()
    if out is None:
        return
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, _ = circuit.plot(lesion=None if lesion.is_sham else lesion)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=dpi)
    plt.close(fig)
    click.echo(f"diagram written to {out}")
