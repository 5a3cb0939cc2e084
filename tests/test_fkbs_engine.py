"""Inference: the paper's baseline, operators, defaults, NaN and range handling, traces, batches."""

import math
from pathlib import Path

import numpy as np
import pytest
import skfuzzy as fuzz

import fkbs
from fkbs import (
    Constant,
    Engine,
    Gaussian,
    InputError,
    InputVariable,
    Linear,
    OutputVariable,
    PiecewiseLinear,
    Rectangle,
    Trapezoid,
    Triangle,
)

ROOT = Path(__file__).resolve().parent.parent


@pytest.fixture(scope="module")
def baseline():
    return fkbs.load(str(ROOT / "rules/rna_baseline.fcl"))


def test_it_calls_the_nurses_for_a_strongly_negative_face(baseline):
    out = baseline.evaluate({"emotion": -0.9, "sound": 60, "head": 0}).outputs
    assert out["nurse_call"] == pytest.approx(0.8142857142857143, abs=1e-12)
    assert out["nurse_call"] == pytest.approx(0.81, abs=0.005)


def test_it_does_not_call_for_a_neutral_face(baseline):
    assert baseline.evaluate({"emotion": 0, "sound": 60, "head": 0}).outputs[
        "nurse_call"
    ] == pytest.approx(0.19, abs=0.005)


def test_a_neutral_face_looking_down_with_a_quiet_voice_gives_exactly_one_half(baseline):
    assert baseline.evaluate({"emotion": 0, "sound": 40, "head": 25}).outputs["nurse_call"] == 0.5


def test_a_happy_patient_gets_a_smile_and_no_call(baseline):
    out = baseline.evaluate({"emotion": 0.8, "sound": 60, "head": 0}).outputs
    assert out["expression"] > 0.8 and out["nurse_call"] < 0.2


def test_inputs_outside_the_range_are_clipped(baseline):
    assert (
        baseline.evaluate({"emotion": -5, "sound": 200, "head": -3}).outputs
        == baseline.evaluate({"emotion": -1, "sound": 90, "head": 0}).outputs
    )
    assert baseline.evaluate({"emotion": -5, "sound": 200, "head": -3}).inputs == {
        "emotion": -1,
        "sound": 90,
        "head": 0,
    }


def test_a_nan_input_is_an_error_not_a_number(baseline):
    with pytest.raises(InputError, match="'sound' is NaN"):
        baseline.evaluate({"emotion": 0, "sound": math.nan, "head": 0})
    with pytest.raises(InputError, match="row 1"):
        baseline.evaluate_batch({"emotion": [0, 0], "sound": [40, math.nan], "head": [0, 0]})


def test_missing_and_unknown_inputs_are_named(baseline):
    with pytest.raises(InputError, match="missing input.*head"):
        baseline.evaluate({"emotion": 0, "sound": 40})
    with pytest.raises(InputError, match="unknown input.*'hed'"):
        baseline.evaluate({"emotion": 0, "sound": 40, "head": 0, "hed": 1})


def _sparse():
    x = InputVariable("x", 0, 10, [Triangle("low", 0, 2, 4), Triangle("high", 6, 8, 10)])
    y = OutputVariable("y", 0, 1, [Triangle("a", 0, 0.5, 1)], default=-1.0)
    z = OutputVariable("z", 0, 1, [Triangle("a", 0, 0.5, 1)], default=math.nan)
    return Engine([x], [y, z], ["IF x IS low THEN y IS a, z IS a", "IF x IS high THEN y IS a"])


def test_where_no_rule_fires_each_output_takes_its_default_and_says_so():
    e = _sparse()
    r = e.evaluate({"x": 5})
    assert r.outputs["y"] == -1.0 and math.isnan(r.outputs["z"])
    assert r.defaulted == {"y", "z"}
    r = e.evaluate({"x": 8})
    assert r.outputs["y"] == pytest.approx(0.5) and r.defaulted == {"z"}
    b = e.evaluate_batch({"x": [5, 8, 2]})
    assert b.defaulted["z"].tolist() == [True, True, False]
    assert b["y"][0] == -1.0


