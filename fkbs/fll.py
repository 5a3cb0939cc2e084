"""FLL, the FuzzyLite Language: import and export.

    Engine: SimpleDimmer
    InputVariable: Ambient
      range: 0.000 1.000
      term: DARK Triangle 0.000 0.250 0.500
    OutputVariable: Power
      range: 0.000 1.000
      aggregation: Maximum
      defuzzifier: Centroid 200
      default: nan
      term: LOW Triangle 0.000 0.250 0.500
    RuleBlock:
      conjunction: none
      implication: Minimum
      activation: General
      rule: if Ambient is DARK then Power is HIGH

One `key: value` a line, `#` starts a comment. Terms take fuzzylite's class names and parameter
orders (see `fkbs.dialects.FUZZYLITE_TERMS`); norms fuzzylite's class names. FLL carries fuzzylite's
semantics, as its FCL does: a weighted output accumulates each term's activations (by a sum when it
has no aggregation), and `WeightedAverage` over monotonic terms is Tsukamoto's. The resolution
after an integral defuzzifier is kept on the output; it is used only under
`discretisation="fuzzylite"`. Variable descriptions are not kept. fkbs refuses what it cannot
evaluate: disabled components, term heights other than 1, activation methods other than General.
"""

from __future__ import annotations

import math
from typing import NoReturn

from . import dialects as _dialects
from .engine import Engine
from .errors import DefinitionError, ExportError, FileFormatError, FKBSError, RuleSyntaxError
from .fcl import (
    antecedent_text,
    check_weighted,
    fmt,
    fuzzylite_linear,
    fuzzylite_parameters,
    fuzzylite_term,
)
from .rules import PERMISSIVE, parse_rule
from .terms import Function
from .variables import InputVariable, OutputVariable

_DEFUZZIFIERS = {
    "Centroid": "centroid",
    "Bisector": "bisector",
    "MeanOfMaximum": "mom",
    "SmallestOfMaximum": "som",
    "LargestOfMaximum": "lom",
    "WeightedAverage": "weighted_average",
    "WeightedSum": "weighted_sum",
}
_DEFUZZIFIER_CLASS = {v: k for k, v in _DEFUZZIFIERS.items()}
_WEIGHTED_TYPES = ("Automatic", "TakagiSugeno", "Tsukamoto")


class _Component:
    def __init__(self, key: str, value: str, line: int):
        self.key = key
        self.name = value
        self.line = line
        self.items: list[tuple[str, str, int, int]] = []  # key, value, line, column of value


def _lines(text: str, path):
    """(key, value, line, column of value) for each line that says something."""
    for n, raw in enumerate(text.splitlines(), start=1):
        line = raw.split("#", 1)[0].rstrip()
        if not line.strip():
            continue
        key, sep, value = line.partition(":")
        if not sep:
            raise FileFormatError(f"expected 'key: value', got {line.strip()!r}", n, path)
        start = len(key) + 1
        column = start + len(value) - len(value.lstrip()) + 1
        yield key.strip(), value.strip(), n, column


def _components(text: str, path) -> list[_Component]:
    out: list[_Component] = []
    for key, value, n, column in _lines(text, path):
        if key in ("Engine", "InputVariable", "OutputVariable", "RuleBlock"):
            out.append(_Component(key, value, n))
        elif not out:
            raise FileFormatError(f"{key!r} before any Engine, variable or rule block", n, path)
        else:
            out[-1].items.append((key, value, n, column))
    return out


def _fail(message, line, path) -> NoReturn:
    raise FileFormatError(message, line, path)


def _boolean(value, line, path) -> bool:
    if value not in ("true", "false"):
        _fail(f"expected true or false, got {value!r}", line, path)
    return value == "true"


def _number(value, line, path) -> float:
    try:
        return float(value)
    except ValueError:
        _fail(f"expected a number, got {value!r}", line, path)


def _norm(value, line, path):
    if value == "none":
        return None
    name = _dialects.FUZZYLITE_NORMS.get(value)
    if name is None:
        _fail(f"unknown norm {value!r}; valid: {', '.join(_dialects.FUZZYLITE_NORMS)}", line, path)
    return name


def _term(value, line, path):
    name, _, rest = value.partition(" ")
    cls, _, params = rest.strip().partition(" ")
    if not name or not cls:
        _fail(f"expected 'term: name Class parameters', got {value!r}", line, path)
    if cls not in _dialects.FUZZYLITE_TERMS:
        _fail(
            f"unknown term {cls!r} for {name!r}; valid: {', '.join(_dialects.FUZZYLITE_TERMS)}",
            line,
            path,
        )
    kind, order = _dialects.FUZZYLITE_TERMS[cls]
    try:
        if kind == "function":
            return Function(name, params)
        numbers = [_number(p, line, path) for p in params.split()]
        return fuzzylite_term(kind, order, name, numbers)
    except FKBSError as exc:
        raise FileFormatError(str(exc), line, path) from None


