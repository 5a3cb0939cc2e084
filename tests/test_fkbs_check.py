"""The linter finds unknown and unused names, dead and conflicting rules, and coverage gaps."""

from pathlib import Path

import fkbs
from fkbs import Engine, InputVariable, OutputVariable, Trapezoid, Triangle
from fkbs.check import lint

ROOT = Path(__file__).resolve().parent.parent


def _codes(findings):
    return [(f.code, f.message) for f in findings]


def test_it_reports_everything_wrong_with_a_messy_rule_base():
    errors = []
    engine = fkbs.load(str(ROOT / "tests/data/fkbs/lint_me.fcl"), errors=errors)
    assert len(engine.rules) == 4  # the bad rule was skipped for linting, not loaded
    found = _codes(lint(engine, errors))
    text = "\n".join(f"{c}: {m}" for c, m in found)
    assert "syntax: " in text and "line 37" in text and "'hihg'" in text
    assert "unused-input: input 'unused'" in text
    assert "unused-term: term x.spare" in text
    assert "conflict: rules 1 and 2 have the same antecedent but conclude y IS on vs off" in text
    assert "never-fires: rule 3" in text
    assert "coverage-gap: no rule fires" in text and "e.g. x=0, z=0" in text


def test_the_baseline_has_no_gaps_or_conflicts():
    findings = lint(fkbs.load(str(ROOT / "rules/rna_baseline.fcl")))
    assert [f.code for f in findings] == ["unused-term"]  # record IS no is never concluded


def test_an_output_that_some_inputs_leave_to_its_default_is_a_coverage_gap():
    x = InputVariable("x", 0, 10, [Trapezoid("low", 0, 0, 4, 6), Trapezoid("high", 4, 6, 10, 10)])
    y = OutputVariable("y", 0, 1, [Triangle("a", 0, 0.5, 1)], default=0.0)
    z = OutputVariable("z", 0, 1, [Triangle("a", 0, 0.5, 1)], default=0.0)
    e = Engine([x], [y, z], ["IF x IS low THEN y IS a, z IS a", "IF x IS high THEN y IS a"])
    gaps = [f for f in lint(e) if f.code == "coverage-gap"]
    assert len(gaps) == 1 and "output 'z'" in gaps[0].message and "x=6" in gaps[0].message


def test_duplicate_rules_are_reported():
    e = fkbs.load(str(ROOT / "rules/tipper.fis"))
    e.add_rules("IF food IS rancid OR service IS poor THEN tip IS cheap")
    assert any(f.code == "duplicate" and "rules 1 and 4" in f.message for f in lint(e))