def test_the_trace_gives_memberships_strengths_and_the_aggregated_set(baseline):
    r = baseline.evaluate({"emotion": -0.3, "sound": 50, "head": 15}, trace=True)
    assert r.memberships["emotion"] == pytest.approx(
        {"negative": 0.5, "neutral": 0.4, "positive": 0.0}
    )
    assert r.memberships["sound"]["low"] == pytest.approx(1 / 3)
    assert len(r.strengths) == 9
    assert r.strengths[0] == pytest.approx(0.5)
    assert r.strengths[3] == pytest.approx(min(1 / 3, 0.5))
    x, y = r.aggregated["nurse_call"]
    assert x[0] == 0 and x[-1] == 1 and np.all(np.diff(x) >= 0)
    # the polyline is the aggregated set: its centroid is the output
    u = np.linspace(0, 1, 1_000_001)
    assert centroid(u, np.interp(u, x, y)) == pytest.approx(r.outputs["nurse_call"], abs=1e-7)
    assert r.to_dict()["rules"][0]["text"].startswith("IF emotion IS negative")


def test_a_batch_gives_exactly_what_single_evaluations_give(baseline):
    rng = np.random.default_rng(7)
    n = 3000
    b = {
        "emotion": rng.uniform(-1.2, 1.2, n),
        "sound": rng.uniform(25, 95, n),
        "head": rng.uniform(-5, 65, n),
    }
    b["emotion"][:50] = np.round(b["emotion"][:50], 1)  # breakpoints and plateau edges
    b["head"][50:100] = 25.0
    out = baseline.evaluate_batch(b, chunk_size=257)
    for i in range(0, n, 7):
        single = baseline.evaluate({k: v[i] for k, v in b.items()}).outputs
        for k, v in single.items():
            assert out[k][i] == pytest.approx(v, abs=1e-12)


def test_batches_are_chunked_so_any_size_works(baseline):
    n = 50_000
    b = {"emotion": np.full(n, -0.9), "sound": np.full(n, 60.0), "head": 0.0}
    out = baseline.evaluate_batch(b, chunk_size=4096)
    assert out["nurse_call"].shape == (n,)
    assert np.all(out["nurse_call"] == out["nurse_call"][0])


def _two_terms(**ops):
    x = InputVariable("x", 0, 10, [Trapezoid("low", 0, 0, 2, 6), Trapezoid("high", 4, 8, 10, 10)])
    w = InputVariable("w", 0, 10, [Triangle("mid", 0, 5, 10)])
    y = OutputVariable(
        "y", 0, 10, [Triangle("small", 0, 2, 6), Trapezoid("big", 3, 7, 10, 10)], default=0.0
    )
    rules = ["IF x IS low AND w IS mid THEN y IS small", "IF x IS high OR w IS mid THEN y IS big"]
    return Engine([x, w], [y], rules, **ops)


def _reference(x, w, t, s, impl, agg, method="centroid"):
    """Independent computation on a fine grid with scikit-fuzzy's defuzzifier."""
    low, high = (
        fuzz.trapmf(np.array([x]), [0, 0, 2, 6])[0],
        fuzz.trapmf(np.array([x]), [4, 8, 10, 10])[0],
    )
    mid = fuzz.trimf(np.array([w]), [0, 5, 10])[0]
    r1, r2 = t(low, mid), s(high, mid)
    u = np.linspace(0, 10, 100001 if method == "centroid" else 20001)
    small, big = fuzz.trimf(u, [0, 2, 6]), fuzz.trapmf(u, [3, 7, 10, 10])
    agg_set = agg(impl(r1, small), impl(r2, big))
    return centroid(u, agg_set) if method == "centroid" else fuzz.defuzz(u, agg_set, method)


