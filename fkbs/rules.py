"""Rule language: tokenizer, AST and parser.

    IF emotion IS negative AND (sound IS NOT normal OR head IS very low)
    THEN nurse_call IS yes, record IS yes WITH 0.8

Keywords are case-insensitive (IF THEN IS AND OR NOT WITH, and the hedges very somewhat extremely
seldom any); variable and term names are case-sensitive. NOT binds tighter than AND, AND tighter
than OR. Consequents are separated by commas (or AND, as fuzzylite writes them). `WITH w` weights
the rule. `x IS any` holds for every x.

Two dialects read more: `Syntax(flat=True)` gives AND and OR one precedence, left to right, as
jFuzzyLogic's grammar does (`a AND b OR c AND d` is `((a AND b) OR c) AND d`);
`Syntax(chained=True)` lets an antecedent test an output (fuzzylite's chained rules: the degree is
the activation that the rules before it gave that output's term); `Syntax(repeated_outputs=True)`
lets one consequent name an output twice, as jFuzzyLogic allows; `Syntax(consequent_hedges=True)`
lets a hedge modify the strength a rule gives one output (`THEN y IS very high`), as fuzzylite does.
The tree is the same whatever the syntax, and `Rule.text` always writes this module's own syntax,
with parentheses where precedence needs them.
"""

from __future__ import annotations

import difflib
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import NoReturn

from .errors import RuleSyntaxError
from .hedges import ANY, HEDGES

KEYWORDS = {"if", "then", "is", "and", "or", "not", "with"}

_TOKEN = re.compile(
    r"""
    (?P<ws>[ \t\r\f\v]+)
  | (?P<nl>\n)
  | (?P<comment>//[^\n]*|\#[^\n]*)
  | (?P<block>\(\*.*?\*\)|/\*.*?\*/)
  | (?P<num>[-+]?(?:\d+(?:\.(?!\.)\d*)?|\.\d+)(?:[eE][-+]?\d+)?)
  | (?P<name>[A-Za-z_][A-Za-z0-9_]*)
  | (?P<punct>:=|\.\.|[():;,\[\]=|+\-*/^%~!{}])
  | (?P<str>'[^'\n]*')
    """,
    re.VERBOSE | re.DOTALL,
)


@dataclass(frozen=True)
class Token:
    kind: str  # "num", "name", "punct", "str", "end"
    value: str
    line: int
    column: int

    @property
    def lower(self) -> str:
        return self.value.lower()


def tokenize(text: str, line: int = 1, column: int = 1) -> list[Token]:
    """Split `text` into tokens carrying 1-based line and column; comments are skipped."""
    tokens: list[Token] = []
    pos = 0
    line_start = -(column - 1)
    while pos < len(text):
        m = _TOKEN.match(text, pos)
        if m is None:
            raise RuleSyntaxError(f"unexpected character {text[pos]!r}", line, pos - line_start + 1)
        kind = m.lastgroup
        assert kind is not None  # every alternative of _TOKEN is a named group
        value = m.group()
        if kind == "nl":
            line += 1
            line_start = m.end()
        elif kind == "block":
            if "\n" in value:
                line += value.count("\n")
                line_start = pos + value.rindex("\n") + 1
        elif kind not in ("ws", "comment"):
            tokens.append(Token(kind, value, line, pos - line_start + 1))
        pos = m.end()
    tokens.append(Token("end", "", line, pos - line_start + 1))
    return tokens


# ---------------------------------------------------------------------------------------------- AST


@dataclass(frozen=True)
class Syntax:
    """What a rule may say beyond the core language (see the module docstring)."""

    flat: bool = False
    chained: bool = False
    repeated_outputs: bool = False
    consequent_hedges: bool = False


STRICT = Syntax()
# What a Rule object built by a reader may hold: the engine re-checks such rules with it.
PERMISSIVE = Syntax(chained=True, repeated_outputs=True, consequent_hedges=True)


@dataclass(frozen=True)
class Proposition:
    variable: str
    term: str | None  # None only with the hedge `any`, which stands for the term
    hedges: tuple[str, ...] = ()

    def text(self) -> str:
        words = [self.variable, "IS", *self.hedges]
        return " ".join(words if self.term is None else [*words, self.term])


@dataclass(frozen=True)
class And:
    operands: tuple[Node, ...]

    def text(self) -> str:
        return " AND ".join(_wrap(o, Or) for o in self.operands)


