"""Shared pieces of the command line: options checked before anything runs, and interrupts.

* :func:`parse_lesions`: repeated ``--lesion`` options, validated against the circuit;
* :class:`Finite`: a float option that refuses NaN, infinities and values outside its range;
* :data:`SEED`: a seed option in ``[0, MAX_SEED]`` (a larger one would wrap to another animal);
* :func:`interruptible`: one SIGINT or SIGTERM stops the command with one line and exit status
  130 or 143.
"""

from __future__ import annotations

import contextlib
import math

import click

from neurorat._core.seeds import MAX_SEED, SeedError, check_seed
from neurorat.lesion import Lesion, LesionError, check_windows


def parse_lesions(specs, circuit=None, *, dt=None, steps=None, what="the run"):
    """Combine repeated ``--lesion`` options with '+' and check them (a usage error, exit 2,
    naming the bad part and the nearest valid name, before any simulation). Given the run's
    ``steps`` of ``dt`` seconds, a window that would never act in it is refused too. With a
    ``circuit`` the lesion is resolved against it, once, and the
    :class:`~neurorat.circuits.ResolvedLesion` returned (what the command passes on); without
    one, the parsed :class:`~neurorat.Lesion`."""
    lesion = Lesion()
    try:
        for spec in specs:
            lesion = lesion + Lesion.parse(spec)
        if circuit is not None:
            from neurorat.circuits import resolve_lesion

            return resolve_lesion(lesion, circuit, dt, steps=steps, what=what)
        if steps is not None:
            check_windows(lesion, steps * dt, dt, steps=steps, what=what)
    except LesionError as error:
        raise click.BadParameter(str(error), param_hint="'--lesion'") from None
    return lesion


class Finite(click.FloatRange):
    """A float option that must be finite and lie in its range (bounds as in
    :class:`click.FloatRange`): ``nan``, ``inf`` and out-of-range values are usage errors
    (exit status 2) naming the value and the range."""

    name = "float"

    def convert(self, value, param, ctx):
        number = click.FLOAT.convert(value, param, ctx)
        if not math.isfinite(number):
            self.fail(f"{value!r} is not a finite number (expected {self._interval()})", param, ctx)
        if self.min is not None or self.max is not None:
            return super().convert(number, param, ctx)
        return number

    def _interval(self) -> str:
        return self._describe_range()

    def _describe_range(self) -> str:
        if self.min is None and self.max is None:
            return "finite"
        return super()._describe_range()


class Seed(click.IntRange):
    """A seed in ``[0, MAX_SEED]``: JAX keys keep 32 bits, so a larger seed would silently be
    the same animal as a smaller one."""

    name = "seed"

    def __init__(self):
        super().__init__(0, MAX_SEED)

    def convert(self, value, param, ctx):
        number = click.INT.convert(value, param, ctx)
        try:
            return check_seed(number)
        except SeedError as error:
            self.fail(str(error), param, ctx)


SEED = Seed()


@contextlib.contextmanager
def interruptible(kept):
    """Run the block with :func:`neurorat.runtime.interrupt.handling`; on SIGINT or SIGTERM (or
    Ctrl-C) print ``interrupted: <kept()>`` to stderr and exit 130 or 143, no traceback.
    ``kept`` is a function returning what the interrupted command leaves on disk."""
    from neurorat.runtime import interrupt as _interrupt

    try:
        with _interrupt.handling():
            yield
            _interrupt.check()
    except KeyboardInterrupt as error:
        click.echo(f"\ninterrupted: {kept()}", err=True)
        raise click.exceptions.Exit(_interrupt.exit_code(error)) from None


def kept_files(out, written) -> str:
    """What an interrupted command leaves in ``out``: the files it finished (written
    atomically, so never a half-written one)."""
    if not written:
        return f"nothing was written to {out} (results are written when the run ends)"
    return f"kept {', '.join(p.name for p in written)} in {out}; the other results were not written"


