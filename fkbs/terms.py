"""Membership functions ("terms"), vectorised over numpy arrays, with MATLAB's semantics.

Parameter orders follow MATLAB's Fuzzy Logic Toolbox (trimf, trapmf, gbellmf, sigmf, smf, ...)
except `Gaussian(mean, sigma)` and `Gauss2(mean1, sigma1, mean2, sigma2)`, which follow FCL and
fuzzylite; the `.fis` reader and writer swap them. The terms MATLAB lacks (ramp, spike, cosine,
concave, binary, arc, semi-ellipse, function) take fuzzylite's parameters in fuzzylite's order.
Every term has `membership(x)` (array in, array out) and a scalar twin used by the engine's
single-evaluation path. Piecewise-linear terms also expose `points()`, which the exact centroid
integrates. Monotonic terms also invert: `tsukamoto(y)` is the x where the term reaches y, as
fuzzylite's Tsukamoto defuzzification needs.
"""

from __future__ import annotations

import bisect
import math
from collections.abc import Callable, Sequence
from typing import ClassVar

import numpy as np

from .errors import TermParameterError


def _num(v) -> float:
    return float(v)


class Term:
    """A named membership function. Subclasses set `kind`, `param_names` and the formulas."""

    kind: ClassVar[str] = ""
    param_names: ClassVar[tuple[str, ...]] = ()
    sugeno: bool = False  # a Function term decides per instance

    def __init__(self, name: str, *params: float):
        self.name = str(name)
        if len(params) != len(self.param_names):
            raise TermParameterError(
                f"term {self.name!r} ({self.kind}) takes {len(self.param_names)} parameters "
                f"({', '.join(self.param_names)}), got {len(params)}"
            )
        try:
            self.params = tuple(_num(p) for p in params)
        except (TypeError, ValueError) as exc:
            raise TermParameterError(f"term {self.name!r} ({self.kind}): {exc}") from None
        if not all(math.isfinite(p) for p in self.params):
            raise TermParameterError(f"term {self.name!r} ({self.kind}): parameters must be finite")
        self._validate()

    def _fail(self, why: str):
        shown = ", ".join(f"{n}={p:g}" for n, p in zip(self.param_names, self.params, strict=False))
        raise TermParameterError(f"term {self.name!r} ({self.kind}): {why} (got {shown})")

    def _validate(self) -> None:
        pass

    def membership(self, x):
        raise NotImplementedError

    def scalar(self) -> Callable[[float], float]:
        """A pure-Python function of one float, equal to `membership` on scalars."""
        f = self.membership
        return lambda x: float(f(np.asarray(x, dtype=float)))

    def scalar_code(self, x: str) -> str | None:
        """A Python expression of variable `x` (inlined by the engine), or None to call
        `scalar()`."""
        return None

    def points(self) -> list[tuple[float, float]] | None:
        """Breakpoints (x, y) of a piecewise-linear term, constant beyond the ends; None otherwise.

        Two points may share an x to draw a vertical edge.
        """
        return None

    def breakpoints(self) -> list[float]:
        """X positions where the term changes shape (used for grids, coverage checks and plots)."""
        pts = self.points()
        return sorted({p[0] for p in pts}) if pts else list(self.params)

    monotonic: ClassVar[bool] = False

    def tsukamoto(self, y):
        """The x where a monotonic term reaches degree y (fuzzylite's closed forms)."""
        raise TypeError(f"term {self.name!r} ({self.kind}) is not monotonic")

    def __eq__(self, other):
        return type(self) is type(other) and (self.name, self.params) == (other.name, other.params)

    def __hash__(self):
        return hash((type(self), self.name, self.params))

    def __repr__(self):
        return f"{type(self).__name__}({self.name!r}, {', '.join(repr(p) for p in self.params)})"


def _up(x, a, b):
    """0 below a, 1 from b on, linear in between (MATLAB's left edge of trapmf)."""
    if b > a:
        return np.clip((x - a) / (b - a), 0.0, 1.0)
    return (x >= a).astype(float)


def _down(x, c, d):
    if d > c:
        return np.clip((d - x) / (d - c), 0.0, 1.0)
    return (x <= d).astype(float)


def _lit(v: float) -> str:
    return repr(float(v))


