"""Property: any engine written as FCL (and, when expressible, as .fis) reads back the same."""

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from fkbs import (
    Bell,
    Engine,
    ExportError,
    Gaussian,
    InputVariable,
    OutputVariable,
    PiecewiseLinear,
    Sigmoid,
    Trapezoid,
    Triangle,
    dumps_fcl,
    dumps_fis,
    loads_fcl,
    loads_fis,
)
from fkbs.rules import And, Consequent, Not, Or, Proposition, Rule

NUM = st.floats(0, 10, allow_nan=False).map(lambda v: round(v, 3))


@st.composite
def term(draw, name):
    kind = draw(st.sampled_from(["tri", "trap", "gauss", "bell", "sig", "points"]))
    p = sorted(draw(st.lists(NUM, min_size=4, max_size=4)))
    if p[0] == p[3]:
        p[3] = p[0] + 1
    if kind == "tri":
        return Triangle(name, p[0], p[1], p[3])
    if kind == "trap":
        return Trapezoid(name, *p)
    if kind == "gauss":
        return Gaussian(name, p[1], 0.5 + p[0] / 4)
    if kind == "bell":
        return Bell(name, 1 + p[0] / 5, 2, p[2])
    if kind == "sig":
        return Sigmoid(name, draw(st.sampled_from([-2.0, 1.5])), p[1])
    return PiecewiseLinear(name, [(p[0], 0.0), (p[1], 1.0), (p[3], 0.25)])


@st.composite
def engines(draw):
    inputs = [
        InputVariable(
            f"in{i}", 0, 10, [draw(term(f"t{j}")) for j in range(draw(st.integers(1, 3)))]
        )
        for i in range(draw(st.integers(1, 3)))
    ]
    out_terms = [Triangle("lo", 0, 0, 6), Trapezoid("hi", 3, 7, 10, 10)]
    outputs = [OutputVariable("out", 0, 10, out_terms, "centroid", 5.0)]

    def prop():
        v = draw(st.sampled_from(inputs))
        hedges = tuple(draw(st.lists(st.sampled_from(["not", "very", "somewhat"]), max_size=1)))
        return Proposition(v.name, draw(st.sampled_from(v.terms)).name, hedges)

    rules = []
    for _ in range(draw(st.integers(1, 4))):
        shape = draw(st.sampled_from(["one", "and", "or", "not", "mixed"]))
        a, b, c = prop(), prop(), prop()
        ante = {
            "one": a,
            "and": And((a, b)),
            "or": Or((a, b)),
            "not": Not(a),
            "mixed": And((a, Or((b, c)))),
        }[shape]
        cons = (Consequent("out", draw(st.sampled_from(["lo", "hi"]))),)
        rules.append(Rule(ante, cons, draw(st.sampled_from([1.0, 0.5]))))
    ops = draw(
        st.sampled_from(
            [("min", "max", "min", "max"), ("prod", "probabilistic_sum", "prod", "sum")]
        )
    )
    conj, disj, impl, agg = ops
    return Engine(
        inputs,
        outputs,
        rules,
        conjunction=conj,
        disjunction=disj,
        implication=impl,
        aggregation=agg,
    )


# Below this a rule's strength is rounding: NOT (x IS not t) is 1 - (1 - t(x)), which is 0 where
# t(x) is 1e-18 in a Gaussian's tail, and t(x) itself is not; a rule that fires at 1e-18 moves the
# output from its default to the centroid, so outputs are compared where the rules fire clearly.
ROUNDING = 1e-9


def _same(a, b):
    pts = {v.name: np.linspace(0, 10, 23) for v in a.inputs}
    ra, rb = a.evaluate_batch(pts), b.evaluate_batch(pts)
    clear = []
    for k in range(23):
        point = {name: values[k] for name, values in pts.items()}
        sa = a.evaluate(point, trace=True).strengths
        sb = b.evaluate(point, trace=True).strengths
        np.testing.assert_allclose(sa, sb, atol=1e-12)
        clear.append(all(s == 0 or s > ROUNDING for s in sa + sb))
    assert any(clear), "no point where the rules fire clearly to compare"
    np.testing.assert_allclose(ra["out"][clear], rb["out"][clear], atol=1e-12)


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(engines())
def test_any_engine_survives_an_fcl_round_trip(engine):
    text = dumps_fcl(engine)
    back = loads_fcl(text)
    assert dumps_fcl(back) == text
    _same(engine, back)


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(engines())
def test_any_expressible_engine_survives_a_fis_round_trip(engine):
    try:
        text = dumps_fis(engine)
    except ExportError:
        return
    back = loads_fis(text)
    assert dumps_fis(back) == text
    _same(engine, back)
