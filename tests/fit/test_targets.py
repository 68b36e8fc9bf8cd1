"""Target files and the loss: the paper's file, each target's excess against hand-computed
values, and every bad file refused with one line naming the problem."""

from __future__ import annotations

import math

import pytest

from neurorat.errors import FitError
from neurorat.fit.loss import EXCESS_CAP, KOENE, NAN_EXCESS, Target, load_targets, penalty


def test_the_papers_targets_carry_their_numbers_and_sources():
    targets = load_targets()
    assert targets.path == str(KOENE)
    by = {t.measure: t for t in targets.targets}
    assert by["clean_selection_pretraining"].target == 0.945
    assert by["clean_selection_recall"].target == 0.983
    assert by["closely_fought_pretraining"].target == 0.37
    assert by["closely_fought_recall"].target == 0.22
    assert by["indecision_ratio"].kind == "at_most" and by["indecision_ratio"].target == 0.5
    assert "94.5%" in by["clean_selection_pretraining"].source
    assert "more than half" in by["amygdala_indecision_ratio"].source
    for t in targets.targets:
        assert t.source and t.tolerance > 0
    # the amygdala ratio and the lesioned rats' order need amygdala-lesioned rats
    assert targets.groups() == ["sham", "amygdala"]


@pytest.mark.parametrize(
    ("kind", "value", "excess"),
    [
        ("within", 0.5, 0.0),
        ("within", 0.55, 0.0),  # on the edge
        ("within", 0.6, 1.0),  # 0.1 off, 0.05 accepted, tolerance 0.05
        ("within", 0.3, 3.0),
        ("at_least", 0.9, 0.0),
        ("at_least", 0.4, 2.0),
        ("at_most", 0.1, 0.0),
        ("at_most", 0.6, 2.0),
        ("within", 100.0, (100 - 0.55) / 0.05),  # far off: not capped
        ("within", math.nan, NAN_EXCESS),
        ("at_least", math.inf, 0.0),
        ("at_most", math.inf, NAN_EXCESS),
    ],
)
def test_excess_in_tolerances(kind, value, excess):
    target = Target("clean_selection_recall", 0.5, 0.05, "a sentence", kind=kind, weight=2.0)
    assert target.excess(value) == pytest.approx(excess)
    assert target.loss(value) == pytest.approx(2.0 * float(penalty(excess)))


def test_the_penalty_is_quadratic_then_linear_and_keeps_ordering_far_off():
    c = EXCESS_CAP
    assert penalty(3.0) == 9.0 and penalty(c) == c**2
    assert penalty(c + 1) == pytest.approx(c**2 + 2 * c)  # the slope at the cap, continued
    assert penalty(50.0) < penalty(60.0)  # two far-off candidates still ordered
    # continuous and convex at the joint
    eps = 1e-6
    assert penalty(c + eps) - penalty(c) == pytest.approx(penalty(c) - penalty(c - eps), rel=1e-3)


def write(tmp_path, text):
    path = tmp_path / "t.toml"
    path.write_text(text)
    return path


GOOD = """
[[targets]]
measure = "clean_selection_recall"
target = 0.9
tolerance = 0.05
source = "the paper"
"""


def test_a_users_file_with_one_target(tmp_path):
    targets = load_targets(write(tmp_path, GOOD))
    assert [t.measure for t in targets.targets] == ["clean_selection_recall"]
    assert targets.groups() == ["sham"]
    assert targets.loss({"clean_selection_recall": 0.8}) == pytest.approx(1.0)


@pytest.mark.parametrize(
    ("text", "words"),
    [
        ("x = [", ["not valid TOML"]),
        ("title = 'no targets'", ["no targets"]),
        (GOOD.replace("tolerance = 0.05", "tolerence = 0.05"),
         ["unknown key 'tolerence'", "did you mean 'tolerance'"]),
        (GOOD.replace("clean_selection_recall", "clean_selection_recal"),
         ["unknown measure 'clean_selection_recal'", "did you mean 'clean_selection_recall'"]),
        (GOOD.replace("0.05", "0"), ["tolerance must be above 0"]),
        (GOOD.replace('source = "the paper"', ""), ["missing source"]),
        (GOOD.replace('source = "the paper"', 'source = "  "'), ["source must be the sentence"]),
        (GOOD + 'kind = "at_lest"\n', ["unknown kind 'at_lest'", "'at_least'"]),
        (GOOD.replace("target = 0.9", 'target = "high"'), ["target must be a number"]),
        (GOOD + "weight = 0\n", ["weight 0"]),
        (GOOD.replace("clean_selection_recall", "clean_selection_recall@amygdla"),
         ["unknown group 'amygdla'", "'amygdala'"]),
        (GOOD.replace("clean_selection_recall", "amygdala_indecision_ratio@amygdala"), ["takes no '@"]),
        ("titel = 'x'\n" + GOOD, ["unknown key 'titel'", "'title'"]),
    ],
)  # fmt: skip
def test_bad_target_files_are_refused_naming_the_problem(tmp_path, text, words):
    with pytest.raises(FitError) as error:
        load_targets(write(tmp_path, text))
    message = str(error.value)
    assert "\n" not in message
    for word in words:
        assert word in message


def test_a_missing_target_file_or_folder(tmp_path):
    with pytest.raises(FitError, match="cannot read the target file"):
        load_targets(tmp_path / "nothing.toml")
    with pytest.raises(FitError, match="is a folder"):
        load_targets(tmp_path)


def test_the_papers_file_is_named_by_its_place_in_the_package(tmp_path):
    assert load_targets().label() == "neurorat/fit/targets/koene.toml"
    path = tmp_path / "mine.toml"
    path.write_text(GOOD)
    assert load_targets(path).label() == str(path)
