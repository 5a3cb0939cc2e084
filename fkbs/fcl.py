"""FCL (IEC 61131-7 Fuzzy Control Language) import and export.

Read: FUNCTION_BLOCK, VAR_INPUT / VAR_OUTPUT (`name : REAL;`, optionally `RANGE(lo .. hi)`),
FUZZIFY / DEFUZZIFY with `TERM name := ...;` (points `(x, y) (x, y) ...`, a bare number for a
singleton, or a named function: trian, trape, gauss, gauss2, gbell, sigm, dsigm, psigm, sshape,
zshape, pishape, rect, singleton, constant, linear — fuzzylite's and MATLAB's names are accepted
too), `RANGE := (lo .. hi);`, `METHOD : COG | COA | MM | LM | RM | COGS | WTSUM;`, `DEFAULT := value
| NAN;`, and RULEBLOCKs with `AND`, `OR`, `ACT`, `ACCU` and `RULE n : IF ... THEN ... [WITH w];`.
Comments `(* *)`, `//`, `#`. Several rule blocks are merged when their operators agree.
"""

from __future__ import annotations

import math

from . import norms as _norms
from . import terms as _terms
from .engine import Engine
from .errors import DefinitionError, FileFormatError, FKBSError, RuleSyntaxError, TermParameterError
from .rules import Token, parse_tokens, tokenize
from .variables import InputVariable, OutputVariable

FUNCTIONS = {
    "trian": "triangle",
    "triangle": "triangle",
    "trimf": "triangle",
    "trape": "trapezoid",
    "trapezoid": "trapezoid",
    "trapmf": "trapezoid",
    "gauss": "gaussian",
    "gaussian": "gaussian",
    "gauss2": "gauss2",
    "gaussianproduct": "gauss2",
    "gbell": "bell",
    "bell": "bell",
    "gbellmf": "bell",
    "sigm": "sigmoid",
    "sigmoid": "sigmoid",
    "sigmf": "sigmoid",
    "dsigm": "dsigmoid",
    "dsigmoid": "dsigmoid",
    "dsigmf": "dsigmoid",
    "psigm": "psigmoid",
    "psigmoid": "psigmoid",
    "psigmf": "psigmoid",
    "sshape": "sshape",
    "smf": "sshape",
    "zshape": "zshape",
    "zmf": "zshape",
    "pishape": "pishape",
    "pimf": "pishape",
    "rect": "rectangle",
    "rectangle": "rectangle",
    "singleton": "singleton",
    "constant": "constant",
    "linear": "linear",
}
_WRITE = {
    "triangle": "trian",
    "trapezoid": "trape",
    "gaussian": "gauss",
    "gauss2": "gauss2",
    "bell": "gbell",
    "sigmoid": "sigm",
    "dsigmoid": "dsigm",
    "psigmoid": "psigm",
    "sshape": "sshape",
    "zshape": "zshape",
    "pishape": "pishape",
    "rectangle": "rect",
    "constant": "constant",
    "linear": "linear",
}
METHODS = {
    "cog": "centroid",
    "centroid": "centroid",
    "coa": "bisector",
    "bisector": "bisector",
    "mm": "mom",
    "mom": "mom",
    "meanofmaximum": "mom",
    "lm": "som",
    "som": "som",
    "smallestofmaximum": "som",
    "rm": "lom",
    "lom": "lom",
    "largestofmaximum": "lom",
    "cogs": "weighted_average",
    "weightedaverage": "weighted_average",
    "wtaver": "weighted_average",
    "wtsum": "weighted_sum",
    "weightedsum": "weighted_sum",
}
_WRITE_METHOD = {
    "centroid": "COG",
    "bisector": "COA",
    "mom": "MM",
    "som": "LM",
    "lom": "RM",
    "weighted_average": "COGS",
    "weighted_sum": "WTSUM",
}
# IEC 61131-7 pairs each AND with its De Morgan dual when OR is not given.
_DUAL = {
    "min": "max",
    "prod": "probabilistic_sum",
    "bounded_difference": "bounded_sum",
    "drastic_product": "drastic_sum",
    "einstein_product": "einstein_sum",
    "hamacher_product": "hamacher_sum",
}


def fmt(v: float) -> str:
    """Shortest text that reads back as the same float (integers without a trailing .0)."""
    if math.isnan(v):
        return "NAN"
    if v == int(v) and abs(v) < 1e15:
        return str(int(v))
    return repr(float(v))