class Triangle(Term):
    kind = "triangle"
    param_names = ("a", "b", "c")

    def _validate(self):
        a, b, c = self.params
        if not (a <= b <= c):
            self._fail("parameters must satisfy a <= b <= c")

    def membership(self, x):
        # a == b == c is a spike, 1 at a only, as MATLAB, fuzzylite and jFuzzyLogic read it
        a, b, c = self.params
        x = np.asarray(x, dtype=float)
        return np.minimum(_up(x, a, b), _down(x, b, c))

    def scalar_code(self, x):
        a, b, c = self.params
        left = f"({x} - {_lit(a)}) / {_lit(b - a)}" if b > a else "1.0"
        right = f"({_lit(c)} - {x}) / {_lit(c - b)}" if c > b else "1.0"
        return (
            f"(0.0 if {x} < {_lit(a)} or {x} > {_lit(c)} else {left} if {x} < {_lit(b)} "
            f"else 1.0 if {x} == {_lit(b)} else {right})"
        )

    def scalar(self):
        a, b, c = self.params

        def f(x):
            if x < a or x > c:
                return 0.0
            if x < b:
                return (x - a) / (b - a)
            if x == b:
                return 1.0
            return (c - x) / (c - b)

        return f

    def points(self):
        a, b, c = self.params
        return [(a, 0.0), (b, 1.0), (c, 0.0)]


class Trapezoid(Term):
    kind = "trapezoid"
    param_names = ("a", "b", "c", "d")

    def _validate(self):
        a, b, c, d = self.params
        if not (a <= b <= c <= d):
            self._fail("parameters must satisfy a <= b <= c <= d")

    def membership(self, x):
        a, b, c, d = self.params
        x = np.asarray(x, dtype=float)
        return np.minimum(_up(x, a, b), _down(x, c, d))

    def scalar_code(self, x):
        a, b, c, d = self.params
        left = f"({x} - {_lit(a)}) / {_lit(b - a)}" if b > a else "1.0"
        right = f"({_lit(d)} - {x}) / {_lit(d - c)}" if d > c else "1.0"
        return (
            f"(0.0 if {x} < {_lit(a)} or {x} > {_lit(d)} else {left} if {x} < {_lit(b)} "
            f"else 1.0 if {x} <= {_lit(c)} else {right})"
        )

    def scalar(self):
        a, b, c, d = self.params

        def f(x):
            if x < a or x > d:
                return 0.0
            if x < b:
                return (x - a) / (b - a)
            if x <= c:
                return 1.0
            return (d - x) / (d - c)

        return f

    def points(self):
        a, b, c, d = self.params
        return [(a, 0.0), (b, 1.0), (c, 1.0), (d, 0.0)]


class Rectangle(Term):
    kind = "rectangle"
    param_names = ("start", "end")

    def _validate(self):
        if not self.params[0] < self.params[1]:
            self._fail("a rectangle needs start < end")

    def membership(self, x):
        a, b = self.params
        x = np.asarray(x, dtype=float)
        return ((x >= a) & (x <= b)).astype(float)

    def scalar_code(self, x):
        a, b = self.params
        return f"(1.0 if {_lit(a)} <= {x} <= {_lit(b)} else 0.0)"

    def points(self):
        a, b = self.params
        return [(a, 0.0), (a, 1.0), (b, 1.0), (b, 0.0)]


