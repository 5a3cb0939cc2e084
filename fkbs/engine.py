"""The engine: a compiled rule base, evaluated one input at a time or in batches.

At construction the rule base is compiled into two generated Python functions — a scalar one (plain
floats, for single evaluations) and a numpy one (for chunks of a batch) — that compute every input
term's membership, every rule's firing strength and every output piece's level; plus one
defuzzification plan per output (see `fkbs.defuzzifiers`). Nothing is rebuilt between evaluations.

Inputs outside a variable's range are clipped to it. A NaN (or missing, or unknown) input raises
`InputError`: a NaN never silently becomes a number. Outputs are computed in declaration order, so
a function term of a Takagi-Sugeno output can read the outputs before it, as fuzzylite's can.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence

import numpy as np

from . import hedges as _hedges
from . import norms as _norms
from .defuzzifiers import (
    DISCRETISATIONS,
    FUZZYLITE6_TOLERANCE,
    ExactPlan,
    SampledPlan,
    WeightedPlan,
    segments_defuzz,
)
from .errors import DefinitionError, InputError
from .rules import (
    PERMISSIVE,
    And,
    Not,
    Proposition,
    Rule,
    parse_rule,
    parse_rules,
    propositions,
)
from .terms import Function, Term
from .variables import InputVariable, OutputVariable

# The fine grid on which exact integration falls back for curved sets.
FINE_RESOLUTION = 10001
CHUNK = 16384

# The (rule index, consequent hedges) whose strengths feed one piece of a plan.
_Feeds = list[tuple[int, tuple[str, ...]]]

_HEDGE_CODE = {
    "not": "(1.0 - {})",
    "very": "({0} * {0})",
    "somewhat": "_sqrt({})",
    "extremely": "_h_extremely({})",
    "seldom": "_h_seldom({})",
}


class Result:
    """One evaluation: `outputs` (name -> float) and `defaulted` (outputs that fell back to
    default).

    With `trace=True` also `memberships` (input -> term -> degree), `strengths` (one per rule, in
    order, weight included) and `aggregated` (output -> (x, y) arrays of its aggregated fuzzy set;
    None for Takagi-Sugeno outputs).
    """

    __slots__ = (
        "outputs",
        "defaulted",
        "inputs",
        "memberships",
        "strengths",
        "aggregated",
        "rules",
    )

    def __init__(
        self,
        outputs,
        defaulted,
        inputs,
        memberships=None,
        strengths=None,
        aggregated=None,
        rules=None,
    ):
        self.outputs = outputs
        self.defaulted = defaulted
        self.inputs = inputs
        self.memberships = memberships
        self.strengths = strengths
        self.aggregated = aggregated
        self.rules = rules

    def __getitem__(self, name):
        return self.outputs[name]

    def to_dict(self) -> dict:
        """JSON-ready form (floats, lists; NaN stays NaN)."""
        d = {
            "inputs": dict(self.inputs),
            "outputs": dict(self.outputs),
            "defaulted": sorted(self.defaulted),
        }
        if self.strengths is not None:
            d["memberships"] = self.memberships
            d["rules"] = [
                {"rule": i + 1, "text": t, "strength": s}
                for i, (t, s) in enumerate(zip(self.rules, self.strengths, strict=True))
            ]
            d["aggregated"] = {
                k: None if v is None else {"x": v[0].tolist(), "y": v[1].tolist()}
                for k, v in self.aggregated.items()
            }
        return d

    def __repr__(self):
        return f"Result(outputs={self.outputs!r}, defaulted={sorted(self.defaulted)!r})"


class BatchResult(dict):
    """Output name -> numpy array of values; `defaulted` maps output name -> boolean array."""

    defaulted: dict[str, np.ndarray]


class Engine:
    """A fuzzy inference system (Mamdani, Takagi-Sugeno or Tsukamoto).

    `rules` are `Rule` objects or rule text. Operators are named as in `fkbs.norms` (min, prod,
    bounded_difference, drastic_product, einstein_product, hamacher_product, nilpotent_minimum /
    max, probabilistic_sum, bounded_sum, drastic_sum, einstein_sum, hamacher_sum,
    nilpotent_maximum, normalized_sum; aggregation also sum). An output may carry its own
    aggregation, which wins over the engine's.

    Integration: by default (`resolution=None`, `discretisation=None`) piecewise-linear sets are
    defuzzified exactly and others are integrated on a fine grid. `discretisation` reproduces an
    integrating engine instead: "matlab" samples N points including both ends, "fuzzylite" the
    midpoints of N intervals, "jfuzzylogic" N points from the minimum on, one step apart, stopping
    short of the maximum; each with that engine's own centroid, bisector and maxima. "fuzzylite6"
    is fuzzylite 6's C++ engine, whose numbers fuzzylite 6 and 7 publish: fuzzylite's points, its
    older maxima and bisector, and rules that fire only from a strength of 1e-6. N is
    `resolution`, else the output's own `resolution` (from its file), else the engine's usual
    default (`DISCRETISATIONS`). `resolution=N` alone means "matlab", as it always has.
    """

    def __init__(
        self,
        inputs: Sequence[InputVariable],
        outputs: Sequence[OutputVariable],
        rules: Iterable[Rule | str] = (),
        *,
        name: str = "engine",
        conjunction: str = "min",
        disjunction: str = "max",
        implication: str = "min",
        aggregation: str = "max",
        resolution: int | None = None,
        discretisation: str | None = None,
        description: str = "",
    ):
        self.name = name
        self.description = description
        self.inputs = list(inputs)
        self.outputs = list(outputs)
        names = [v.name for v in self.inputs + self.outputs]
        dup = {n for n in names if names.count(n) > 1}
        if dup:
            raise DefinitionError(f"duplicate variable name(s): {', '.join(sorted(dup))}")
        if not names:
            raise DefinitionError("an engine needs at least one variable")
        self.conjunction = _norms.get(conjunction, "t", "conjunction")
        self.disjunction = _norms.get(disjunction, "s", "disjunction")
        self.implication = _norms.get(implication, "t", "implication")
        self.aggregation = _norms.get(aggregation, "s", "aggregation")
        if resolution is not None and int(resolution) < 2:
            raise DefinitionError("resolution must be at least 2 points")
        self.resolution = None if resolution is None else int(resolution)
        if discretisation is None and self.resolution is not None:
            discretisation = "matlab"
        if discretisation is not None and discretisation not in DISCRETISATIONS:
            raise DefinitionError(
                f"unknown discretisation {discretisation!r}; valid: {', '.join(DISCRETISATIONS)}"
            )
        self.discretisation = discretisation
        # The dialect of the file it was read from, and what its reader decided where dialects
        # disagree; `fkbs check` prints both.
        self.dialect: str | None = None
        self.notes: list[str] = []
        self.rules: list[Rule] = []
        self._compile([self._check_rule(r) for r in rules])

    # ------------------------------------------------------------------ definition
    @property
    def input_terms(self) -> dict[str, list[str]]:
        return {v.name: v.term_names() for v in self.inputs}

    @property
    def output_terms(self) -> dict[str, list[str]]:
        return {v.name: v.term_names() for v in self.outputs}

    def input(self, name: str) -> InputVariable:
        return next(v for v in self.inputs if v.name == name)

    def output(self, name: str) -> OutputVariable:
        return next(v for v in self.outputs if v.name == name)

    @property
    def kind(self) -> str:
        """ "sugeno" if every output is Takagi-Sugeno, else "mamdani"."""
        return "sugeno" if all(o.is_sugeno for o in self.outputs) else "mamdani"

    def aggregation_of(self, o: OutputVariable) -> _norms.Norm:
        """The norm that accumulates output `o`: its own, else the engine's."""
        return o.aggregation or self.aggregation

    def _check_rule(self, rule: Rule | str) -> Rule:
        if isinstance(rule, str):
            return parse_rule(rule, self.input_terms, self.output_terms)
        # A Rule object, from a reader or built by hand: re-parse its text so it gets the same
        # checks and messages. Its text is canonical, and a reader may have allowed what a person
        # typing a rule may not (an output tested in an antecedent, one output concluded twice).
        return parse_rule(rule.text, self.input_terms, self.output_terms, syntax=PERMISSIVE)

    def add_rules(self, text: str | Iterable[Rule | str]) -> None:
        """Add rules (text with one rule per line, or an iterable); all or nothing on error."""
        if isinstance(text, str):
            new = parse_rules(text, self.input_terms, self.output_terms)
        else:
            new = [self._check_rule(r) for r in text]
        self._compile(self.rules + new)

    def with_resolution(self, resolution: int | None, discretisation: str | None = None) -> Engine:
        """A copy of this engine integrating with `resolution` points the way `discretisation`
        does (None and None: exact; a resolution alone: MATLAB's way)."""
        copy = Engine(
            self.inputs,
            self.outputs,
            self.rules,
            name=self.name,
            conjunction=self.conjunction.name,
            disjunction=self.disjunction.name,
            implication=self.implication.name,
            aggregation=self.aggregation.name,
            resolution=resolution,
            discretisation=discretisation,
            description=self.description,
        )
        copy.dialect = self.dialect
        copy.notes = list(self.notes)
        return copy

    # ------------------------------------------------------------------ compilation
    def _compile(self, rules: list[Rule]) -> None:
        """Build everything into locals and only then install it, so a failure changes nothing."""
        in_index = {v.name: i for i, v in enumerate(self.inputs)}
        outputs = {o.name: o for o in self.outputs}
        term_index: dict[tuple[str, str], int] = {}
        term_list: list[tuple[int, Term]] = []
        for v in self.inputs:
            for t in v.terms:
                if isinstance(t, Function) and t.formula.names - {"x"}:
                    raise DefinitionError(
                        f"input {v.name!r}: function term {t.name!r} may use only x, not "
                        + ", ".join(sorted(t.formula.names - {"x"}))
                    )
                term_index[(v.name, t.name)] = len(term_list)
                term_list.append((in_index[v.name], t))
        props: dict[Proposition, int] = {}
        for rule in rules:
            for p in propositions(rule.antecedent):
                if p.variable not in outputs:
                    props.setdefault(p, len(props))

        # The generated source holds only generated identifiers and float literals (repr), never a
        # name read from a file, so a rule base cannot inject code.
        ns: dict = {"_sqrt": math.sqrt, **_norms.SCALAR_HELPERS}
        ns["_h_extremely"] = _hedges.SCALAR["extremely"]
        ns["_h_seldom"] = _hedges.SCALAR["seldom"]
        vns: dict = {
            "_and": self.conjunction.compute,
            "_or": self.disjunction.compute,
            "_np": np,
            "_hedge": _hedges.apply,
        }
        xargs = "".join(f", x{i}" for i in range(len(self.inputs)))
        s_lines = [f"def _core(_n{xargs}):"]
        v_lines = [f"def _core(_n{xargs}):", "    _zero = _np.zeros(_n)"]
        for k, (i, t) in enumerate(term_list):
            code = t.scalar_code(f"x{i}")
            if code is None:
                ns[f"_m{k}"] = t.scalar()
                code = f"_m{k}(x{i})"
            s_lines.append(f"    m{k} = {code}")
            vns[f"_m{k}"] = t.membership
            v_lines.append(f"    m{k} = _m{k}(x{i})")
        for p, j in props.items():
            if p.term is None:  # `x IS any`: the hedges before `any` apply to 1
                base, vbase, hedges = "1.0", "(_zero + 1.0)", p.hedges[:-1]
            else:
                k = term_index[(p.variable, p.term)]
                base, vbase, hedges = f"m{k}", f"m{k}", p.hedges
            code = base
            for h in reversed(hedges):
                code = _HEDGE_CODE[h].format(code)
            s_lines.append(f"    p{j} = {code}")
            vns[f"_hedges{j}"] = hedges
            v_lines.append(
                f"    p{j} = _hedge(_hedges{j}, {vbase})" if hedges else f"    p{j} = {vbase}"
            )
        cj, dj = self.conjunction, self.disjunction
        threshold = FUZZYLITE6_TOLERANCE if self.discretisation == "fuzzylite6" else None

        # Chained rules (fuzzylite): a proposition on an output is the activation that the rules
        # before this one gave that term, accumulated with the output's norm (a sum when a
        # weighted output has none).
        concluded: dict[tuple[str, str], list[tuple[int, tuple[str, ...]]]] = {}
        chained_norms = {}
        for o in self.outputs:
            chained_norms[o.name] = (
                o.aggregation if o.weighted or o.is_sugeno else self.aggregation_of(o)
            ) or _norms.NORMS["sum"]
        acc_names: dict[str, str] = {}
        for name, norm in chained_norms.items():
            acc_names[name] = f"_chain{len(acc_names)}"
            vns[acc_names[name]] = norm.compute

        def chained(p, scalar):
            earlier = concluded.get((p.variable, p.term), [])
            norm = chained_norms[p.variable]
            hedges = p.hedges
            if p.term is None:  # `power IS any`
                code, hedges = ("1.0" if scalar else "(_zero + 1.0)"), hedges[:-1]
            elif not earlier:
                code = "0.0" if scalar else "_zero"
            elif scalar:
                code = _fold_scalar(norm, [level(q, h, True) for q, h in earlier])
            else:
                code = level(*earlier[0], False)
                for q, h in earlier[1:]:
                    code = f"{acc_names[p.variable]}({code}, {level(q, h, False)})"
            if scalar:
                for h in reversed(hedges):
                    code = _HEDGE_CODE[h].format(code)
                return code
            if hedges:
                key = f"_hedgesc{len(vns)}"
                vns[key] = hedges
                return f"_hedge({key}, {code})"
            return code

        def level(r, hedges, scalar):
            """A rule's strength as one consequent takes it, through that consequent's hedges."""
            code = f"s{r}"
            if threshold:  # fuzzylite's C++ engine fires a rule only above its tolerance
                code = (
                    f"({code} if {code} >= {threshold!r} else 0.0)"
                    if scalar
                    else f"_np.where({code} >= {threshold!r}, {code}, 0.0)"
                )
            if not hedges:
                return code
            if scalar:
                for h in reversed(hedges):
                    code = _HEDGE_CODE[h].format(code)
                return code
            key = f"_hedgesl{len(vns)}"
            vns[key] = hedges
            return f"_hedge({key}, {code})"

        def s_expr(node):
            if isinstance(node, Proposition):
                return chained(node, True) if node.variable in outputs else f"p{props[node]}"
            if isinstance(node, Not):
                return f"(1.0 - {s_expr(node.operand)})"
            norm = cj if isinstance(node, And) else dj
            return _fold_scalar(norm, [s_expr(o) for o in node.operands])

        def v_expr(node):
            if isinstance(node, Proposition):
                return chained(node, False) if node.variable in outputs else f"p{props[node]}"
            if isinstance(node, Not):
                return f"(1.0 - {v_expr(node.operand)})"
            fn = "_and" if isinstance(node, And) else "_or"
            ops = [v_expr(o) for o in node.operands]
            acc = ops[0]
            for o in ops[1:]:
                acc = f"{fn}({acc}, {o})"
            return acc

        for r, rule in enumerate(rules):
            w = "" if rule.weight == 1.0 else f" * {rule.weight!r}"
            s_lines.append(f"    s{r} = {s_expr(rule.antecedent)}{w}")
            v_lines.append(f"    s{r} = {v_expr(rule.antecedent)}{w} + _zero")
            for c in rule.consequents:
                concluded.setdefault((c.variable, c.term), []).append((r, c.hedges))

        plans = []
        s_levels, v_levels = [], []
        for o in self.outputs:
            plan, groups, norm = self._plan(o, rules)
            plans.append(plan)
            key = f"_group{len(plans)}"
            vns[key] = norm.compute
            s_lv, v_lv = [], []
            for idx in groups:
                if not idx:
                    s_lv.append("0.0")
                    v_lv.append("_zero")
                else:
                    s_lv.append(_fold_scalar(norm, [level(r, h, True) for r, h in idx]))
                    acc = level(*idx[0], False)
                    for r, hs in idx[1:]:
                        acc = f"{key}({acc}, {level(r, hs, False)})"
                    v_lv.append(acc)
            s_levels.append("(" + "".join(f"{c}, " for c in s_lv) + ")")
            v_levels.append("(" + "".join(f"{c}, " for c in v_lv) + ")")
        mt = "(" + "".join(f"m{k}, " for k in range(len(term_list))) + ")"
        st = "(" + "".join(f"s{r}, " for r in range(len(rules))) + ")"
        s_lines.append(f"    return {mt}, {st}, ({''.join(f'{lv}, ' for lv in s_levels)})")
        v_lines.append(f"    return {st}, ({''.join(f'{lv}, ' for lv in v_levels)})")
        exec(compile("\n".join(s_lines), f"<fkbs {self.name!r} scalar>", "exec"), ns)
        exec(compile("\n".join(v_lines), f"<fkbs {self.name!r} vector>", "exec"), vns)

        self._term_list = term_list
        self._score = ns["_core"]
        self._vcore = vns["_core"]
        self._plans = plans
        self._in_specs = [(v.name, v.minimum, v.maximum) for v in self.inputs]
        self._in_names = frozenset(v.name for v in self.inputs)
        self._in_list = [v.name for v in self.inputs]
        self._out_names = [o.name for o in self.outputs]
        self._needs_env = any(getattr(p, "needs_env", False) for p in plans)
        self._finish = [
            (o.name, o.lock_range, o.minimum, o.maximum, o.lock_previous) for o in self.outputs
        ]
        self._plain = not any(o.lock_range or o.lock_previous for o in self.outputs)
        self._scalars = [(o.name, plan.scalar) for o, plan in zip(self.outputs, plans, strict=True)]
        self.rules = list(rules)
        # Rules are fixed once compiled; their text is asked for at every traced evaluation.
        self._rule_texts = [r.text for r in self.rules]

    def _resolution_of(self, o: OutputVariable, mode: str) -> int:
        return self.resolution or o.resolution or DISCRETISATIONS[mode]

    def _plan(
        self, o: OutputVariable, rules: list[Rule]
    ) -> tuple[ExactPlan | SampledPlan | WeightedPlan, list[_Feeds], _norms.Norm]:
        """Defuzzification plan for output `o`, the (rule, consequent hedges) whose strengths feed
        each plan piece, and the norm that combines the strengths of one piece."""
        pairs = [
            (r, c) for r, rule in enumerate(rules) for c in rule.consequents if c.variable == o.name
        ]
        agg = self.aggregation_of(o)
        if not pairs:
            return WeightedPlan(o, []), [], agg
        if o.is_sugeno or o.weighted:
            if o.aggregation is None:
                groups = [[(r, c.hedges)] for r, c in pairs]
                terms = [o.term(c.term) for _, c in pairs]
            else:
                # one piece per position: terms defined alike accumulate together (jFuzzyLogic
                # accumulates COGS per value; fuzzylite per term)
                by_key: dict = {}
                for r, c in pairs:
                    t = o.term(c.term)
                    by_key.setdefault(_position(t), (t, []))[1].append((r, c.hedges))
                terms = [t for t, _ in by_key.values()]
                groups = [idx for _, idx in by_key.values()]
            return WeightedPlan(o, [self._z(o, t) for t in terms]), groups, agg
        if agg.name == "max":
            names = list(dict.fromkeys(c.term for _, c in pairs))
            groups = [[(r, c.hedges) for r, c in pairs if c.term == n] for n in names]
        else:
            names = [c.term for _, c in pairs]
            groups = [[(r, c.hedges)] for r, c in pairs]
        terms = [o.term(n) for n in names]
        if self.discretisation is not None:
            plan = SampledPlan(
                o,
                terms,
                self.implication,
                agg,
                self._resolution_of(o, self.discretisation),
                self.discretisation,
            )
            return plan, groups, agg
        exact = (
            all(t.points() is not None for t in terms)
            and self.implication.name in ("min", "prod")
            and agg.name in ("max", "sum")
        )
        if exact:
            return ExactPlan(o, terms, self.implication.name, agg.name), groups, agg
        return SampledPlan(o, terms, self.implication, agg, FINE_RESOLUTION, "fine"), groups, agg

    def _z(self, o: OutputVariable, t):
        """What a weighted output weighs for term `t`: a number, or a term to evaluate."""
        if t.kind == "linear":
            if len(t.params) != len(self.inputs) + 1:
                raise DefinitionError(
                    f"output {o.name!r}: linear term {t.name!r} needs "
                    f"{len(self.inputs) + 1} "
                    f"coefficients (one per input, then the constant), got {len(t.params)}"
                )
            return t
        if t.kind in ("constant", "singleton"):
            return t.params[0]
        if t.kind == "function" and t.sugeno:
            known = {v.name for v in self.inputs + self.outputs}
            unknown = sorted(t.formula.names - known)
            if unknown:
                raise DefinitionError(
                    f"output {o.name!r}: function term {t.name!r} uses unknown name(s) "
                    f"{', '.join(unknown)}"
                )
            return t
        if o.tsukamoto:
            if self.discretisation == "fuzzylite6":
                return ("tsukamoto6", t, o.minimum, o.maximum)
            return ("tsukamoto", t)
        mode = self.discretisation
        return _term_centroid(o, t, None if mode is None else self._resolution_of(o, mode), mode)

    # ------------------------------------------------------------------ evaluation
    def _unknown(self, inputs: Mapping) -> None:
        extra = sorted(set(inputs) - self._in_names)
        if extra:
            raise InputError(
                f"unknown input(s) {', '.join(map(repr, extra))}; inputs are: "
                + ", ".join(v.name for v in self.inputs)
            )

    def evaluate(
        self, inputs: Mapping[str, float], *, trace: bool = False, sets: bool = True
    ) -> Result:
        """Evaluate one input (name -> number). Values are clipped to their variable's range.

        With ``trace``, the result also holds the memberships, the rules' strengths and texts
        and, unless ``sets`` is False, each output's aggregated set (for plotting; the dearest
        part of a trace, so a caller that only explains a decision goes without it)."""
        xs = []
        for name, lo, hi in self._in_specs:
            try:
                v = float(inputs[name])
            except KeyError:
                missing = [n for n, _, _ in self._in_specs if n not in inputs]
                raise InputError(f"missing input(s): {', '.join(missing)}") from None
            except (TypeError, ValueError):
                raise InputError(f"input {name!r} is not a number: {inputs[name]!r}") from None
            if v != v:
                raise InputError(f"input {name!r} is NaN")
            xs.append(lo if v < lo else hi if v > hi else v)
        if len(inputs) != len(xs):
            self._unknown(inputs)
        m, s, levels = self._score(1, *xs)
        outputs = {}
        defaulted = set()
        env = dict(zip(self._in_list, xs, strict=True)) if self._needs_env else None
        for (name, scalar), lv, fin in zip(self._scalars, levels, self._finish, strict=True):
            value, dflt = scalar(lv, xs, env)
            if not self._plain and fin[1]:
                value = min(max(value, fin[2]), fin[3])
            outputs[name] = value
            if env is not None:
                env[name] = value
            if dflt:
                defaulted.add(name)
        clipped = dict(zip(self._in_list, xs, strict=True))
        if not trace:
            return Result(outputs, defaulted, clipped)
        memberships: dict[str, dict[str, float]] = {v.name: {} for v in self.inputs}
        for k, (i, t) in enumerate(self._term_list):
            memberships[self.inputs[i].name][t.name] = m[k]
        aggregated = (
            {
                name: plan.trace(lv)
                for name, plan, lv in zip(self._out_names, self._plans, levels, strict=True)
            }
            if sets
            else None
        )
        return Result(
            outputs,
            defaulted,
            clipped,
            memberships,
            list(s),
            aggregated,
            list(self._rule_texts),
        )

    def evaluate_batch(
        self, inputs: Mapping[str, Sequence[float] | np.ndarray], *, chunk_size: int = CHUNK
    ) -> BatchResult:
        """Evaluate many inputs at once (name -> 1-D array or scalar, broadcast together).

        Returns a `BatchResult` (dict of output arrays, plus `.defaulted` boolean arrays). Work is
        done in chunks of `chunk_size`, so memory stays bounded whatever the batch size. Rows are
        a series in time for outputs that lock their previous value. An engine without inputs
        answers one row.
        """
        missing = [n for n, _, _ in self._in_specs if n not in inputs]
        if missing:
            raise InputError(f"missing input(s): {', '.join(missing)}")
        self._unknown(inputs)
        try:
            cols = np.broadcast_arrays(
                *[np.asarray(inputs[n], dtype=float).ravel() for n, _, _ in self._in_specs]
            )
        except (TypeError, ValueError) as exc:
            raise InputError(f"batch inputs must be numeric arrays of one length: {exc}") from None
        for (name, _, _), c in zip(self._in_specs, cols, strict=True):
            bad = np.flatnonzero(np.isnan(c))
            if bad.size:
                raise InputError(f"input {name!r} is NaN at row {int(bad[0])} ({bad.size} rows)")
        n = cols[0].shape[0] if cols else 1
        xs_all = [np.clip(c, lo, hi) for c, (_, lo, hi) in zip(cols, self._in_specs, strict=True)]
        out = BatchResult({name: np.empty(n) for name in self._out_names})
        out.defaulted = {name: np.empty(n, dtype=bool) for name in self._out_names}
        previous = dict.fromkeys(self._out_names, math.nan)
        for a in range(0, n, chunk_size):
            rows = min(chunk_size, n - a)
            xs = [x[a : a + chunk_size] for x in xs_all]
            _, levels = self._vcore(rows, *xs)
            env = dict(zip(self._in_list, xs, strict=True)) if self._needs_env else None
            for name, plan, lv, fin in zip(
                self._out_names, self._plans, levels, self._finish, strict=True
            ):
                H = np.stack(lv, axis=1) if lv else np.zeros((rows, 0))
                v, d = plan.vector(H, xs, env)
                if fin[4]:
                    v, previous[name] = _lock_previous(v, d, previous[name])
                if fin[1]:
                    v = np.clip(v, fin[2], fin[3])
                out[name][a : a + chunk_size] = v
                out.defaulted[name][a : a + chunk_size] = d
                if env is not None:
                    env[name] = v
        return out

    def __repr__(self):
        return (
            f"Engine({self.name!r}, inputs={[v.name for v in self.inputs]}, "
            f"outputs={[v.name for v in self.outputs]}, rules={len(self.rules)})"
        )


