"""Shared pieces of the command line: lesion options parsed before anything runs."""

from __future__ import annotations

import click

from neurorat.lesion import Lesion, LesionError


def parse_lesions(specs, circuit=None) -> Lesion:
    """Combine repeated ``--lesion`` options with '+' and validate them (a usage error, exit 2,
    naming the bad part and the nearest valid name, before any simulation)."""
    lesion = Lesion()
    try:
        for spec in specs:
            lesion = lesion + Lesion.parse(spec)
        if circuit is not None:
            lesion.validate(circuit)
    except LesionError as error:
        raise click.BadParameter(str(error), param_hint="--lesion") from None
    return lesion
