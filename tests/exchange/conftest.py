"""Circuits the exchange tests share."""

from __future__ import annotations

import pytest

from neurorat.circuits import Circuit
from neurorat.populations import LeakyIntegrator, Linear, Ramp, Rectified, Sigmoid


@pytest.fixture
def mixed_circuit():
    """A circuit of every output function (Sigmoid, Rectified, Linear, Ramp), a unit with a
    nonzero initial value, a matrix, an all_but_self and an all_to_all projection, and a
    projection back to the first population (so connections run both ways in the document's
    order)."""
    c = Circuit("mixed")
    c.add_input("drive", 3)
    c.add_input("bias", 3)
    c.add_population("sig", LeakyIntegrator(3, tau=0.02, output=Sigmoid(gain=4.0, threshold=0.3),
                                            method="euler", initial=0.1))  # fmt: skip
    c.add_population("rect", LeakyIntegrator(3, tau=0.05, output=Rectified(0.1, 2.0),
                                             method="euler"))  # fmt: skip
    c.add_population("lin", LeakyIntegrator(3, tau=0.03, output=Linear(0.5), method="euler"))
    c.add_population("ramp", LeakyIntegrator(3, output=Ramp(-0.1, 2.0), method="euler"))
    c.connect("drive", "sig")
    c.connect("bias", "rect", [0.5, 1.0, 1.5])
    c.connect("sig", "rect", 1.0, [[0, 1, -1], [2, 0, 0], [0, -0.5, 1]])
    c.connect("rect", "lin", -0.7, "all_but_self")
    c.connect("lin", "ramp", 1.0, "all_to_all")
    c.connect("ramp", "sig", -0.4)
    return c