def centroid(u, y):
    """scikit-fuzzy's centroid (exact for the sampled polyline), vectorised so tests stay fast."""
    x0, x1, y0, y1 = u[:-1], u[1:], y[:-1], y[1:]
    dx = x1 - x0
    return float(
        (dx * (x0 * (2 * y0 + y1) + x1 * (y0 + 2 * y1))).sum() / (3 * (dx * (y0 + y1)).sum())
    )


NORMS = {
    "min": np.fmin,
    "prod": np.multiply,
    "bounded_difference": lambda a, b: np.maximum(0, a + b - 1),
    "drastic_product": lambda a, b: b if a == 1 else a if b == 1 else 0.0,
    "einstein_product": lambda a, b: a * b / (2 - (a + b - a * b)),
    "hamacher_product": lambda a, b: 0.0 if a + b - a * b == 0 else a * b / (a + b - a * b),
    "max": np.fmax,
    "probabilistic_sum": lambda a, b: a + b - a * b,
    "bounded_sum": lambda a, b: np.minimum(1, a + b),
    "drastic_sum": lambda a, b: b if a == 0 else a if b == 0 else 1.0,
    "einstein_sum": lambda a, b: (a + b) / (1 + a * b),
    "hamacher_sum": lambda a, b: 1.0 if a * b == 1 else (a + b - 2 * a * b) / (1 - a * b),
    "sum": np.add,
}


@pytest.mark.parametrize(
    ("conj", "disj"),
    [
        ("min", "max"),
        ("prod", "probabilistic_sum"),
        ("bounded_difference", "bounded_sum"),
        ("drastic_product", "drastic_sum"),
        ("einstein_product", "einstein_sum"),
        ("hamacher_product", "hamacher_sum"),
    ],
)
def test_each_conjunction_and_disjunction_gives_the_textbook_strength(conj, disj):
    e = _two_terms(conjunction=conj, disjunction=disj)
    for x, w in [(3.0, 4.0), (5.0, 5.0), (1.0, 2.5), (9.0, 7.0)]:
        r = e.evaluate({"x": x, "w": w}, trace=True)
        low = e.input("x").term("low").membership(np.array(x))
        high = e.input("x").term("high").membership(np.array(x))
        mid = e.input("w").term("mid").membership(np.array(w))
        assert r.strengths[0] == pytest.approx(float(NORMS[conj](float(low), float(mid))))
        assert r.strengths[1] == pytest.approx(float(NORMS[disj](float(high), float(mid))))
        b = e.evaluate_batch({"x": [x], "w": [w]})
        assert b["y"][0] == pytest.approx(r.outputs["y"], abs=1e-9)


@pytest.mark.parametrize(
    ("impl", "agg"),
    [
        ("min", "max"),
        ("prod", "max"),
        ("min", "sum"),
        ("prod", "sum"),
        ("min", "probabilistic_sum"),
        ("prod", "bounded_sum"),
    ],
)
def test_implication_and_aggregation_match_a_fine_grid_reference(impl, agg):
    e = _two_terms(implication=impl, aggregation=agg)
    for x, w in [(3.0, 4.0), (5.0, 5.0), (1.0, 2.5), (4.5, 9.0)]:
        got = e.evaluate({"x": x, "w": w}).outputs["y"]
        want = _reference(x, w, np.fmin, np.fmax, NORMS[impl], NORMS[agg])
        assert got == pytest.approx(want, abs=1e-6)
        assert e.evaluate_batch({"x": [x], "w": [w]})["y"][0] == pytest.approx(got, abs=1e-9)


