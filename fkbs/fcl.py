"""FCL import and export, in three dialects: IEC 61131-7 (fkbs's own), jFuzzyLogic and fuzzylite.

Read: FUNCTION_BLOCKs (several to a file), VAR_INPUT / VAR_OUTPUT (`name : REAL;`, a `RANGE(lo ..
hi)` or, as jFuzzyLogic writes it, `RANGE := (lo .. hi);` after the declaration), FUZZIFY /
DEFUZZIFY with `TERM name := ...;` (points `(x, y) (x, y) ...`, a bare number, or a named function
with its parameters or formula), `RANGE := (lo .. hi);`, `METHOD : ...;`, `DEFAULT := value | NAN
[| NC];`, `ACCU`, fuzzylite's `LOCK` and `ENABLED`, and RULEBLOCKs with `AND`, `OR`, `ACT`, `ACCU`
and `RULE n : IF ... THEN ... [WITH w];`. Comments `(* *)`, `/* */`, `//`, `#`.

`fkbs.dialects` says how the dialects differ and how a file's dialect is told; this module applies
it. Every choice the file's dialect made where the others would not goes to `Engine.notes`, which
`fkbs check` prints. Errors name the line (and, in rules, the column).

Write: `dumps_fcl(engine, dialect=...)` writes what the dialect can say, and raises `ExportError`
for the rest; reading the text back in the same dialect gives an engine that evaluates the same.
fkbs's own dialect ("iec") writes everything fkbs can hold, using a few words of its own where IEC
has none (a DEFUZZIFY's `ACCU`, `LOCK`, `RESOLUTION`, `METHOD : COGS TSUKAMOTO`, and the terms
MATLAB and fuzzylite added).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import NoReturn

from . import dialects as _dialects
from . import formula as _formula
from . import norms as _norms
from . import terms as _terms
from .engine import Engine
from .errors import (
    DefinitionError,
    ExportError,
    FileFormatError,
    FKBSError,
    RuleSyntaxError,
    TermParameterError,
)
from .rules import (
    PERMISSIVE,
    And,
    Consequent,
    Not,
    Or,
    Proposition,
    Rule,
    Syntax,
    Token,
    parse_tokens,
    propositions,
    tokenize,
)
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
    "dsigm_positive": "dsigmoid_positive",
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
    "ramp": "ramp",
    "spike": "spike",
    "cosine": "cosine",
    "concave": "concave",
    "binary": "binary",
    "arc": "arc",
    "semiellipse": "semiellipse",
    "function": "function",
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
    "dsigmoid_positive": "dsigm_positive",
    "psigmoid": "psigm",
    "sshape": "sshape",
    "zshape": "zshape",
    "pishape": "pishape",
    "rectangle": "rect",
    "ramp": "ramp",
    "spike": "spike",
    "cosine": "cosine",
    "concave": "concave",
    "binary": "binary",
    "arc": "arc",
    "semiellipse": "semiellipse",
    "function": "function",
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
_FUZZYLITE_METHODS = {**METHODS, "cogss": "weighted_sum"}
_JFUZZYLOGIC_METHODS = {
    "cog": "centroid",
    "coa": "bisector",
    "mm": "mom",
    "lm": "som",
    "rm": "lom",
    "cogs": "weighted_average",
    "cogf": "weighted_average",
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
    "nilpotent_minimum": "nilpotent_maximum",
}
_BLOCK_WORDS = (
    "VAR_INPUT",
    "VAR_OUTPUT",
    "FUZZIFY",
    "DEFUZZIFY",
    "RULEBLOCK",
    "END_FUNCTION_BLOCK",
)
_OUTPUT_WORDS = ("TERM", "RANGE", "METHOD", "DEFAULT", "ACCU", "LOCK", "ENABLED", "RESOLUTION")


def fmt(v: float) -> str:
    """Shortest text that reads back as the same float (integers without a trailing .0)."""
    if math.isnan(v):
        return "NAN"
    if math.isinf(v):
        return "inf" if v > 0 else "-inf"
    if v == int(v) and abs(v) < 1e15:
        return str(int(v))
    return repr(float(v))


# A setting as a file gives it: (value token, keyword token).
_Setting = tuple[Token, Token]


class _Variable:
    """What a FUZZIFY or DEFUZZIFY block says, before the dialect decides what it means."""

    def __init__(self, token: Token, output: bool):
        self.token = token
        self.output = output
        self.terms: list[tuple[Token, _terms.Term]] = []  # (name token, term)
        self.range: tuple[float, float] | None = None
        self.method: tuple[str, Token] | None = None  # (fkbs method, its token)
        self.tsukamoto = False
        self.default: float | None = None
        self.no_change = False
        self.accu: _Setting | None = None
        self.lock_range = False
        self.resolution: tuple[float, Token] | None = None  # (points, keyword token)


class _Block:
    def __init__(self, name: str, token: Token):
        self.name = name
        self.token = token
        self.declared_in: dict = {}  # name -> (token, range or None)
        self.declared_out: dict = {}
        self.fuzzify: dict[str, _Variable] = {}
        self.defuzzify: dict[str, _Variable] = {}
        # (operators {WORD: setting}, rules [(label, rule tokens)])
        self.ruleblocks: list[tuple[dict[str, _Setting], list[tuple[Token, list[Token]]]]] = []


class _Reader:
    def __init__(self, text: str, path: str | None, dialect: str, notes: list[str]):
        self.path = path
        self.text = text
        self.dialect = dialect
        self.notes = notes
        try:
            self.toks = tokenize(text)
        except RuleSyntaxError as exc:
            raise FileFormatError(exc.reason, exc.line, path) from None
        self.i = 0

    @property
    def tok(self) -> Token:
        return self.toks[self.i]

    def fail(self, message, tok=None) -> NoReturn:
        raise FileFormatError(message, (tok or self.tok).line, self.path)

    def next(self) -> Token:
        t = self.tok
        if t.kind == "end":
            self.fail("unexpected end of file")
        self.i += 1
        return t

    def at(self, *words) -> bool:
        return self.tok.kind == "name" and self.tok.value.upper() in words

    def punct(self, value) -> bool:
        return self.tok.kind == "punct" and self.tok.value == value

    def expect(self, value):
        t = self.tok
        if (t.kind == "name" and t.value.upper() == value) or (
            t.kind == "punct" and t.value == value
        ):
            self.i += 1
            return t
        if self.dialect == "jfuzzylogic" and self._recover(value):
            return t
        found = "end of file" if t.kind == "end" else repr(t.value)
        self.fail(f"expected {value!r}, found {found}")

    def _recover(self, value) -> bool:
        """jFuzzyLogic's parser mends one-token slips and carries on: a missing ';', '=' for
        ':='. fkbs follows it there, and says so."""
        t = self.tok
        if value == ":=" and t.kind == "punct" and t.value == "=":
            self.i += 1
            self.notes.append(f"line {t.line}: '=' read as ':=', as jFuzzyLogic does")
            return True
        if value == ";" and (
            t.kind == "end" or t.line > self.toks[self.i - 1].line or self.at(*_OUTPUT_WORDS)
        ):
            self.notes.append(
                f"line {self.toks[self.i - 1].line}: ';' missing, supplied as jFuzzyLogic does"
            )
            return True
        return False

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
        sign = 1.0
        if t.kind == "punct" and t.value in "+-" and self.toks[self.i + 1].kind == "name":
            sign = -1.0 if t.value == "-" else 1.0
            self.i += 1
            t = self.tok
        if t.kind == "num":
            self.i += 1
            return float(t.value)
        if t.kind == "name" and t.value.upper() in ("NAN", "INF"):
            self.i += 1
            return sign * float(t.value.lower())
        self.fail(
            f"expected a number, found {t.value!r}" if t.kind != "end" else "expected a number"
        )

    def is_number(self) -> bool:
        t = self.tok
        if t.kind == "num" or (t.kind == "name" and t.value.upper() in ("NAN", "INF")):
            return True
        # a sign before inf; the last token is always "end", so a punct has one after it
        return t.kind == "punct" and t.value in "+-" and self.toks[self.i + 1].lower == "inf"

    def range_(self):
        self.expect("(")
        lo = self.number()
        self.expect("..")
        hi = self.number()
        self.expect(")")
        return lo, hi

    # ------------------------------------------------------------------ structure
    def blocks(self) -> list[_Block]:
        blocks = [self.block()]
        while self.tok.kind != "end":
            blocks.append(self.block())
        return blocks

    def block(self) -> _Block:
        start = self.expect("FUNCTION_BLOCK")
        name = "engine"
        if self.tok.kind == "name" and not self.at(*_BLOCK_WORDS):
            name = self.next().value
        block = _Block(name, start)
        while not self.at("END_FUNCTION_BLOCK"):
            t = self.tok
            if self.at("VAR_INPUT", "VAR_OUTPUT"):
                self.i += 1
                self.declarations(block, t.value.upper() == "VAR_OUTPUT")
            elif self.at("FUZZIFY", "DEFUZZIFY"):
                self.i += 1
                out = t.value.upper() == "DEFUZZIFY"
                v = self.name("a variable name")
                table = block.defuzzify if out else block.fuzzify
                if v.value in table:
                    self.fail(f"{t.value.upper()} {v.value} appears twice", v)
                table[v.value] = self.var_block(v, out)
            elif self.at("RULEBLOCK"):
                self.i += 1
                block.ruleblocks.append(self.rule_block())
            elif t.kind == "end":
                self.fail("missing END_FUNCTION_BLOCK")
            else:
                self.fail(
                    f"unexpected {t.value!r}; expected VAR_INPUT, VAR_OUTPUT, FUZZIFY, DEFUZZIFY, "
                    "RULEBLOCK or END_FUNCTION_BLOCK"
                )
        self.i += 1
        return block

    def declarations(self, block: _Block, output: bool):
        target = block.declared_out if output else block.declared_in
        while not self.at("END_VAR"):
            v = self.name("a variable name")
            self.expect(":")
            self.name("a type such as REAL")
            rng = None
            if self.at("RANGE"):
                self.i += 1
                rng = self.range_()
            if self.punct(":="):
                self.i += 1
                self.number()
            self.expect(";")
            if self.at("RANGE"):  # jFuzzyLogic: `x : REAL; RANGE := (lo .. hi);`
                self.i += 1
                self.expect(":=")
                rng = self.range_()
                self.expect(";")
            if v.value in block.declared_in or v.value in block.declared_out:
                self.fail(f"variable {v.value!r} declared twice", v)
            target[v.value] = (v, rng)
        self.i += 1

    def var_block(self, v: Token, out: bool) -> _Variable:
        end = "END_DEFUZZIFY" if out else "END_FUZZIFY"
        info = _Variable(v, out)
        while not self.at(end):
            t = self.tok
            if t.kind == "end":
                self.fail(f"missing {end} for {v.value}", v)
            word = t.value.upper() if t.kind == "name" else t.value
            self.i += 1
            if word == "TERM":
                name = self.name("a term name")
                self.expect(":=")
                term = self.term_def(name)
                info.terms.append((name, term))
                if term.kind == "function":
                    continue  # its formula ran to the end of the definition
            elif word == "RANGE":
                self.expect(":=")
                info.range = self.range_()
            elif word == "METHOD" and out:
                self.expect(":")
                self.method(info)
            elif word == "DEFAULT" and out:
                self.expect(":=")
                self.default(info)
            elif word == "ACCU" and out:
                self.expect(":")
                info.accu = (self.name("an accumulation method"), t)
            elif word == "LOCK":
                self.expect(":")
                self.lock(info)
            elif word == "ENABLED":
                self.expect(":")
                self.enabled()
            elif word == "RESOLUTION" and out:
                self.expect(":=")
                info.resolution = (self.number(), t)
            else:
                self.fail(
                    f"unexpected {t.value!r} in {'DEFUZZIFY' if out else 'FUZZIFY'} {v.value}", t
                )
            self.expect(";")
        self.i += 1
        return info

    def method(self, info: _Variable):
        m = self.name("a defuzzification method")
        table = {
            "iec": METHODS,
            "jfuzzylogic": _JFUZZYLOGIC_METHODS,
            "fuzzylite": _FUZZYLITE_METHODS,
        }[self.dialect]
        if m.value.lower() not in table:
            valid = "COG, COA, MM, LM, RM, COGS, WTSUM"
            if self.dialect == "jfuzzylogic":
                valid = "COG, COA, MM, LM, RM, COGS, COGF"
            elif self.dialect == "fuzzylite":
                valid = "COG, COA, MM, LM, RM, COGS, COGSS"
            self.fail(f"unknown METHOD {m.value!r}; valid: {valid}", m)
        info.method = (table[m.value.lower()], m)
        if self.dialect == "iec" and self.at("TSUKAMOTO"):  # fkbs's own word
            self.i += 1
            info.tsukamoto = True

    def default(self, info: _Variable):
        if self.at("NC"):
            t = self.next()
            if self.dialect == "iec":
                self.fail(
                    "DEFAULT := NC (keep the previous value) is not supported: give a number", t
                )
            info.default, info.no_change = math.nan, True
            return
        info.default = self.number()
        if self.punct("|"):
            self.i += 1
            t = self.tok
            if not self.at("NC"):
                self.fail(f"expected NC after '|', found {t.value!r}")
            self.i += 1
            info.no_change = True

    def lock(self, info: _Variable):
        while True:
            word = self.name("PREVIOUS or RANGE")
            if word.value.upper() == "PREVIOUS" and info.output:
                info.no_change = True
            elif word.value.upper() == "RANGE":
                info.lock_range = info.output  # inputs are always kept in range
            else:
                self.fail(f"unknown LOCK {word.value!r}; valid: PREVIOUS, RANGE", word)
            if not self.punct(","):
                return
            self.i += 1

    def enabled(self):
        word = self.name("TRUE or FALSE")
        if word.value.upper() == "FALSE":
            self.fail("ENABLED : FALSE is not supported: remove what is disabled", word)
        if word.value.upper() != "TRUE":
            self.fail(f"expected TRUE or FALSE, found {word.value!r}", word)

    def term_def(self, name: Token):
        try:
            if self.punct("("):
                pts = []
                while self.punct("("):
                    self.i += 1
                    x = self.number_or_reference()
                    self.expect(",")
                    y = self.number_or_reference()
                    self.expect(")")
                    pts.append((x, y))
                return _terms.PiecewiseLinear(name.value, pts)
            if self.is_number():
                value = self.number()
                if self.dialect == "fuzzylite":
                    return _terms.Constant(name.value, value)
                return _terms.Singleton(name.value, value)
            fn = self.name("a membership function")
            return self.named_term(name, fn)
        except TermParameterError as exc:
            raise FileFormatError(str(exc), name.line, self.path) from None

    def number_or_reference(self) -> float:
        if self.tok.kind == "name" and not self.is_number():
            self.reference()
        return self.number()

    def reference(self) -> NoReturn:
        t = self.tok
        self.fail(
            f"term parameters that name variables ({t.value!r}) are not supported: give numbers",
            t,
        )

    def formula_text(self) -> str:
        """The raw text of a formula: to the ';' (or, in fuzzylite, the end of the line)."""
        first = self.tok
        start = self._offset(first)
        last = first
        while not (self.punct(";") or self.tok.kind == "end"):
            if self.dialect == "fuzzylite" and self.tok.line > first.line:
                break
            if self.at("END_FUZZIFY", "END_DEFUZZIFY"):
                break
            last = self.tok
            self.i += 1
        end = self._offset(last) + len(last.value)
        if self.punct(";"):
            self.i += 1
        return self.text[start:end]

    def _offset(self, tok: Token) -> int:
        lines = self.text.split("\n")
        return sum(len(ln) + 1 for ln in lines[: tok.line - 1]) + tok.column - 1

    def named_term(self, name: Token, fn: Token):
        word = fn.value
        if self.dialect == "fuzzylite":
            spec = _dialects.FUZZYLITE_TERMS.get(word) or next(
                (v for k, v in _dialects.FUZZYLITE_TERMS.items() if k.lower() == word.lower()),
                None,
            )
            if spec is None:
                self.fail(
                    f"unknown fuzzylite term {word!r} for {name.value!r}; valid: "
                    + ", ".join(_dialects.FUZZYLITE_TERMS),
                    fn,
                )
            fl_kind, order = spec
            if fl_kind == "function":
                return _terms.Function(name.value, self.formula_text())
            return fuzzylite_term(fl_kind, order, name.value, self.parameters())
        if self.dialect == "jfuzzylogic":
            return self.jfuzzylogic_term(name, fn)
        kind = FUNCTIONS.get(word.lower())
        if kind is None:
            self.fail(
                f"unknown membership function {word!r} for term {name.value!r}; valid: "
                + ", ".join(sorted(set(_WRITE.values()) | {"singleton"})),
                fn,
            )
        if kind == "function":
            return _terms.Function(name.value, self.formula_text())
        return _terms.make(kind, name.value, self.parameters())

    def parameters(self) -> list[float]:
        params = []
        while self.is_number():
            params.append(self.number())
        ends = (*_OUTPUT_WORDS, "END_FUZZIFY", "END_DEFUZZIFY")
        if self.tok.kind == "name" and self.dialect == "jfuzzylogic" and not self.at(*ends):
            self.reference()
        return params

    def jfuzzylogic_term(self, name: Token, fn: Token):
        word = fn.value.upper()
        if word == "FUNCTION":
            return _terms.Function(name.value, self.formula_text(), jfuzzylogic=True)
        if word == "SINGLETONS":
            self.fail("SINGLETONS (weighted singletons) are not supported", fn)
        kinds = {
            "TRIAN": "triangle",
            "TRAPE": "trapezoid",
            "GAUSS": "gaussian",
            "GAUSS2": "gauss2",
            "GBELL": "bell",
            "SIGM": "sigmoid",
            "DSIGM": "dsigmoid_positive",
            "COSINE": "cosine",
        }
        if word not in kinds:
            self.fail(
                f"unknown membership function {fn.value!r} for term {name.value!r}; valid: "
                + ", ".join(kinds)
                + ", FUNCTION",
                fn,
            )
        params = self.parameters()
        if word == "COSINE":  # COSINE half-width offset
            if len(params) != 2:
                self.fail(f"COSINE takes 2 parameters (net_max offset), got {len(params)}", fn)
            return _terms.Cosine(name.value, params[1], 2.0 * params[0])
        return _terms.make(kinds[word], name.value, params)

    def rule_block(self) -> tuple[dict[str, _Setting], list[tuple[Token, list[Token]]]]:
        if self.tok.kind == "name" and not self.at(
            "AND", "OR", "ACT", "ACCU", "RULE", "END_RULEBLOCK", "ENABLED"
        ):
            self.i += 1
        ops: dict[str, _Setting] = {}
        rules: list[tuple[Token, list[Token]]] = []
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
            elif word == "ENABLED":
                self.i += 1
                self.expect(":")
                self.enabled()
                self.expect(";")
            elif word == "RULE":
                self.i += 1
                label = self.next()
                self.expect(":")
                rules.append((label, self.rule_body(label)))
            else:
                self.fail(
                    f"unexpected {t.value!r} in RULEBLOCK; expected AND, OR, ACT, ACCU, RULE or "
                    "END_RULEBLOCK"
                )
        self.i += 1
        return ops, rules

    def rule_body(self, label: Token) -> list[Token]:
        start = self.i
        line = self.tok.line
        while not self.punct(";"):
            ends_line = self.dialect == "fuzzylite" and self.tok.line > line
            if self.tok.kind == "end" or self.at("RULE", "END_RULEBLOCK") or ends_line:
                if self.dialect == "iec":
                    self.fail(f"RULE {label.value} is missing its ';'", label)
                if self.dialect == "jfuzzylogic":
                    self.notes.append(
                        f"line {label.line}: RULE {label.value} has no ';'; supplied as jFuzzyLogic"
                        " does"
                    )
                last = self.toks[self.i - 1]
                end = Token("end", "", last.line, last.column + len(last.value))
                return self.toks[start : self.i] + [end]
            self.i += 1
        end_tok = self.tok
        body = self.toks[start : self.i] + [Token("end", "", end_tok.line, end_tok.column)]
        self.i += 1
        return body


def fuzzylite_term(kind: str, order, name: str, params: list[float]):
    """A term from fuzzylite's parameters (fuzzylite's order, an optional height at the end)."""
    cls = _terms.TERM_TYPES[kind]
    if kind == "points":
        if len(params) % 2:
            raise TermParameterError(
                f"term {name!r} (Discrete): heights are not supported (odd number of values)"
            )
        return _terms.make(kind, name, params)
    if kind == "linear":
        return _terms.Linear(name, *params)
    count = len(order) if order else len(cls.param_names)
    if len(params) == count + 1:
        if params[-1] != 1.0:
            raise TermParameterError(
                f"term {name!r}: a height other than 1 ({fmt(params[-1])}) is not supported"
            )
        params = params[:-1]
    if order is not None and len(params) == len(order):
        params = [params[k] for k in order]
    return _terms.make(kind, name, params)


def fuzzylite_linear(term, inputs: int):
    """fuzzylite's linear terms may omit coefficients: the missing ones are 0, and there is a
    constant only when there are more coefficients than inputs."""
    cs = list(term.params)
    weights = (cs[:inputs] + [0.0] * inputs)[:inputs]
    constant = cs[-1] if len(cs) > inputs else 0.0
    return _terms.Linear(term.name, *weights, constant)


def _norm(tok_pair, kind, role, path):
    tok, _ = tok_pair
    try:
        return _norms.get(tok.value, kind, role).name
    except DefinitionError as exc:
        raise FileFormatError(str(exc), tok.line, path) from None


# ---------------------------------------------------------------------------------------- build
def _universe(v, info, decl_range, dialect, path, notes, output=False):
    tok = info.token if info else decl_range[0]
    rng = (info.range if info else None) or decl_range[1]
    terms = [t for _, t in info.terms] if info else []
    if dialect == "jfuzzylogic" and output and decl_range[1] and not (info and info.range):
        # jFuzzyLogic drops the declaration's range (its VAR_OUTPUT never reaches the variable),
        # so its outputs integrate over the range of their terms
        notes.append(f"{v}: the RANGE of its declaration is not used, as in jFuzzyLogic")
        rng = None
    if rng is not None:
        return rng
    if dialect == "jfuzzylogic":
        spans = [_dialects.jfuzzylogic_support(t) for t in terms]
        spans = [s for s in spans if not math.isnan(s[0])]
        if not terms:
            value = info.default if info and info.default is not None else math.nan
            value = 0.0 if math.isnan(value) else value
            return value, value
        if not spans:
            notes.append(
                f"{v}: no RANGE and only FUNCTION terms, whose positions depend on the inputs; "
                "its range is taken as [0, 1], which only plots and lock-range use"
            )
            return 0.0, 1.0
        lo, hi = min(s[0] for s in spans), max(s[1] for s in spans)
        if lo == hi:
            notes.append(f"{v}: its terms all sit at {fmt(lo)}; its range is widened by 1 each way")
            lo, hi = lo - 1.0, hi + 1.0
        notes.append(f"{v}: no RANGE; range [{fmt(lo)}, {fmt(hi)}] from its terms, as jFuzzyLogic")
        return lo, hi
    xs = [x for t in terms for x in t.breakpoints()]
    if len(set(xs)) < 2:
        raise FileFormatError(f"variable {v!r} needs a RANGE", tok.line, path)
    notes.append(
        f"{v}: no RANGE; range [{fmt(min(xs))}, {fmt(max(xs))}] from its terms' breakpoints"
    )
    return min(xs), max(xs)


def _build(block: _Block, dialect: str, path, errors, notes) -> Engine:
    decl_in, decl_out = block.declared_in, block.declared_out
    blocks_in, blocks_out = block.fuzzify, block.defuzzify
    for decl, blocks, kw in ((decl_in, blocks_in, "FUZZIFY"), (decl_out, blocks_out, "DEFUZZIFY")):
        for v, (tok, _) in decl.items():
            if v not in blocks and dialect != "jfuzzylogic":
                raise FileFormatError(
                    f"variable {v!r} is declared but has no {kw} block", tok.line, path
                )
            if v not in blocks:
                notes.append(f"{v}: declared without a {kw} block; it has no terms")
        for v, info in blocks.items():
            if v not in decl:
                if dialect != "jfuzzylogic":
                    raise FileFormatError(
                        f"{kw} {v} names a variable that is not declared", info.token.line, path
                    )
                decl[v] = (info.token, None)
                notes.append(f"{v}: not declared; its {kw} block declares it, as jFuzzyLogic does")

    # output -> (norm, ACCU setting) from the rule blocks that conclude it
    ruleblock_accu: dict[str, tuple[str, _Setting | None]] = {}
    settings = _operators(block, dialect, path, notes)
    in_terms = {
        v: [n.value for n, _ in blocks_in[v].terms] if v in blocks_in else [] for v in decl_in
    }
    out_terms = {
        v: [n.value for n, _ in blocks_out[v].terms] if v in blocks_out else [] for v in decl_out
    }
    syntax = {
        "iec": PERMISSIVE,
        "jfuzzylogic": Syntax(flat=True, repeated_outputs=True),
        "fuzzylite": PERMISSIVE,
    }[dialect]
    rules = []
    for ops, body in block.ruleblocks:
        accu = ops.get("ACCU")
        for label, toks in body:
            try:
                rule = parse_tokens(toks, in_terms, out_terms, syntax)
            except RuleSyntaxError as exc:
                if errors is None:
                    if path:
                        exc.args = (f"{path}:{exc.args[0]}",)
                    raise
                errors.append(exc)
                continue
            if dialect == "fuzzylite":
                rule = _dialects.fuzzylite_rule(rule)
            rules.append(rule)
            if dialect == "jfuzzylogic":
                if (
                    rule.antecedent
                    != parse_tokens(toks, in_terms, out_terms, PERMISSIVE).antecedent
                ):
                    notes.append(
                        f"line {label.line}: RULE {label.value}: AND and OR taken left to right, "
                        "as jFuzzyLogic does"
                    )
                norm = _jfuzzylogic_accu(accu, path)
                for c in rule.consequents:
                    seen = ruleblock_accu.setdefault(c.variable, (norm, accu))
                    if seen[0] != norm:
                        setting = accu or seen[1]
                        raise FileFormatError(
                            f"output {c.variable!r} is concluded by rule blocks with different "
                            f"ACCU ({seen[0]} and {norm})",
                            setting[1].line if setting else 0,
                            path,
                        )

    inputs = []
    for v in decl_in:
        fuzzify = blocks_in.get(v)
        lo, hi = _universe(v, fuzzify, decl_in[v], dialect, path, notes)
        terms = [t for _, t in fuzzify.terms] if fuzzify else []
        if dialect == "fuzzylite":
            terms = _dialects.unique_terms(v, terms, notes)
        try:
            inputs.append(InputVariable(v, lo, hi, terms))
        except DefinitionError as exc:
            raise FileFormatError(str(exc), decl_in[v][0].line, path) from None
    outputs = [
        _output(
            v, blocks_out.get(v), decl_out[v], dialect, path, notes, ruleblock_accu, len(inputs)
        )
        for v in decl_out
    ]
    try:
        engine = Engine(inputs, outputs, rules, name=block.name, **settings)
    except FKBSError as exc:
        raise FileFormatError(str(exc), 0, path) from None
    engine.dialect = dialect
    engine.notes = notes
    return engine


def _jfuzzylogic_accu(accu, path) -> str:
    if accu is None:
        return "sum"
    tok = accu[0]
    name = _dialects.JFUZZYLOGIC_ACCU.get(tok.value.upper())
    if name is None:
        raise FileFormatError(
            f"unknown ACCU {tok.value!r}; valid: {', '.join(_dialects.JFUZZYLOGIC_ACCU)}",
            tok.line,
            path,
        )
    return name


def _output(v, info, decl, dialect, path, notes, ruleblock_accu, n_inputs) -> OutputVariable:
    lo, hi = _universe(v, info, decl, dialect, path, notes, output=True)
    terms = [t for _, t in info.terms] if info else []
    if dialect == "fuzzylite":
        terms = [fuzzylite_linear(t, n_inputs) if t.kind == "linear" else t for t in terms]
        terms = _dialects.unique_terms(v, terms, notes)
    tok = info.token if info else decl[0]
    sugeno = bool(terms) and all(t.sugeno or t.kind == "singleton" for t in terms)
    if info and info.method:
        method = info.method[0]
    elif sugeno or dialect == "fuzzylite" and terms and all(t.monotonic for t in terms):
        method = "weighted_average"
    else:
        method = "centroid"
    if dialect == "jfuzzylogic" and sugeno and method != "weighted_average":
        notes.append(
            f"{v}: METHOD {info.method[1].value if info and info.method else 'COG'} over singleton "
            "terms (jFuzzyLogic refuses to evaluate it); fkbs takes their centre of gravity (COGS)"
        )
        method = "weighted_average"
    default = info.default if info and info.default is not None else math.nan
    lock_previous = bool(info and info.no_change)
    if dialect == "jfuzzylogic" and math.isnan(default) and not lock_previous:
        # jFuzzyLogic leaves an output without a default at its last value
        lock_previous = True
        notes.append(f"{v}: no DEFAULT; like jFuzzyLogic it keeps its previous value in a series")
    aggregation = None
    if dialect == "jfuzzylogic":
        if info and info.accu:
            raise FileFormatError(
                "ACCU belongs in the RULEBLOCK in jFuzzyLogic's FCL", info.accu[1].line, path
            )
        aggregation = ruleblock_accu.get(v, (None, None))[0]
        if aggregation is not None and info is not None and not ruleblock_accu[v][1]:
            notes.append(f"{v}: no ACCU in its rule block; SUM, as jFuzzyLogic")
    elif info and info.accu:
        aggregation = _norm(info.accu, "s", "aggregation", path)
    elif dialect == "fuzzylite" and method in ("weighted_average", "weighted_sum"):
        aggregation = "sum"  # fuzzylite accumulates a weighted output's terms, by a sum if none
    tsukamoto = bool(info and info.tsukamoto)
    if dialect == "fuzzylite" and method in ("weighted_average", "weighted_sum") and terms:
        tsukamoto = all(t.monotonic for t in terms)
        if tsukamoto:
            notes.append(f"{v}: weighted over monotonic terms, so Tsukamoto, as fuzzylite")
    weighted = method in ("weighted_average", "weighted_sum")
    if weighted and aggregation not in (None, "sum"):
        notes.append(
            f"{v}: each singleton's activations accumulate ({aggregation}) before they are "
            "weighed, as " + ("jFuzzyLogic" if dialect == "jfuzzylogic" else "fuzzylite") + " does"
        )
    if dialect == "jfuzzylogic":
        for t in terms:
            if t.kind == "dsigmoid_positive":
                notes.append(f"{v}.{t.name}: DSIGM is max(s1 - s2, 0), as jFuzzyLogic has it")
    resolution = None
    if info and info.resolution:
        resolution = int(info.resolution[0])
    try:
        return OutputVariable(
            v,
            lo,
            hi,
            terms,
            method,
            default,
            aggregation=aggregation,
            tsukamoto=tsukamoto,
            lock_previous=lock_previous,
            lock_range=bool(info and info.lock_range),
            resolution=resolution,
        )
    except DefinitionError as exc:
        raise FileFormatError(str(exc), tok.line, path) from None


def _operators(block, dialect, path, notes) -> dict:
    settings: dict = {}
    for ops, _ in block.ruleblocks:
        if dialect == "jfuzzylogic":
            this = _jfuzzylogic_operators(ops, path, notes)
        else:
            this = _iec_operators(ops, dialect, path)
        for key, val in this.items():
            if val is None:
                continue
            if key in settings and settings[key] != val:
                word = {"conjunction": "AND", "disjunction": "OR", "implication": "ACT"}.get(
                    key, "ACCU"
                )
                line = ops.get(word)
                raise FileFormatError(
                    f"RULEBLOCKs disagree on {key} ({settings[key]} vs {val}); merge them or use "
                    "one",
                    line[1].line if line else 0,
                    path,
                )
            settings[key] = val
    if dialect != "jfuzzylogic":
        accus = {
            _norm(info.accu, "s", "aggregation", path)
            for info in block.defuzzify.values()
            if info.accu
        }
        if len(accus) == 1 and "aggregation" not in settings and dialect == "iec":
            # one ACCU on every output that gives one: the engine's, as fkbs has always read it
            settings["aggregation"] = accus.pop()
    for key, val in (
        ("conjunction", "min"),
        ("disjunction", "max"),
        ("implication", "min"),
        ("aggregation", "max"),
    ):
        settings.setdefault(key, val)
    return settings


def _iec_operators(ops, dialect, path) -> dict:
    def norm(word, kind, role):
        if word not in ops:
            return None
        if ops[word][0].value.upper() == "NONE":
            return None
        return _norm(ops[word], kind, role, path)

    and_ = norm("AND", "t", "conjunction")
    or_ = norm("OR", "s", "disjunction")
    if dialect == "iec":
        if and_ is not None and or_ is None:
            or_ = _DUAL.get(and_)
        elif or_ is not None and and_ is None:
            and_ = {v: k for k, v in _DUAL.items()}.get(or_, "min")
    return {
        "conjunction": and_,
        "disjunction": or_,
        "implication": norm("ACT", "t", "implication"),
        "aggregation": norm("ACCU", "s", "aggregation"),
    }


def _jfuzzylogic_operators(ops, path, notes) -> dict:
    pair = None
    for word in ("AND", "OR"):  # jFuzzyLogic: each sets both; OR is read after AND here
        if word not in ops:
            continue
        tok = ops[word][0]
        name = tok.value.upper()
        if word == "OR":
            name = _dialects.JFUZZYLOGIC_OR.get(name)
        if name not in _dialects.JFUZZYLOGIC_AND:
            valid = _dialects.JFUZZYLOGIC_AND if word == "AND" else _dialects.JFUZZYLOGIC_OR
            raise FileFormatError(
                f"unknown {word} {tok.value!r}; valid: {', '.join(valid)}", tok.line, path
            )
        pair = _dialects.JFUZZYLOGIC_AND[name]
    if pair and len([w for w in ("AND", "OR") if w in ops]) == 1 and pair[0] != "min":
        notes.append(f"AND {pair[0]} with OR {pair[1]}, the pair jFuzzyLogic sets together")
    implication = None
    if "ACT" in ops:
        tok = ops["ACT"][0]
        implication = _dialects.JFUZZYLOGIC_ACT.get(tok.value.upper())
        if implication is None:
            raise FileFormatError(f"unknown ACT {tok.value!r}; valid: MIN, PROD", tok.line, path)
    return {
        "conjunction": pair[0] if pair else None,
        "disjunction": pair[1] if pair else None,
        "implication": implication,
    }


def _read(text: str, path, dialect):
    text = text.lstrip("\ufeff")
    dialect = _dialects.known(dialect)
    notes: list[str] = []
    if dialect is None:
        dialect, why = _dialects.detect_fcl(text)
        if why:
            notes.append(f"read as {dialect}, told by: {', '.join(why)}")
    return _Reader(text, path, dialect, notes).blocks(), dialect, notes


def loads_fcl(
    text: str,
    *,
    path: str | None = None,
    errors: list | None = None,
    dialect: str | None = None,
    block: str | None = None,
) -> Engine:
    """Build an engine from FCL text in `dialect` ("iec", "jfuzzylogic", "fuzzylite"; None: tell
    it from the text). A file with several function blocks needs `block`, the one to build (or
    `loads_fcl_all`). With `errors` (a list), bad rules are collected there and skipped instead of
    aborting the load (used by the linter)."""
    blocks, dialect, notes = _read(text, path, dialect)
    names = [b.name for b in blocks]
    if block is None:
        if len(blocks) > 1:
            raise FileFormatError(
                f"the file has {len(blocks)} function blocks ({', '.join(names)}): name one "
                "(block=, or --block), or load them all",
                blocks[1].token.line,
                path,
            )
        chosen = blocks[0]
    else:
        chosen = next((b for b in blocks if b.name == block), None)
        if chosen is None:
            raise FileFormatError(
                f"no function block {block!r}; the file has {', '.join(names)}", 0, path
            )
    return _build(chosen, dialect, path, errors, list(notes))


def loads_fcl_all(
    text: str, *, path: str | None = None, errors: list | None = None, dialect: str | None = None
) -> dict[str, Engine]:
    """Every function block of an FCL text, by name, in file order."""
    blocks, dialect, notes = _read(text, path, dialect)
    engines: dict[str, Engine] = {}
    for b in blocks:
        if b.name in engines:
            raise FileFormatError(f"two function blocks are named {b.name!r}", b.token.line, path)
        engines[b.name] = _build(b, dialect, path, errors, list(notes))
    return engines


# ---------------------------------------------------------------------------------------- write
def _term_text(t, dialect: str, inputs=()) -> str:
    if dialect == "jfuzzylogic":
        return _jfuzzylogic_term_text(t, inputs)
    if dialect == "fuzzylite":
        return _fuzzylite_term_text(t)
    if t.kind == "points":
        return " ".join(f"({fmt(x)}, {fmt(y)})" for x, y in t.points())
    if t.kind == "singleton":
        return fmt(t.params[0])
    if t.kind == "function":
        return f"function {t.formula.text}"
    return " ".join([_WRITE[t.kind], *(fmt(p) for p in t.params)])


def _points_text(points) -> str:
    return " ".join(f"({fmt(x)}, {fmt(y)})" for x, y in points)


def _jfuzzylogic_term_text(t, inputs) -> str:
    p = t.params
    if t.kind in ("singleton", "constant"):
        return fmt(p[0])
    if t.kind == "linear":  # jFuzzyLogic has no linear term: the same sum, as a FUNCTION
        terms = [f"{fmt(c)} * {n}" for c, n in zip(p[:-1], inputs, strict=True) if c]
        return f"FUNCTION {' + '.join([*terms, fmt(p[-1])])}"
    if t.kind == "function":
        text = _formula.jfuzzylogic_text(t.formula)
        if text is None:
            raise ExportError(
                f"term {t.name!r}: jFuzzyLogic's FUNCTION cannot say {t.formula.text}"
            )
        return f"FUNCTION {text}"
    if t.kind == "cosine":
        return f"COSINE {fmt(p[1] / 2)} {fmt(p[0])}"
    if t.kind == "gauss2" and p[0] > p[2]:
        raise ExportError(f"term {t.name!r}: jFuzzyLogic's GAUSS2 needs mean1 <= mean2")
    names = {
        "triangle": "TRIAN",
        "trapezoid": "TRAPE",
        "gaussian": "GAUSS",
        "gauss2": "GAUSS2",
        "bell": "GBELL",
        "sigmoid": "SIGM",
        "dsigmoid_positive": "DSIGM",
    }
    if t.kind in names:
        return " ".join([names[t.kind], *(fmt(v) for v in p)])
    if t.points() is not None and all(math.isfinite(x) for x, _ in t.points()):
        return _points_text(t.points())
    raise ExportError(f"term {t.name!r} ({t.kind}) has no jFuzzyLogic form")


def _fuzzylite_term_text(t) -> str:
    if t.kind in ("singleton", "constant"):
        return fmt(t.params[0])
    if t.kind == "points":
        return _points_text(t.points())
    if t.kind == "function":
        return f"Function {t.formula.text}"
    if t.kind not in _dialects.FUZZYLITE_CLASS:
        raise ExportError(f"term {t.name!r} ({t.kind}) has no fuzzylite form")
    return " ".join([_dialects.FUZZYLITE_CLASS[t.kind], *map(fmt, fuzzylite_parameters(t))])


def fuzzylite_parameters(t) -> list[float]:
    """A term's parameters in fuzzylite's order."""
    _, order = _dialects.FUZZYLITE_TERMS[_dialects.FUZZYLITE_CLASS[t.kind]]
    if order is None:
        return list(t.params)
    params = [0.0] * len(order)
    for pos, k in enumerate(order):
        params[k] = t.params[pos]
    return params


def antecedent_text(node, dialect: str) -> str:
    """An antecedent in the dialect's rule syntax (jFuzzyLogic: every group in parentheses, since
    its AND and OR share a level; fuzzylite: lower-case keywords, hedges only)."""
    if isinstance(node, Proposition):
        if dialect == "jfuzzylogic":
            if node.term is None or node.hedges not in ((), ("not",)):
                raise ExportError(f"jFuzzyLogic has no hedges: {node.text()}")
            return f"{node.variable} IS {'NOT ' if node.hedges else ''}{node.term}"
        return " ".join([node.variable, "is", *node.hedges, *([node.term] if node.term else [])])
    if isinstance(node, Not):
        if dialect == "fuzzylite":
            if not isinstance(node.operand, Proposition):
                raise ExportError("fuzzylite has no NOT over a group, only the hedge 'not'")
            p = node.operand
            return antecedent_text(Proposition(p.variable, p.term, ("not", *p.hedges)), dialect)
        return f"NOT ({antecedent_text(node.operand, dialect)})"
    word = " AND " if isinstance(node, And) else " OR "
    if dialect == "fuzzylite":
        word = word.lower()
    parts = []
    for o in node.operands:
        text = antecedent_text(o, dialect)
        wrap = isinstance(o, And | Or) and (dialect == "jfuzzylogic" or isinstance(o, Or))
        parts.append(f"({text})" if wrap else text)
    return word.join(parts)


def _rule_text(rule, dialect: str) -> str:
    if dialect == "iec":
        return rule.text
    ante = antecedent_text(rule.antecedent, dialect)
    if dialect == "fuzzylite":
        cons = " and ".join(
            " ".join([c.variable, "is", *c.hedges, c.term]) for c in rule.consequents
        )
        weight = "" if rule.weight == 1.0 else f" with {fmt(rule.weight)}"
        return f"if {ante} then {cons}{weight}"
    if any(c.hedges for c in rule.consequents):
        raise ExportError(f"jFuzzyLogic has no hedges: {rule.text}")
    cons = ", ".join(f"{c.variable} IS {c.term}" for c in rule.consequents)
    weight = "" if rule.weight == 1.0 else f" WITH {fmt(rule.weight)}"
    return f"IF {ante} THEN {cons}{weight}"


def _split(rule: Rule, keep: Callable[[Consequent], bool]) -> list[Rule]:
    """The rule as one rule per run of consequents that `keep` accepts and that names each output
    once (what a dialect without repeated outputs can say; it evaluates the same)."""
    out: list[list[Consequent]] = []
    seen: set[str] = set()
    current: list[Consequent] = []
    for c in rule.consequents:
        if not keep(c):
            continue
        if c.variable in seen:
            out.append(current)
            seen, current = set(), []
        seen.add(c.variable)
        current.append(c)
    if current:
        out.append(current)
    return [type(rule)(rule.antecedent, tuple(cs), rule.weight) for cs in out]


def _chained(engine) -> bool:
    outs = {o.name for o in engine.outputs}
    return any(any(p.variable in outs for p in propositions(r.antecedent)) for r in engine.rules)


def check_weighted(o, dialect: str):
    if not (o.is_sugeno or o.weighted):
        return
    mamdani = [t.name for t in o.terms if not (t.sugeno or t.kind == "singleton")]
    if mamdani and not o.tsukamoto:
        raise ExportError(
            f"output {o.name!r}: {dialect} cannot weigh the centroids of Mamdani terms "
            f"({', '.join(mamdani)})"
        )


def dumps_fcl(engine: Engine, dialect: str = "iec") -> str:
    """FCL text for `engine` in `dialect`; reading it back in that dialect gives an engine that
    evaluates the same. Raises `ExportError` for what the dialect cannot say."""
    return dumps_fcl_all([engine], dialect)


def dumps_fcl_all(engines, dialect: str = "iec") -> str:
    """FCL text with one function block per engine."""
    if dialect not in _dialects.DIALECTS:
        raise ExportError(f"unknown dialect {dialect!r}; valid: {', '.join(_dialects.DIALECTS)}")
    writer = {"iec": _iec_block, "jfuzzylogic": _jfuzzylogic_block, "fuzzylite": _fuzzylite_block}
    blocks = [writer[dialect](e) for e in engines]
    head = ["// fuzzylite FCL, written by fkbs", ""] if dialect == "fuzzylite" else []
    return "\n".join(head) + "\n".join(blocks)


def block_name(engine: Engine) -> str:
    """The engine's name as FCL can write it (an identifier)."""
    kept = "".join(c for c in engine.name if c.isalnum() or c == "_") or "engine"
    return f"_{kept}" if kept[0].isdigit() else kept


