"""The engine: a compiled rule base, evaluated one input at a time or in batches.

At construction the rule base is compiled into two generated Python functions — a scalar one (plain
floats, for single evaluations) and a numpy one (for chunks of a batch) — that compute every input
term's membership, every rule's firing strength and every output piece's level; plus one
defuzzification plan per output (see `fkbs.defuzzifiers`). Nothing is rebuilt between evaluations.

Inputs outside a variable's range are clipped to it. A NaN (or missing, or unknown) input raises
`InputError`: a NaN never silently becomes a number.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence

import numpy as np

from . import hedges as _hedges
from . import norms as _norms
from .defuzzifiers import ExactPlan, SampledPlan, WeightedPlan, segments_defuzz
from .errors import DefinitionError, InputError
from .rules import And, Not, Proposition, Rule, parse_rule, parse_rules, propositions
from .variables import InputVariable, OutputVariable

DEFAULT_RESOLUTION = 10001
CHUNK = 16384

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
    """A fuzzy inference system (Mamdani or Takagi-Sugeno).

    `rules` are `Rule` objects or rule text. Operators are named as in `fkbs.norms` (min, prod,
    bounded_difference, drastic_product, einstein_product, hamacher_product / max,
    probabilistic_sum, bounded_sum, drastic_sum, einstein_sum, hamacher_sum; aggregation also sum).
    `resolution=None` (the default) defuzzifies piecewise-linear sets exactly and samples others on
    10001 points; an integer N samples every Mamdani output on N points, as MATLAB does.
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
        if not self.inputs or not self.outputs:
            raise DefinitionError("an engine needs at least one input and one output")
        self.conjunction = _norms.get(conjunction, "t", "conjunction")
        self.disjunction = _norms.get(disjunction, "s", "disjunction")
        self.implication = _norms.get(implication, "t", "implication")
        self.aggregation = _norms.get(aggregation, "s", "aggregation")
        if resolution is not None and int(resolution) < 2:
            raise DefinitionError("resolution must be at least 2 points")
        self.resolution = None if resolution is None else int(resolution)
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

    def _check_rule(self, rule: Rule | str) -> Rule:
        if isinstance(rule, str):
            return parse_rule(rule, self.input_terms, self.output_terms)
        # a Rule built by hand: re-parse its text so it gets the same checks and messages
        return parse_rule(rule.text, self.input_terms, self.output_terms)

    def add_rules(self, text: str | Iterable[Rule | str]) -> None:
        """Add rules (text with one rule per line, or an iterable); all or nothing on error."""
        if isinstance(text, str):
            new = parse_rules(text, self.input_terms, self.output_terms)
        else:
            new = [self._check_rule(r) for r in text]
        self._compile(self.rules + new)

    def with_resolution(self, resolution: int | None) -> Engine:
        """A copy of this engine defuzzifying with `resolution` (None: exact)."""
        return Engine(
            self.inputs,
            self.outputs,
            self.rules,
            name=self.name,
            conjunction=self.conjunction.name,
            disjunction=self.disjunction.name,
            implication=self.implication.name,
            aggregation=self.aggregation.name,
            resolution=resolution,
            description=self.description,
        )

    # ------------------------------------------------------------------ compilation
    def _compile(self, rules: list[Rule]) -> None:
        """Build everything into locals and only then install it, so a failure changes nothing."""
        in_index = {v.name: i for i, v in enumerate(self.inputs)}
        term_index: dict[tuple[str, str], int] = {}
        term_list = []
        for v in self.inputs:
            for t in v.terms:
                term_index[(v.name, t.name)] = len(term_list)
                term_list.append((in_index[v.name], t))
        props: dict[Proposition, int] = {}
        for r in rules:
            for p in propositions(r.antecedent):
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
        xargs = ", ".join(f"x{i}" for i in range(len(self.inputs)))
        s_lines = [f"def _core({xargs}):"]
        v_lines = [f"def _core({xargs}):"]
        for k, (i, t) in enumerate(term_list):
            code = t.scalar_code(f"x{i}")
            if code is None:
                ns[f"_m{k}"] = t.scalar()
                code = f"_m{k}(x{i})"
            s_lines.append(f"    m{k} = {code}")
            vns[f"_m{k}"] = t.membership
            v_lines.append(f"    m{k} = _m{k}(x{i})")
        for p, j in props.items():
            k = term_index[(p.variable, p.term)]
            code = f"m{k}"
            for h in reversed(p.hedges):
                code = _HEDGE_CODE[h].format(code)
            s_lines.append(f"    p{j} = {code}")
            vns[f"_hedges{j}"] = p.hedges
            v_lines.append(
                f"    p{j} = _hedge(_hedges{j}, m{k})" if p.hedges else f"    p{j} = m{k}"
            )
        cj, dj = self.conjunction, self.disjunction

        def s_expr(node):
            if isinstance(node, Proposition):
                return f"p{props[node]}"
            if isinstance(node, Not):
                return f"(1.0 - {s_expr(node.operand)})"
            norm = cj if isinstance(node, And) else dj
            ops = [s_expr(o) for o in node.operands]
            if norm.name in ("min", "max"):
                return f"{norm.name}({', '.join(ops)})"
            acc = ops[0]
            for o in ops[1:]:
                acc = norm.scalar_code(acc, o)
            return acc

        def v_expr(node):
            if isinstance(node, Proposition):
                return f"p{props[node]}"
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

        plans = []
        s_levels, v_levels = [], []
        for o in self.outputs:
            plan, groups = self._plan(o, rules)
            plans.append(plan)
            s_lv, v_lv = [], []
            for idx in groups:
                if not idx:
                    s_lv.append("0.0")
                    v_lv.append("_zero")
                elif len(idx) == 1:
                    s_lv.append(f"s{idx[0]}")
                    v_lv.append(f"s{idx[0]}")
                else:
                    s_lv.append(f"max({', '.join(f's{i}' for i in idx)})")
                    acc = f"s{idx[0]}"
                    for i in idx[1:]:
                        acc = f"_np.maximum({acc}, s{i})"
                    v_lv.append(acc)
            s_levels.append("(" + "".join(f"{c}, " for c in s_lv) + ")")
            v_levels.append("(" + "".join(f"{c}, " for c in v_lv) + ")")
        mt = "(" + "".join(f"m{k}, " for k in range(len(term_list))) + ")"
        st = "(" + "".join(f"s{r}, " for r in range(len(rules))) + ")"
        s_lines.append(f"    return {mt}, {st}, ({', '.join(s_levels)},)")
        v_lines.insert(1, "    _zero = _np.zeros_like(x0)")
        v_lines.append(f"    return {st}, ({', '.join(v_levels)},)")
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
        self._scalars = [(o.name, plan.scalar) for o, plan in zip(self.outputs, plans, strict=True)]
        self.rules = list(rules)

    def _plan(self, o: OutputVariable, rules: list[Rule]):
        """Defuzzification plan for output `o` and, per plan piece, the rules whose strengths feed
        it."""
        pairs = [
            (r, c) for r, rule in enumerate(rules) for c in rule.consequents if c.variable == o.name
        ]
        if not pairs:
            return WeightedPlan(o, []), []
        weighted = o.is_sugeno or o.defuzzifier in ("weighted_average", "weighted_sum")
        if weighted:
            zs = []
            for _, c in pairs:
                t = o.term(c.term)
                if t.kind == "linear":
                    if len(t.params) != len(self.inputs) + 1:
                        raise DefinitionError(
                            f"output {o.name!r}: linear term {t.name!r} needs "
                            f"{len(self.inputs) + 1} "
                            f"coefficients (one per input, then the constant), got {len(t.params)}"
                        )
                    zs.append(t)
                elif t.kind in ("constant", "singleton"):
                    zs.append(t.params[0])
                else:
                    zs.append(_term_centroid(o, t, self.resolution))
            return WeightedPlan(o, zs), [[r] for r, _ in pairs]
        if self.aggregation.name == "max":
            names = list(dict.fromkeys(c.term for _, c in pairs))
            groups = [[r for r, c in pairs if c.term == n] for n in names]
        else:
            names = [c.term for _, c in pairs]
            groups = [[r] for r, _ in pairs]
        terms = [o.term(n) for n in names]
        exact = (
            self.resolution is None
            and all(t.points() is not None for t in terms)
            and self.implication.name in ("min", "prod")
            and self.aggregation.name in ("max", "sum")
        )
        if exact:
            return ExactPlan(o, terms, self.implication.name, self.aggregation.name), groups
        if self.resolution is not None:
            return SampledPlan(
                o, terms, self.implication, self.aggregation, self.resolution
            ), groups
        plan = SampledPlan(
            o, terms, self.implication, self.aggregation, DEFAULT_RESOLUTION, matlab=False
        )
        return plan, groups

    # ------------------------------------------------------------------ evaluation
    def _unknown(self, inputs: Mapping) -> None:
        extra = sorted(set(inputs) - self._in_names)
        if extra:
            raise InputError(
                f"unknown input(s) {', '.join(map(repr, extra))}; inputs are: "
                + ", ".join(v.name for v in self.inputs)
            )

    def evaluate(self, inputs: Mapping[str, float], *, trace: bool = False) -> Result:
        """Evaluate one input (name -> number). Values are clipped to their variable's range."""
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
        m, s, levels = self._score(*xs)
        outputs = {}
        defaulted = set()
        for (name, scalar), lv in zip(self._scalars, levels, strict=True):
            value, dflt = scalar(lv, xs)
            outputs[name] = value
            if dflt:
                defaulted.add(name)
        clipped = dict(zip(self._in_list, xs, strict=True))
        if not trace:
            return Result(outputs, defaulted, clipped)
        memberships: dict[str, dict[str, float]] = {v.name: {} for v in self.inputs}
        for k, (i, t) in enumerate(self._term_list):
            memberships[self.inputs[i].name][t.name] = m[k]
        aggregated = {
            name: plan.trace(lv)
            for name, plan, lv in zip(self._out_names, self._plans, levels, strict=True)
        }
        return Result(
            outputs,
            defaulted,
            clipped,
            memberships,
            list(s),
            aggregated,
            [r.text for r in self.rules],
        )

    def evaluate_batch(
        self, inputs: Mapping[str, Sequence[float] | np.ndarray], *, chunk_size: int = CHUNK
    ) -> BatchResult:
        """Evaluate many inputs at once (name -> 1-D array or scalar, broadcast together).

        Returns a `BatchResult` (dict of output arrays, plus `.defaulted` boolean arrays). Work is
        done in chunks of `chunk_size`, so memory stays bounded whatever the batch size.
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
        n = cols[0].shape[0] if cols else 0
        xs_all = [np.clip(c, lo, hi) for c, (_, lo, hi) in zip(cols, self._in_specs, strict=True)]
        out = BatchResult({name: np.empty(n) for name in self._out_names})
        out.defaulted = {name: np.empty(n, dtype=bool) for name in self._out_names}
        for a in range(0, n, chunk_size):
            xs = [x[a : a + chunk_size] for x in xs_all]
            _, levels = self._vcore(*xs)
            for name, plan, lv in zip(self._out_names, self._plans, levels, strict=True):
                H = np.stack(lv, axis=1) if lv else np.zeros((len(xs[0]), 0))
                v, d = plan.vector(H, xs)
                out[name][a : a + chunk_size] = v
                out.defaulted[name][a : a + chunk_size] = d
        return out

    def __repr__(self):
        return (
            f"Engine({self.name!r}, inputs={[v.name for v in self.inputs]}, "
            f"outputs={[v.name for v in self.outputs]}, rules={len(self.rules)})"
        )


def _term_centroid(o: OutputVariable, t, resolution) -> float:
    if t.points() is not None and resolution is None:
        plan = ExactPlan(o, [t], "min", "max")
        return segments_defuzz("centroid", plan.segments([1.0]))
    x = np.linspace(o.minimum, o.maximum, resolution or DEFAULT_RESOLUTION)
    y = t.membership(x)
    if resolution is None:
        y = y * np.r_[0.5, np.ones(len(x) - 2), 0.5]
    return float((x * y).sum() / y.sum())


__all__ = ["BatchResult", "Engine", "Result"]
