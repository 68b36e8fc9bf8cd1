"""The ``neurorat`` command line.

Sub-commands live in their own modules and are imported only when called, so ``neurorat
--help`` is quick and a command's heavy dependencies (Brax) load only when it runs. A misspelt
command is a usage error naming the nearest one; Ctrl-C is one line and exit status 130.
"""

from __future__ import annotations

import errno
import importlib
import os
import sys

import click

WRITE_ERRORS = {
    errno.EFBIG: "a file-size limit: see 'ulimit -f'",
    errno.ENOSPC: "the disk is full",
    errno.EDQUOT: "a disk quota is reached",
    errno.EROFS: "the file system is read-only",
}
"""Errors of writing that end a command with one line (exit status 1), not a traceback."""

OPEN_DEADLINE = 60.0
"""Seconds the command line gives one NetCDF file to open before it refuses it as damaged
(:data:`neurorat.recordings.integrity.OPEN_DEADLINE`)."""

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
    """A click group whose commands are imported on first use.

    Run as the command line (:meth:`main`), it owns its process: before any command imports
    JAX it quiets XLA's C++ log (``TF_CPP_MIN_LOG_LEVEL=3`` unless the user chose a level: XLA
    logs a warning for every program loaded from the compilation cache, and on some CPUs a
    "could lead to SIGILL" error; see :mod:`neurorat.runtime.cache`), and it handles SIGINT and
    SIGTERM from the start (:func:`neurorat.runtime.interrupt.handling`), so a signal during a
    command's imports is one ``interrupted:`` line and exit status 130 or 143. Importing
    :mod:`neurorat.cli` changes nothing.
    """

    def main(self, *args, **kwargs):
        if "jax" not in sys.modules:  # too late once JAX is loaded: its C++ log is set up
            os.environ.setdefault("TF_CPP_MIN_LOG_LEVEL", "3")
        from neurorat.recordings import integrity as _integrity

        _integrity.give_up_opening_after(OPEN_DEADLINE)
        try:
            return super().main(*args, **kwargs)
        finally:
            _integrity.give_up_opening_after(None)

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
        from neurorat.runtime import interrupt as _interrupt

        try:
            with _interrupt.handling():
                return super().invoke(ctx)
        except KeyboardInterrupt as error:  # a command without its own handling, or its imports
            click.echo("\ninterrupted: no file was left half-written", err=True)
            ctx.exit(_interrupt.exit_code(error))
        except OSError as error:
            if error.errno not in WRITE_ERRORS:
                raise
            where = f" {error.filename}" if error.filename else ""
            raise click.ClickException(
                f"cannot write{where}: {error.strerror or error} ({WRITE_ERRORS[error.errno]}); "
                "what was written completely is kept, nothing half-written"
            ) from None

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