class PiecewiseLinear(Term):
    """Points (x, y) joined by straight lines, constant beyond the first and last (FCL's point
    form)."""

    kind = "points"

    def __init__(self, name: str, points: Sequence[tuple[float, float]]):
        self.name = str(name)
        try:
            pts = [(_num(x), _num(y)) for x, y in points]
        except (TypeError, ValueError):
            raise TermParameterError(
                f"term {self.name!r} (points): points must be pairs of numbers"
            ) from None
        if not pts:
            raise TermParameterError(f"term {self.name!r} (points): needs at least one point")
        for i, (x, y) in enumerate(pts):
            if not (math.isfinite(x) and math.isfinite(y)):
                raise TermParameterError(
                    f"term {self.name!r} (points): point {i + 1} is not finite"
                )
            if not 0.0 <= y <= 1.0:
                raise TermParameterError(
                    f"term {self.name!r} (points): membership {y:g} of point {i + 1} is outside "
                    "[0, 1]"
                )
            if i and x < pts[i - 1][0]:
                raise TermParameterError(
                    f"term {self.name!r} (points): x must not decrease (point {i + 1}: {x:g} < "
                    f"{pts[i - 1][0]:g})"
                )
            if i > 1 and x == pts[i - 1][0] == pts[i - 2][0]:
                raise TermParameterError(
                    f"term {self.name!r} (points): at most two points may share x = {x:g}"
                )
        self._pts = pts
        self.params = tuple(v for p in pts for v in p)
        self._xs = np.array([p[0] for p in pts])
        self._ys = np.array([p[1] for p in pts])

    def membership(self, x):
        return np.interp(np.asarray(x, dtype=float), self._xs, self._ys)

    def scalar(self):
        xs = [p[0] for p in self._pts]
        ys = [p[1] for p in self._pts]
        n = len(xs)

        def f(x):
            j = bisect.bisect_right(xs, x) - 1
            if j < 0:
                return ys[0]
            if j >= n - 1:
                return ys[-1]
            return ys[j] + (ys[j + 1] - ys[j]) * (x - xs[j]) / (xs[j + 1] - xs[j])

        return f

    def points(self):
        return list(self._pts)

    def __repr__(self):
        return f"PiecewiseLinear({self.name!r}, {self._pts!r})"


def _sigmoid(x, a, c):
    # tanh form: no overflow for large |a (x - c)|
    return 0.5 * (1.0 + np.tanh(0.5 * a * (x - c)))


def _sigmoid_scalar(x, a, c):
    return 0.5 * (1.0 + math.tanh(0.5 * a * (x - c)))


class Gaussian(Term):
    kind = "gaussian"
    param_names = ("mean", "sigma")

    def _validate(self):
        if self.params[1] <= 0:
            self._fail("sigma must be positive")

    def membership(self, x):
        m, s = self.params
        x = np.asarray(x, dtype=float)
        return np.exp(-((x - m) ** 2) / (2.0 * s * s))

    def scalar(self):
        m, s = self.params
        k = 1.0 / (2.0 * s * s)
        return lambda x: math.exp(-((x - m) ** 2) * k)


class Gauss2(Term):
    """MATLAB gauss2mf: left Gaussian below mean1, right Gaussian above mean2, 1 in between."""

    kind = "gauss2"
    param_names = ("mean1", "sigma1", "mean2", "sigma2")

    def _validate(self):
        if self.params[1] <= 0 or self.params[3] <= 0:
            self._fail("sigmas must be positive")

    def membership(self, x):
        m1, s1, m2, s2 = self.params
        x = np.asarray(x, dtype=float)
        left = np.where(x <= m1, np.exp(-((x - m1) ** 2) / (2 * s1 * s1)), 1.0)
        right = np.where(x >= m2, np.exp(-((x - m2) ** 2) / (2 * s2 * s2)), 1.0)
        return left * right

    def scalar(self):
        m1, s1, m2, s2 = self.params

        def f(x):
            left = math.exp(-((x - m1) ** 2) / (2 * s1 * s1)) if x <= m1 else 1.0
            right = math.exp(-((x - m2) ** 2) / (2 * s2 * s2)) if x >= m2 else 1.0
            return left * right

        return f


class Bell(Term):
    """MATLAB gbellmf: 1 / (1 + |(x - c) / a| ** (2 b))."""

    kind = "bell"
    param_names = ("a", "b", "c")

    def _validate(self):
        if self.params[0] == 0:
            self._fail("width a must not be zero")
        if self.params[1] <= 0:
            self._fail("slope b must be positive")

    def membership(self, x):
        a, b, c = self.params
        x = np.asarray(x, dtype=float)
        return 1.0 / (1.0 + np.abs((x - c) / a) ** (2 * b))

    def scalar(self):
        a, b, c = self.params
        return lambda x: 1.0 / (1.0 + abs((x - c) / a) ** (2 * b))


class Sigmoid(Term):
    """MATLAB sigmf: 1 / (1 + exp(-a (x - c)))."""

    kind = "sigmoid"
    param_names = ("a", "c")

    def membership(self, x):
        a, c = self.params
        return _sigmoid(np.asarray(x, dtype=float), a, c)

    def scalar(self):
        a, c = self.params
        return lambda x: _sigmoid_scalar(x, a, c)

    monotonic = True

    def tsukamoto(self, y):
        a, c = self.params
        with np.errstate(divide="ignore"):
            return c + np.log(1.0 / np.asarray(y, dtype=float) - 1.0) / -a


