"""A brain area of your own, in one file: an exploration drive added to the rat's brain.

The area is a description (``Exploration``: its name, its parameters and what it records) and a
step registered for it (``ExplorationStep``): its part of the brain's one circuit (an input
``novelty`` and a population ``exploration`` that pushes the ventral basal ganglia's forward
channel) and what it computes each control step before the circuit (novelty: the place cells'
configuration changed since the last step). The brain builds the circuit from every area's
part, steps every area around it, records what the area declares, and knows its parameters by
path (``exploration.gain``), so ``--set``, studies and fits reach them. Its population is
lesioned by name like any other (``"exploration"``).

Run it: ``python examples/exploration_area.py`` (``--small`` for a short protocol) prints how
far the rats travel with the drive, without it, and with it lesioned.
"""

from __future__ import annotations

import argparse
import dataclasses

import jax.numpy as jnp
import numpy as np

from neurorat.models.rat.anatomy import RAT_AREAS
from neurorat.models.rat.area import Area, AreaStep, register
from neurorat.models.rat.basal_ganglia import ORIENTING
from neurorat.models.rat.sensory import relay
from neurorat.parameters import field, parameter_set
from neurorat.recordings.schema import Variable


@parameter_set
class ExplorationParams:
    """``gain``: how strongly a change of place drives exploration."""

    gain: float = field(
        2.0, low=0.0, high=10.0, doc="novelty drive per unit change of the place configuration",
        source="an example area",
    )  # fmt: skip


@dataclasses.dataclass(frozen=True)
class Exploration(Area):
    """An exploration drive: novelty (a change of the seen landmark configuration) excites a
    population that pushes the rat forward through the ventral basal ganglia."""

    name: str = "exploration"
    records: tuple = (
        Variable("novelty", ("time", "novelty_unit"), "1",
                 "change of the place configuration this step", "float32", "brain.novelty"),
    )  # fmt: skip
    params = ExplorationParams


@register(Exploration)
class ExplorationStep(AreaStep):
    """The drive's input and population; novelty before the circuit."""

    def circuit(self, c) -> None:
        """Input ``novelty``; population ``exploration`` onto the forward orienting channel."""
        c.add_input("novelty", 1, dim="novelty_unit")
        c.add_population("exploration", relay(1), area="exploration", dim="novelty_unit")
        c.connect("novelty", "exploration", 1.0)
        forward = np.zeros((len(ORIENTING), 1))
        forward[ORIENTING.index("forward")] = 0.5
        c.connect("exploration", "ventral_salience", pattern=forward)

    def initial_state(self):
        """The last place configuration seen (none yet)."""
        return jnp.zeros(4)

    def sense(self, params, last, signals, lesioned, key):
        """Novelty: how much the place configuration changed since the last step."""
        now = signals["place_configuration"]
        change = jnp.sqrt(jnp.sum((now - last) ** 2))
        novelty = jnp.clip(params["exploration"].gain * change, 0.0, 1.0)
        return now, {"novelty": novelty[None]}

    def act(self, params, state, signals, lesioned, key):
        """Nothing after the circuit: the drive acts through the basal ganglia."""
        return state, {}


AREAS = (*RAT_AREAS, Exploration())
"""The rat's areas and the exploration drive."""


def main(argv=None) -> dict:
    """Run sham, drive lesioned and without the area; print the distance travelled."""
    from neurorat.experiments.plus_maze.experiment import PlusMazeExperiment, PlusMazeProtocol

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--small", action="store_true")
    args = parser.parse_args(argv)
    protocol = PlusMazeProtocol(100, 100, 100) if args.small else PlusMazeProtocol()
    seeds = [0, 1]

    def distance(ds):
        step = np.hypot(np.diff(ds.x.values, axis=-1), np.diff(ds.y.values, axis=-1))
        return step.sum(axis=-1).mean(axis=-1)

    with_drive = PlusMazeExperiment("kinematic", protocol, areas=AREAS)
    ds = with_drive.run_batch(seeds, ["sham", "exploration"])
    plain = PlusMazeExperiment("kinematic", protocol).run_batch(seeds, ["sham"])
    out = {
        "with the drive": float(distance(ds.sel(condition="sham"))),
        "drive lesioned": float(distance(ds.sel(condition="exploration"))),
        "without the area": float(distance(plain.sel(condition="sham"))),
    }
    for label, metres in out.items():
        print(f"{label}: {metres:.2f} m travelled (mean of {len(seeds)} rats)")
    return out


if __name__ == "__main__":
    main()
