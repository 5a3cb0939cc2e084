"""Formulas: the arithmetic of fuzzylite's `Function` terms and jFuzzyLogic's `FUNCTION` terms.

A formula such as `sin(inputX) / inputX` or `fabs(outputFx - trueFx)` is parsed once into a tree
and evaluated many times, on floats or on numpy arrays. It is never handed to `eval`: only numbers,
variable names, the operators below and a fixed table of functions exist, so a rule base cannot run
code.

Operators, tightest first: unary `-` `+` `~` `!`; `^` (right to left); `*` `/` `%`; `+` `-`;
`and`; `or` — as fuzzylite orders them. jFuzzyLogic puts `%` beside `^`, both left to right, and
names the natural logarithm `ln` and the common one `log`; `Formula(text, jfuzzylogic=True)` reads
that dialect. Comparisons (`gt`, `eq`, ...) use fuzzylite's tolerance of 1e-6 and give 1 or 0.
"""

from __future__ import annotations

import math
import re
from collections.abc import Callable, Mapping
from typing import NoReturn

import numpy as np

from .errors import TermParameterError

_TOLERANCE = 1e-6


def _eq(a, b):
    return np.where(np.abs(np.subtract(a, b)) < _TOLERANCE, 1.0, 0.0)


def _gt(a, b):
    return np.where((np.subtract(a, b) > 0) & (_eq(a, b) == 0), 1.0, 0.0)


def _lt(a, b):
    return _gt(b, a)


def _round(a):
    # C++'s round (half away from zero), which fuzzylite uses; numpy rounds half to even.
    return np.where(np.asarray(a) >= 0, np.floor(np.add(a, 0.5)), np.ceil(np.subtract(a, 0.5)))


FUNCTIONS: dict[str, tuple[int, Callable]] = {
    "abs": (1, np.abs),
    "fabs": (1, np.abs),
    "acos": (1, np.arccos),
    "asin": (1, np.arcsin),
    "atan": (1, np.arctan),
    "acosh": (1, np.arccosh),
    "asinh": (1, np.arcsinh),
    "atanh": (1, np.arctanh),
    "ceil": (1, np.ceil),
    "floor": (1, np.floor),
    "cos": (1, np.cos),
    "cosh": (1, np.cosh),
    "sin": (1, np.sin),
    "sinh": (1, np.sinh),
    "tan": (1, np.tan),
    "tanh": (1, np.tanh),
    "exp": (1, np.exp),
    "expm1": (1, np.expm1),
    "log": (1, np.log),
    "log10": (1, np.log10),
    "log1p": (1, np.log1p),
    "sqrt": (1, np.sqrt),
    "round": (1, _round),
    "atan2": (2, np.arctan2),
    "fmod": (2, np.fmod),
    "pow": (2, np.power),
    "max": (2, np.maximum),
    "min": (2, np.minimum),
    "eq": (2, _eq),
    "neq": (2, lambda a, b: 1.0 - _eq(a, b)),
    "gt": (2, _gt),
    "ge": (2, lambda a, b: np.maximum(_gt(a, b), _eq(a, b))),
    "lt": (2, _lt),
    "le": (2, lambda a, b: np.maximum(_lt(a, b), _eq(a, b))),
}
_JFL_NAMES = {"ln": "log", "log": "log10"}

# What a formula computes with: a float, or an array of them.
Value = float | np.ndarray

_BINARY: dict[str, Callable[[Value, Value], Value]] = {
    "+": np.add,
    "-": np.subtract,
    "*": np.multiply,
    "/": np.divide,
    "%": np.fmod,
    "^": np.power,
    "and": lambda a, b: np.where((np.asarray(a) != 0) & (np.asarray(b) != 0), 1.0, 0.0),
    "or": lambda a, b: np.where((np.asarray(a) != 0) | (np.asarray(b) != 0), 1.0, 0.0),
}
_UNARY: dict[str, Callable[[Value], Value]] = {
    "-": np.negative,
    "~": np.negative,
    "+": np.positive,
    "!": lambda a: np.where(np.asarray(a) == 0, 1.0, 0.0),
}

_TOKEN = re.compile(
    r"\s*(?:(?P<num>(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?)|(?P<name>[A-Za-z_][A-Za-z0-9_]*)"
    r"|(?P<op>[-+*/%^(),~!]))"
)