def loads_fll(text: str, *, path: str | None = None, errors: list | None = None) -> Engine:
    """Build an engine from FLL text. With `errors`, bad rules are collected and skipped."""
    components = _components(text.lstrip("\ufeff"), path)
    name, description = "engine", ""
    inputs: list[_Component] = []
    outputs: list[_Component] = []
    blocks: list[_Component] = []
    for c in components:
        if c.key == "Engine":
            name = c.name or name
            for key, value, n, _ in c.items:
                if key != "description":
                    _fail(f"{key!r} does not belong to the Engine", n, path)
                description = value
        elif c.key == "RuleBlock":
            blocks.append(c)
        else:
            (inputs if c.key == "InputVariable" else outputs).append(c)
    notes: list[str] = []
    built_in = [_input(c, path, notes) for c in inputs]
    built_out = [_output(c, path, len(built_in), notes) for c in outputs]
    settings: dict = {}
    rules = []
    in_terms = {v.name: v.term_names() for v in built_in}
    out_terms = {v.name: v.term_names() for v in built_out}
    for block in blocks:
        for key, value, n, column in block.items:
            if key in ("conjunction", "disjunction", "implication"):
                norm = _norm(value, n, path)
                role = {"conjunction": "conjunction", "disjunction": "disjunction"}.get(
                    key, "implication"
                )
                if norm is not None and settings.setdefault(role, norm) != norm:
                    _fail(f"rule blocks disagree on {role} ({settings[role]} vs {norm})", n, path)
            elif key == "activation":
                if value not in ("General", "none", ""):
                    _fail(f"activation {value!r} is not supported; use General", n, path)
            elif key == "enabled":
                if not _boolean(value, n, path):
                    _fail("a disabled rule block is not supported: remove it", n, path)
            elif key == "rule":
                try:
                    rule = parse_rule(value, in_terms, out_terms, n, column, syntax=PERMISSIVE)
                    rules.append(_dialects.fuzzylite_rule(rule))
                except RuleSyntaxError as exc:
                    if errors is None:
                        if path:
                            exc.args = (f"{path}:{exc.args[0]}",)
                        raise
                    errors.append(exc)
            elif key != "description":
                _fail(f"{key!r} does not belong to a RuleBlock", n, path)
    try:
        engine = Engine(built_in, built_out, rules, name=name, description=description, **settings)
    except FKBSError as exc:
        raise FileFormatError(str(exc), 0, path) from None
    engine.dialect = "fuzzylite"
    engine.notes = notes
    return engine


def _variable_items(c: _Component, path, allowed: tuple[str, ...], notes: list[str]):
    found: dict = {"terms": []}
    for key, value, n, _ in c.items:
        if key == "term":
            found["terms"].append(_term(value, n, path))
        elif key == "enabled":
            if not _boolean(value, n, path):
                _fail(f"disabled variable {c.name!r} is not supported: remove it", n, path)
        elif key == "range":
            parts = value.split()
            if len(parts) != 2:
                _fail(f"expected a range of two numbers, got {value!r}", n, path)
            found["range"] = (_number(parts[0], n, path), _number(parts[1], n, path), n)
        elif key in allowed:
            found[key] = (value, n)
        elif key != "description":
            _fail(f"{key!r} does not belong to {c.key} {c.name}", n, path)
    if "range" not in found:
        _fail(f"{c.key} {c.name} has no range", c.line, path)
    found["terms"] = _dialects.unique_terms(c.name, found["terms"], notes)
    return found


def _input(c: _Component, path, notes) -> InputVariable:
    found = _variable_items(c, path, ("lock-range",), notes)
    lo, hi, _ = found["range"]
    try:
        return InputVariable(c.name, lo, hi, found["terms"])
    except DefinitionError as exc:
        raise FileFormatError(str(exc), c.line, path) from None


def _output(c: _Component, path, n_inputs: int, notes) -> OutputVariable:
    keys = ("lock-range", "aggregation", "accumulation", "defuzzifier", "default")
    found = _variable_items(c, path, (*keys, "lock-previous", "lock-valid"), notes)
    lo, hi, _ = found["range"]
    terms = [fuzzylite_linear(t, n_inputs) if t.kind == "linear" else t for t in found["terms"]]
    method, resolution, tsukamoto = "centroid", None, False
    if "defuzzifier" in found:
        value, n = found["defuzzifier"]
        cls, _, param = value.partition(" ")
        if cls not in _DEFUZZIFIERS:
            _fail(f"unknown defuzzifier {cls!r}; valid: {', '.join(_DEFUZZIFIERS)}", n, path)
        method = _DEFUZZIFIERS[cls]
        param = param.strip()
        if method in ("weighted_average", "weighted_sum"):
            if param and param not in _WEIGHTED_TYPES:
                _fail(f"unknown type {param!r}; valid: {', '.join(_WEIGHTED_TYPES)}", n, path)
            monotonic = bool(terms) and all(t.monotonic for t in terms)
            tsukamoto = param == "Tsukamoto" or (param in ("", "Automatic") and monotonic)
        elif param:
            resolution = int(_number(param, n, path))
    elif terms and all(t.sugeno or t.kind == "singleton" for t in terms):
        method = "weighted_average"
    agg_value, agg_line = found.get("aggregation") or found.get("accumulation") or ("none", 0)
    aggregation = _norm(agg_value, agg_line, path)
    if aggregation is None and method in ("weighted_average", "weighted_sum"):
        aggregation = "sum"  # fuzzylite adds up a weighted term's activations when none is given
    flags = {}
    for key, attr in (
        ("lock-range", "lock_range"),
        ("lock-previous", "lock_previous"),
        ("lock-valid", "lock_previous"),
    ):
        if key in found:
            value, n = found[key]
            flags[attr] = _boolean(value, n, path)
    default = math.nan
    if "default" in found:
        value, n = found["default"]
        default = _number(value, n, path)
    try:
        return OutputVariable(
            c.name,
            lo,
            hi,
            terms,
            method,
            default,
            aggregation=aggregation,
            tsukamoto=tsukamoto,
            resolution=resolution,
            **flags,
        )
    except DefinitionError as exc:
        raise FileFormatError(str(exc), c.line, path) from None


