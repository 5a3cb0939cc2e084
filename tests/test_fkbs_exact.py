"""The exact defuzzifiers on random piecewise-linear rule bases: single == batch == a dense grid."""

import zlib

import numpy as np
import pytest

from fkbs import (
    Engine,
    InputVariable,
    OutputVariable,
    PiecewiseLinear,
    Rectangle,
    Trapezoid,
    Triangle,
)

METHODS = ["centroid", "bisector", "mom", "som", "lom"]


def _random_engine(rng, method, implication, aggregation):
    x = InputVariable("x", 0, 1, [Triangle("a", 0, 0, 1), Triangle("b", 0, 1, 1)])
    z = InputVariable("z", 0, 1, [Trapezoid("c", 0, 0.3, 0.6, 1)])
    terms = []
    for i in range(3):
        p = np.sort(rng.choice(np.linspace(0, 10, 41), 4, replace=True))
        if p[0] == p[3]:
            p[3] = p[0] + 0.25
        kind = rng.integers(3)
        if kind == 0:
            terms.append(Trapezoid(f"t{i}", *p))
        elif kind == 1:
            terms.append(Triangle(f"t{i}", p[0], p[1], p[3]))
        else:
            terms.append(
                PiecewiseLinear(f"t{i}", [(p[0], 0), (p[1], rng.uniform(0.2, 1)), (p[3], 0)])
            )
    terms.append(Rectangle("r", 6, 7.5))
    y = OutputVariable("y", 0, 10, terms, method, -1.0)
    rules = [
        "IF x IS a THEN y IS t0",
        "IF x IS b THEN y IS t1",
        "IF z IS c THEN y IS t2",
        "IF x IS b AND z IS c THEN y IS r WITH 0.7",
        "IF x IS a AND z IS c THEN y IS t1",
    ]
    return Engine([x, z], [y], rules, implication=implication, aggregation=aggregation)


def _dense(engine, point, method):
    r = engine.evaluate(point, trace=True)
    impl = np.fmin if engine.implication.name == "min" else np.multiply
    n = 200_000  # midpoints of equal cells: jumps and breakpoints fall on cell edges
    u = (np.arange(n) + 0.5) * (10 / n)
    if method in ("mom", "som", "lom"):  # maxima may be single points: sample the breakpoints too
        u = np.union1d(u, r.aggregated["y"][0])
    out = engine.output("y")
    total = np.zeros_like(u)
    for rule, s in zip(engine.rules, r.strengths, strict=True):
        mu = out.term(rule.consequents[0].term).membership(u)
        part = impl(s, mu)
        total = total + part if engine.aggregation.name == "sum" else np.fmax(total, part)
    if method == "centroid":
        return float((u * total).sum() / total.sum())
    if method == "bisector":
        c = np.cumsum(total)
        return float(u[np.searchsorted(c, c[-1] / 2)])
    at = total >= total.max() - 1e-12
    return {"som": u[at].min(), "lom": u[at].max(), "mom": u[at].mean()}[method]


@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize(
    ("implication", "aggregation"),
    [("min", "max"), ("prod", "max"), ("min", "sum"), ("prod", "sum")],
)
def test_random_rule_bases_defuzzify_exactly_in_single_and_batch_evaluation(
    method, implication, aggregation
):
    rng = np.random.default_rng(zlib.crc32(f"{method} {implication} {aggregation}".encode()))
    for _ in range(3):
        e = _random_engine(rng, method, implication, aggregation)
        pts = {"x": rng.uniform(0, 1, 40), "z": rng.uniform(0, 1, 40)}
        pts["x"][:4] = [0, 1, 0.5, 0.25]
        batch = e.evaluate_batch(pts, chunk_size=16)
        for i in range(40):
            p = {"x": float(pts["x"][i]), "z": float(pts["z"][i])}
            single = e.evaluate(p).outputs["y"]
            assert batch["y"][i] == pytest.approx(single, abs=1e-9), (p, method)
            if i < 3:
                tol = 1e-6 if method == "centroid" else 1e-4
                assert single == pytest.approx(_dense(e, p, method), abs=tol), (p, method)