def jax_setup() -> None:
    """Switch on JAX's persistent compilation cache (a second run skips most compiling); call
    it before the command writes anything. A ``NEURORAT_JAX_CACHE`` that cannot be used (a
    file, a path under a file, a folder that cannot be made) is a usage error (exit 2); an
    unusable default folder only costs time (a warning)."""
    from neurorat.runtime.cache import CacheError, chosen, enable_compilation_cache

    try:
        enable_compilation_cache()
    except CacheError as error:
        if chosen():
            raise click.UsageError(f"{error} (set NEURORAT_JAX_CACHE to a folder, or to "
                                   "'off')") from None  # fmt: skip
        click.echo(f"warning: no JAX compilation cache: {error}", err=True)


class Diverged(click.ClickException):
    """A run whose state turned non-finite (:class:`neurorat.runtime.finite.NonFiniteError`): one line
    naming the first non-finite variable and the time, exit status
    :data:`neurorat.runtime.finite.EXIT_STATUS` (3)."""

    exit_code = 3

    def __init__(self, error, out=None):
        from neurorat.cli._output import MANIFEST

        kept = ""
        if out is not None:
            left = [p.name for p in out.iterdir() if not p.name.startswith(".")]
            if left == [MANIFEST]:  # nothing but the folder's manifest: leave no trace
                (out / MANIFEST).unlink(missing_ok=True)
                kept = "; nothing was written"
            else:
                kept = f"; nothing new was written to {out}"
        super().__init__(
            f"the run diverged: {error.failure.reason}{kept}. A parameter (--set) or lesion may "
            "make the model unstable: see the ranges in docs/brain.md"
        )


def read_recording(recording):
    """The NetCDF recording at ``recording`` (a command's RECORDING argument); a file that cannot
    be read as one is a usage error (exit 2) naming it."""
    from neurorat.recordings.netcdf import load

    try:
        return load(recording)
    except Exception as error:  # any unreadable file is a usage error
        raise click.BadParameter(
            f"cannot read {recording} as a NetCDF recording: {error}", param_hint="RECORDING"
        ) from None


PARAMS_HELP = (
    "A parameter file (TOML, such as the best.toml a `neurorat fit` writes; docs/fit.md): every "
    "parameter it sets holds for the whole run or study, as --set would set it."
)
"""The help of every command's ``--params FILE``."""


def read_params_option(path, param_hint="'--params'") -> dict:
    """The parameters of a ``--params FILE`` (declared path -> checked value), or ``{}``; a bad
    file is a usage error (exit 2) naming it, before any work."""
    if path is None:
        return {}
    from neurorat.errors import FitError
    from neurorat.fit.parameter_file import read_parameters

    try:
        return read_parameters(path)
    except FitError as error:
        raise click.BadParameter(str(error), param_hint=param_hint) from None


STUDY_BRAIN_OPTIONS = ("neurons", "neurons_per_channel", "place_code", "override_copy")
"""The static ``brain.*`` parameters a plus-maze study takes as protocol options (one compile
for all its conditions); the other static ones need one run each (``neurorat run``)."""


def study_parameters(params: dict, protocol: str, param_hint="'--params'") -> tuple[str, dict]:
    """A ``--params`` file's settings for a study: ``(terms, brain options)``: the per-run
    parameters as ``path=value`` lesion terms joined by ``+`` (added to every condition), and
    the static ones the plus-maze study builds its brain with; any other static one is a usage
    error."""
    terms, brain = [], {}
    if params and protocol not in ("plus-maze", "plus_maze"):
        raise click.BadParameter("a parameter file sets brain parameters of the plus-maze "
                                 "protocol", param_hint=param_hint)  # fmt: skip
    for path, value in params.items():
        if path.startswith("brain."):
            name = path.split(".", 1)[1]
            if name not in STUDY_BRAIN_OPTIONS:
                raise click.BadParameter(
                    f"{path} is static (it rebuilds the brain), and a study's conditions share "
                    f"one compile: a study takes only brain.{', brain.'.join(STUDY_BRAIN_OPTIONS)}"
                    "; run one rat with `neurorat run --params`", param_hint=param_hint,
                )  # fmt: skip
            brain[name] = value
        elif hasattr(value, "shape") and getattr(value, "ndim", 0):
            raise click.BadParameter(
                f"{path} is an array; a study's conditions set scalar parameters (use "
                "`neurorat run --params`)", param_hint=param_hint,
            )  # fmt: skip
        else:
            terms.append(f"{path}={float(value)!r}")
    return "+".join(terms), brain
