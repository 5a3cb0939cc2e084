"""Lint a rule base: unknown and unused names, rules that never fire, conflicts, coverage gaps,
and the choices its file's dialect made (as notes).

`lint(engine, load_errors)` returns `Finding`s. "Never fires" and coverage gaps are found by
evaluating the rule base on a sample of the input space: every input's range ends and term
breakpoints, the midpoints between them, and an even spread — the full grid when it is small, a
seeded random sample of it otherwise — so they are strong hints, reported with example points.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass

import numpy as np

from .engine import Engine
from .rules import And, Not, Proposition, Rule, propositions

MAX_POINTS = 200_000


@dataclass(frozen=True)
class Finding:
    level: str  # "error", "warning" or "info"
    code: str
    message: str

    def __str__(self) -> str:
        return f"{self.level}: {self.code}: {self.message}"


def _axis(v, n_even=21) -> np.ndarray:
    pts = {v.minimum, v.maximum}
    for t in v.terms:
        pts.update(x for x in t.breakpoints() if v.minimum <= x <= v.maximum)
    pts.update(np.linspace(v.minimum, v.maximum, n_even).tolist())
    xs = np.array(sorted(pts))
    mids = 0.5 * (xs[1:] + xs[:-1])
    return np.unique(np.concatenate([xs, mids]))


def sample_space(
    engine: Engine, max_points: int = MAX_POINTS, seed: int = 0
) -> dict[str, np.ndarray]:
    if not engine.inputs:
        return {}
    axes = [_axis(v) for v in engine.inputs]
    total = math.prod(len(a) for a in axes)
    cols: np.ndarray | list[np.ndarray]  # one column of values per input
    if total <= max_points:
        grid = np.array(list(itertools.product(*axes))) if len(axes) > 1 else axes[0][:, None]
        cols = grid.T
    else:
        rng = np.random.default_rng(seed)
        cols = [a[rng.integers(0, len(a), max_points)] for a in axes]
    return {v.name: np.asarray(c, dtype=float) for v, c in zip(engine.inputs, cols, strict=True)}


def _canonical(node) -> str:
    if isinstance(node, Proposition):
        return node.text()
    if isinstance(node, Not):
        return f"NOT ({_canonical(node.operand)})"
    word = " AND " if isinstance(node, And) else " OR "
    return "(" + word.join(sorted(_canonical(o) for o in node.operands)) + ")"


def _point(engine, sample, i) -> str:
    return ", ".join(f"{v.name}={float(sample[v.name][i]):g}" for v in engine.inputs)


def lint(engine: Engine, load_errors=()) -> list[Finding]:
    findings = [Finding("error", "syntax", str(e)) for e in load_errors]
    # what the file's dialect decided where the dialects disagree
    findings += [Finding("info", "dialect", note) for note in engine.notes]
    rules: list[Rule] = engine.rules
    used_in = {(p.variable, p.term) for r in rules for p in propositions(r.antecedent)}
    used_out = {(c.variable, c.term) for r in rules for c in r.consequents}
    for v in engine.inputs:
        if not any(var == v.name for var, _ in used_in):
            findings.append(
                Finding("warning", "unused-input", f"input {v.name!r} is used by no rule")
            )
            continue
        for t in v.terms:
            if (v.name, t.name) not in used_in:
                findings.append(
                    Finding("info", "unused-term", f"term {v.name}.{t.name} is used by no rule")
                )
    for o in engine.outputs:
        if not any(var == o.name for var, _ in used_out):
            findings.append(
                Finding(
                    "warning",
                    "unused-output",
                    f"output {o.name!r} is concluded by no rule (always default)",
                )
            )
            continue
        for t in o.terms:
            if (o.name, t.name) not in used_out:
                findings.append(
                    Finding(
                        "info", "unused-term", f"term {o.name}.{t.name} is concluded by no rule"
                    )
                )

    groups: dict[str, list[int]] = {}
    for i, r in enumerate(rules):
        groups.setdefault(_canonical(r.antecedent), []).append(i)
    for idx in groups.values():
        for i, j in itertools.combinations(idx, 2):
            a, b = rules[i], rules[j]
            ca = {c.variable: c.term for c in a.consequents}
            cb = {c.variable: c.term for c in b.consequents}
            clash = sorted(v for v in ca.keys() & cb.keys() if ca[v] != cb[v])
            if clash:
                what = ", ".join(f"{v} IS {ca[v]} vs {cb[v]}" for v in clash)
                findings.append(
                    Finding(
                        "warning",
                        "conflict",
                        f"rules {i + 1} and {j + 1} have the same antecedent but conclude {what}",
                    )
                )
            elif ca == cb:
                findings.append(
                    Finding("warning", "duplicate", f"rules {i + 1} and {j + 1} are the same rule")
                )

    if not rules:
        findings.append(Finding("warning", "no-rules", "the rule base has no rules"))
        return findings
    sample = sample_space(engine)
    n = len(next(iter(sample.values()))) if sample else 1
    xs = [np.clip(sample[name], lo, hi) for name, lo, hi in engine._in_specs]
    strengths, _ = engine._vcore(n, *xs)
    S = np.stack([np.broadcast_to(s, (n,)) for s in strengths], axis=1)
    for i, r in enumerate(rules):
        if r.weight == 0:
            findings.append(
                Finding("warning", "never-fires", f"rule {i + 1} has weight 0: {r.text}")
            )
        elif not (S[:, i] > 0).any():
            findings.append(
                Finding(
                    "warning",
                    "never-fires",
                    f"rule {i + 1} fires nowhere on {n} sample points: {r.text}",
                )
            )
    none = ~(S > 0).any(axis=1)
    if none.any():
        ex = "; ".join(_point(engine, sample, k) for k in np.flatnonzero(none)[:3])
        findings.append(
            Finding(
                "warning",
                "coverage-gap",
                f"no rule fires on {int(none.sum())} of {n} sample points ({none.mean():.1%}), "
                f"e.g. {ex}",
            )
        )
    for o in engine.outputs:
        idx = [i for i, r in enumerate(rules) if any(c.variable == o.name for c in r.consequents)]
        if not idx:
            continue
        gap = ~(S[:, idx] > 0).any(axis=1) & ~none
        if gap.any():
            ex = "; ".join(_point(engine, sample, k) for k in np.flatnonzero(gap)[:3])
            findings.append(
                Finding(
                    "warning",
                    "coverage-gap",
                    f"output {o.name!r} gets its default on {int(gap.sum())} of {n} sample points "
                    f"({gap.mean():.1%}) where other rules fire, e.g. {ex}",
                )
            )
    return findings
