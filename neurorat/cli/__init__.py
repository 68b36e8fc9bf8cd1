"""The ``neurorat`` command line.

Sub-commands live in their own modules and are imported only when called, so ``neurorat
--help`` is quick and a command's heavy dependencies (Brax) load only when it runs.
"""

from __future__ import annotations

import importlib

import click

COMMANDS = {
    "selection": ("neurorat.cli.selection", "selection"),
    "selection-sweep": ("neurorat.cli.selection", "selection_sweep"),
    "maze": ("neurorat.cli.maze", "maze"),
    "run": ("neurorat.cli.run", "run"),
    "lesion": ("neurorat.cli.lesion", "lesion"),
    "plot": ("neurorat.cli.plot", "plot"),
    "describe": ("neurorat.cli.describe", "describe"),
}


class LazyGroup(click.Group):
    """A click group whose commands are imported on first use."""

    def list_commands(self, ctx):
        return [name for name in COMMANDS if self._available(name)]

    def get_command(self, ctx, name):
        if name not in COMMANDS:
            return None
        module, attr = COMMANDS[name]
        try:
            return getattr(importlib.import_module(module), attr)
        except ModuleNotFoundError as error:
            if error.name != module:
                raise
            return None

    @staticmethod
    def _available(name):
        return importlib.util.find_spec(COMMANDS[name][0]) is not None


@click.group(cls=LazyGroup)
@click.version_option(package_name="neurorat")
def main():
    """neurorat: brain circuits in JAX, a simulated rat in the plus maze, and lesion studies."""
