"""FCL import and export: the shipped baseline, every term form, round trips, errors with lines."""

import math
from pathlib import Path

import numpy as np
import pytest

import fkbs
from fkbs import FileFormatError, RuleSyntaxError, dumps_fcl, loads_fcl

ROOT = Path(__file__).resolve().parent.parent


DATA = ROOT / "tests/data/fkbs"


def _grid(engine, n=7):
    axes = [np.linspace(v.minimum, v.maximum, n) for v in engine.inputs]
    mesh = np.meshgrid(*axes, indexing="ij")
    return {v.name: m.ravel() for v, m in zip(engine.inputs, mesh, strict=True)}


def _same_outputs(a, b, n=7):
    g = _grid(a, n)
    ra, rb = a.evaluate_batch(g), b.evaluate_batch(g)
    for k in ra:
        np.testing.assert_allclose(ra[k], rb[k], rtol=0, atol=1e-12)


def test_the_shipped_baseline_is_the_paper_knowledge_base():
    e = fkbs.load(str(ROOT / "rules/rna_baseline.fcl"))
    assert [v.name for v in e.inputs] == ["emotion", "sound", "head"]
    assert [v.name for v in e.outputs] == ["nurse_call", "record", "expression"]
    assert e.input("emotion").term("negative").params == (-1, -1, -0.6, 0)
    assert e.input("head").term("low").params == (5, 25, 45)
    assert e.output("expression").term("smile").params == (0.5, 0.8, 1, 1)
    assert len(e.rules) == 9
    assert (
        e.rules[3].text == "IF sound IS low AND head IS low THEN nurse_call IS yes, record IS yes"
    )
    assert (e.conjunction.name, e.disjunction.name, e.implication.name, e.aggregation.name) == (
        "min",
        "max",
        "min",
        "max",
    )
    assert {o.defuzzifier for o in e.outputs} == {"centroid"}


def test_export_then_import_gives_the_same_engine():
    e = fkbs.load(str(ROOT / "rules/rna_baseline.fcl"))
    text = dumps_fcl(e)
    back = loads_fcl(text)
    assert dumps_fcl(back) == text
    assert [r.text for r in back.rules] == [r.text for r in e.rules]
    _same_outputs(e, back)


FULL = """
FUNCTION_BLOCK everything
VAR_INPUT
    a : REAL;
    b : REAL RANGE(0 .. 10);
END_VAR
VAR_OUTPUT
    m : REAL;
    s : REAL;
END_VAR
FUZZIFY a
    RANGE := (0 .. 10);
    TERM t1 := (0, 1) (2, 1) (5, 0);   // points
    TERM t2 := trian 2 5 8;
    TERM t3 := trape 5 7 10 10;
    TERM t4 := gauss 5 1.5;
    TERM t5 := gauss2 3 1 6 2;
    TERM t6 := gbell 2 3 5;
    TERM t7 := sigm 2 5;
    TERM t8 := dsigm 5 2 5 7;
    TERM t9 := psigm 2 3 -2 8;
    TERM t10 := sshape 1 8;
    TERM t11 := zshape 1 8;
    TERM t12 := pishape 1 4 5 9;
    TERM t13 := rect 3 6;
    TERM t14 := 4;
END_FUZZIFY
FUZZIFY b
    TERM lo := Triangle 0 0 10;   (* fuzzylite spelling *)
    TERM hi := trimf 0 10 10;     (* MATLAB spelling *)
END_FUZZIFY
DEFUZZIFY m
    RANGE := (0 .. 1);
    TERM no := trape 0 0 0.2 0.5;
    TERM yes := (0.5, 0) (0.8, 1) (1, 1);
    METHOD : COA;
    DEFAULT := NAN;
END_DEFUZZIFY
DEFUZZIFY s
    RANGE := (0 .. 100);
    TERM c := 10;
    TERM l := linear 2 3 1;
    METHOD : COGS;
    DEFAULT := 50;
END_DEFUZZIFY
RULEBLOCK first
    AND : PROD;
    ACT : PROD;
    ACCU : MAX;
    RULE 1 : IF a IS t1 AND b IS lo THEN m IS no, s IS c;
    RULE 2 : IF a IS very t2 OR NOT (b IS hi AND a IS t4) THEN m IS yes WITH 0.5;
    RULE 3 : if a is somewhat t5 or a is extremely t6 or a is seldom t7 then m is yes, s is l;
END_RULEBLOCK
RULEBLOCK second
    AND : PROD;
    RULE 4 : IF a IS t8 OR a IS t9 OR a IS t10 OR a IS t11 OR a IS t12 OR a IS t13 OR a IS t14 THEN
    m IS no;
END_RULEBLOCK
END_FUNCTION_BLOCK
"""


