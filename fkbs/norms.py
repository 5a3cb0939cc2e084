"""T-norms (conjunction, implication) and S-norms (disjunction, aggregation).

Each norm has a vectorised `compute(a, b)` over numpy arrays and a `scalar_code(a, b)` template: the
engine compiles a rule base into one Python function for single evaluations, so the scalar path does
not pay numpy's per-call overhead.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from .errors import DefinitionError


@dataclass(frozen=True)
class Norm:
    name: str
    kind: str  # "t" or "s"
    compute: Callable
    scalar_code: Callable[[str, str], str]
    fcl: str
    fis: str


def _drastic_product(a, b):
    return np.where(a == 1.0, b, np.where(b == 1.0, a, 0.0))


def _drastic_sum(a, b):
    return np.where(a == 0.0, b, np.where(b == 0.0, a, 1.0))


def _hamacher_product(a, b):
    d = a + b - a * b
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(d == 0.0, 0.0, a * b / np.where(d == 0.0, 1.0, d))


def _hamacher_sum(a, b):
    d = 1.0 - a * b
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(d == 0.0, 1.0, (a + b - 2.0 * a * b) / np.where(d == 0.0, 1.0, d))


def scalar_drastic_product(a: float, b: float) -> float:
    return b if a == 1.0 else (a if b == 1.0 else 0.0)


def scalar_drastic_sum(a: float, b: float) -> float:
    return b if a == 0.0 else (a if b == 0.0 else 1.0)


def scalar_hamacher_product(a: float, b: float) -> float:
    d = a + b - a * b
    return 0.0 if d == 0.0 else a * b / d


def scalar_hamacher_sum(a: float, b: float) -> float:
    d = 1.0 - a * b
    return 1.0 if d == 0.0 else (a + b - 2.0 * a * b) / d


def scalar_nilpotent_minimum(a: float, b: float) -> float:
    return min(a, b) if a + b > 1.0 else 0.0


def scalar_nilpotent_maximum(a: float, b: float) -> float:
    return max(a, b) if a + b < 1.0 else 1.0


SCALAR_HELPERS = {
    "_dprod": scalar_drastic_product,
    "_dsum": scalar_drastic_sum,
    "_hprod": scalar_hamacher_product,
    "_hsum": scalar_hamacher_sum,
    "_nmin": scalar_nilpotent_minimum,
    "_nmax": scalar_nilpotent_maximum,
}

_NORMS = [
    Norm("min", "t", np.minimum, lambda a, b: f"min({a}, {b})", "MIN", "min"),
    Norm("prod", "t", np.multiply, lambda a, b: f"({a} * {b})", "PROD", "prod"),
    Norm(
        "bounded_difference",
        "t",
        lambda a, b: np.maximum(0.0, a + b - 1.0),
        lambda a, b: f"max(0.0, {a} + {b} - 1.0)",
        "BDIF",
        "bounded_difference",
    ),
    Norm(
        "drastic_product",
        "t",
        _drastic_product,
        lambda a, b: f"_dprod({a}, {b})",
        "DPROD",
        "drastic_product",
    ),
    Norm(
        "einstein_product",
        "t",
        lambda a, b: a * b / (2.0 - (a + b - a * b)),
        lambda a, b: f"(({a}) * ({b}) / (2.0 - (({a}) + ({b}) - ({a}) * ({b}))))",
        "EPROD",
        "einstein_product",
    ),
    Norm(
        "hamacher_product",
        "t",
        _hamacher_product,
        lambda a, b: f"_hprod({a}, {b})",
        "HPROD",
        "hamacher_product",
    ),
    Norm(
        "nilpotent_minimum",
        "t",
        lambda a, b: np.where(a + b > 1.0, np.minimum(a, b), 0.0),
        lambda a, b: f"_nmin({a}, {b})",
        "NMIN",
        "nilpotent_minimum",
    ),
    Norm("max", "s", np.maximum, lambda a, b: f"max({a}, {b})", "MAX", "max"),
    Norm(
        "probabilistic_sum",
        "s",
        lambda a, b: a + b - a * b,
        lambda a, b: f"(({a}) + ({b}) - ({a}) * ({b}))",
        "ASUM",
        "probor",
    ),
    Norm(
        "bounded_sum",
        "s",
        lambda a, b: np.minimum(1.0, a + b),
        lambda a, b: f"min(1.0, {a} + {b})",
        "BSUM",
        "bounded_sum",
    ),
    Norm("drastic_sum", "s", _drastic_sum, lambda a, b: f"_dsum({a}, {b})", "DSUM", "drastic_sum"),
    Norm(
        "einstein_sum",
        "s",
        lambda a, b: (a + b) / (1.0 + a * b),
        lambda a, b: f"((({a}) + ({b})) / (1.0 + ({a}) * ({b})))",
        "ESUM",
        "einstein_sum",
    ),
    Norm(
        "hamacher_sum", "s", _hamacher_sum, lambda a, b: f"_hsum({a}, {b})", "HSUM", "hamacher_sum"
    ),
    Norm(
        "nilpotent_maximum",
        "s",
        lambda a, b: np.where(a + b < 1.0, np.maximum(a, b), 1.0),
        lambda a, b: f"_nmax({a}, {b})",
        "NMAX",
        "nilpotent_maximum",
    ),
    # fuzzylite's NormalizedSum and jFuzzyLogic's NSUM: (a + b) / max(1, a + b).
    Norm(
        "normalized_sum",
        "s",
        lambda a, b: (a + b) / np.maximum(1.0, a + b),
        lambda a, b: f"(({a}) + ({b})) / max(1.0, ({a}) + ({b}))",
        "NSUM",
        "normalized_sum",
    ),
    # Aggregation only: the plain (unbounded) sum MATLAB uses for 'sum'.
    Norm("sum", "s", np.add, lambda a, b: f"({a} + {b})", "SUM", "sum"),
]

NORMS: dict[str, Norm] = {n.name: n for n in _NORMS}

_ALIASES = {
    "minimum": "min",
    "product": "prod",
    "algebraic_product": "prod",
    "algebraicproduct": "prod",
    "bdif": "bounded_difference",
    "boundeddifference": "bounded_difference",
    "dprod": "drastic_product",
    "drasticproduct": "drastic_product",
    "eprod": "einstein_product",
    "einsteinproduct": "einstein_product",
    "hprod": "hamacher_product",
    "hamacherproduct": "hamacher_product",
    "maximum": "max",
    "asum": "probabilistic_sum",
    "probor": "probabilistic_sum",
    "algebraic_sum": "probabilistic_sum",
    "algebraicsum": "probabilistic_sum",
    "bsum": "bounded_sum",
    "boundedsum": "bounded_sum",
    "dsum": "drastic_sum",
    "drasticsum": "drastic_sum",
    "esum": "einstein_sum",
    "einsteinsum": "einstein_sum",
    "hsum": "hamacher_sum",
    "hamachersum": "hamacher_sum",
    "unboundedsum": "sum",
    "unbounded_sum": "sum",
    "nmin": "nilpotent_minimum",
    "nilpotentminimum": "nilpotent_minimum",
    "nmax": "nilpotent_maximum",
    "nilpotentmaximum": "nilpotent_maximum",
    "nsum": "normalized_sum",
    "normalizedsum": "normalized_sum",
}


def get(name: str, kind: str, role: str) -> Norm:
    """Look up a norm by any of its names; `kind` is "t" or "s", `role` names it in errors."""
    key = name.strip().lower()
    key = _ALIASES.get(key, key)
    norm = NORMS.get(key)
    allowed = sorted(
        n.name for n in _NORMS if n.kind == kind and (n.name != "sum" or role == "aggregation")
    )
    if norm is None or norm.name not in allowed:
        raise DefinitionError(f"unknown {role} operator {name!r}; valid: {', '.join(allowed)}")
    return norm
