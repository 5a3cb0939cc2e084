"""What the engine gained to carry fuzzylite's and jFuzzyLogic's models: discretisations, an
output's own aggregation, Tsukamoto, chained rules, function terms, locks, variables without terms.
Expected values are worked out by hand or by an independent sum over the documented points."""

import math

import numpy as np
import pytest

from fkbs import (
    Bell,
    Constant,
    DefinitionError,
    Engine,
    InputVariable,
    Linear,
    OutputVariable,
    RuleSyntaxError,
    Trapezoid,
    Triangle,
)
from fkbs.rules import Consequent, Proposition, Rule
from fkbs.terms import Function, Ramp


def _one_rule(term, defuzzifier="centroid"):
    x = InputVariable("x", 0, 1, [Triangle("up", 0, 1, 1)])
    y = OutputVariable("y", 0, 1, [term], defuzzifier)
    return Engine([x], [y], [f"IF x IS up THEN y IS {term.name}"])


def _clipped(term, h, xs):
    return np.minimum(h, term.membership(xs))


@pytest.mark.parametrize("method", ["centroid", "bisector", "mom", "som", "lom"])
def test_fuzzylite_integrates_on_the_midpoints_of_n_intervals(method):
    term = Triangle("t", 0.1, 0.3, 0.9)
    e = _one_rule(term, method).with_resolution(200, discretisation="fuzzylite")
    xs = (np.arange(200) + 0.5) / 200
    ys = _clipped(term, 0.5, xs)
    if method == "centroid":
        want = (xs * ys).sum() / ys.sum()
    elif method == "bisector":
        gap = np.abs(np.cumsum(ys) / ys.sum() - 0.5)
        want = xs[gap == gap.min()].mean()
    else:
        top = xs[ys == ys.max()]
        want = {"mom": top.mean(), "som": top.min(), "lom": top.max()}[method]
    assert e.evaluate({"x": 0.5}).outputs["y"] == pytest.approx(want, abs=1e-12)
    assert e.evaluate_batch({"x": [0.5]})["y"][0] == pytest.approx(want, abs=1e-12)


def test_jfuzzylogic_integrates_on_n_points_from_the_minimum_stopping_short_of_the_maximum():
    term = Triangle("t", 0.1, 0.3, 0.9)
    e = _one_rule(term).with_resolution(None, discretisation="jfuzzylogic")
    xs = np.arange(1000) / 1000
    ys = _clipped(term, 0.5, xs)
    assert e.evaluate({"x": 0.5}).outputs["y"] == pytest.approx((xs * ys).sum() / ys.sum())


def test_jfuzzylogic_centre_of_area_walks_in_from_both_ends():
    term = Trapezoid("t", 0.2, 0.2, 0.4, 0.4)  # a plateau from 0.2 to 0.4
    e = _one_rule(term, "bisector").with_resolution(10, discretisation="jfuzzylogic")
    # samples 0.0, 0.1, ..., 0.9 have 1, 1, 1 at 0.2, 0.3, 0.4: the walk meets on 0.3
    assert e.evaluate({"x": 1.0}).outputs["y"] == pytest.approx(0.3)


def test_an_output_resolution_from_its_file_applies_only_under_a_discretisation():
    x = InputVariable("x", 0, 1, [Triangle("up", 0, 1, 1)])
    bell = Bell("b", 0.2, 2, 0.4)
    y = OutputVariable("y", 0, 1, [bell], resolution=8)
    e = Engine([x], [y], ["IF x IS up THEN y IS b"])
    xs = (np.arange(8) + 0.5) / 8
    ys = _clipped(bell, 0.7, xs)
    coarse = e.with_resolution(None, discretisation="fuzzylite").evaluate({"x": 0.7})
    assert coarse.outputs["y"] == pytest.approx((xs * ys).sum() / ys.sum())
    fine = np.linspace(0, 1, 400001)
    yf = _clipped(bell, 0.7, fine)
    exact = (fine * yf).sum() / yf.sum()
    assert e.evaluate({"x": 0.7}).outputs["y"] == pytest.approx(exact, abs=1e-7)


def _two_rules_to_one_constant(aggregation):
    x = InputVariable("x", 0, 1, [Triangle("lo", -1, 0, 1), Triangle("hi", 0, 1, 2)])
    y = OutputVariable(
        "y",
        0,
        10,
        [Constant("a", 2.0), Constant("b", 8.0)],
        "weighted_average",
        aggregation=aggregation,
    )
    rules = ["IF x IS lo THEN y IS a", "IF x IS hi THEN y IS a", "IF x IS hi THEN y IS b"]
    return Engine([x], [y], rules)


def test_a_weighted_output_with_its_own_aggregation_accumulates_each_term_first():
    # at x = 0.75: lo = 0.25, hi = 0.75
    per_rule = _two_rules_to_one_constant(None).evaluate({"x": 0.75}).outputs["y"]
    assert per_rule == pytest.approx((0.25 * 2 + 0.75 * 2 + 0.75 * 8) / 1.75)
    grouped = _two_rules_to_one_constant("max").evaluate({"x": 0.75}).outputs["y"]
    assert grouped == pytest.approx((0.75 * 2 + 0.75 * 8) / 1.5)
    assert _two_rules_to_one_constant("max").evaluate_batch({"x": [0.75]})["y"][0] == grouped