class DSigmoid(Term):
    """MATLAB dsigmf: |sigmf(a1, c1) - sigmf(a2, c2)|."""

    kind = "dsigmoid"
    param_names = ("a1", "c1", "a2", "c2")

    def membership(self, x):
        a1, c1, a2, c2 = self.params
        x = np.asarray(x, dtype=float)
        return np.abs(_sigmoid(x, a1, c1) - _sigmoid(x, a2, c2))

    def scalar(self):
        a1, c1, a2, c2 = self.params
        return lambda x: abs(_sigmoid_scalar(x, a1, c1) - _sigmoid_scalar(x, a2, c2))


class PSigmoid(Term):
    """MATLAB psigmf: sigmf(a1, c1) * sigmf(a2, c2)."""

    kind = "psigmoid"
    param_names = ("a1", "c1", "a2", "c2")

    def membership(self, x):
        a1, c1, a2, c2 = self.params
        x = np.asarray(x, dtype=float)
        return _sigmoid(x, a1, c1) * _sigmoid(x, a2, c2)

    def scalar(self):
        a1, c1, a2, c2 = self.params
        return lambda x: _sigmoid_scalar(x, a1, c1) * _sigmoid_scalar(x, a2, c2)


def _smf(x, a, b):
    m = (a + b) / 2.0
    r = (x - a) / (b - a)
    q = (x - b) / (b - a)
    return np.where(x <= a, 0.0, np.where(x <= m, 2 * r * r, np.where(x <= b, 1 - 2 * q * q, 1.0)))


def _zmf(x, a, b):
    m = (a + b) / 2.0
    r = (x - a) / (b - a)
    q = (x - b) / (b - a)
    return np.where(x <= a, 1.0, np.where(x <= m, 1 - 2 * r * r, np.where(x <= b, 2 * q * q, 0.0)))


def _smf_scalar(x, a, b):
    if x <= a:
        return 0.0
    if x <= (a + b) / 2.0:
        r = (x - a) / (b - a)
        return 2 * r * r
    if x <= b:
        q = (x - b) / (b - a)
        return 1 - 2 * q * q
    return 1.0


def _zmf_scalar(x, a, b):
    return 1.0 - _smf_scalar(x, a, b)


class SShape(Term):
    """MATLAB smf: 0 up to a, quadratic S up to b, then 1."""

    kind = "sshape"
    param_names = ("a", "b")

    def _validate(self):
        if not self.params[0] < self.params[1]:
            self._fail("parameters must satisfy a < b")

    def membership(self, x):
        return _smf(np.asarray(x, dtype=float), *self.params)

    def scalar(self):
        a, b = self.params
        return lambda x: _smf_scalar(x, a, b)

    monotonic = True

    def tsukamoto(self, y):
        a, b = self.params
        y = np.asarray(y, dtype=float)
        with np.errstate(invalid="ignore"):
            return np.where(
                y <= 0.5, a + (b - a) * np.sqrt(y / 2.0), b - (b - a) * np.sqrt((1.0 - y) / 2.0)
            )


class ZShape(Term):
    """MATLAB zmf: 1 up to a, quadratic Z down to b, then 0."""

    kind = "zshape"
    param_names = ("a", "b")

    def _validate(self):
        if not self.params[0] < self.params[1]:
            self._fail("parameters must satisfy a < b")

    def membership(self, x):
        return _zmf(np.asarray(x, dtype=float), *self.params)

    def scalar(self):
        a, b = self.params
        return lambda x: _zmf_scalar(x, a, b)

    monotonic = True

    def tsukamoto(self, y):
        a, b = self.params
        y = np.asarray(y, dtype=float)
        with np.errstate(invalid="ignore"):
            return np.where(
                y <= 0.5, b - (b - a) * np.sqrt(y / 2.0), a + (b - a) * np.sqrt((1.0 - y) / 2.0)
            )