def _fold_scalar(norm, codes: list[str]) -> str:
    if len(codes) == 1:
        return codes[0]
    if norm.name in ("min", "max"):
        return f"{norm.name}({', '.join(codes)})"
    acc = codes[0]
    for c in codes[1:]:
        acc = norm.scalar_code(acc, c)
    return acc


def _position(t):
    """What makes two terms of a weighted output one position: their definition."""
    return (t.kind, t.formula.text if t.kind == "function" else t.params)


def _lock_previous(v, defaulted, previous):
    """Forward-fill rows that defaulted or are NaN with the last good value (carried over)."""
    bad = defaulted | np.isnan(v)
    if not bad.any():
        return v, float(v[-1]) if v.size else previous
    idx = np.where(bad, -1, np.arange(v.size))
    np.maximum.accumulate(idx, out=idx)
    filled = np.where(idx >= 0, v[np.maximum(idx, 0)], previous)
    v = np.where(bad & ~np.isnan(filled), filled, v)
    last = v[~np.isnan(v)]
    return v, float(last[-1]) if last.size else previous


def _term_centroid(o: OutputVariable, t, resolution, mode) -> float:
    if t.points() is not None and mode is None:
        exact = ExactPlan(o, [t], "min", "max")
        return segments_defuzz("centroid", exact.segments([1.0]))
    sampled = SampledPlan(
        o,
        [t],
        _norms.NORMS["min"],
        _norms.NORMS["max"],
        resolution or FINE_RESOLUTION,
        mode or "fine",
    )
    return float(sampled.scalar((1.0,), None, None)[0])


__all__ = ["BatchResult", "Engine", "Result"]