@pytest.mark.parametrize("method", ["centroid", "bisector", "mom", "som", "lom"])
def test_each_defuzzifier_is_exact_for_piecewise_linear_sets(method):
    x = InputVariable("x", 0, 10, [Trapezoid("low", 0, 0, 2, 6), Trapezoid("high", 4, 8, 10, 10)])
    w = InputVariable("w", 0, 10, [Triangle("mid", 0, 5, 10)])
    y = OutputVariable(
        "y", 0, 10, [Triangle("small", 0, 2, 6), Trapezoid("big", 3, 7, 10, 10)], method, 0.0
    )
    e = Engine(
        [x, w],
        [y],
        ["IF x IS low AND w IS mid THEN y IS small", "IF x IS high OR w IS mid THEN y IS big"],
    )
    assert e.evaluate({"x": 0.0, "w": 0.0}).defaulted == {"y"}
    for xv, wv in [(3.0, 4.0), (5.0, 5.0), (1.0, 2.5), (4.5, 9.0), (0.0, 1.0)]:
        got = e.evaluate({"x": xv, "w": wv}).outputs["y"]
        want = _reference(xv, wv, np.fmin, np.fmax, np.fmin, np.fmax, method)
        assert got == pytest.approx(want, abs=2e-4), (xv, wv)
        assert e.evaluate_batch({"x": [xv], "w": [wv]})["y"][0] == pytest.approx(got, abs=1e-9)


def test_a_resolution_reproduces_matlab_style_sampled_centroids():
    tipper = fkbs.load(str(ROOT / "rules/tipper.fis"))
    # MATLAB's documented evalfis(tipper, [1 2]) with its default 101 points
    assert tipper.with_resolution(101).evaluate({"service": 1, "food": 2}).outputs[
        "tip"
    ] == pytest.approx(5.5586, abs=5e-5)
    u = np.linspace(0, 30, 101)
    r = tipper.evaluate({"service": 1, "food": 2}, trace=True)
    exact = r.outputs["tip"]
    x, y = r.aggregated["tip"]
    sampled = np.interp(u, x, y)
    assert tipper.with_resolution(101).evaluate({"service": 1, "food": 2}).outputs[
        "tip"
    ] == pytest.approx(float((u * sampled).sum() / sampled.sum()), abs=1e-12)
    assert exact == pytest.approx(5.553949936344731, abs=1e-12)


def test_non_piecewise_linear_output_terms_fall_back_to_a_fine_grid():
    x = InputVariable("x", 0, 1, [Triangle("a", 0, 0, 1)])
    y = OutputVariable("y", 0, 10, [Gaussian("g", 3, 1)], default=0.0)
    e = Engine([x], [y], ["IF x IS a THEN y IS g"])
    u = np.linspace(0, 10, 1_000_001)
    m = np.fmin(0.4, fuzz.gaussmf(u, 3, 1))
    assert e.evaluate({"x": 0.6}).outputs["y"] == pytest.approx(centroid(u, m), abs=1e-6)
    assert e.with_resolution(101).evaluate({"x": 0.6}).outputs["y"] == pytest.approx(
        float((u[::10000] * m[::10000]).sum() / m[::10000].sum()), abs=1e-12
    )


def test_rectangles_and_points_with_vertical_edges_integrate_exactly():
    x = InputVariable("x", 0, 1, [Triangle("a", 0, 0, 1)])
    y = OutputVariable(
        "y",
        0,
        10,
        [Rectangle("r", 2, 4), PiecewiseLinear("p", [(5, 0), (5, 1), (8, 0)])],
        default=0.0,
    )
    e = Engine([x], [y], ["IF x IS a THEN y IS r", "IF x IS NOT a THEN y IS p"])
    # levels 1 and 0: only the rectangle -> centroid 3
    assert e.evaluate({"x": 0}).outputs["y"] == pytest.approx(3.0, abs=1e-12)
    # levels 0.5/0.5: rectangle [2,4] at 0.5 (area 1, centre 3) + right triangle clipped at 0.5
    got = e.evaluate({"x": 0.5}).outputs["y"]
    u = np.linspace(0, 10, 1_000_001)
    m = np.fmax(
        np.fmin(0.5, ((u >= 2) & (u <= 4)).astype(float)),
        np.fmin(0.5, np.interp(u, [5, 5, 8], [0, 1, 0])),
    )
    assert got == pytest.approx(centroid(u, m), abs=1e-5)