class PiShape(Term):
    """MATLAB pimf: smf(a, b) * zmf(c, d)."""

    kind = "pishape"
    param_names = ("a", "b", "c", "d")

    def _validate(self):
        a, b, c, d = self.params
        if not (a < b <= c < d):
            self._fail("parameters must satisfy a < b <= c < d")

    def membership(self, x):
        a, b, c, d = self.params
        x = np.asarray(x, dtype=float)
        return _smf(x, a, b) * _zmf(x, c, d)

    def scalar(self):
        a, b, c, d = self.params
        return lambda x: _smf_scalar(x, a, b) * _zmf_scalar(x, c, d)


class DSigmoidPositive(Term):
    """jFuzzyLogic's DSIGM: max(sigmf(a1, c1) - sigmf(a2, c2), 0), where MATLAB takes |...|."""

    kind = "dsigmoid_positive"
    param_names = ("a1", "c1", "a2", "c2")

    def membership(self, x):
        a1, c1, a2, c2 = self.params
        x = np.asarray(x, dtype=float)
        return np.maximum(_sigmoid(x, a1, c1) - _sigmoid(x, a2, c2), 0.0)

    def scalar(self):
        a1, c1, a2, c2 = self.params
        return lambda x: max(_sigmoid_scalar(x, a1, c1) - _sigmoid_scalar(x, a2, c2), 0.0)


class Ramp(Term):
    """fuzzylite's Ramp: 0 at `start`, 1 at `end`, straight in between (either direction)."""

    kind = "ramp"
    param_names = ("start", "end")
    monotonic = True

    def _validate(self):
        if self.params[0] == self.params[1]:
            self._fail("a ramp needs start != end")

    def membership(self, x):
        (x0, y0), (x1, y1) = self.points()
        return np.interp(np.asarray(x, dtype=float), [x0, x1], [y0, y1])

    def scalar(self):
        s, e = self.params
        lo, hi = min(s, e), max(s, e)

        def f(x):
            if x <= lo:
                return 0.0 if s < e else 1.0
            if x >= hi:
                return 1.0 if s < e else 0.0
            return (x - s) / (e - s)

        return f

    def points(self):
        s, e = self.params
        return [(s, 0.0), (e, 1.0)] if s < e else [(e, 1.0), (s, 0.0)]

    def tsukamoto(self, y):
        s, e = self.params
        return s + (e - s) * np.asarray(y, dtype=float)


class Spike(Term):
    """fuzzylite's Spike: exp(-|10 (x - center) / width|)."""

    kind = "spike"
    param_names = ("center", "width")

    def _validate(self):
        if self.params[1] == 0:
            self._fail("width must not be zero")

    def membership(self, x):
        c, w = self.params
        return np.exp(-np.abs(10.0 / w * (np.asarray(x, dtype=float) - c)))

    def scalar(self):
        c, w = self.params
        k = 10.0 / w
        return lambda x: math.exp(-abs(k * (x - c)))


class Cosine(Term):
    """fuzzylite's Cosine: (1 + cos(2 pi (x - center) / width)) / 2 within width / 2 of center.

    jFuzzyLogic's `COSINE half c` is `Cosine(c, 2 * half)`.
    """

    kind = "cosine"
    param_names = ("center", "width")

    def _validate(self):
        if not self.params[1] > 0:
            self._fail("width must be positive")

    def membership(self, x):
        c, w = self.params
        x = np.asarray(x, dtype=float)
        inside = np.abs(x - c) <= 0.5 * w
        return np.where(inside, 0.5 * (1.0 + np.cos(2.0 * math.pi / w * (x - c))), 0.0)

    def scalar(self):
        c, w = self.params
        k = 2.0 * math.pi / w
        return lambda x: 0.5 * (1.0 + math.cos(k * (x - c))) if abs(x - c) <= 0.5 * w else 0.0


class Concave(Term):
    """fuzzylite's Concave: (e - i) / (2e - i - x) below `end` when it rises (i <= e), 1 beyond;
    mirrored when it falls (i > e)."""

    kind = "concave"
    param_names = ("inflection", "end")
    monotonic = True

    def membership(self, x):
        i, e = self.params
        x = np.asarray(x, dtype=float)
        with np.errstate(divide="ignore", invalid="ignore"):
            if i <= e:
                return np.where(x < e, (e - i) / (2.0 * e - i - x), 1.0)
            return np.where(x > e, (i - e) / (i - 2.0 * e + x), 1.0)

    def scalar(self):
        i, e = self.params
        if i <= e:
            return lambda x: (e - i) / (2.0 * e - i - x) if x < e else 1.0
        return lambda x: (i - e) / (i - 2.0 * e + x) if x > e else 1.0

    def tsukamoto(self, y):
        i, e = self.params
        with np.errstate(divide="ignore"):
            return (i - e) / np.asarray(y, dtype=float) + 2.0 * e - i


