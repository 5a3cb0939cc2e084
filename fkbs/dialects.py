"""Dialects: what IEC 61131-7 FCL, jFuzzyLogic and fuzzylite mean where they disagree.

The same FCL text can mean different systems. A file's dialect decides, as follows ("iec" is
IEC 61131-7 as fkbs has always read it; jFuzzyLogic's and fuzzylite's choices are theirs):

* A variable without RANGE — iec and fuzzylite: the span of its terms' breakpoints; jFuzzyLogic:
  the union of its terms' supports, a gaussian counting mean +- 4 sigma, a sigmoid
  inflection +- 9 / |gain|, a bell centre +- a * 999^(1 / 2b), a cosine its width. jFuzzyLogic
  also drops a range given in VAR_OUTPUT (only DEFUZZIFY's counts).
* ACCU absent — iec and fuzzylite: MAX; jFuzzyLogic: SUM. ACCU goes in the RULEBLOCK (all
  outputs) or a DEFUZZIFY (one output) for iec, in the RULEBLOCK (for the outputs its rules
  conclude) for jFuzzyLogic, in the DEFUZZIFY for fuzzylite.
* COGS with several rules on one singleton — iec: each rule weighs on its own; jFuzzyLogic and
  fuzzylite: the singleton's activations accumulate first, with ACCU (fuzzylite: a sum if none).
* AND and OR — iec: the one not given is the other's De Morgan dual; jFuzzyLogic: each sets both,
  in pairs (MIN/MAX, PROD/ASUM, BDIF/BSUM, DMIN/DMAX, NIPMIN/NIPMAX, HAMACHER/EINSTEIN);
  fuzzylite: independent. AND binds tighter than OR, except in jFuzzyLogic, where they share a
  level and apply left to right.
* DSIGM — |s1 - s2| (iec, fuzzylite, MATLAB); max(s1 - s2, 0) (jFuzzyLogic).
* DEFAULT absent — NaN; jFuzzyLogic then keeps the previous value (as with NC), fuzzylite does
  with `| NC`; iec refuses NC.
* A rule ends at `;`, or in fuzzylite at the end of its line; fuzzylite's consequent hedges carry
  on to the consequents after them.
* Term names — iec: trian, trape, gauss, ... (and MATLAB's, and fuzzylite's Triangle...);
  jFuzzyLogic: TRIAN, TRAPE, GAUSS, GAUSS2, GBELL, SIGM, DSIGM, COSINE, FUNCTION; fuzzylite: its
  classes, with fuzzylite's parameter order.

`detect_fcl(text)` names the dialect a file is written in, with the reasons; readers take an
explicit `dialect=` instead when the caller knows better. This module also holds each dialect's
vocabulary (term names and parameter orders, norm names) that its readers and writers share.
"""

from __future__ import annotations

import copy
import math
import re

from .errors import FileFormatError
from .rules import Consequent, Rule

DIALECTS = ("iec", "jfuzzylogic", "fuzzylite")

# fuzzylite class -> (fkbs kind, index of each fkbs parameter in fuzzylite's parameter list)
FUZZYLITE_TERMS: dict[str, tuple[str, tuple[int, ...] | None]] = {
    "Triangle": ("triangle", None),
    "Trapezoid": ("trapezoid", None),
    "Rectangle": ("rectangle", None),
    "Discrete": ("points", None),
    "Gaussian": ("gaussian", None),
    "GaussianProduct": ("gauss2", None),
    "Bell": ("bell", (1, 2, 0)),  # center width slope -> a = width, b = slope, c = center
    "Sigmoid": ("sigmoid", (1, 0)),  # inflection slope -> a = slope, c = inflection
    "SigmoidDifference": ("dsigmoid", (1, 0, 2, 3)),  # left rising falling right
    "SigmoidProduct": ("psigmoid", (1, 0, 2, 3)),
    "SShape": ("sshape", None),
    "ZShape": ("zshape", None),
    "PiShape": ("pishape", None),
    "Ramp": ("ramp", None),
    "Spike": ("spike", None),
    "Cosine": ("cosine", None),
    "Concave": ("concave", None),
    "Binary": ("binary", None),
    "Arc": ("arc", None),
    "SemiEllipse": ("semiellipse", None),
    "Constant": ("constant", None),
    "Linear": ("linear", None),
    "Function": ("function", None),
}
FUZZYLITE_CLASS = {kind: cls for cls, (kind, _) in FUZZYLITE_TERMS.items()}
FUZZYLITE_CLASS["singleton"] = "Constant"

