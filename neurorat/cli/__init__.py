"""The ``neurorat`` command line.

Sub-commands live in their own modules and are imported only when called, so ``neurorat
--help`` is quick and a command's heavy dependencies (Brax) load only when it runs. A misspelt
command is a usage error naming the nearest one; Ctrl-C is one line and exit status 130.
"""

from __future__ import annotations

import importlib
import os

import click

# XLA logs a spurious C++ error for every program loaded from the compilation cache on some CPUs
# (see neurorat.runtime.cache). The command line owns its process: quiet XLA's C++ log before any
# command imports JAX, unless the user chose a level.
os.environ.setdefault("TF_CPP_MIN_LOG_LEVEL", "3")

COMMANDS = {
    "selection": ("neurorat.cli.selection", "selection"),
    "selection-sweep": ("neurorat.cli.selection", "selection_sweep"),
    "maze": ("neurorat.cli.maze", "maze"),
    "run": ("neurorat.cli.run", "run"),
    "lesion": ("neurorat.cli.lesion", "lesion"),
    "replicate": ("neurorat.cli.replicate", "replicate"),
    "fit": ("neurorat.cli.fit", "fit"),
    "plot": ("neurorat.cli.plot", "plot"),
    "describe": ("neurorat.cli.describe", "describe"),
    "export": ("neurorat.cli.export", "export"),
    "animate": ("neurorat.cli.animate", "animate"),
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

    def resolve_command(self, ctx, args):
        try:
            return super().resolve_command(ctx, args)
        except click.exceptions.NoSuchCommand:
            from neurorat._core.names import unknown_name_message

            ctx.fail(unknown_name_message("command", args[0], self.list_commands(ctx)))

    def invoke(self, ctx):
        try:
            return super().invoke(ctx)
        except KeyboardInterrupt as error:  # a command without its own handling, or its imports
            from neurorat.runtime.interrupt import exit_code

            click.echo("\ninterrupted: no file was left half-written", err=True)
            ctx.exit(exit_code(error))

    @staticmethod
    def _available(name):
        return importlib.util.find_spec(COMMANDS[name][0]) is not None


@click.group(cls=LazyGroup)
@click.version_option(package_name="neurorat", help="Show the version and exit.")
def main():
    """neurorat: brain circuits in JAX, a simulated rat in the plus maze, and lesion studies."""
    from neurorat.runtime.cores import cores

    try:  # the environment is input too: refuse a bad value before any command starts
        cores()
    except ValueError as error:
        raise click.UsageError(str(error)) from None