class _Reader:
    def __init__(self, text: str, path: str | None):
        self.path = path
        try:
            self.toks = tokenize(text)
        except RuleSyntaxError as exc:
            raise FileFormatError(exc.reason, exc.line, path) from None
        self.i = 0

    @property
    def tok(self) -> Token:
        return self.toks[self.i]

    def fail(self, message, tok=None):
        raise FileFormatError(message, (tok or self.tok).line, self.path)

    def next(self) -> Token:
        t = self.tok
        if t.kind == "end":
            self.fail("unexpected end of file")
        self.i += 1
        return t

    def at(self, *words) -> bool:
        return self.tok.kind == "name" and self.tok.value.upper() in words

    def expect(self, value):
        t = self.tok
        if (t.kind == "name" and t.value.upper() == value) or (
            t.kind == "punct" and t.value == value
        ):
            self.i += 1
            return t
        found = "end of file" if t.kind == "end" else repr(t.value)
        self.fail(f"expected {value!r}, found {found}")

    def name(self, what) -> Token:
        t = self.tok
        if t.kind != "name":
            self.fail(
                f"expected {what}, found {t.value!r}" if t.kind != "end" else f"expected {what}"
            )
        self.i += 1
        return t

    def number(self) -> float:
        t = self.tok
        if t.kind == "num":
            self.i += 1
            return float(t.value)
        if t.kind == "name" and t.value.upper() == "NAN":
            self.i += 1
            return math.nan
        self.fail(
            f"expected a number, found {t.value!r}" if t.kind != "end" else "expected a number"
        )

    def range_(self):
        self.expect("(")
        lo = self.number()
        self.expect("..")
        hi = self.number()
        self.expect(")")
        return lo, hi

    def read(self):
        self.expect("FUNCTION_BLOCK")
        name = "engine"
        if self.tok.kind == "name" and not self.at(
            "VAR_INPUT", "VAR_OUTPUT", "FUZZIFY", "DEFUZZIFY", "RULEBLOCK"
        ):
            name = self.next().value
        decl_in, decl_out = {}, {}
        blocks_in, blocks_out = {}, {}
        ruleblocks = []
        while not self.at("END_FUNCTION_BLOCK"):
            t = self.tok
            if self.at("VAR_INPUT", "VAR_OUTPUT"):
                self.i += 1
                target = decl_in if t.value.upper() == "VAR_INPUT" else decl_out
                while not self.at("END_VAR"):
                    v = self.name("a variable name")
                    self.expect(":")
                    self.name("a type such as REAL")
                    rng = None
                    if self.at("RANGE"):
                        self.i += 1
                        rng = self.range_()
                    if self.tok.kind == "punct" and self.tok.value == ":=":
                        self.i += 1
                        self.number()
                    self.expect(";")
                    if v.value in decl_in or v.value in decl_out:
                        self.fail(f"variable {v.value!r} declared twice", v)
                    target[v.value] = (v, rng)
                self.i += 1
            elif self.at("FUZZIFY", "DEFUZZIFY"):
                self.i += 1
                out = t.value.upper() == "DEFUZZIFY"
                v = self.name("a variable name")
                table = blocks_out if out else blocks_in
                if v.value in table:
                    self.fail(f"{t.value.upper()} {v.value} appears twice", v)
                table[v.value] = self.var_block(v, out)
            elif self.at("RULEBLOCK"):
                self.i += 1
                ruleblocks.append(self.rule_block())
            elif t.kind == "end":
                self.fail("missing END_FUNCTION_BLOCK")
            else:
                self.fail(
                    f"unexpected {t.value!r}; expected VAR_INPUT, VAR_OUTPUT, FUZZIFY, DEFUZZIFY, "
                    "RULEBLOCK or END_FUNCTION_BLOCK"
                )
        return name, decl_in, decl_out, blocks_in, blocks_out, ruleblocks

    def var_block(self, v: Token, out: bool):
        end = "END_DEFUZZIFY" if out else "END_FUZZIFY"
        info = {
            "token": v,
            "terms": [],
            "range": None,
            "method": None,
            "default": None,
            "accu": None,
        }
        while not self.at(end):
            t = self.tok
            if t.kind == "end":
                self.fail(f"missing {end} for {v.value}", v)
            word = t.value.upper() if t.kind == "name" else t.value
            self.i += 1
            if word == "TERM":
                name = self.name("a term name")
                self.expect(":=")
                info["terms"].append((name, self.term_def(name)))
            elif word == "RANGE":
                self.expect(":=")
                info["range"] = self.range_()
            elif word == "METHOD" and out:
                self.expect(":")
                m = self.name("a defuzzification method")
                if m.value.lower() not in METHODS:
                    self.fail(
                        f"unknown METHOD {m.value!r}; valid: COG, COA, MM, LM, RM, COGS, WTSUM", m
                    )
                info["method"] = METHODS[m.value.lower()]
            elif word == "DEFAULT" and out:
                self.expect(":=")
                if self.at("NC"):
                    self.fail(
                        "DEFAULT := NC (keep the previous value) is not supported: give a number"
                    )
                info["default"] = self.number()
            elif word == "ACCU" and out:
                self.expect(":")
                info["accu"] = (self.name("an accumulation method"), t)
            else:
                self.fail(
                    f"unexpected {t.value!r} in {'DEFUZZIFY' if out else 'FUZZIFY'} {v.value}", t
                )
            self.expect(";")
        self.i += 1
        return info

    def term_def(self, name: Token):
        t = self.tok
        try:
            if t.kind == "punct" and t.value == "(":
                pts = []
                while self.tok.kind == "punct" and self.tok.value == "(":
                    self.i += 1
                    x = self.number()
                    self.expect(",")
                    y = self.number()
                    self.expect(")")
                    pts.append((x, y))
                return _terms.PiecewiseLinear(name.value, pts)
            if t.kind == "num":
                return _terms.Singleton(name.value, self.number())
            fn = self.name("a membership function")
            kind = FUNCTIONS.get(fn.value.lower())
            if kind is None:
                self.fail(
                    f"unknown membership function {fn.value!r} for term {name.value!r}; valid: "
                    + ", ".join(sorted(set(_WRITE.values()) | {"singleton"})),
                    fn,
                )
            params = []
            while self.tok.kind == "num" or self.at("NAN"):
                params.append(self.number())
            return _terms.make(kind, name.value, params)
        except TermParameterError as exc:
            raise FileFormatError(str(exc), name.line, self.path) from None

    def rule_block(self):
        if self.tok.kind == "name" and not self.at(
            "AND", "OR", "ACT", "ACCU", "RULE", "END_RULEBLOCK"
        ):
            self.i += 1
        ops = {}
        rules = []
        while not self.at("END_RULEBLOCK"):
            t = self.tok
            if t.kind == "end":
                self.fail("missing END_RULEBLOCK")
            word = t.value.upper() if t.kind == "name" else t.value
            if word in ("AND", "OR", "ACT", "ACCU"):
                self.i += 1
                self.expect(":")
                ops[word] = (self.name(f"an {word} operator"), t)
                self.expect(";")
            elif word == "RULE":
                self.i += 1
                label = self.next()
                self.expect(":")
                start = self.i
                while not (self.tok.kind == "punct" and self.tok.value == ";"):
                    if self.tok.kind == "end" or self.at("RULE", "END_RULEBLOCK"):
                        self.fail(f"RULE {label.value} is missing its ';'", label)
                    self.i += 1
                end_tok = self.tok
                body = self.toks[start : self.i] + [Token("end", "", end_tok.line, end_tok.column)]
                self.i += 1
                rules.append((label, body))
            else:
                self.fail(
                    f"unexpected {t.value!r} in RULEBLOCK; expected AND, OR, ACT, ACCU, RULE or "
                    "END_RULEBLOCK"
                )
        self.i += 1
        return ops, rules


