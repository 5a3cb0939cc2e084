"""Membership functions match scikit-fuzzy / MATLAB and validate their parameters."""

import numpy as np
import pytest
import skfuzzy as fuzz

from fkbs import (
    Bell,
    DSigmoid,
    Gauss2,
    Gaussian,
    PiecewiseLinear,
    PiShape,
    PSigmoid,
    Rectangle,
    Sigmoid,
    Singleton,
    SShape,
    TermParameterError,
    Trapezoid,
    Triangle,
    ZShape,
)
from fkbs.terms import make

X = np.linspace(-2.0, 12.0, 2801)

CASES = [
    (Triangle("t", 0, 5, 10), lambda x: fuzz.trimf(x, [0, 5, 10])),
    (Triangle("left", 0, 0, 4), lambda x: fuzz.trimf(x, [0, 0, 4])),
    (Triangle("right", 3, 8, 8), lambda x: fuzz.trimf(x, [3, 8, 8])),
    (Trapezoid("t", 1, 3, 6, 9), lambda x: fuzz.trapmf(x, [1, 3, 6, 9])),
    (Trapezoid("shoulder", 0, 0, 1, 3), lambda x: fuzz.trapmf(x, [0, 0, 1, 3])),
    (Trapezoid("shoulder_r", 7, 9, 10, 10), lambda x: fuzz.trapmf(x, [7, 9, 10, 10])),
    (Gaussian("g", 5, 1.5), lambda x: fuzz.gaussmf(x, 5, 1.5)),
    (Gauss2("g2", 3, 1.0, 6, 2.0), lambda x: fuzz.gauss2mf(x, 3, 1.0, 6, 2.0)),
    (Bell("b", 2, 4, 6), lambda x: fuzz.gbellmf(x, 2, 4, 6)),
    (Sigmoid("s", 2, 4), lambda x: fuzz.sigmf(x, 4, 2)),
    (Sigmoid("s_neg", -1.5, 6), lambda x: fuzz.sigmf(x, 6, -1.5)),
    (DSigmoid("d", 5, 2, 5, 7), lambda x: fuzz.dsigmf(x, 2, 5, 7, 5)),
    (PSigmoid("p", 2, 3, -2, 8), lambda x: fuzz.psigmf(x, 3, 2, 8, -2)),
    (SShape("sh", 1, 8), lambda x: fuzz.smf(x, 1, 8)),
    (ZShape("zh", 1, 8), lambda x: fuzz.zmf(x, 1, 8)),
    (PiShape("pi", 1, 4, 5, 10), lambda x: fuzz.pimf(x, 1, 4, 5, 10)),
]


@pytest.mark.parametrize(("term", "reference"), CASES, ids=lambda c: getattr(c, "kind", ""))
def test_each_membership_function_matches_scikit_fuzzy(term, reference):
    np.testing.assert_allclose(term.membership(X), reference(X), atol=1e-12)


@pytest.mark.parametrize(
    "term",
    [c[0] for c in CASES]
    + [
        Rectangle("r", 2, 5),
        PiecewiseLinear("p", [(0, 0), (2, 1), (2, 0.5), (6, 0.2)]),
        Singleton("one", 3.0),
    ],
    ids=repr,
)
def test_the_scalar_twin_of_every_term_agrees_with_its_vector_form(term):
    xs = [-2.0, 0.0, 0.5, 1.0, 2.0, 3.0, 3.25, 4.0, 5.0, 5.5, 6.0, 7.0, 8.0, 9.0, 10.0, 12.0]
    f = term.scalar()
    np.testing.assert_allclose([f(x) for x in xs], term.membership(np.array(xs)), atol=1e-13)
    code = term.scalar_code("x")
    if code is not None:
        np.testing.assert_allclose(
            [eval(code, {}, {"x": x}) for x in xs], term.membership(np.array(xs))
        )


def test_dsigmoid_is_the_absolute_difference_like_matlab():
    t = DSigmoid(
        "d", 5, 7, 5, 2
    )  # first sigmoid to the right of the second: difference is negative
    x = np.array([4.5])
    assert t.membership(x)[0] == pytest.approx(abs(fuzz.dsigmf(x, 7, 5, 2, 5)[0]))


def test_sigmoids_do_not_overflow_far_from_their_centre():
    with np.errstate(all="raise"):
        assert Sigmoid("s", 50, 0).membership(np.array([-1e6, 1e6])).tolist() == [0.0, 1.0]
    assert Sigmoid("s", 50, 0).scalar()(-1e6) == 0.0


def test_piecewise_linear_points_interpolate_and_stay_constant_beyond_the_ends():
    t = PiecewiseLinear("p", [(1, 0.2), (3, 1), (5, 0)])
    assert t.membership(np.array([0, 1, 2, 3, 4, 5, 9])).tolist() == pytest.approx(
        [0.2, 0.2, 0.6, 1, 0.5, 0, 0]
    )


def test_rectangle_is_one_inside_and_zero_outside():
    assert Rectangle("r", 2, 5).membership(np.array([1.9, 2, 3.5, 5, 5.1])).tolist() == [
        0,
        1,
        1,
        1,
        0,
    ]


def test_singleton_is_one_only_at_its_value():
    assert Singleton("s", 2).membership(np.array([1.999, 2, 2.001])).tolist() == [0, 1, 0]


@pytest.mark.parametrize(
    ("kind", "params", "words"),
    [
        ("triangle", (2, 1, 3), "a <= b <= c"),
        ("trapezoid", (0, 2, 1, 3), "a <= b <= c <= d"),
        ("gaussian", (0, 0), "sigma"),
        ("bell", (0, 1, 1), "width"),
        ("sshape", (3, 1), "a < b"),
        ("rectangle", (4, 4), "start < end"),
        ("pishape", (1, 0, 2, 3), "a < b <= c < d"),
    ],
)
def test_bad_parameters_raise_an_error_naming_the_term(kind, params, words):
    with pytest.raises(TermParameterError) as err:
        make(kind, "low", params)
    assert "'low'" in str(err.value)
    assert words in str(err.value)


def test_a_triangle_with_a_greater_than_b_is_refused():
    with pytest.raises(TermParameterError, match=r"term 'low' \(triangle\)"):
        Triangle("low", 5, 1, 6)


def test_points_must_not_go_backwards_or_leave_zero_one():
    with pytest.raises(TermParameterError, match="must not decrease"):
        PiecewiseLinear("p", [(2, 0), (1, 1)])
    with pytest.raises(TermParameterError, match="outside"):
        PiecewiseLinear("p", [(0, 0), (1, 1.5)])


def test_wrong_parameter_counts_are_reported():
    with pytest.raises(TermParameterError, match="takes 3 parameters"):
        Triangle("t", 1, 2)