@dataclass(frozen=True)
class Or:
    operands: tuple[Node, ...]

    def text(self) -> str:
        return " OR ".join(o.text() for o in self.operands)


@dataclass(frozen=True)
class Not:
    operand: Node

    def text(self) -> str:
        return "NOT " + _wrap(self.operand, (And, Or), always=True)


# An antecedent: a proposition, or AND / OR / NOT of antecedents.
Node = Proposition | And | Or | Not


def _wrap(node: Node, types: type | tuple[type, ...], always: bool = False) -> str:
    if isinstance(node, types) or (always and not isinstance(node, Not)):
        return f"({node.text()})"
    return node.text()


@dataclass(frozen=True)
class Consequent:
    variable: str
    term: str
    hedges: tuple[str, ...] = ()  # applied to the rule's strength for this output only

    def text(self) -> str:
        return " ".join([self.variable, "IS", *self.hedges, self.term])


@dataclass(frozen=True)
class Rule:
    antecedent: Node
    consequents: tuple[Consequent, ...]
    weight: float = 1.0

    @property
    def text(self) -> str:
        s = f"IF {self.antecedent.text()} THEN " + ", ".join(c.text() for c in self.consequents)
        if self.weight != 1.0:
            s += f" WITH {self.weight!r}"
        return s

    def __str__(self) -> str:
        return self.text


def propositions(node):
    """Yield the propositions of an antecedent, left to right."""
    if isinstance(node, Proposition):
        yield node
    elif isinstance(node, Not):
        yield from propositions(node.operand)
    else:
        for o in node.operands:
            yield from propositions(o)


# ------------------------------------------------------------------------------------------- parser


def _suggest(word: str, names: Sequence[str]) -> list[str]:
    if not names:
        return []
    close = difflib.get_close_matches(word, names, n=len(names), cutoff=0.6)
    return close + [n for n in names if n not in close]


