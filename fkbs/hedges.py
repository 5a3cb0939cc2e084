"""Linguistic hedges, as fuzzylite defines them: `not`, `very`, `somewhat`, `extremely`, `seldom`,
`any`.

A hedge maps a membership degree to another degree. `very low` is `very(low(x))`; several hedges
apply from the right (`not very low` is `not(very(low(x)))`). `any` stands for a whole term that
every value belongs to, so `x IS any` is 1 whatever x is, and takes no term after it.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

HEDGES = ("not", "very", "somewhat", "extremely", "seldom")
# `any` is a hedge in fuzzylite, but it replaces the term instead of modifying one.
ANY = "any"


def _extremely(y):
    return np.where(y <= 0.5, 2.0 * y * y, 1.0 - 2.0 * (1.0 - y) * (1.0 - y))


def _seldom(y):
    return np.where(y <= 0.5, np.sqrt(0.5 * y), 1.0 - np.sqrt(0.5 * (1.0 - np.minimum(y, 1.0))))


def _extremely_scalar(y: float) -> float:
    return 2.0 * y * y if y <= 0.5 else 1.0 - 2.0 * (1.0 - y) * (1.0 - y)


def _seldom_scalar(y: float) -> float:
    return math.sqrt(0.5 * y) if y <= 0.5 else 1.0 - math.sqrt(0.5 * (1.0 - y))


VECTOR: dict[str, Callable] = {
    "not": lambda y: 1.0 - y,
    "very": lambda y: y * y,
    "somewhat": np.sqrt,
    "extremely": _extremely,
    "seldom": _seldom,
    "any": lambda y: np.ones_like(y),
}

SCALAR: dict[str, Callable[[float], float]] = {
    "not": lambda y: 1.0 - y,
    "very": lambda y: y * y,
    "somewhat": math.sqrt,
    "extremely": _extremely_scalar,
    "seldom": _seldom_scalar,
    "any": lambda y: 1.0,
}


def apply(hedges: tuple[str, ...], y):
    """Apply `hedges` (written left to right, as in the rule) to membership degrees `y`."""
    for name in reversed(hedges):
        y = VECTOR[name](y)
    return y


def apply_scalar(hedges: tuple[str, ...], y: float) -> float:
    for name in reversed(hedges):
        y = SCALAR[name](y)
    return y
