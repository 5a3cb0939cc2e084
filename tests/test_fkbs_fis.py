"""MATLAB .fis import and export: the tipper, Sugeno systems, numeric rules, errors with lines."""

from pathlib import Path

import numpy as np
import pytest

import fkbs
from fkbs import ExportError, FileFormatError, dumps_fis, loads_fcl, loads_fis

ROOT = Path(__file__).resolve().parent.parent


def test_the_tipper_reads_as_matlab_defines_it():
    e = fkbs.load(str(ROOT / "rules/tipper.fis"))
    assert e.input("service").term("good").params == (
        5.0,
        1.5,
    )  # gaussmf [sigma c] -> (mean, sigma)
    assert e.input("food").term("delicious").params == (7, 9, 10, 10)
    assert [r.text for r in e.rules] == [
        "IF service IS poor OR food IS rancid THEN tip IS cheap",
        "IF service IS good THEN tip IS average",
        "IF service IS excellent OR food IS delicious THEN tip IS generous",
    ]
    assert (
        e.output("tip").default == 15.0
    )  # MATLAB answers the middle of the range when nothing fires


def test_the_tipper_gives_matlabs_documented_answer_at_its_resolution():
    e = fkbs.load(str(ROOT / "rules/tipper.fis")).with_resolution(101)
    assert e.evaluate({"service": 1, "food": 2}).outputs["tip"] == pytest.approx(5.5586, abs=5e-5)


def _same(a, b):
    axes = [np.linspace(v.minimum, v.maximum, 6) for v in a.inputs]
    mesh = np.meshgrid(*axes, indexing="ij")
    g = {v.name: m.ravel() for v, m in zip(a.inputs, mesh, strict=True)}
    ra, rb = a.evaluate_batch(g), b.evaluate_batch(g)
    for k in ra:
        np.testing.assert_allclose(ra[k], rb[k], atol=1e-12)


def test_fis_export_then_import_gives_the_same_engine():
    e = fkbs.load(str(ROOT / "rules/tipper.fis"))
    text = dumps_fis(e)
    assert dumps_fis(loads_fis(text)) == text
    _same(e, loads_fis(text))
    with open(str(ROOT / "rules/tipper.fis")) as fh:
        assert text == fh.read()


def test_the_baseline_converts_to_fis_and_back():
    e = fkbs.load(str(ROOT / "rules/rna_baseline.fcl"))
    back = loads_fis(dumps_fis(e))
    _same(e, back)
    assert back.output("nurse_call").default == 0.5


SUGENO = """[System]
Name='sug'
Type='sugeno'
NumInputs=2
NumOutputs=1
NumRules=3
AndMethod='prod'
OrMethod='probor'
ImpMethod='prod'
AggMethod='sum'
DefuzzMethod='wtaver'

[Input1]
Name='x'
Range=[0 10]
NumMFs=2
MF1='lo':'gbellmf',[5 2 0]
MF2='hi':'sigmf',[1 5]

[Input2]
Name='y'
Range=[-1 1]
NumMFs=2
MF1='neg':'zmf',[-1 0.5]
MF2='pos':'gauss2mf',[0.3 0 0.2 0.5]

[Output1]
Name='z'
Range=[0 40]
NumMFs=2
MF1='flat':'constant',[5]
MF2='ramp':'linear',[2 -3 1]

[Rules]
1 -2, 1 (1) : 1
2 2, 2 (0.5) : 2
0 1, 2 (1) : 1
"""


def test_a_sugeno_system_reads_evaluates_and_round_trips():
    e = loads_fis(SUGENO)
    assert e.kind == "sugeno"
    assert e.rules[0].text == "IF x IS lo AND NOT (y IS pos) THEN z IS flat"
    x, y = 4.0, 0.2
    lo = 1 / (1 + abs(x / 5) ** 4)
    hi = 1 / (1 + np.exp(-(x - 5)))
    neg = e.input("y").term("neg").membership(np.array(y))
    pos = e.input("y").term("pos").membership(np.array(y))
    w = [lo * (1 - pos), 0.5 * (hi + pos - hi * pos), neg]
    z = [5, 2 * x - 3 * y + 1, 2 * x - 3 * y + 1]
    want = float(np.dot(w, z) / np.sum(w))
    assert e.evaluate({"x": x, "y": y}).outputs["z"] == pytest.approx(want)
    back = loads_fis(dumps_fis(e))
    _same(e, back)
    assert "MF2='pos':'gauss2mf',[0.3 0 0.2 0.5]" in dumps_fis(e)


@pytest.mark.parametrize(
    ("change", "line", "words"),
    [
        (
            ("MF2='hi':'sigmf',[1 5]", "MF2='hi':'wiggle',[1 5]"),
            18,
            "unknown membership function 'wiggle'",
        ),
        (("1 -2, 1 (1) : 1", "1 -3, 1 (1) : 1"), 35, "no term number -3"),
        (("2 2, 2 (0.5) : 2", "2 2 2 (0.5) : 2"), 36, "expected a rule"),
        (("Range=[-1 1]", "Range=[1 -1]"), 22, "minimum < maximum"),
        (("MF1='neg':'zmf',[-1 0.5]", "MF1='neg':'zmf',[0.5 -1]"), 24, "a < b"),
        (("DefuzzMethod='wtaver'", "DefuzzMethod='middle'"), 11, "unknown DefuzzMethod"),
    ],
)
def test_errors_in_a_fis_file_name_the_line(change, line, words):
    with pytest.raises(FileFormatError) as err:
        loads_fis(SUGENO.replace(*change))
    assert err.value.line == line, str(err.value)
    assert words in str(err.value)


def test_rules_that_fis_cannot_express_are_refused_on_export():
    e = fkbs.load(str(ROOT / "rules/rna_baseline.fcl"))
    e.add_rules("IF emotion IS very negative THEN nurse_call IS yes")
    with pytest.raises(ExportError, match="hedges"):
        dumps_fis(e)
    mixed = loads_fcl(
        "FUNCTION_BLOCK m\nVAR_INPUT a : REAL; b : REAL; END_VAR\nVAR_OUTPUT y : REAL; END_VAR\n"
        "FUZZIFY a RANGE := (0 .. 1); TERM t := trian 0 0 1; END_FUZZIFY\n"
        "FUZZIFY b RANGE := (0 .. 1); TERM t := trian 0 0 1; END_FUZZIFY\n"
        "DEFUZZIFY y RANGE := (0 .. 1); TERM t := trian 0 0 1; END_DEFUZZIFY\n"
        "RULEBLOCK r RULE 1 : IF a IS t AND (b IS t OR a IS t) THEN y IS t; "
        "END_RULEBLOCK\nEND_FUNCTION_BLOCK\n"
    )
    with pytest.raises(ExportError, match="mixes AND/OR"):
        dumps_fis(mixed)


@pytest.mark.parametrize("count", ["inf", "nan", "-1", "2.5", ":3"])
def test_a_count_that_is_not_a_whole_number_is_a_format_error_at_its_line(count):
    text = (ROOT / "rules/tipper.fis").read_text().replace("NumMFs=3", f"NumMFs={count}", 1)
    with pytest.raises(FileFormatError, match="NumMFs must be"):
        loads_fis(text)


def test_a_name_with_a_control_character_still_loads():
    text = (ROOT / "rules/tipper.fis").read_text().replace("Name='tipper'", "Name='tip\x00per'", 1)
    assert loads_fis(text).name == "tip\x00per"
