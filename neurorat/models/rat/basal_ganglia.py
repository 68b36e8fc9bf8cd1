"""The rat's two basal ganglia loops (Koene et al., sec. 2.1): the dorsal loop selects among
the fixed action patterns, the ventral loop among the orienting sectors and the override.

Both loops are the basal ganglia of Gurney, Prescott & Redgrave (2001)
(:func:`~neurorat.models.gpr.basal_ganglia`: rate units, or pools of LIF neurons in a spiking
brain), included in the brain's circuit as ``dorsal.*`` and ``ventral.*``. Their inputs are
salience relays: touch and taste drive the dorsal channels (away from a wall on the right, on
the left, in front; consume), vision and the amygdala's values the ventral sectors. A high-gain
copy of the dorsal salience drives the ventral override channel and inhibits the orienting
channels, so a collision or feeding impulse overrides navigation. Selection is dis-inhibition of
the output nuclei (GPi), read by the motor area.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from neurorat._core.names import unknown_name_message
from neurorat.models.gpr import basal_ganglia
from neurorat.models.rat.area import Area, AreaStep, register
from neurorat.models.rat.sensory import N_SECTORS, SECTORS
from neurorat.populations import LeakyIntegrator, Ramp

#: The dorsal basal ganglia's fixed action patterns (Koene et al., sec. 2.1), in channel order.
FIXED_ACTIONS = ("avoid_right_wall", "avoid_left_wall", "avoid_front_wall", "consume")

ORIENTING = (*SECTORS, "dorsal_override")
"""The ventral basal ganglia's channels: the eight orienting sectors, then the override."""

TUNING_SEEDS = {"dorsal": 0, "ventral": 1}
"""The seeds of the spiking neurons' tuning in each loop (``neurons="lif"``): fixed, so every
rat has the same neurons (the run's seed draws the rest), and different, so the two loops never
share neurons."""


def loop_circuit(config, loop: str):
    """The basal ganglia of one loop (``"dorsal"``: the 4 fixed action patterns, ``"ventral"``:
    the orienting channels and the override) as ``config`` (a
    :class:`~neurorat.models.rat.config.BrainConfig`) builds them: rate units, or pools of
    ``config.neurons_per_channel`` LIF neurons tuned from :data:`TUNING_SEEDS`."""
    if loop not in TUNING_SEEDS:
        raise ValueError(unknown_name_message("loop", str(loop), TUNING_SEEDS))
    n = len(FIXED_ACTIONS) if loop == "dorsal" else len(ORIENTING)
    if config.neurons == "rate":
        return basal_ganglia(n, dopamine=config.dopamine, variant=config.variant)
    return basal_ganglia(
        n, dopamine=config.dopamine, variant=config.variant, neurons=config.neurons,
        neurons_per_channel=config.neurons_per_channel, seed=TUNING_SEEDS[loop],
    )  # fmt: skip


@dataclasses.dataclass(frozen=True)
class BasalGanglia(Area):
    """The dorsal and ventral loops, their salience relays and the dorsal override (structure
    from :class:`~neurorat.models.rat.config.BrainConfig`: the variant, dopamine, the override's
    gain, threshold and inhibition, rate or spiking units)."""

    name: str = "basal_ganglia"


@register(BasalGanglia)
class BasalGangliaStep(AreaStep):
    """The loops are all circuit: the area has no step of its own (the motor area reads their
    output nuclei)."""

    def circuit(self, c) -> None:
        """Salience relays, the override copy and both loops."""
        config = self.config
        c.add_population("dorsal_salience", LeakyIntegrator(4, tau=0.005, output=Ramp(0.0, 1.0)),
                         area="dorsal_basal_ganglia", dim="dorsal_channel",
                         coords=FIXED_ACTIONS)  # fmt: skip
        c.add_population("ventral_salience",
                         LeakyIntegrator(len(ORIENTING), tau=0.005, output=Ramp(0.0, 1.0)),
                         area="ventral_basal_ganglia", dim="ventral_channel",
                         coords=ORIENTING)  # fmt: skip
        # dorsal channels: away from a wall on the right (right whisker), on the left, in front;
        # consume food (taste)
        c.connect("touch", "dorsal_salience",
                  pattern=np.array([[0, 1, 0], [1, 0, 0], [0, 0, 1], [0, 0, 0]]))  # fmt: skip
        c.connect("taste", "dorsal_salience", pattern=np.array([[0], [0], [0], [1]]))
        to_sectors = np.vstack([np.eye(N_SECTORS), np.zeros((1, N_SECTORS))])
        c.connect("vision", "ventral_salience", pattern=to_sectors)
        c.connect("amygdala", "ventral_salience", pattern=to_sectors)
        # The high-gain copy of the dorsal input on the ventral override channel: a unit summing
        # the dorsal saliences through a steep ramp (slope `override_gain`) from
        # `override_threshold`, saturating at c = 0.2, about where the dorsal basal ganglia (4
        # channels) begin to select (c ~ 0.22), so collision and feeding override navigation as
        # the dorsal side takes over.
        copy = Ramp(config.override_threshold, config.override_gain)
        c.add_population("dorsal_copy", LeakyIntegrator(1, tau=0.005, output=copy),
                         area="ventral_basal_ganglia", dim="copy_unit")  # fmt: skip
        # the summed dorsal saliences, or with override_copy="max" the largest: the paper's
        # "high gain copy of the most salient signal"
        pattern = "all_to_all" if config.override_copy == "sum" else "max"
        c.connect("dorsal_salience", "dorsal_copy", 1.0, pattern)
        override = np.zeros((len(ORIENTING), 1))
        override[-1] = 1.0
        # ... and the same copy inhibits the orienting channels, so that a collision or feeding
        # impulse overrides navigation (Koene et al. 2.1: the dorsal and ventral basal ganglia
        # must not dis-inhibit competing actions at once; in GPR a second strong channel would
        # otherwise stay selected beside the override channel)
        override[:-1] = -config.override_inhibition
        c.connect("dorsal_copy", "ventral_salience", pattern=override)
        for loop, channels in (("dorsal", FIXED_ACTIONS), ("ventral", ORIENTING)):
            c.include(loop_circuit(config, loop), loop, sources={"salience": f"{loop}_salience"},
                      area=f"{loop}_basal_ganglia", coords={"channel": channels},
                      share_parameters=False)  # fmt: skip
