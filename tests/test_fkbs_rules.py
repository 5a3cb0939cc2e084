"""The rule language: parsing, precedence, error messages a person can act on, atomic loading."""

from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import fkbs
from fkbs import RuleSyntaxError
from fkbs.rules import And, Consequent, Not, Or, Proposition, Rule, parse_rule, parse_rules

ROOT = Path(__file__).resolve().parent.parent


INPUTS = {
    "emotion": ["negative", "neutral", "positive"],
    "sound": ["low", "normal", "high"],
    "head": ["normal", "low", "high"],
}
OUTPUTS = {"nurse_call": ["no", "yes"], "record": ["no", "yes"]}


def parse(text):
    return parse_rule(text, INPUTS, OUTPUTS)


def test_it_parses_the_issue_example_with_hedges_parentheses_and_a_weight():
    r = parse(
        "IF emotion IS negative AND (sound IS NOT normal OR head IS very low) THEN nurse_call IS "
        "yes, record IS yes WITH 0.8"
    )
    assert r.antecedent == And(
        (
            Proposition("emotion", "negative"),
            Or((Proposition("sound", "normal", ("not",)), Proposition("head", "low", ("very",)))),
        )
    )
    assert r.consequents == (Consequent("nurse_call", "yes"), Consequent("record", "yes"))
    assert r.weight == 0.8


def test_keywords_are_case_insensitive():
    assert parse("if emotion is negative then nurse_call is yes") == parse(
        "IF emotion Is negative THEN nurse_call IS yes"
    )


def test_and_binds_tighter_than_or_and_not_tighter_than_and():
    r = parse("IF emotion IS negative OR NOT sound IS low AND head IS low THEN record IS yes")
    assert r.antecedent == Or(
        (
            Proposition("emotion", "negative"),
            And((Not(Proposition("sound", "low")), Proposition("head", "low"))),
        )
    )


def test_consequents_may_be_joined_by_and_as_fuzzylite_writes_them():
    assert parse("IF emotion IS negative THEN nurse_call IS yes AND record IS yes").consequents == (
        Consequent("nurse_call", "yes"),
        Consequent("record", "yes"),
    )


def test_an_unknown_variable_names_line_column_and_the_closest_valid_names():
    with pytest.raises(RuleSyntaxError) as err:
        parse_rules(
            "IF emotion IS negative THEN record IS yes\nIF emoton IS negative THEN record IS yes",
            INPUTS,
            OUTPUTS,
        )
    e = err.value
    assert (e.line, e.column) == (2, 4)
    assert e.valid[0] == "emotion"
    assert "unknown input variable 'emoton'" in str(e)
    assert "line 2, column 4" in str(e)


def test_an_unknown_term_suggests_the_terms_of_that_variable():
    with pytest.raises(RuleSyntaxError) as err:
        parse("IF sound IS lwo THEN record IS yes")
    assert err.value.column == 13
    assert err.value.valid[:3] == ["low", "normal", "high"] or err.value.valid[0] == "low"
    assert "unknown term 'lwo' of variable 'sound'" in str(err.value)


def test_an_output_used_as_input_is_reported_with_the_valid_inputs():
    with pytest.raises(RuleSyntaxError) as err:
        parse("IF record IS yes THEN nurse_call IS yes")
    assert set(err.value.valid) == set(INPUTS)


def test_a_missing_then_is_reported_where_it_was_expected():
    with pytest.raises(RuleSyntaxError) as err:
        parse("IF emotion IS negative nurse_call IS yes")
    assert err.value.column == 24
    assert "THEN" in err.value.valid


def test_an_unclosed_parenthesis_is_reported():
    with pytest.raises(RuleSyntaxError, match=r"expected '\)'"):
        parse("IF (emotion IS negative THEN record IS yes")


def test_hedges_are_refused_in_consequents():
    with pytest.raises(RuleSyntaxError, match="not allowed in a consequent"):
        parse("IF emotion IS negative THEN record IS very yes")


def test_a_weight_outside_zero_one_is_refused():
    with pytest.raises(RuleSyntaxError, match="outside"):
        parse("IF emotion IS negative THEN record IS yes WITH 1.5")


def test_an_output_twice_in_one_consequent_is_refused():
    with pytest.raises(RuleSyntaxError, match="twice"):
        parse("IF emotion IS negative THEN record IS yes, record IS no")


def test_a_bad_rule_leaves_the_engine_as_it_was():
    engine = fkbs.load(str(ROOT / "rules/rna_baseline.fcl"))
    before = list(engine.rules)
    value = engine.evaluate({"emotion": 0, "sound": 40, "head": 25}).outputs
    with pytest.raises(RuleSyntaxError) as err:
        engine.add_rules(
            "IF head IS high THEN nurse_call IS yes\nIF head IS hihg THEN nurse_call IS yes"
        )
    assert err.value.line == 2
    assert engine.rules == before
    assert engine.evaluate({"emotion": 0, "sound": 40, "head": 25}).outputs == value


def test_added_rules_take_part_in_inference():
    engine = fkbs.load(str(ROOT / "rules/rna_baseline.fcl"))
    engine.add_rules("IF head IS high THEN expression IS smile")
    assert len(engine.rules) == 10
    assert engine.evaluate({"emotion": 0, "sound": 60, "head": 60}).outputs[
        "expression"
    ] == pytest.approx(0.5)


# ------------------------------------------------------------------------------ property: text
# round trip
HEDGE_LISTS = st.lists(
    st.sampled_from(["not", "very", "somewhat", "extremely", "seldom"]), max_size=2
).map(tuple)
PROPS = st.builds(
    lambda v, t, h: Proposition(v, INPUTS[v][t], h),
    st.sampled_from(sorted(INPUTS)),
    st.integers(0, 2),
    HEDGE_LISTS,
)


def _tree(children):
    return st.one_of(
        st.builds(Not, children),
        st.lists(children, min_size=2, max_size=3).map(lambda xs: And(tuple(xs))),
        st.lists(children, min_size=2, max_size=3).map(lambda xs: Or(tuple(xs))),
    )


def _flatten(node):
    """The parser flattens a AND (b AND c) into one n-ary AND; do the same to compare."""
    if isinstance(node, Not):
        return Not(_flatten(node.operand))
    if isinstance(node, And | Or):
        ops = []
        for o in map(_flatten, node.operands):
            ops.extend(o.operands if type(o) is type(node) else [o])
        return type(node)(tuple(ops))
    return node


RULES = st.builds(
    Rule,
    st.recursive(PROPS, _tree, max_leaves=6),
    st.lists(st.sampled_from(sorted(OUTPUTS)), min_size=1, max_size=2, unique=True).map(
        lambda vs: tuple(Consequent(v, "yes") for v in vs)
    ),
    st.sampled_from([1.0, 0.5, 0.25, 0.8]),
)


@settings(max_examples=150, deadline=None)
@given(RULES)
def test_any_rule_reads_back_from_its_own_text(rule):
    back = parse(rule.text)
    assert back.antecedent == _flatten(rule.antecedent)
    assert back.consequents == rule.consequents
    assert back.weight == rule.weight
    assert parse(back.text) == back