# fuzzylite norm classes (as FLL names them) -> fkbs norm
FUZZYLITE_NORMS = {
    "Minimum": "min",
    "AlgebraicProduct": "prod",
    "BoundedDifference": "bounded_difference",
    "DrasticProduct": "drastic_product",
    "EinsteinProduct": "einstein_product",
    "HamacherProduct": "hamacher_product",
    "NilpotentMinimum": "nilpotent_minimum",
    "Maximum": "max",
    "AlgebraicSum": "probabilistic_sum",
    "BoundedSum": "bounded_sum",
    "DrasticSum": "drastic_sum",
    "EinsteinSum": "einstein_sum",
    "HamacherSum": "hamacher_sum",
    "NilpotentMaximum": "nilpotent_maximum",
    "NormalizedSum": "normalized_sum",
    "UnboundedSum": "sum",
}
FUZZYLITE_NORM_CLASS = {v: k for k, v in FUZZYLITE_NORMS.items()}

# jFuzzyLogic: each AND or OR statement sets both connectives.
JFUZZYLOGIC_AND = {
    "MIN": ("min", "max"),
    "PROD": ("prod", "probabilistic_sum"),
    "BDIF": ("bounded_difference", "bounded_sum"),
    "DMIN": ("drastic_product", "drastic_sum"),
    "NIPMIN": ("nilpotent_minimum", "nilpotent_maximum"),
    "HAMACHER": ("hamacher_product", "einstein_sum"),
}
JFUZZYLOGIC_OR = {
    "MAX": "MIN",
    "ASUM": "PROD",
    "BSUM": "BDIF",
    "DMAX": "DMIN",
    "NIPMAX": "NIPMIN",
    "EINSTEIN": "HAMACHER",
}
JFUZZYLOGIC_ACCU = {
    "MAX": "max",
    "BSUM": "bounded_sum",
    "NSUM": "normalized_sum",
    "PROBOR": "probabilistic_sum",
    "SUM": "sum",
}
JFUZZYLOGIC_ACT = {"MIN": "min", "PROD": "prod"}

# Signs read in the code, comments removed; the comment signs are read in the raw text.
_JFL_COMMENTS = [(r"/\*", "C-style /* */ comments")]
_JFL_SIGNS = [
    (r"(?i)\bFUNCTION\s+\(|:=\s*FUNCTION\b", "FUNCTION terms"),
    (r"(?i)\bCOGF\b", "METHOD : COGF"),
    (r"(?i):=\s*COSINE\b", "COSINE terms"),
    (r"(?i):=\s*SINGLETONS\b", "SINGLETONS terms"),
    (r"(?i):\s*(DMIN|DMAX|NIPMIN|NIPMAX|HAMACHER|EINSTEIN|PROBOR)\s*;", "jFuzzyLogic norm names"),
    (r"(?is)VAR_(INPUT|OUTPUT)\b(?:(?!END_VAR).)*?;\s*RANGE\s*:=", "RANGE after a declaration"),
    (r"(?i)\bDEFAULT\s*=\s*[-+\d.]", "DEFAULT = value"),
]
_FL_COMMENTS = [(r"(?i)(//|#)[^\n]*fuzzylite", "a comment naming fuzzylite")]
_FL_SIGNS = [
    (r"(?im)^\s*LOCK\s*:", "LOCK"),
    (r"(?im)^\s*ENABLED\s*:", "ENABLED"),
    (r"(?i)\bCOGSS\b", "METHOD : COGSS"),
    (r"(?i)\|\s*NC\b", "DEFAULT := value | NC"),
]


def _open_rules(text: str) -> bool:
    """Whether a RULE line lacks its ';' and the next line starts another RULE or ends the block:
    fuzzylite writes one rule a line, without the ';'."""
    lines = [ln.split("//")[0].strip() for ln in text.splitlines()]
    lines = [ln for ln in lines if ln]
    for here, after in zip(lines, lines[1:], strict=False):
        opens = re.match(r"(?i)RULE\s+\w+\s*:", here) and not here.endswith(";")
        if opens and re.match(r"(?i)(RULE\s|END_RULEBLOCK)", after):
            return True
    return False


def _strip_comments(text: str) -> str:
    text = re.sub(r"(?s)\(\*.*?\*\)|/\*.*?\*/", " ", text)
    return re.sub(r"(//|#)[^\n]*", " ", text)


def _ranges_missing(code: str) -> bool:
    """Whether some FUZZIFY or DEFUZZIFY block, and its declaration, give no RANGE: fkbs and
    fuzzylite always write one, jFuzzyLogic derives it from the terms."""
    declared = {m.group(1) for m in re.finditer(r"(?i)\b(\w+)\s*:\s*REAL\s*(?:;\s*)?RANGE\b", code)}
    for m in re.finditer(r"(?is)\b(DE)?FUZZIFY\s+(\w+)(.*?)\bEND_(?:DE)?FUZZIFY\b", code):
        if m.group(2) not in declared and not re.search(r"(?i)\bRANGE\b", m.group(3)):
            return True
    return False


