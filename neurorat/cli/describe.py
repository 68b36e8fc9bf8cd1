"""``neurorat describe``: print a circuit's table and draw its diagram.

``neurorat describe --circuit rat --out brain.png`` draws the rat's whole brain (the seed
paper's fig. 1, generated from the code); ``--circuit basal-ganglia [--variant V]
[--channels N] [--neurons lif]`` the basal ganglia alone (``--neurons lif --format nir --out
bg.nir``: the spiking form as a NIR graph). ``--lesion SPEC`` (repeat it to combine terms with
'+') greys out what the lesion silences; a bad spec fails before anything is drawn.
"""

from __future__ import annotations

from pathlib import Path

import click

from neurorat.cli._common import parse_lesions
from neurorat.cli._output import OutputPath, check_output_file
from neurorat.cli.selection import neuron_options, spiking_options
from neurorat.models.gpr import VARIANTS

CIRCUITS = ("rat", "basal-ganglia")
FORMATS = (".png", ".svg", ".pdf")
"""The image formats ``--out`` may name (by its extension)."""


def build_circuit(name: str, variant: str = "gpr2001", channels: int = 6, **neurons):
    """The circuit the command draws: ``"rat"`` (the brain of :mod:`neurorat.models.rat`) or
    ``"basal-ganglia"`` (:func:`~neurorat.models.gpr`, with the ``neurons``
    options: ``neurons="lif"``, ``neurons_per_channel``, ``seed``)."""
    if name == "rat":
        from neurorat.models.rat.brain import BrainConfig, brain_circuit

        return brain_circuit(BrainConfig(variant=variant))
    from neurorat.models.gpr import basal_ganglia

    return basal_ganglia(channels, variant=variant, **neurons)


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
    type=click.IntRange(1, 100),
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
    type=OutputPath(dir_okay=False, path_type=Path),
    default=None,
    help="write the diagram to this image file (.png, .svg or .pdf, by extension)",
)
@click.option(
    "--format",
    "fmt",
    type=click.Choice(("diagram", "neuroml", "nir")),
    default="diagram",
    show_default=True,
    help="what --out holds: the drawn diagram, the circuit as a NeuroML 2 document (.nml, "
    "with the LEMS components of its new types beside it as .lems.xml) or, for --neurons "
    "lif, as a NIR graph (.nir); the lesion's gains are applied",
)
@spiking_options
@click.option(
    "--dpi",
    default=150,
    show_default=True,
    type=click.IntRange(30, 1200),
    help="resolution of a PNG diagram, dots per inch",
)
@click.pass_context
def describe(ctx, circuit_name, variant, channels, lesions, out, fmt, neurons,
             neurons_per_channel, tuning_seed, dpi):  # fmt: skip
    """Print a circuit's inputs, populations and projections and draw its diagram, or export
    it as NeuroML 2 (``--format neuroml --out FILE.nml``) or, spiking, as NIR (``--neurons lif
    --format nir --out FILE.nir``)."""
    suffix = {"neuroml": ".nml", "nir": ".nir"}.get(fmt)
    if suffix and out is None:
        raise click.UsageError(f"--format {fmt} needs --out FILE{suffix}")
    spiking = neuron_options(ctx, neurons, neurons_per_channel, tuning_seed)
    if spiking and circuit_name != "basal-ganglia":
        raise click.UsageError("--neurons lif is for --circuit basal-ganglia (no spiking rat yet)")
    if fmt == "nir" and not spiking:
        raise click.UsageError("--format nir writes spiking circuits: add --neurons lif")
    if out is not None:
        out = check_output_file(out, (suffix,) if suffix else FORMATS)
    if fmt == "nir":  # sized from the rate form before the pools are built
        _check_nir_size(build_circuit(circuit_name, variant, channels), channels,
                        spiking["neurons_per_channel"])  # fmt: skip
    circuit = build_circuit(circuit_name, variant, channels, **spiking)
    lesion = parse_lesions(lesions, circuit)
    if fmt == "neuroml":  # refuses what NeuroML cannot hold before printing anything
        _export_neuroml(circuit, lesion, out)
    if fmt == "nir":
        _export_nir(circuit, lesion, out)
    circuit.describe()
    if out is None or suffix:
        return
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from neurorat._core.atomic import atomic_path
    from neurorat.circuits import plot_circuit

    fig, _ = plot_circuit(circuit, lesion=None if lesion.is_sham else lesion)
    try:
        with atomic_path(out) as tmp:
            fig.savefig(tmp, format=out.suffix[1:].lower(), dpi=dpi)
    finally:
        plt.close(fig)
    click.echo(f"diagram written to {out}")


def _check_nir_size(rate_circuit, channels: int, neurons: int) -> None:
    """Refuse (exit 2) a NIR export that would not fit in the memory available."""
    try:
        from neurorat.exchange.nir import graph_bytes
    except ImportError as error:
        raise click.UsageError(f"NIR export needs the exchange extra: {error}") from None
    from neurorat.studies.resources import available_memory
    from neurorat.studies.resources import size_text as _size

    needed, available = graph_bytes(rate_circuit, neurons), available_memory()
    if available is not None and needed > available:
        raise click.UsageError(
            f"refusing the NIR export: {channels} channels x {neurons} neurons per channel "
            f"need about {_size(needed)} of memory for the graph's dense weight matrices "
            f"(available: {_size(available)}); use fewer channels or --neurons-per-channel"
        )


def _export_neuroml(circuit, lesion, out: Path) -> None:
    """Write ``circuit`` (lesioned) as NeuroML 2; what NeuroML cannot express is a usage error."""
    try:
        from neurorat.exchange.neuroml import definitions_path, simulation_path, to_neuroml
    except ImportError as error:
        raise click.UsageError(f"NeuroML export needs the exchange extra: {error}") from None
    try:
        to_neuroml(circuit, out, lesion=None if lesion.is_sham else lesion)
    except ValueError as error:
        raise click.BadParameter(str(error), param_hint="'--format neuroml'") from None
    click.echo(
        f"NeuroML 2 written to {out} (LEMS components: {definitions_path(out)}; jNeuroML "
        f"simulation: {simulation_path(out)})",
        err=True,
    )


def _export_nir(circuit, lesion, out: Path) -> None:
    """Write the spiking ``circuit`` (lesioned) as a NIR graph; what NIR cannot hold is a usage
    error."""
    try:
        import nir  # noqa: F401

        from neurorat.exchange.nir import NIRError, to_nir
    except ImportError as error:
        raise click.UsageError(f"NIR export needs the exchange extra: {error}") from None
    try:
        to_nir(circuit, out, lesion=None if lesion.is_sham else lesion)
    except NIRError as error:
        raise click.BadParameter(str(error), param_hint="'--format nir'") from None
    click.echo(f"NIR graph written to {out}", err=True)