def _norm(tok_pair, kind, role, path):
    tok, _ = tok_pair
    try:
        return _norms.get(tok.value, kind, role).name
    except DefinitionError as exc:
        raise FileFormatError(str(exc), tok.line, path) from None


def loads_fcl(text: str, *, path: str | None = None, errors: list | None = None) -> Engine:
    """Build an engine from FCL text. With `errors` (a list), bad rules are collected there and
    skipped instead of aborting the load (used by the linter)."""
    r = _Reader(text, path)
    name, decl_in, decl_out, blocks_in, blocks_out, ruleblocks = r.read()
    for decl, blocks, kw in ((decl_in, blocks_in, "FUZZIFY"), (decl_out, blocks_out, "DEFUZZIFY")):
        for v, (tok, _) in decl.items():
            if v not in blocks:
                raise FileFormatError(
                    f"variable {v!r} is declared but has no {kw} block", tok.line, path
                )
        for v, info in blocks.items():
            if v not in decl:
                raise FileFormatError(
                    f"{kw} {v} names a variable that is not declared", info["token"].line, path
                )

    def build(v, info, decl_range, output):
        tok = info["token"]
        rng = info["range"] or decl_range
        terms = [t for _, t in info["terms"]]
        if rng is None:
            xs = [x for t in terms for x in t.breakpoints()]
            if len(set(xs)) < 2:
                raise FileFormatError(f"variable {v!r} needs a RANGE", tok.line, path)
            rng = (min(xs), max(xs))
        try:
            if output:
                method = info["method"] or (
                    "weighted_average"
                    if terms and all(t.sugeno or t.kind == "singleton" for t in terms)
                    else "centroid"
                )
                default = info["default"] if info["default"] is not None else math.nan
                return OutputVariable(v, rng[0], rng[1], terms, method, default)
            return InputVariable(v, rng[0], rng[1], terms)
        except DefinitionError as exc:
            raise FileFormatError(str(exc), tok.line, path) from None

    inputs = [build(v, blocks_in[v], decl_in[v][1], False) for v in decl_in]
    outputs = [build(v, blocks_out[v], decl_out[v][1], True) for v in decl_out]

    settings = {}
    for ops, _ in ruleblocks:
        and_ = _norm(ops["AND"], "t", "conjunction", path) if "AND" in ops else None
        or_ = _norm(ops["OR"], "s", "disjunction", path) if "OR" in ops else None
        if and_ is not None and or_ is None:
            or_ = _DUAL[and_]
        elif or_ is not None and and_ is None:
            and_ = {v: k for k, v in _DUAL.items()}.get(or_, "min")
        this = {
            "conjunction": and_,
            "disjunction": or_,
            "implication": _norm(ops["ACT"], "t", "implication", path) if "ACT" in ops else None,
            "aggregation": _norm(ops["ACCU"], "s", "aggregation", path) if "ACCU" in ops else None,
        }
        for key, val in this.items():
            if val is None:
                continue
            if key in settings and settings[key] != val:
                line = ops.get(
                    {"conjunction": "AND", "disjunction": "OR", "implication": "ACT"}.get(
                        key, "ACCU"
                    )
                )
                raise FileFormatError(
                    f"RULEBLOCKs disagree on {key} ({settings[key]} vs {val}); merge them or use "
                    "one",
                    line[1].line if line else 0,
                    path,
                )
            settings[key] = val
    for info in blocks_out.values():
        if info["accu"]:
            val = _norm(info["accu"], "s", "aggregation", path)
            if settings.get("aggregation", val) != val:
                raise FileFormatError(
                    "ACCU differs between outputs; fkbs uses one aggregation",
                    info["accu"][1].line,
                    path,
                )
            settings["aggregation"] = val
    for key, val in (
        ("conjunction", "min"),
        ("disjunction", "max"),
        ("implication", "min"),
        ("aggregation", "max"),
    ):
        settings.setdefault(key, val)

    in_terms = {v.name: v.term_names() for v in inputs}
    out_terms = {v.name: v.term_names() for v in outputs}
    rules = []
    for _, body in ruleblocks:
        for _label, toks in body:
            try:
                rules.append(parse_tokens(toks, in_terms, out_terms))
            except RuleSyntaxError as exc:
                if errors is None:
                    if path:
                        exc.args = (f"{path}:{exc.args[0]}",)
                    raise
                errors.append(exc)
    try:
        return Engine(inputs, outputs, rules, name=name, **settings)
    except FKBSError as exc:
        raise FileFormatError(str(exc), 0, path) from None