def _iec_block(engine: Engine) -> str:
    out = [f"FUNCTION_BLOCK {block_name(engine)}", ""]
    out.append("VAR_INPUT")
    out += [f"    {v.name} : REAL;" for v in engine.inputs]
    out += ["END_VAR", "", "VAR_OUTPUT"]
    out += [f"    {v.name} : REAL;" for v in engine.outputs]
    out += ["END_VAR", ""]
    for v in engine.inputs:
        out.append(f"FUZZIFY {v.name}")
        out.append(f"    RANGE := ({fmt(v.minimum)} .. {fmt(v.maximum)});")
        out += [f"    TERM {t.name} := {_term_text(t, 'iec')};" for t in v.terms]
        out += ["END_FUZZIFY", ""]
    for o in engine.outputs:
        out.append(f"DEFUZZIFY {o.name}")
        out.append(f"    RANGE := ({fmt(o.minimum)} .. {fmt(o.maximum)});")
        out += [f"    TERM {t.name} := {_term_text(t, 'iec')};" for t in o.terms]
        method = _WRITE_METHOD[o.defuzzifier] + (" TSUKAMOTO" if o.tsukamoto else "")
        out.append(f"    METHOD : {method};")
        out.append(f"    DEFAULT := {fmt(o.default)};")
        if o.aggregation is not None:
            out.append(f"    ACCU : {o.aggregation.fcl};")
        locks = [w for w, on in (("PREVIOUS", o.lock_previous), ("RANGE", o.lock_range)) if on]
        if locks:
            out.append(f"    LOCK : {', '.join(locks)};")
        if o.resolution is not None:
            out.append(f"    RESOLUTION := {o.resolution};")
        out += ["END_DEFUZZIFY", ""]
    out.append("RULEBLOCK rules")
    out.append(f"    AND : {engine.conjunction.fcl};")
    out.append(f"    OR : {engine.disjunction.fcl};")
    out.append(f"    ACT : {engine.implication.fcl};")
    out.append(f"    ACCU : {engine.aggregation.fcl};")
    rules = [piece for r in engine.rules for piece in _split(r, lambda c: True)]
    out += [f"    RULE {i} : {r.text};" for i, r in enumerate(rules, start=1)]
    out += ["END_RULEBLOCK", "", "END_FUNCTION_BLOCK", ""]
    return "\n".join(out)