class Binary(Term):
    """fuzzylite's Binary: 1 from `start` towards `direction` (which may be +-inf), else 0."""

    kind = "binary"
    param_names = ("start", "direction")

    def __init__(self, name: str, start: float, direction: float):
        self.name = str(name)
        try:
            self.params = (_num(start), _num(direction))
        except (TypeError, ValueError) as exc:
            raise TermParameterError(f"term {self.name!r} (binary): {exc}") from None
        if not math.isfinite(self.params[0]) or math.isnan(self.params[1]):
            raise TermParameterError(
                f"term {self.name!r} (binary): start must be finite and direction a number"
            )
        if self.params[0] == self.params[1]:
            self._fail("direction must differ from start")

    def membership(self, x):
        s, d = self.params
        x = np.asarray(x, dtype=float)
        return (x >= s if d > s else x <= s).astype(float)

    def scalar(self):
        s, d = self.params
        if d > s:
            return lambda x: 1.0 if x >= s else 0.0
        return lambda x: 1.0 if x <= s else 0.0

    def points(self):
        s, d = self.params
        return [(s, 0.0), (s, 1.0)] if d > s else [(s, 1.0), (s, 0.0)]


class Arc(Term):
    """fuzzylite 8's Arc: a quarter circle from 0 at `start` up to 1 at `end`, flat beyond."""

    kind = "arc"
    param_names = ("start", "end")
    monotonic = True

    def _validate(self):
        if self.params[0] == self.params[1]:
            self._fail("an arc needs start != end")

    def membership(self, x):
        s, e = self.params
        x = np.asarray(x, dtype=float)
        r = e - s
        lo, hi = min(s, e), max(s, e)
        inside = (x >= lo) & (x <= hi)
        beyond = (x > e) if s < e else (x < e)
        with np.errstate(invalid="ignore"):
            arc = np.sqrt(np.maximum(r * r - (x - e) ** 2, 0.0)) / abs(r)
        return np.where(inside, arc, beyond.astype(float))

    def scalar(self):
        f = self.membership
        return lambda x: float(f(x))

    def tsukamoto(self, y):
        s, e = self.params
        r = e - s
        sign = -1.0 if s < e else 1.0
        return e + sign * np.sqrt(r * r - (np.asarray(y, dtype=float) * r) ** 2)


class SemiEllipse(Term):
    """fuzzylite 8's SemiEllipse: half an ellipse over [start, end], 1 at the middle."""

    kind = "semiellipse"
    param_names = ("start", "end")

    def _validate(self):
        if self.params[0] == self.params[1]:
            self._fail("a semi-ellipse needs start != end")

    def membership(self, x):
        s, e = min(self.params), max(self.params)
        r = 0.5 * (e - s)
        c = s + r
        x = np.asarray(x, dtype=float)
        inside = (x >= s) & (x <= e)
        return np.where(inside, np.sqrt(np.maximum(r * r - (x - c) ** 2, 0.0)) / r, 0.0)

    def scalar(self):
        s, e = min(self.params), max(self.params)
        r = 0.5 * (e - s)
        c = s + r
        return lambda x: math.sqrt(max(r * r - (x - c) ** 2, 0.0)) / r if s <= x <= e else 0.0


