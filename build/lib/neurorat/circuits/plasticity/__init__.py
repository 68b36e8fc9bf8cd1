"""Learning rules for plastic projections (see :mod:`~neurorat.circuits.plasticity.rule` for the
interface; one file per rule).

* :class:`Hebbian`: ``dW/dt = eta post pre^T - decay W``;
* :class:`ThreeFactor`: reward-modulated, with an eligibility trace;
* :class:`Recruitment`: store a novel presynaptic pattern in the first free row;
* :class:`RewardMax`: keep the largest reward met while each source unit was active;
* :class:`Imprint`: write a pattern into the row of the most active gate unit.
"""

from neurorat.circuits.plasticity.hebbian import Hebbian
from neurorat.circuits.plasticity.imprint import Imprint
from neurorat.circuits.plasticity.recruitment import Recruitment
from neurorat.circuits.plasticity.reward_max import RewardMax
from neurorat.circuits.plasticity.rule import RULES, LearningRule
from neurorat.circuits.plasticity.three_factor import ThreeFactor

__all__ = ["RULES", "Hebbian", "Imprint", "LearningRule", "Recruitment", "RewardMax", "ThreeFactor"]