def _jfuzzylogic_block(engine: Engine) -> str:
    if _chained(engine):
        raise ExportError("jFuzzyLogic reads an output in an antecedent as its last value")
    pair = {v: k for k, v in _dialects.JFUZZYLOGIC_AND.items()}.get(
        (engine.conjunction.name, engine.disjunction.name)
    )
    if pair is None:
        raise ExportError(
            f"jFuzzyLogic pairs AND and OR; {engine.conjunction.name} with "
            f"{engine.disjunction.name} is not one of its pairs"
        )
    act = {v: k for k, v in _dialects.JFUZZYLOGIC_ACT.items()}.get(engine.implication.name)
    if act is None:
        raise ExportError(f"jFuzzyLogic's ACT is MIN or PROD, not {engine.implication.name}")
    accu_names = {v: k for k, v in _dialects.JFUZZYLOGIC_ACCU.items()}
    accu = {}
    for o in engine.outputs:
        if o.lock_range:
            raise ExportError(f"output {o.name!r}: jFuzzyLogic has no lock-range")
        if o.lock_previous and not math.isnan(o.default):
            raise ExportError(f"output {o.name!r}: jFuzzyLogic keeps its last value only as NC")
        if o.defuzzifier == "weighted_sum" or o.tsukamoto:
            raise ExportError(f"output {o.name!r}: jFuzzyLogic has neither WTSUM nor Tsukamoto")
        check_weighted(o, "jFuzzyLogic")
        norm = o.aggregation if o.weighted or o.is_sugeno else engine.aggregation_of(o)
        name = "sum" if norm is None else norm.name
        if name not in accu_names:
            raise ExportError(f"output {o.name!r}: jFuzzyLogic has no ACCU {name}")
        accu[o.name] = name
    names = [v.name for v in engine.inputs]
    out = [f"FUNCTION_BLOCK {block_name(engine)}", "", "VAR_INPUT"]
    for v in engine.inputs:
        out.append(f"    {v.name} : REAL; RANGE := ({fmt(v.minimum)} .. {fmt(v.maximum)});")
    out += ["END_VAR", "", "VAR_OUTPUT"]
    out += [f"    {v.name} : REAL;" for v in engine.outputs]
    out += ["END_VAR", ""]
    for v in engine.inputs:
        if v.terms:
            out.append(f"FUZZIFY {v.name}")
            out += [f"    TERM {t.name} := {_term_text(t, 'jfuzzylogic')};" for t in v.terms]
            out += ["END_FUZZIFY", ""]
    for o in engine.outputs:
        out.append(f"DEFUZZIFY {o.name}")
        out += [f"    TERM {t.name} := {_term_text(t, 'jfuzzylogic', names)};" for t in o.terms]
        method = _WRITE_METHOD[o.defuzzifier]
        if method == "COGS" and any(t.kind in ("function", "linear") for t in o.terms):
            method = "COGF"
        out.append(f"    METHOD : {method};")
        out.append(f"    DEFAULT := {'NC' if math.isnan(o.default) else fmt(o.default)};")
        out.append(f"    RANGE := ({fmt(o.minimum)} .. {fmt(o.maximum)});")
        out += ["END_DEFUZZIFY", ""]
    for k, name in enumerate(dict.fromkeys(accu.values()) or ["max"], start=1):

        def in_block(c: Consequent, name: str = name) -> bool:
            return accu[c.variable] == name

        rules = [piece for r in engine.rules for piece in _split(r, in_block)]
        out.append(f"RULEBLOCK rules{k}" if len(set(accu.values())) > 1 else "RULEBLOCK rules")
        out.append(f"    AND : {pair};")
        out.append(f"    ACT : {act};")
        out.append(f"    ACCU : {accu_names[name]};")
        out += [f"    RULE {i} : {_rule_text(r, 'jfuzzylogic')};" for i, r in enumerate(rules, 1)]
        out += ["END_RULEBLOCK", ""]
    out += ["END_FUNCTION_BLOCK", ""]
    return "\n".join(out)