class Function(Term):
    """A term given by a formula (see `fkbs.formula`).

    On an input, or on a Mamdani output, the formula is the membership function of `x`. On a
    Takagi-Sugeno output it gives the output's value for the rule from the engine's variables
    (inputs, and outputs computed before this one), like fuzzylite's Function and jFuzzyLogic's
    FUNCTION terms. It is a Sugeno term exactly when it does not use `x`.
    """

    kind = "function"
    param_names = ()

    def __init__(self, name: str, formula, *, jfuzzylogic: bool = False):
        from .formula import Formula

        self.name = str(name)
        if isinstance(formula, Formula):
            self.formula = formula
        else:
            try:
                self.formula = Formula(str(formula), jfuzzylogic=jfuzzylogic)
            except TermParameterError as exc:
                raise TermParameterError(f"term {self.name!r} (function): {exc}") from None
        self.params = ()
        self.sugeno = not self.formula.uses("x")

    def membership(self, x):
        if self.formula.names - {"x"}:
            raise TypeError(
                f"term {self.name!r}: its formula uses {', '.join(sorted(self.formula.names))}, "
                "so it is not a membership function of x alone"
            )
        x = np.asarray(x, dtype=float)
        return np.broadcast_to(self.formula.evaluate({"x": x}), x.shape).astype(float)

    def value(self, env):
        """The formula over `env` (variable name -> value), for Takagi-Sugeno outputs."""
        return self.formula.evaluate(env)

    def breakpoints(self):
        return []

    def __eq__(self, other):
        return type(other) is Function and (self.name, self.formula) == (other.name, other.formula)

    def __hash__(self):
        return hash((Function, self.name, self.formula.text))

    def __repr__(self):
        return f"Function({self.name!r}, {self.formula.text!r})"


class Singleton(Term):
    """1 at exactly `value`, 0 elsewhere; as an output term it acts like a Sugeno constant."""

    kind = "singleton"
    param_names = ("value",)

    def membership(self, x):
        return (np.asarray(x, dtype=float) == self.params[0]).astype(float)

    def scalar_code(self, x):
        return f"(1.0 if {x} == {_lit(self.params[0])} else 0.0)"

    def breakpoints(self):
        return [self.params[0]]


class Constant(Term):
    """Takagi-Sugeno output term: the constant `value`."""

    kind = "constant"
    param_names = ("value",)
    sugeno = True

    def membership(self, x):
        raise TypeError(f"term {self.name!r} is a Sugeno constant and has no membership function")

    def breakpoints(self):
        return [self.params[0]]


class Linear(Term):
    """Takagi-Sugeno output term: c1*x1 + ... + cn*xn + c0 over the engine's inputs, in order."""

    kind = "linear"
    sugeno = True

    def __init__(self, name: str, *coefficients: float):
        self.name = str(name)
        try:
            self.params = tuple(_num(c) for c in coefficients)
        except (TypeError, ValueError):
            raise TermParameterError(
                f"term {self.name!r} (linear): coefficients must be numbers"
            ) from None
        if not self.params:
            raise TermParameterError(f"term {self.name!r} (linear): needs at least the constant c0")
        if not all(math.isfinite(p) for p in self.params):
            raise TermParameterError(f"term {self.name!r} (linear): coefficients must be finite")

    def membership(self, x):
        raise TypeError(
            f"term {self.name!r} is a Sugeno linear term and has no membership function"
        )

    def value(self, inputs):
        """`inputs` is a sequence of the engine's input values (scalars or equal-length arrays)."""
        *cs, c0 = self.params
        total = c0
        for c, x in zip(cs, inputs, strict=True):
            total = total + c * x
        return total

    def breakpoints(self):
        return []


TERM_TYPES: dict[str, type[Term]] = {
    cls.kind: cls
    for cls in (
        Triangle,
        Trapezoid,
        Rectangle,
        PiecewiseLinear,
        Gaussian,
        Gauss2,
        Bell,
        Sigmoid,
        DSigmoid,
        PSigmoid,
        SShape,
        ZShape,
        PiShape,
        DSigmoidPositive,
        Ramp,
        Spike,
        Cosine,
        Concave,
        Binary,
        Arc,
        SemiEllipse,
        Function,
        Singleton,
        Constant,
        Linear,
    )
}


def make(kind: str, name: str, params: Sequence[float]) -> Term:
    """Build a term from its kind name (see `TERM_TYPES`) and parameter list."""
    cls = TERM_TYPES.get(kind)
    if cls is None:
        raise TermParameterError(
            f"term {name!r}: unknown membership function {kind!r}; valid: {', '.join(TERM_TYPES)}"
        )
    if cls is PiecewiseLinear:
        if len(params) % 2:
            raise TermParameterError(f"term {name!r} (points): needs pairs of numbers")
        return PiecewiseLinear(name, list(zip(params[::2], params[1::2], strict=True)))
    if cls is Function:
        raise TermParameterError(f"term {name!r} (function): is made from a formula, not numbers")
    if cls is Binary and len(params) != 2:
        raise TermParameterError(f"term {name!r} (binary) takes 2 parameters (start, direction)")
    return cls(name, *params)