def dumps_fll(engine: Engine) -> str:
    """FLL text for `engine`; `loads_fll` reads it back into an engine that evaluates the same.
    Raises `ExportError` for what fuzzylite cannot say."""
    out = [f"Engine: {engine.name}"]
    if engine.description:
        out.append(f"description: {engine.description}")
    for v in engine.inputs:
        out += [
            f"InputVariable: {v.name}",
            "  enabled: true",
            f"  range: {fmt(v.minimum)} {fmt(v.maximum)}",
            "  lock-range: false",
        ]
        out += [f"  term: {_term_text(t)}" for t in v.terms]
    for o in engine.outputs:
        out += _output_text(engine, o)
    out += [
        "RuleBlock: rules",
        "  enabled: true",
        f"  conjunction: {_dialects.FUZZYLITE_NORM_CLASS[engine.conjunction.name]}",
        f"  disjunction: {_dialects.FUZZYLITE_NORM_CLASS[engine.disjunction.name]}",
        f"  implication: {_dialects.FUZZYLITE_NORM_CLASS[engine.implication.name]}",
        "  activation: General",
    ]
    for r in engine.rules:
        for piece in _dialects.fuzzylite_pieces(r):
            out.append(f"  rule: {_rule(piece)}")
    return "\n".join(out) + "\n"


def _term_text(t) -> str:
    if t.kind == "points":
        pts = " ".join(f"{fmt(x)} {fmt(y)}" for x, y in t.points())
        return f"{t.name} Discrete {pts}"
    if t.kind == "function":
        return f"{t.name} Function {t.formula.text}"
    if t.kind not in _dialects.FUZZYLITE_CLASS:
        raise ExportError(f"term {t.name!r} ({t.kind}) has no fuzzylite form")
    params = " ".join(fmt(p).lower() for p in fuzzylite_parameters(t))
    return f"{t.name} {_dialects.FUZZYLITE_CLASS[t.kind]} {params}".rstrip()


def _output_text(engine: Engine, v: OutputVariable) -> list[str]:
    check_weighted(v, "fuzzylite")
    weighted = v.weighted or v.is_sugeno
    if weighted:
        if v.tsukamoto and v.aggregation is None:
            raise ExportError(
                f"output {v.name!r}: fuzzylite accumulates a term's activations before inverting "
                "it; give the output an aggregation"
            )
        norm = v.aggregation
        if norm is not None and norm.name == "sum":
            norm = None  # fuzzylite sums a weighted output's activations when it names none
        kind = "Tsukamoto" if v.tsukamoto else "TakagiSugeno"
        defuzzifier = f"{_DEFUZZIFIER_CLASS[v.defuzzifier]} {kind}"
    else:
        norm = engine.aggregation_of(v)
        defuzzifier = _DEFUZZIFIER_CLASS[v.defuzzifier]
        if v.resolution is not None:
            defuzzifier += f" {v.resolution}"
    aggregation = "none" if norm is None else _dialects.FUZZYLITE_NORM_CLASS[norm.name]
    lines = [
        f"OutputVariable: {v.name}",
        "  enabled: true",
        f"  range: {fmt(v.minimum)} {fmt(v.maximum)}",
        f"  lock-range: {'true' if v.lock_range else 'false'}",
        f"  aggregation: {aggregation}",
        f"  defuzzifier: {defuzzifier}",
        f"  default: {fmt(v.default).lower()}",
        f"  lock-previous: {'true' if v.lock_previous else 'false'}",
    ]
    return lines + [f"  term: {_term_text(t)}" for t in v.terms]


def _rule(rule) -> str:
    ante = antecedent_text(rule.antecedent, "fuzzylite")
    cons = " and ".join(" ".join([c.variable, "is", *c.hedges, c.term]) for c in rule.consequents)
    weight = "" if rule.weight == 1.0 else f" with {fmt(rule.weight)}"
    return f"if {ante} then {cons}{weight}"
