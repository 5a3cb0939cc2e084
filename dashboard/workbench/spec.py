"""A rule base as plain data, so a browser can edit it: to and from fkbs engines and FCL.

A spec is JSON::

    {"name": "rna_baseline",
     "settings": {"conjunction": "min", "disjunction": "max", "implication": "min",
                  "aggregation": "max", "resolution": null},
     "inputs": [{"name": "emotion", "min": -1, "max": 1, "terms": [
         {"name": "negative", "kind": "trapezoid", "params": [-1, -1, -0.6, 0]}, ...]}],
     "outputs": [{"name": "nurse_call", "min": 0, "max": 1, "terms": [...],
                  "defuzzifier": "centroid", "default": 0}],
     "rules": [{"text": "IF emotion IS negative THEN nurse_call IS yes", "weight": 1.0,
                "enabled": true}],
     "labels": {"sound": {"label": "voice", "unit": "dB", "terms": {"low": "quiet"}}}}

An output's ``default`` is null for NaN (JSON has no NaN). Disabled rules have no meaning to
the engine; a version keeps them as ``// disabled rule N: ...;`` lines of its FCL, so a draft
started from it gets them back in place. ``labels`` are the words nurses read for the inputs
and their terms (``dashboard.labels``), only those an expert gave; they ride in the FCL as
``// label ...`` comment lines.
"""

import copy
import math
import re

import numpy as np

import fkbs
from dashboard import labels
from fkbs.rules import parse_rule
from fkbs.terms import make

DISABLED = re.compile(r"^\s*// disabled rule (\d+): (.*);\s*$", re.MULTILINE)
CURVE_POINTS = 201


def rule_line(rule: dict) -> str:
    """The rule as the engine reads it: its text, and ``WITH w`` unless the weight is 1."""
    weight = float(rule.get("weight", 1.0))
    return rule["text"] if weight == 1.0 else f"{rule['text']} WITH {weight!r}"


def _term_spec(term) -> dict:
    return {"name": term.name, "kind": term.kind, "params": list(term.params)}


def spec_from_engine(
    engine: fkbs.Engine, disabled: list[tuple[int, str]] = (), words: dict | None = None
) -> dict:
    rules = [{"text": r.text, "weight": 1.0, "enabled": True} for r in engine.rules]
    for rule in rules:
        split_weight(rule)
    for position, text in sorted(disabled):
        entry = {"text": text, "weight": 1.0, "enabled": False}
        split_weight(entry)
        rules.insert(min(position - 1, len(rules)), entry)
    return {
        "name": engine.name,
        "settings": {
            "conjunction": engine.conjunction.name,
            "disjunction": engine.disjunction.name,
            "implication": engine.implication.name,
            "aggregation": engine.aggregation.name,
            "resolution": engine.resolution,
        },
        "inputs": [
            {
                "name": v.name,
                "min": v.minimum,
                "max": v.maximum,
                "terms": [_term_spec(t) for t in v.terms],
            }
            for v in engine.inputs
        ],
        "outputs": [
            {
                "name": v.name,
                "min": v.minimum,
                "max": v.maximum,
                "terms": [_term_spec(t) for t in v.terms],
                "defuzzifier": v.defuzzifier,
                "default": None if math.isnan(v.default) else v.default,
            }
            for v in engine.outputs
        ],
        "rules": rules,
        "labels": labels.for_inputs(words or {}, [v.name for v in engine.inputs]),
    }


def split_weight(rule: dict) -> None:
    """Move a trailing ``WITH w`` of the text into the rule's weight."""
    match = re.search(r"\s+WITH\s+([-+0-9.eE]+)\s*$", rule["text"], re.IGNORECASE)
    if match:
        rule["weight"] = float(match.group(1))
        rule["text"] = rule["text"][: match.start()]


def make_term(term: dict):
    return make(term["kind"], term["name"], [float(p) for p in term["params"]])


def variables_from_spec(spec: dict):
    inputs = [
        fkbs.InputVariable(v["name"], v["min"], v["max"], [make_term(t) for t in v["terms"]])
        for v in spec["inputs"]
    ]
    outputs = [
        fkbs.OutputVariable(
            v["name"],
            v["min"],
            v["max"],
            [make_term(t) for t in v["terms"]],
            v.get("defuzzifier", "centroid"),
            math.nan if v.get("default") is None else v["default"],
        )
        for v in spec["outputs"]
    ]
    return inputs, outputs


def engine_from_spec(spec: dict) -> fkbs.Engine:
    """The engine of the spec's enabled rules; raises ``fkbs.FKBSError`` on any problem."""
    inputs, outputs = variables_from_spec(spec)
    settings = dict(spec.get("settings") or {})
    return fkbs.Engine(
        inputs,
        outputs,
        [rule_line(r) for r in spec["rules"] if r.get("enabled", True)],
        name=spec.get("name") or "rule_base",
        **settings,
    )


def fcl_from_spec(spec: dict) -> str:
    text = fkbs.dumps_fcl(engine_from_spec(spec))
    words = labels.fcl_lines(spec.get("labels") or {})
    if words:
        head, tail = text.split("\n", 1)
        text = "\n".join([head, *words, tail])
    disabled = [
        f"    // disabled rule {n}: {rule_line(r)};"
        for n, r in enumerate(spec["rules"], start=1)
        if not r.get("enabled", True)
    ]
    if disabled:
        head, tail = text.rsplit("END_RULEBLOCK", 1)
        text = head + "\n".join(disabled) + "\nEND_RULEBLOCK" + tail
    return text


def spec_from_fcl(text: str) -> dict:
    engine = fkbs.loads_fcl(text)
    disabled = [(int(n), rule) for n, rule in DISABLED.findall(text)]
    return spec_from_engine(engine, disabled, labels.parse(text))


def term_names(spec: dict, role: str) -> dict[str, list[str]]:
    return {v["name"]: [t["name"] for t in v["terms"]] for v in spec[role]}


def check_rule(spec: dict, text: str, line: int = 1):
    """Parse one rule against the spec's variables; raises ``fkbs.RuleSyntaxError``."""
    return parse_rule(text, term_names(spec, "inputs"), term_names(spec, "outputs"), line=line)


def variable(spec: dict, name: str) -> tuple[str, dict]:
    """(role, variable) of the input or output called ``name``; KeyError if there is none."""
    for role in ("inputs", "outputs"):
        for v in spec[role]:
            if v["name"] == name:
                return role, v
    raise KeyError(name)


def curve(term: dict, minimum: float, maximum: float) -> dict | None:
    """Points to draw a term with, from the engine's own membership function."""
    built = make_term(term)
    if built.sugeno:
        return None
    xs = np.linspace(minimum, maximum, CURVE_POINTS)
    breaks = [x for x in built.breakpoints() if minimum <= x <= maximum]
    xs = np.unique(np.concatenate([xs, np.asarray(breaks, dtype=float)]))
    return {"x": xs.tolist(), "y": built.membership(xs).tolist()}


def copy_spec(spec: dict) -> dict:
    return copy.deepcopy(spec)
