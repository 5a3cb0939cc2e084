"""fuzzylite's and jFuzzyLogic's terms, the hedge `any`, nilpotent norms and normalized sum,
against values worked out by hand from each library's documented formula."""

import math

import numpy as np
import pytest

from fkbs import Engine, InputVariable, OutputVariable, TermParameterError, Triangle
from fkbs.formula import Formula
from fkbs.norms import NORMS, get
from fkbs.terms import (
    Arc,
    Binary,
    Concave,
    Cosine,
    DSigmoidPositive,
    Function,
    Ramp,
    SemiEllipse,
    Sigmoid,
    Spike,
    SShape,
    Trapezoid,
    ZShape,
    make,
)

# sigmf(5, 2) and sigmf(5, 7) at 4.5
_S1, _S2 = 1 / (1 + math.exp(-12.5)), 1 / (1 + math.exp(12.5))


@pytest.mark.parametrize(
    ("term", "x", "expected"),
    [
        (Ramp("r", 1, 3), [0, 1, 2, 3, 4], [0, 0, 0.5, 1, 1]),
        (Ramp("down", 3, 1), [0, 1, 2.5, 3, 4], [1, 1, 0.25, 0, 0]),
        (Spike("s", 2, 4), [2, 2.4, 1.2], [1, math.exp(-1), math.exp(-2)]),
        (Cosine("c", 0, 2), [0, 0.5, 1, -1.5], [1, 0.5, 0, 0]),
        # rising concave: (e - i) / (2e - i - x) below e
        (Concave("up", 1, 2), [0, 1, 1.5, 2, 3], [1 / 3, 0.5, 2 / 3, 1, 1]),
        (Concave("down", 3, 2), [1, 2, 2.5, 3, 4], [1, 1, 2 / 3, 0.5, 1 / 3]),
        (Binary("b", 1, math.inf), [0, 1, 2], [0, 1, 1]),
        (Binary("b", 1, -math.inf), [0, 1, 2], [1, 1, 0]),
        # quarter circle of radius 2 around x = 2, flat at 1 beyond
        (Arc("a", 0, 2), [-1, 0, 1, 2, 3], [0, 0, math.sqrt(3) / 2, 1, 1]),
        (SemiEllipse("e", 0, 2), [-1, 0, 1, 1.5, 2], [0, 0, 1, math.sqrt(0.75), 0]),
        # jFuzzyLogic's DSIGM keeps only the positive part of the difference
        (DSigmoidPositive("d", 5, 2, 5, 7), [4.5], [_S1 - _S2]),
        (DSigmoidPositive("d", 5, 7, 5, 2), [4.5], [0.0]),
        (Triangle("spike", 2, 2, 2), [1.9, 2, 2.1], [0, 1, 0]),
        (Trapezoid("spike", 2, 2, 2, 2), [1.9, 2, 2.1], [0, 1, 0]),
        (Function("f", "x ^ 2 / 4"), [0, 1, 2], [0, 0.25, 1]),
    ],
    ids=lambda v: repr(v) if hasattr(v, "kind") else "",
)
def test_each_term_has_its_documented_shape_in_both_forms(term, x, expected):
    np.testing.assert_allclose(term.membership(np.array(x, dtype=float)), expected, atol=1e-12)
    f = term.scalar()
    np.testing.assert_allclose([f(float(v)) for v in x], expected, atol=1e-12)


@pytest.mark.parametrize(
    "term",
    [
        Ramp("r", 1, 3),
        Ramp("r", 3, 1),
        Sigmoid("s", 4, 2),
        Sigmoid("s", -3, 1),
        SShape("s", 1, 3),
        ZShape("z", 1, 3),
        Concave("c", 1, 2),
        Concave("c", 3, 2),
        Arc("a", 0, 2),
        Arc("a", 2, 0),
    ],
    ids=repr,
)
def test_tsukamoto_inverts_each_monotonic_term(term):
    assert term.monotonic
    for y in (0.1, 0.3, 0.5, 0.8):
        x = float(term.tsukamoto(y))
        assert float(term.membership(np.array([x]))[0]) == pytest.approx(y, abs=1e-9)