def _fuzzylite_norm(norm) -> str:
    names = {"sum": "UnboundedSum"}
    return names.get(norm.name, norm.fcl)


def _fuzzylite_block(engine: Engine) -> str:
    out = [f"FUNCTION_BLOCK {block_name(engine)}", "", "VAR_INPUT"]
    out += [f"    {v.name}: REAL;" for v in engine.inputs]
    out += ["END_VAR", "", "VAR_OUTPUT"]
    out += [f"    {v.name}: REAL;" for v in engine.outputs]
    out += ["END_VAR", ""]
    for v in engine.inputs:
        out.append(f"FUZZIFY {v.name}")
        out.append(f"    RANGE := ({fmt(v.minimum)} .. {fmt(v.maximum)});")
        out += [f"    TERM {t.name} := {_term_text(t, 'fuzzylite')};" for t in v.terms]
        out += ["END_FUZZIFY", ""]
    for o in engine.outputs:
        check_weighted(o, "fuzzylite")
        out.append(f"DEFUZZIFY {o.name}")
        out.append(f"    RANGE := ({fmt(o.minimum)} .. {fmt(o.maximum)});")
        out += [f"    TERM {t.name} := {_term_text(t, 'fuzzylite')};" for t in o.terms]
        weighted = o.weighted or o.is_sugeno
        method = {"weighted_sum": "COGSS"}.get(o.defuzzifier, _WRITE_METHOD[o.defuzzifier])
        out.append(f"    METHOD : {method};")
        if weighted:
            if o.aggregation is not None and o.aggregation.name != "sum":
                out.append(f"    ACCU : {_fuzzylite_norm(o.aggregation)};")
            elif o.tsukamoto and o.aggregation is None:
                raise ExportError(
                    f"output {o.name!r}: fuzzylite accumulates a term's activations before "
                    "inverting it; give the output an aggregation"
                )
        else:
            out.append(f"    ACCU : {_fuzzylite_norm(engine.aggregation_of(o))};")
        out.append(f"    DEFAULT := {fmt(o.default).lower()}{' | NC' if o.lock_previous else ''};")
        if o.lock_range:
            out.append("    LOCK : RANGE;")
        out += ["END_DEFUZZIFY", ""]
    out.append("RULEBLOCK rules")
    out.append(f"    AND : {engine.conjunction.fcl};")
    out.append(f"    OR : {engine.disjunction.fcl};")
    out.append(f"    ACT : {engine.implication.fcl};")
    rules = [piece for r in engine.rules for piece in _dialects.fuzzylite_pieces(r)]
    out += [f"    RULE {i} : {_rule_text(r, 'fuzzylite')}" for i, r in enumerate(rules, start=1)]
    out += ["END_RULEBLOCK", "", "END_FUNCTION_BLOCK", ""]
    return "\n".join(out)