def test_tsukamoto_weighs_the_x_where_each_monotonic_term_reaches_its_activation():
    x = InputVariable("x", 0, 1, [Triangle("lo", -1, 0, 1), Triangle("hi", 0, 1, 2)])
    y = OutputVariable(
        "y", 0, 10, [Ramp("up", 0, 10), Ramp("down", 10, 0)], "weighted_average", tsukamoto=True
    )
    e = Engine([x], [y], ["IF x IS lo THEN y IS down", "IF x IS hi THEN y IS up"])
    # lo = 0.2 -> down reaches 0.2 at 8; hi = 0.8 -> up reaches 0.8 at 8
    assert e.evaluate({"x": 0.8}).outputs["y"] == pytest.approx(8.0)
    # lo = 0.6 -> 4; hi = 0.4 -> 4 ... and at x = 0.3: lo 0.7 -> 3, hi 0.3 -> 3
    assert e.evaluate_batch({"x": [0.3]})["y"][0] == pytest.approx(3.0)
    with pytest.raises(DefinitionError, match="monotonic"):
        OutputVariable("z", 0, 1, [Triangle("t", 0, 1, 1)], "weighted_average", tsukamoto=True)


def test_a_chained_rule_reads_the_activation_earlier_rules_gave_an_output_term():
    x = InputVariable("x", 0, 1, [Triangle("lo", -1, 0, 1), Triangle("hi", 0, 1, 2)])
    power = OutputVariable("power", 0, 1, [Triangle("low", 0, 0, 1), Triangle("high", 0, 1, 1)])
    inverse = OutputVariable("inverse", 0, 1, [Triangle("low", 0, 0, 1), Triangle("high", 0, 1, 1)])
    chained = Rule(Proposition("power", "low"), (Consequent("inverse", "high"),))
    e = Engine(
        [x],
        [power, inverse],
        [
            "IF x IS lo THEN power IS high",
            "IF x IS hi THEN power IS low",
            "IF x IS hi THEN power IS low WITH 0.5",
            chained,
        ],
    )
    r = e.evaluate({"x": 0.7}, trace=True)
    # power.low was activated by rules 2 (0.7) and 3 (0.35): their maximum is 0.7
    assert r.strengths[3] == pytest.approx(0.7)
    b = e.evaluate_batch({"x": [0.7]})
    assert b["inverse"][0] == pytest.approx(r.outputs["inverse"])
    # typed by a person, an output in an antecedent is still a mistake
    with pytest.raises(RuleSyntaxError, match="unknown input"):
        e.add_rules("IF power IS low THEN inverse IS high")


def test_a_function_term_reads_the_inputs_and_the_outputs_before_it():
    x = InputVariable("x_in", 0, 4, [Triangle("all", -10, 2, 14)])
    square = OutputVariable("square", 0, 16, [Function("f", "x_in * x_in")], "weighted_average")
    twice = OutputVariable("twice", 0, 40, [Function("g", "square + square")], "weighted_average")
    e = Engine([x], [square, twice], ["IF x_in IS all THEN square IS f, twice IS g"])
    assert e.evaluate({"x_in": 3}).outputs == {"square": 9.0, "twice": 18.0}
    b = e.evaluate_batch({"x_in": [1, 2, 3]})
    assert b["twice"].tolist() == [2.0, 8.0, 18.0]


def test_lock_previous_keeps_the_last_value_across_a_batch_and_lock_range_clips():
    x = InputVariable("x", 0, 10, [Trapezoid("mid", 2, 3, 7, 8)])
    y = OutputVariable(
        "y", 0, 5, [Linear("l", 1, 0)], "weighted_average", lock_previous=True, lock_range=True
    )
    e = Engine([x], [y], ["IF x IS mid THEN y IS l"])
    b = e.evaluate_batch({"x": [1, 4, 6, 9, 1, 3]}, chunk_size=2)
    # 1: nothing before; 4 and 6: y = x, clipped to 5; 9 and 1: nothing fires, keep 5; 3: 3
    assert np.isnan(b["y"][0])
    assert b["y"][1:].tolist() == [4.0, 5.0, 5.0, 5.0, 3.0]
    assert b.defaulted["y"].tolist() == [True, False, False, True, True, False]
    assert math.isnan(e.evaluate({"x": 9}).outputs["y"])  # one evaluation has no previous row


def test_variables_may_have_no_terms_and_an_engine_no_inputs():
    free = InputVariable("speed", 0, 10, [])
    x = InputVariable("x", 0, 1, [Triangle("up", 0, 1, 1)])
    y = OutputVariable("y", 0, 100, [Linear("l", 10, 0, 0)], "weighted_average")
    e = Engine([free, x], [y], ["IF x IS up THEN y IS l"])
    assert e.evaluate({"speed": 3, "x": 1}).outputs["y"] == 30.0
    silent = Engine([], [OutputVariable("out", 1, 1, [], default=1.0)])
    r = silent.evaluate({})
    assert r.outputs == {"out": 1.0} and r.defaulted == {"out"}
    assert silent.evaluate_batch({})["out"].tolist() == [1.0]