def test_takagi_sugeno_outputs_take_the_weighted_average_or_sum():
    x = InputVariable("x", 0, 10, [Trapezoid("low", 0, 0, 2, 8), Trapezoid("high", 2, 8, 10, 10)])
    avg = OutputVariable(
        "avg", 0, 100, [Constant("small", 10), Linear("grow", 5, 1)], "weighted_average", 0
    )
    total = OutputVariable(
        "total", 0, 100, [Constant("small", 10), Linear("grow", 5, 1)], "weighted_sum", 0
    )
    e = Engine(
        [x],
        [avg, total],
        [
            "IF x IS low THEN avg IS small, total IS small",
            "IF x IS high THEN avg IS grow, total IS grow WITH 0.5",
        ],
    )
    assert e.kind == "sugeno"
    lo, hi = 4 / 6, 0.5 * 2 / 6
    out = e.evaluate({"x": 4}).outputs
    assert out["avg"] == pytest.approx((lo * 10 + hi * 21) / (lo + hi))
    assert out["total"] == pytest.approx(lo * 10 + hi * 21)
    b = e.evaluate_batch({"x": [4.0, 9.0]})
    assert b["avg"][0] == pytest.approx(out["avg"]) and b["avg"][1] == pytest.approx(46.0)


def test_weighted_average_over_mamdani_terms_uses_each_term_centroid(baseline):
    out = baseline.output("nurse_call")
    x = InputVariable("x", 0, 1, [Triangle("a", 0, 0, 1), Triangle("b", 0, 1, 1)])
    y = OutputVariable("y", 0, 1, out.terms, "weighted_average", 0)
    e = Engine([x], [y], ["IF x IS a THEN y IS no", "IF x IS b THEN y IS yes"])
    c_no = (0.2 * 0.1 + 0.15 * (0.2 + 0.1)) / 0.35  # rectangle [0, .2] plus triangle [.2, .5]
    assert e.evaluate({"x": 0}).outputs["y"] == pytest.approx(c_no)
    assert e.evaluate({"x": 0.5}).outputs["y"] == pytest.approx(0.5)


def test_an_engine_refuses_unknown_operators_and_duplicate_names(baseline):
    with pytest.raises(fkbs.DefinitionError, match="valid: "):
        Engine(baseline.inputs, baseline.outputs, [], conjunction="median")
    with pytest.raises(fkbs.DefinitionError, match="duplicate"):
        Engine(baseline.inputs + baseline.inputs[:1], baseline.outputs, [])


def test_the_trace_of_a_sugeno_output_has_no_fuzzy_set_and_a_nan_default_is_json_null():
    import json

    from fkbs.cli import _jsonable

    x = InputVariable("x", 0, 10, [Triangle("low", 0, 0, 4)])
    y = OutputVariable("y", 0, 10, [Constant("c", 3)], "weighted_average", math.nan)
    r = Engine([x], [y], ["IF x IS low THEN y IS c"]).evaluate({"x": 9}, trace=True)
    assert r.defaulted == {"y"} and r.aggregated == {"y": None}
    data = json.loads(json.dumps(_jsonable(r.to_dict()), allow_nan=False))
    assert data["outputs"] == {"y": None}
    assert data["rules"] == [{"rule": 1, "text": "IF x IS low THEN y IS c", "strength": 0.0}]


def test_an_output_no_rule_mentions_always_defaults():
    x = InputVariable("x", 0, 1, [Triangle("a", 0, 0, 1)])
    y = OutputVariable("y", 0, 1, [Triangle("t", 0, 0.5, 1)], default=0.25)
    unused = OutputVariable("unused", 0, 1, [Triangle("t", 0, 0.5, 1)], default=0.75)
    e = Engine([x], [y, unused], ["IF x IS a THEN y IS t"])
    r = e.evaluate({"x": 0.2}, trace=True)
    assert r.outputs["unused"] == 0.75 and r.defaulted == {"unused"}
    assert e.evaluate_batch({"x": [0.2, 0.4]})["unused"].tolist() == [0.75, 0.75]