def test_every_term_form_and_both_engine_kinds_round_trip():
    e = loads_fcl(FULL)
    kinds = [t.kind for t in e.input("a").terms]
    assert kinds == [
        "points",
        "triangle",
        "trapezoid",
        "gaussian",
        "gauss2",
        "bell",
        "sigmoid",
        "dsigmoid",
        "psigmoid",
        "sshape",
        "zshape",
        "pishape",
        "rectangle",
        "singleton",
    ]
    assert e.conjunction.name == "prod" and e.disjunction.name == "probabilistic_sum"
    assert e.output("m").defuzzifier == "bisector" and math.isnan(e.output("m").default)
    assert e.output("s").is_sugeno and e.output("s").defuzzifier == "weighted_average"
    assert len(e.rules) == 4
    back = loads_fcl(dumps_fcl(e))
    assert dumps_fcl(back) == dumps_fcl(e)
    _same_outputs(e, back, n=9)


def test_a_file_with_a_bad_rule_names_its_line_and_loads_nothing():
    with pytest.raises(RuleSyntaxError) as err:
        fkbs.load(str(DATA / "bad_rule.fcl"))
    assert err.value.line == 22
    assert err.value.valid[0] == "high"
    assert "bad_rule.fcl" in str(err.value)


@pytest.mark.parametrize(
    ("text", "line", "words"),
    [
        ("FUNCTION_BLOCK x\nVAR_INPUT\n a : REAL;\nEND_VAR\n", 5, "missing END_FUNCTION_BLOCK"),
        (
            "FUNCTION_BLOCK x\nVAR_INPUT\n a : REAL;\nEND_VAR\nFUZZIFY a\n RANGE := (0 .. 1);\n "
            "TERM t := trian 1 0 2;\nEND_FUZZIFY\nEND_FUNCTION_BLOCK",
            7,
            "a <= b <= c",
        ),
        (
            "FUNCTION_BLOCK x\nVAR_INPUT\n a : REAL;\nEND_VAR\nFUZZIFY a\n RANGE := (0 .. 1);\n "
            "TERM t := wobble 1 2;\nEND_FUZZIFY\nEND_FUNCTION_BLOCK",
            7,
            "unknown membership function 'wobble'",
        ),
        (
            "FUNCTION_BLOCK x\nVAR_INPUT\n a : REAL;\nEND_VAR\nEND_FUNCTION_BLOCK",
            3,
            "no FUZZIFY block",
        ),
        (
            "FUNCTION_BLOCK x\nVAR_INPUT\n a : REAL;\nEND_VAR\nFUZZIFY a\n RANGE := (0 .. 1);\n "
            "TERM t := trian 0 0 1;\nEND_FUZZIFY\nRULEBLOCK r\n AND : "
            "MEDIAN;\nEND_RULEBLOCK\nEND_FUNCTION_BLOCK",
            10,
            "unknown conjunction",
        ),
        ("FUNCTION_BLOCK x\n VAR_INPUT\n a : REAL\nEND_VAR", 4, "expected ';'"),
        ("FUNCTION_BLOCK x\n ? \n", 2, "unexpected character"),
    ],
)
def test_errors_in_a_file_name_the_line(text, line, words):
    with pytest.raises(FileFormatError) as err:
        loads_fcl(text)
    assert err.value.line == line
    assert words in str(err.value)


def test_rule_blocks_that_disagree_on_operators_are_refused():
    text = FULL.replace("RULEBLOCK second\n    AND : PROD;", "RULEBLOCK second\n    AND : MIN;")
    with pytest.raises(FileFormatError, match="disagree on conjunction"):
        loads_fcl(text)
