"""Hedges not / very / somewhat / extremely / seldom, alone and inside rules."""

import math

import numpy as np
import pytest

from fkbs import Engine, InputVariable, OutputVariable, Trapezoid, Triangle
from fkbs.hedges import HEDGES, apply, apply_scalar


def _engine(rule):
    x = InputVariable("x", 0, 1, [Triangle("low", -1, 0, 1)])
    y = OutputVariable("y", 0, 1, [Trapezoid("on", 0, 1, 1, 1)], default=0.0)
    return Engine([x], [y], [rule])


@pytest.mark.parametrize(
    ("hedge", "value", "expected"),
    [
        ("not", 0.3, 0.7),
        ("very", 0.3, 0.09),
        ("somewhat", 0.25, 0.5),
        ("extremely", 0.3, 2 * 0.09),
        ("extremely", 0.8, 1 - 2 * 0.04),
        ("seldom", 0.32, math.sqrt(0.16)),
        ("seldom", 0.68, 1 - math.sqrt(0.16)),
    ],
)
def test_each_hedge_maps_a_degree_as_fuzzylite_does(hedge, value, expected):
    assert apply((hedge,), np.array([value]))[0] == pytest.approx(expected)
    assert apply_scalar((hedge,), value) == pytest.approx(expected)


def test_hedges_apply_from_the_right():
    assert apply_scalar(("not", "very"), 0.5) == pytest.approx(0.75)
    assert apply_scalar(("very", "not"), 0.5) == pytest.approx(0.25)


@pytest.mark.parametrize("hedge", HEDGES)
def test_a_hedge_inside_a_rule_changes_the_firing_strength(hedge):
    e = _engine(f"IF x IS {hedge} low THEN y IS on")
    r = e.evaluate({"x": 0.4}, trace=True)
    assert r.strengths[0] == pytest.approx(apply_scalar((hedge,), 0.6))
    batch = e.evaluate_batch({"x": np.array([0.4])})
    assert batch["y"][0] == pytest.approx(r.outputs["y"])


def test_hedges_are_case_insensitive_keywords():
    e = _engine("if x is VERY Not low then y is on")
    assert e.evaluate({"x": 0.25}, trace=True).strengths[0] == pytest.approx(0.25**2)