def detect_fcl(text: str) -> tuple[str, list[str]]:
    """The dialect an FCL text is written in, and the signs that gave it away."""
    code = _strip_comments(text)
    jfl = [why for pattern, why in _JFL_COMMENTS if re.search(pattern, text)]
    jfl += [why for pattern, why in _JFL_SIGNS if re.search(pattern, code)]
    blocks = len(re.findall(r"(?im)^\s*FUNCTION_BLOCK\b", code))
    if blocks > 1:
        jfl.append(f"{blocks} function blocks")
    if _ranges_missing(code):
        jfl.append("variables without RANGE")
    fl = [why for pattern, why in _FL_COMMENTS if re.search(pattern, text)]
    fl += [why for pattern, why in _FL_SIGNS if re.search(pattern, code)]
    if _open_rules(text):
        fl.append("rules without a closing ';'")
    if fl and len(fl) >= len(jfl):
        return "fuzzylite", fl
    if jfl:
        return "jfuzzylogic", jfl
    return "iec", []


def unique_terms(variable: str, terms: list, notes: list[str]) -> list:
    """fuzzylite lets one variable have several terms of one name, and a rule then reaches the
    first; fkbs names every term once, so the later ones are renamed (nothing reaches them)."""
    seen: dict[str, int] = {}
    out = []
    for t in terms:
        n = seen.get(t.name, 0) + 1
        seen[t.name] = n
        if n > 1:
            new = f"{t.name}_{n}"
            while any(o.name == new for o in terms):
                new += "_"
            notes.append(
                f"{variable}: a second term {t.name!r} renamed {new!r}; rules reach the first"
            )
            t = copy.copy(t)
            t.name = new
        out.append(t)
    return out


def fuzzylite_rule(rule: Rule) -> Rule:
    """fuzzylite passes a rule's strength through each consequent's hedges in turn and keeps the
    result for the next consequent (`then a is very x and b is y` gives b very(w) too); fkbs
    hedges each consequent on its own, so the reader spells the chain out."""
    chain: tuple[str, ...] = ()
    consequents: list[Consequent] = []
    for c in rule.consequents:
        chain = (*c.hedges, *chain)
        consequents.append(type(c)(c.variable, c.term, chain))
    return type(rule)(rule.antecedent, tuple(consequents), rule.weight)


def fuzzylite_pieces(rule: Rule) -> list[Rule]:
    """The rule as fuzzylite must read it back: each consequent's hedges written as what it adds
    to the hedges before it (the inverse of `fuzzylite_rule`). Where a consequent's hedges do not
    extend the previous ones, or an output comes again, the rule is cut in two, which evaluates
    the same."""
    pieces: list[list[Consequent]] = []
    current: list[Consequent] = []
    seen: set[str] = set()
    prev: tuple[str, ...] = ()
    for c in rule.consequents:
        chain = c.hedges
        extends = len(chain) >= len(prev) and chain[len(chain) - len(prev) :] == prev
        if current and (c.variable in seen or not extends):
            pieces.append(current)
            current, seen, prev = [], set(), ()
        delta = chain[: len(chain) - len(prev)]
        current.append(type(c)(c.variable, c.term, delta))
        seen.add(c.variable)
        prev = chain
    pieces.append(current)
    return [type(rule)(rule.antecedent, tuple(cs), rule.weight) for cs in pieces]


def known(dialect: str | None) -> str | None:
    """`dialect`, if it is one fkbs knows (None: tell it from the text)."""
    if dialect is not None and dialect not in DIALECTS:
        raise FileFormatError(f"unknown dialect {dialect!r}; valid: {', '.join(DIALECTS)}")
    return dialect


def jfuzzylogic_support(t) -> tuple[float, float]:
    """Where jFuzzyLogic takes a term to live when a variable has no RANGE (its estimateUniverse).

    NaN for a function term, whose position is only known once the inputs are.
    """
    kind, p = t.kind, t.params
    if kind in ("triangle", "trapezoid"):
        return p[0], p[-1]
    if kind == "gaussian":
        return p[0] - 4 * p[1], p[0] + 4 * p[1]
    if kind == "gauss2":
        return p[0] - 4 * p[1], p[2] + 4 * p[3]
    if kind == "bell":
        delta = 999.0 ** (1.0 / (2.0 * p[1])) * p[0]
        return p[2] - delta, p[2] + delta
    if kind == "sigmoid":
        return p[1] - 9.0 / abs(p[0]), p[1] + 9.0 / abs(p[0])
    if kind in ("dsigmoid", "dsigmoid_positive"):
        lows = (p[1] - 9.0 / abs(p[0]), p[3] - 9.0 / abs(p[2]))
        highs = (p[1] + 9.0 / abs(p[0]), p[3] + 9.0 / abs(p[2]))
        return min(lows), max(highs)
    if kind == "cosine":
        return p[0] - 0.5 * p[1], p[0] + 0.5 * p[1]
    if kind in ("singleton", "constant"):
        return p[0], p[0]
    if kind == "points":
        pts = t.points()
        return pts[0][0], pts[-1][0]
    if kind == "function":
        return math.nan, math.nan
    xs = t.breakpoints()
    return (min(xs), max(xs)) if xs else (math.nan, math.nan)