def _term_text(t) -> str:
    if t.kind == "points":
        return " ".join(f"({fmt(x)}, {fmt(y)})" for x, y in t.points())
    if t.kind == "singleton":
        return fmt(t.params[0])
    return " ".join([_WRITE[t.kind], *(fmt(p) for p in t.params)])


def dumps_fcl(engine: Engine) -> str:
    """FCL text for `engine`; `loads_fcl(dumps_fcl(e))` builds an equivalent engine."""
    out = [f"FUNCTION_BLOCK {engine.name}", ""]
    out.append("VAR_INPUT")
    out += [f"    {v.name} : REAL;" for v in engine.inputs]
    out += ["END_VAR", "", "VAR_OUTPUT"]
    out += [f"    {v.name} : REAL;" for v in engine.outputs]
    out += ["END_VAR", ""]
    for v in engine.inputs:
        out.append(f"FUZZIFY {v.name}")
        out.append(f"    RANGE := ({fmt(v.minimum)} .. {fmt(v.maximum)});")
        out += [f"    TERM {t.name} := {_term_text(t)};" for t in v.terms]
        out += ["END_FUZZIFY", ""]
    for v in engine.outputs:
        out.append(f"DEFUZZIFY {v.name}")
        out.append(f"    RANGE := ({fmt(v.minimum)} .. {fmt(v.maximum)});")
        out += [f"    TERM {t.name} := {_term_text(t)};" for t in v.terms]
        out.append(f"    METHOD : {_WRITE_METHOD[v.defuzzifier]};")
        out.append(f"    DEFAULT := {fmt(v.default)};")
        out += ["END_DEFUZZIFY", ""]
    out.append("RULEBLOCK rules")
    out.append(f"    AND : {engine.conjunction.fcl};")
    out.append(f"    OR : {engine.disjunction.fcl};")
    out.append(f"    ACT : {engine.implication.fcl};")
    out.append(f"    ACCU : {engine.aggregation.fcl};")
    out += [f"    RULE {i} : {r.text};" for i, r in enumerate(engine.rules, start=1)]
    out += ["END_RULEBLOCK", "", "END_FUNCTION_BLOCK", ""]
    return "\n".join(out)
