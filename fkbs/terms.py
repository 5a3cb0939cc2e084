"""Membership functions ("terms"), vectorised over numpy arrays, with MATLAB's semantics.

Parameter orders follow MATLAB's Fuzzy Logic Toolbox (trimf, trapmf, gbellmf, sigmf, smf, ...)
except `Gaussian(mean, sigma)` and `Gauss2(mean1, sigma1, mean2, sigma2)`, which follow FCL and
fuzzylite; the `.fis` reader and writer swap them. Every term has `membership(x)` (array in, array
out) and a scalar twin used by the engine's single-evaluation path. Piecewise-linear terms also
expose `points()`, which the exact centroid integrates.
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
    sugeno: ClassVar[bool] = False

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
        if a == c:
            self._fail("a triangle needs a < c")

    def membership(self, x):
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
        if a == d:
            self._fail("a trapezoid needs a < d")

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
    return cls(name, *params)