class Formula:
    """A parsed formula; `evaluate(env)` maps variable names to floats or arrays."""

    def __init__(self, text: str, *, jfuzzylogic: bool = False):
        self.source = str(text)
        self._jfl = jfuzzylogic
        self._tokens = self._tokenize(self.source)
        self._i = 0
        if not self._tokens:
            self._fail("the formula is empty")
        self.tree = self._binary(0)
        if self._i < len(self._tokens):
            self._fail(f"unexpected {self._tokens[self._i][1]!r}")
        del self._tokens
        self.names = frozenset(_names(self.tree))
        self.text = _text(self.tree)

    # ------------------------------------------------------------------ parsing
    def _fail(self, why: str) -> NoReturn:
        raise TermParameterError(f"formula {self.source!r}: {why}")

    def _tokenize(self, text: str) -> list[tuple[str, str]]:
        tokens: list[tuple[str, str]] = []
        pos = 0
        text = text.rstrip()
        while pos < len(text):
            m = _TOKEN.match(text, pos)
            if m is None or m.end() == pos:
                self._fail(f"unexpected character {text[pos:].lstrip()[:1]!r}")
            kind = m.lastgroup
            assert kind is not None  # every match of _TOKEN ends in one of its named groups
            value = m.group(kind)
            if kind == "name" and value.lower() in ("and", "or"):
                kind, value = "op", value.lower()
            tokens.append((kind, value))
            pos = m.end()
        return tokens

    def _peek(self):
        return self._tokens[self._i] if self._i < len(self._tokens) else ("end", "")

    def _take(self):
        tok = self._peek()
        self._i += 1
        return tok

    def _levels(self):
        if self._jfl:
            return [("or",), ("and",), ("+", "-"), ("*", "/"), ("^", "%")]
        return [("or",), ("and",), ("+", "-"), ("*", "/", "%"), ("^",)]

    def _binary(self, level: int):
        levels = self._levels()
        if level == len(levels):
            return self._unary()
        ops = levels[level]
        right_assoc = ops == ("^",)
        left = self._binary(level + 1)
        while self._peek()[0] == "op" and self._peek()[1] in ops:
            op = self._take()[1]
            right = self._binary(level if right_assoc else level + 1)
            left = ("bin", op, left, right)
            if right_assoc:
                break
        return left

    def _unary(self):
        kind, value = self._peek()
        if kind == "op" and value in _UNARY:
            self._take()
            return ("un", value, self._unary())
        return self._atom()

    def _atom(self):
        kind, value = self._take()
        if kind == "num":
            return ("num", float(value))
        if kind == "op" and value == "(":
            node = self._binary(0)
            if self._take() != ("op", ")"):
                self._fail("a '(' is not closed")
            return node
        if kind == "name":
            if self._peek() == ("op", "("):
                return self._call(value)
            if value.lower() in ("nan", "inf"):
                return ("num", float(value.lower()))
            return ("var", value)
        self._fail("unexpected end" if kind == "end" else f"unexpected {value!r}")

    def _call(self, name: str):
        key = name.lower()
        if self._jfl:
            key = _JFL_NAMES.get(key, key)
        if key not in FUNCTIONS:
            self._fail(f"unknown function {name!r}; valid: {', '.join(sorted(FUNCTIONS))}")
        self._take()
        args = [self._binary(0)]
        while self._peek() == ("op", ","):
            self._take()
            args.append(self._binary(0))
        if self._take() != ("op", ")"):
            self._fail(f"the call of {name!r} is not closed")
        arity = FUNCTIONS[key][0]
        if len(args) != arity:
            self._fail(f"{key} takes {arity} argument(s), got {len(args)}")
        return ("call", key, tuple(args))

    # ------------------------------------------------------------------ use
    def evaluate(self, env: Mapping[str, float | np.ndarray]):
        """The formula's value; a name missing from `env` is an error, not a zero."""
        with np.errstate(all="ignore"):
            return _evaluate(self.tree, env)

    def scalar(self, env: Mapping[str, float]) -> float:
        return float(self.evaluate(env))

    def uses(self, name: str) -> bool:
        return name in self.names

    def __eq__(self, other):
        return isinstance(other, Formula) and self.text == other.text

    def __hash__(self):
        return hash(self.text)

    def __repr__(self):
        return f"Formula({self.text!r})"


def _names(node):
    kind = node[0]
    if kind == "var":
        yield node[1]
    elif kind == "un":
        yield from _names(node[2])
    elif kind == "bin":
        yield from _names(node[2])
        yield from _names(node[3])
    elif kind == "call":
        for a in node[2]:
            yield from _names(a)


def _evaluate(node, env):
    kind = node[0]
    if kind == "num":
        return node[1]
    if kind == "var":
        try:
            return env[node[1]]
        except KeyError:
            raise TermParameterError(f"formula uses {node[1]!r}, which has no value") from None
    if kind == "un":
        return _UNARY[node[1]](_evaluate(node[2], env))
    if kind == "bin":
        return _BINARY[node[1]](_evaluate(node[2], env), _evaluate(node[3], env))
    return FUNCTIONS[node[1]][1](*(_evaluate(a, env) for a in node[2]))


def _number(v: float) -> str:
    if math.isnan(v):
        return "nan"
    if math.isinf(v):
        return "inf" if v > 0 else "(0 - inf)"
    if v == int(v) and abs(v) < 1e15:
        return str(int(v))
    return repr(v)


def _text(node, names: Mapping[str, str] | None = None) -> str:
    """Canonical text: nested operations are parenthesised, so every dialect reads it alike."""
    kind = node[0]
    if kind == "num":
        return _number(node[1])
    if kind == "var":
        return node[1]
    if kind == "un":
        inner = _text(node[2], names)
        if node[2][0] == "bin":
            inner = f"({inner})"
        if node[1] in ("-", "~"):
            return f"(0 - {inner})"
        return f"!{inner}" if node[1] == "!" else inner
    if kind == "bin":
        parts = []
        for child in node[2:]:
            t = _text(child, names)
            parts.append(f"({t})" if child[0] == "bin" else t)
        return f"{parts[0]} {node[1]} {parts[1]}"
    fname = (names or {}).get(node[1], node[1])
    return f"{fname}({', '.join(_text(a, names) for a in node[2])})"


def jfuzzylogic_text(formula: Formula) -> str | None:
    """The formula as jFuzzyLogic writes it (`ln`, `log`); `None` if jFuzzyLogic lacks a part."""
    allowed = {"exp", "log", "log10", "sin", "cos", "tan", "abs", "fabs"}

    def check(node):
        kind = node[0]
        if kind in ("num", "var"):
            return True
        if kind == "un":
            return node[1] != "!" and check(node[2])
        if kind == "bin":
            return node[1] not in ("and", "or") and check(node[2]) and check(node[3])
        return node[1] in allowed and all(check(a) for a in node[2])

    if not check(formula.tree):
        return None
    return _text(formula.tree, {"log": "ln", "log10": "log", "fabs": "abs"})