class _Parser:
    def __init__(self, tokens, inputs, outputs, syntax: Syntax = STRICT):
        self.toks = tokens
        self.i = 0
        self.inputs = inputs
        self.outputs = outputs
        self.syntax = syntax
        # a chained antecedent may name an output; inputs win when a name is both
        self.tested = {**outputs, **inputs} if syntax.chained else inputs

    @property
    def tok(self) -> Token:
        return self.toks[self.i]

    def fail(self, message, tok=None, valid=None) -> NoReturn:
        tok = tok or self.tok
        raise RuleSyntaxError(message, tok.line, tok.column, valid)

    def found(self, tok=None) -> str:
        tok = tok or self.tok
        return "end of rule" if tok.kind == "end" else repr(tok.value)

    def keyword(self, word) -> bool:
        if self.tok.kind == "name" and self.tok.lower == word:
            self.i += 1
            return True
        return False

    def expect(self, word):
        if not self.keyword(word):
            self.fail(f"expected {word.upper()}, found {self.found()}", valid=[word.upper()])

    def rule(self) -> Rule:
        self.expect("if")
        ante = self.disjunction()
        if not (self.tok.kind == "name" and self.tok.lower == "then"):
            self.fail(
                f"expected AND, OR or THEN, found {self.found()}", valid=["AND", "OR", "THEN"]
            )
        self.i += 1
        cons = [self.consequent()]
        weight = 1.0
        while True:
            if (
                self.tok.kind == "punct"
                and self.tok.value == ","
                or self.tok.kind == "name"
                and self.tok.lower == "and"
            ):
                self.i += 1
            elif self.tok.kind == "name" and self.tok.lower == "with":
                self.i += 1
                weight = self.weight()
                break
            else:
                break
            cons.append(self.consequent())
        if self.tok.kind != "end":
            self.fail(
                f"expected ',', WITH or end of rule, found {self.found()}", valid=[",", "WITH"]
            )
        seen = {}
        for c in cons:
            if c.variable in seen and not self.syntax.repeated_outputs:
                self.fail(
                    f"output {c.variable!r} appears twice in the consequent", tok=self.toks[0]
                )
            seen[c.variable] = c
        return Rule(ante, tuple(cons), weight)

    def weight(self) -> float:
        tok = self.tok
        if tok.kind != "num":
            self.fail(f"expected a weight between 0 and 1 after WITH, found {self.found()}")
        w = float(tok.value)
        if not 0.0 <= w <= 1.0:
            self.fail(f"rule weight {tok.value} is outside [0, 1]")
        self.i += 1
        return w

    def disjunction(self):
        if self.syntax.flat:
            return self.flat()
        ops = [self.conjunction()]
        while self.keyword("or"):
            ops.append(self.conjunction())
        return ops[0] if len(ops) == 1 else Or(tuple(ops))

    def flat(self):
        """AND and OR at one level, left to right (jFuzzyLogic)."""
        node = self.factor()
        while self.tok.kind == "name" and self.tok.lower in ("and", "or"):
            cls = And if self.tok.lower == "and" else Or
            self.i += 1
            right = self.factor()
            node = cls((*node.operands, right)) if isinstance(node, cls) else cls((node, right))
        return node

    def conjunction(self):
        ops = [self.factor()]
        while self.keyword("and"):
            ops.append(self.factor())
        return ops[0] if len(ops) == 1 else And(tuple(ops))

    def factor(self):
        tok = self.tok
        if tok.kind == "punct" and tok.value == "(":
            self.i += 1
            node = self.disjunction()
            if not (self.tok.kind == "punct" and self.tok.value == ")"):
                self.fail(f"expected ')' to close '(' at column {tok.column}, found {self.found()}")
            self.i += 1
            return node
        if self.keyword("not"):
            return Not(self.factor())
        return self.proposition()

    def variable_name(self, table, role):
        tok = self.tok
        names = list(table)
        if tok.kind != "name" or tok.lower in KEYWORDS:
            self.fail(f"expected {role} variable, found {self.found()}", valid=names)
        if tok.value not in table:
            self.fail(f"unknown {role} variable {tok.value!r}", valid=_suggest(tok.value, names))
        self.i += 1
        return tok.value

    def term_name(self, variable, table, allow_hedges):
        terms = list(table[variable])
        tok = self.tok
        if tok.kind != "name":
            self.fail(f"expected a term of {variable!r}, found {self.found()}", valid=terms)
        if tok.value not in terms:
            if tok.lower in HEDGES and not allow_hedges:
                self.fail(f"hedge {tok.value!r} is not allowed in a consequent", valid=terms)
            self.fail(
                f"unknown term {tok.value!r} of variable {variable!r}",
                valid=_suggest(tok.value, terms) + (list(HEDGES) if allow_hedges else []),
            )
        self.i += 1
        return tok.value

    def proposition(self):
        var = self.variable_name(self.tested, "input or output" if self.syntax.chained else "input")
        self.expect("is")
        hedges = []
        terms = self.tested[var]
        while (
            self.tok.kind == "name"
            and self.tok.lower in (*HEDGES, ANY)
            and self.tok.value not in terms
        ):
            hedges.append(self.tok.lower)
            self.i += 1
            if hedges[-1] == ANY:
                return Proposition(var, None, tuple(hedges))
        return Proposition(var, self.term_name(var, self.tested, True), tuple(hedges))

    def consequent(self):
        var = self.variable_name(self.outputs, "output")
        self.expect("is")
        hedges = []
        terms = self.outputs[var]
        while (
            self.syntax.consequent_hedges
            and self.tok.kind == "name"
            and self.tok.lower in HEDGES
            and self.tok.value not in terms
        ):
            hedges.append(self.tok.lower)
            self.i += 1
        return Consequent(var, self.term_name(var, self.outputs, False), tuple(hedges))


def parse_tokens(
    tokens: list[Token],
    inputs: Mapping[str, Sequence[str]],
    outputs: Mapping[str, Sequence[str]],
    syntax: Syntax = STRICT,
) -> Rule:
    """Parse one rule from `tokens` (ending with an "end" token)."""
    return _Parser(tokens, inputs, outputs, syntax).rule()


def parse_rule(
    text: str,
    inputs: Mapping[str, Sequence[str]],
    outputs: Mapping[str, Sequence[str]],
    line: int = 1,
    column: int = 1,
    syntax: Syntax = STRICT,
) -> Rule:
    """Parse `text` against `inputs` / `outputs` (variable name -> its term names)."""
    return parse_tokens(tokenize(text, line, column), inputs, outputs, syntax)


def parse_rules(
    text: str, inputs: Mapping[str, Sequence[str]], outputs: Mapping[str, Sequence[str]]
) -> list[Rule]:
    """Parse one rule per non-blank line (comments allowed); the first error aborts everything."""
    rules = []
    for n, line in enumerate(text.splitlines(), start=1):
        toks = tokenize(line, n)
        if toks[0].kind != "end":
            rules.append(parse_tokens(toks, inputs, outputs))
    return rules