def test_terms_that_cannot_exist_are_refused_with_their_name():
    with pytest.raises(TermParameterError, match="'r'.*start != end"):
        Ramp("r", 1, 1)
    with pytest.raises(TermParameterError, match="'c'.*width must be positive"):
        Cosine("c", 0, 0)
    with pytest.raises(TermParameterError, match="'f'.*unknown function 'wobble'"):
        Function("f", "wobble(x)")
    with pytest.raises(TermParameterError, match="formula"):
        make("function", "f", [1.0])


def test_a_formula_follows_fuzzylites_precedence_or_jfuzzylogics():
    env = {"a": 2.0, "b": 3.0}
    assert Formula("a + b * 2 ^ 2").evaluate(env) == 14.0
    assert Formula("2 ^ 3 ^ 2").evaluate({}) == 512.0  # right to left
    assert Formula("2 ^ 3 ^ 2", jfuzzylogic=True).evaluate({}) == 64.0  # left to right
    assert Formula("7 * 5 % 3").evaluate({}) == 2.0  # (7 * 5) % 3
    assert Formula("7 * 5 % 3", jfuzzylogic=True).evaluate({}) == 14.0  # 7 * (5 % 3)
    assert Formula("LOG(100) + LN(1)", jfuzzylogic=True).evaluate({}) == 2.0
    assert Formula("gt(a, b) + lt(a, b) + eq(a, 2)").evaluate(env) == 2.0
    assert math.isnan(Formula("sin(a) / a").evaluate({"a": 0.0}))
    # the canonical text parses back to the same tree in both dialects
    f = Formula("fabs(a - b) * (a + 1) / -b")
    assert Formula(f.text).evaluate(env) == f.evaluate(env)
    assert Formula(f.text, jfuzzylogic=True).evaluate(env) == f.evaluate(env)


def test_any_holds_for_every_value_and_takes_no_term():
    x = InputVariable("x", 0, 1, [Triangle("low", -1, 0, 1)])
    y = OutputVariable("y", 0, 1, [Triangle("on", 0, 1, 1)], default=0.0)
    e = Engine([x], [y], ["IF x IS any THEN y IS on", "IF x IS not any THEN y IS on"])
    r = e.evaluate({"x": 0.3}, trace=True)
    assert r.strengths == [1.0, 0.0]
    assert e.rules[0].text == "IF x IS any THEN y IS on"


@pytest.mark.parametrize(
    ("name", "a", "b", "expected"),
    [
        ("nilpotent_minimum", 0.6, 0.7, 0.6),
        ("nilpotent_minimum", 0.3, 0.7, 0.0),
        ("nilpotent_maximum", 0.2, 0.3, 0.3),
        ("nilpotent_maximum", 0.6, 0.7, 1.0),
        ("normalized_sum", 0.2, 0.3, 0.5),
        ("normalized_sum", 0.6, 0.7, 1.0),
        ("hamacher_product", 0.5, 0.5, 0.25 / 0.75),
        ("einstein_sum", 0.5, 0.5, 1 / 1.25),
    ],
)
def test_each_norm_computes_its_formula_in_vector_and_generated_code(name, a, b, expected):
    norm = NORMS[name]
    assert float(norm.compute(np.array(a), np.array(b))) == pytest.approx(expected)
    from fkbs.norms import SCALAR_HELPERS

    assert eval(norm.scalar_code("a", "b"), dict(SCALAR_HELPERS), {"a": a, "b": b}) == (
        pytest.approx(expected)
    )


def test_norms_answer_to_fuzzylites_and_fcls_names():
    assert get("NilpotentMinimum", "t", "conjunction").name == "nilpotent_minimum"
    assert get("NMAX", "s", "disjunction").name == "nilpotent_maximum"
    assert get("NormalizedSum", "s", "aggregation").name == "normalized_sum"
    assert get("UnboundedSum", "s", "aggregation").name == "sum"
