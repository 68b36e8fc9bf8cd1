"""Parameter files (best.toml, --params FILE): written and read back exactly, every bad file
refused with one line naming the file and the problem."""

from __future__ import annotations

import pytest

from neurorat.errors import FitError
from neurorat.fit.parameter_file import read_parameters, write_parameters


def test_round_trip(tmp_path):
    values = {"motor.disinhibition": 0.6123456789, "sensory.panel_innate": 0.8}
    path = write_parameters(tmp_path / "best.toml", values, source="a test",
                            fit={"loss": 1.5, "seeds": "0-3"})  # fmt: skip
    assert read_parameters(path) == values


def test_nested_tables_and_arrays(tmp_path):
    path = tmp_path / "p.toml"
    path.write_text("[parameters.motor]\ndisinhibition = 0.5\nrestless_turn = [0.3, -0.1]\n")
    got = read_parameters(path)
    assert got["motor.disinhibition"] == 0.5
    assert tuple(got["motor.restless_turn"]) == (0.3, -0.1)


@pytest.mark.parametrize(
    ("text", "words"),
    [
        ("[parameters\n", ["not valid TOML"]),
        ("source = 'x'\n", ["sets no parameters"]),
        ("parameter = {}\n", ["unknown key 'parameter'", "'parameters'"]),
        ('[parameters]\n"motor.disinhibiton" = 0.5\n', ["did you mean 'motor.disinhibition'"]),
        ('[parameters]\n"motor.disinhibition" = 1.5\n', ["motor.disinhibition", "1.5"]),
        ('format = "other/2"\n[parameters]\n"motor.forward" = 0.2\n', ["format 'other/2'"]),
    ],
)
def test_bad_parameter_files(tmp_path, text, words):
    path = tmp_path / "p.toml"
    path.write_text(text)
    with pytest.raises(FitError) as error:
        read_parameters(path)
    assert str(path) in str(error.value)
    for word in words:
        assert word in str(error.value)
    with pytest.raises(FitError, match="cannot read"):
        read_parameters(tmp_path / "missing.toml")
