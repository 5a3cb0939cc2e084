"""MATLAB Fuzzy Logic Toolbox `.fis` import and export (Mamdani and Sugeno), and fuzzylite's.

Sections [System], [InputN], [OutputN], [Rules]; MF types trimf, trapmf, gaussmf, gauss2mf, gbellmf,
sigmf, dsigmf, psigmf, smf, zmf, pimf, constant, linear. Rules are MATLAB's numeric form
`1 -2, 1 (0.5) : 1` — term index per input (0: unused, negative: NOT), term index per output,
weight, connection (1 AND, 2 OR). `.fis` has no default value: imported outputs default to the
middle of their range, which is what MATLAB returns when no rule fires. MATLAB ignores parameters
beyond those an MF takes, and so does fkbs. Names that are not identifiers lose the other
characters, as fuzzylite makes them (`Food-Quality` becomes `FoodQuality`).

fuzzylite writes `.fis` files of its own (told by its header comment, or its additions): the MF
types rampmf, cosinemf, concavemf, spikemf, rectmf, binarymf, discretemf [x y x y ...] and
function [formula], in fuzzylite's parameter order; hedges in the fraction of a term number (.01
seldom, .05 somewhat, .2 very, .3 extremely, .4 very very, .99 any: `-2.3` is `not extremely`
term 2); Type 'hybrid' and 'tsukamoto'; a NaN default; fuzzylite's linear terms and its
accumulation of weighted outputs. `dumps_fis(engine, dialect="fuzzylite")` writes them.
Rules with hedges (in MATLAB's .fis) or with both AND and OR cannot be written as `.fis` and raise
`ExportError`.
"""

from __future__ import annotations

import math
import re

from . import norms as _norms
from . import terms as _terms
from .dialects import fuzzylite_pieces, fuzzylite_rule, unique_terms
from .engine import Engine
from .errors import DefinitionError, ExportError, FileFormatError, FKBSError, TermParameterError
from .fcl import fmt, fuzzylite_linear
from .formula import Formula
from .rules import And, Consequent, Not, Or, Proposition, Rule
from .variables import InputVariable, OutputVariable, Variable

# MATLAB name -> (term kind, parameter order as indices into MATLAB's vector)
_MF_IN = {
    "trimf": ("triangle", None),
    "trapmf": ("trapezoid", None),
    "gaussmf": ("gaussian", (1, 0)),
    "gauss2mf": ("gauss2", (1, 0, 3, 2)),
    "gbellmf": ("bell", None),
    "sigmf": ("sigmoid", None),
    "dsigmf": ("dsigmoid", None),
    "psigmf": ("psigmoid", None),
    "smf": ("sshape", None),
    "zmf": ("zshape", None),
    "pimf": ("pishape", None),
    "constant": ("constant", None),
    "linear": ("linear", None),
}
# fuzzylite's additions, with fuzzylite's parameter order
_MF_FUZZYLITE = {
    "rampmf": ("ramp", None),
    "cosinemf": ("cosine", None),
    "concavemf": ("concave", None),
    "spikemf": ("spike", None),
    "rectmf": ("rectangle", None),
    "binarymf": ("binary", None),
    "discretemf": ("points", None),
    "function": ("function", None),
}
_MF_OUT = {kind: (name, order) for name, (kind, order) in _MF_IN.items()}
_MF_OUT_FUZZYLITE = {**_MF_OUT, **{kind: (name, None) for name, (kind, _) in _MF_FUZZYLITE.items()}}
# fuzzylite's hedges, in the fraction of a term number
_HEDGE_CODES: dict[float, tuple[str, ...]] = {
    0.01: ("seldom",),
    0.05: ("somewhat",),
    0.2: ("very",),
    0.3: ("extremely",),
}
_HEDGE_CODES[0.4] = ("very", "very")
_HEDGE_OF = {v: k for k, v in _HEDGE_CODES.items()}
_ANY = 0.99
_DEFUZZ = {
    "centroid": "centroid",
    "bisector": "bisector",
    "mom": "mom",
    "som": "som",
    "lom": "lom",
    "wtaver": "weighted_average",
    "wtsum": "weighted_sum",
}
_DEFUZZ_OUT = {v: k for k, v in _DEFUZZ.items()}

_KV = re.compile(r"^(\w+)\s*=\s*(.*)$")
_MF = re.compile(r"^'([^']*)'\s*:\s*'([^']*)'\s*,\s*\[([^\]]*)\]$")
_RULE = re.compile(r"^([-+\d.\s]+?)\s*,\s*([-+\d.\s]+?)\s*\(\s*([-+\d.eE]+)\s*\)\s*:\s*(\d+)\s*$")


def _unquote(v: str) -> str:
    v = v.strip()
    return v[1:-1] if len(v) >= 2 and v[0] == v[-1] == "'" else v


def _count(raw: str, key: str, line: int, path) -> int:
    """A whole, non-negative count such as NumInputs=2 or NumMFs=3."""
    try:
        value = float(raw)
    except ValueError:
        raise FileFormatError(f"{key} must be a number, got {raw!r}", line, path) from None
    if not math.isfinite(value) or value < 0 or value != int(value):
        raise FileFormatError(f"{key} must be a whole number of 0 or more, got {raw!r}", line, path)
    return int(value)


def _identifier(name: str) -> str:
    """fuzzylite's way to make a name an identifier: keep letters, digits and underscores."""
    kept = "".join(c for c in name if c.isalnum() or c == "_") or "_"
    return f"_{kept}" if kept[0].isdigit() else kept


def _is_fuzzylite(text: str) -> bool:
    head = "\n".join(ln for ln in text.splitlines() if ln.lstrip().startswith(("#", "%")))
    if "fuzzylite" in head.lower():
        return True
    types = re.findall(r"'[^']*'\s*:\s*'([^']*)'", text)
    return any(t.lower() in _MF_FUZZYLITE for t in types) or bool(
        re.search(r"(?im)^\s*Type\s*=\s*'(hybrid|tsukamoto)'", text)
    )


# MATLAB writes some numbers as expressions of its constants, such as [-pi/4 pi/4]
_MATLAB_CONSTANTS = {"pi": math.pi, "Inf": math.inf, "inf": math.inf, "NaN": math.nan}


def _vector(v: str, line: int, path) -> list[float]:
    v = v.strip()
    if not (v.startswith("[") and v.endswith("]")):
        raise FileFormatError(f"expected a vector like [0 1], got {v!r}", line, path)
    out = []
    for x in v[1:-1].replace(",", " ").split():
        try:
            out.append(float(x))
        except ValueError:
            try:
                out.append(float(Formula(x).evaluate(_MATLAB_CONSTANTS)))
            except TermParameterError:
                raise FileFormatError(f"bad number in {v!r}", line, path) from None
    return out


def loads_fis(text: str, *, path: str | None = None, errors: list | None = None) -> Engine:
    """Build an engine from `.fis` text. With `errors`, bad rules are collected and skipped."""
    text = text.lstrip("\ufeff")
    fuzzylite = _is_fuzzylite(text)
    notes: list[str] = ["read as fuzzylite's .fis"] if fuzzylite else []
    sections: list[tuple[str, int, dict, list]] = []
    for n, raw in enumerate(text.splitlines(), start=1):
        line = raw.strip()
        if not line or line.startswith(("%", "#")):
            continue
        if line.startswith("["):
            if not line.endswith("]"):
                raise FileFormatError(f"bad section header {line!r}", n, path)
            sections.append((line[1:-1].strip(), n, {}, []))
            continue
        if not sections:
            raise FileFormatError("expected a [System] section first", n, path)
        name, _, keys, rows = sections[-1]
        if name == "Rules":
            rows.append((n, line))
            continue
        m = _KV.match(line)
        if not m:
            raise FileFormatError(f"expected key=value, got {line!r}", n, path)
        if re.fullmatch(r"MF\d+", m.group(1)):
            # MATLAB reads the MF lines in their order, whatever number they carry
            rows.append((m.group(2).strip(), n))
        else:
            keys[m.group(1)] = (m.group(2).strip(), n)

    by_name = {s[0]: s for s in sections}
    if "System" not in by_name:
        raise FileFormatError("missing [System] section", 0, path)
    _, sys_line, system, _ = by_name["System"]

    def get(keys, key, line, default=None):
        if key in keys:
            return keys[key]
        if default is not None:
            return default, line
        raise FileFormatError(f"missing {key}=", line, path)

    kind = _unquote(get(system, "Type", sys_line, "'mamdani'")[0]).lower()
    kinds = ("mamdani", "sugeno", "hybrid", "tsukamoto") if fuzzylite else ("mamdani", "sugeno")
    if kind not in kinds:
        raise FileFormatError(
            f"Type must be {' or '.join(repr(k) for k in kinds)}, got {kind!r}",
            system["Type"][1],
            path,
        )
    defuzz_raw, defuzz_line = get(
        system, "DefuzzMethod", sys_line, "'wtaver'" if kind == "sugeno" else "'centroid'"
    )
    defuzz = _DEFUZZ.get(_unquote(defuzz_raw).lower())
    if defuzz is None:
        raise FileFormatError(
            f"unknown DefuzzMethod {_unquote(defuzz_raw)!r}; valid: {', '.join(_DEFUZZ)}",
            defuzz_line,
            path,
        )

    def term(mf_raw, mf_line, j, n_inputs):
        m = _MF.match(mf_raw)
        if not m:
            raise FileFormatError(
                f"expected MF{j}='name':'type',[params], got {mf_raw!r}", mf_line, path
            )
        tname, mtype = _identifier(m.group(1)), m.group(2).lower()
        table = {**_MF_IN, **_MF_FUZZYLITE} if fuzzylite else _MF_IN
        if mtype not in table:
            raise FileFormatError(
                f"unknown membership function {mtype!r}; valid: {', '.join(table)}", mf_line, path
            )
        tkind, order = table[mtype]
        try:
            if tkind == "function":
                return _terms.Function(tname, m.group(3))
            params = _vector(f"[{m.group(3)}]", mf_line, path)
            if tkind == "linear":
                t = _terms.Linear(tname, *params)
                return fuzzylite_linear(t, n_inputs) if fuzzylite else t
            if tkind != "points":
                count = len(_terms.TERM_TYPES[tkind].param_names)
                if len(params) > count:
                    extra = params[count:]
                    if fuzzylite and extra != [1.0]:
                        raise FileFormatError(
                            f"MF{j}: a height other than 1 is not supported", mf_line, path
                        )
                    if not fuzzylite:
                        notes.append(
                            f"line {mf_line}: {mtype} parameters beyond {count} ignored, as MATLAB"
                        )
                    params = params[:count]
            if order is not None:
                if len(params) != len(order):
                    raise FileFormatError(f"{mtype} takes {len(order)} parameters", mf_line, path)
                params = [params[k] for k in order]
            return _terms.make(tkind, tname, params)
        except TermParameterError as exc:
            raise FileFormatError(str(exc), mf_line, path) from None

    def variables(prefix, count_key, n_inputs=0):
        count_raw, count_line = get(system, count_key, sys_line)
        count = _count(count_raw, count_key, count_line, path)
        out: list[Variable] = []  # inputs or outputs, as `prefix` says
        for i in range(1, count + 1):
            sec = by_name.get(f"{prefix}{i}")
            if sec is None:
                raise FileFormatError(
                    f"missing [{prefix}{i}] section ({count_key}={count})", count_line, path
                )
            _, line, keys, mf_lines = sec
            raw_name = _unquote(get(keys, "Name", line)[0])
            vname = _identifier(raw_name)
            if vname != raw_name:
                notes.append(f"{raw_name!r} read as {vname!r}, as fuzzylite makes names")
            rng_raw, rng_line = get(keys, "Range", line)
            rng = _vector(rng_raw, rng_line, path)
            if len(rng) != 2 or not rng[0] <= rng[1]:
                raise FileFormatError(
                    f"Range needs two numbers, minimum < maximum (got {rng_raw})", rng_line, path
                )
            nmf_raw, nmf_line = get(keys, "NumMFs", line)
            count = _count(nmf_raw, "NumMFs", nmf_line, path)
            lines = mf_lines
            if len(lines) < count:
                raise FileFormatError(f"missing MF{len(lines) + 1}=", nmf_line, path)
            if len(lines) > count:
                if fuzzylite:  # fuzzylite reads every MF line
                    notes.append(f"{raw_name}: NumMFs={count} but {len(lines)} MF lines; all read")
                    count = len(lines)
                else:
                    notes.append(f"{raw_name}: NumMFs={count}; the MF lines after it are ignored")
            terms = [
                term(mf_raw, mf_line, j, n_inputs)
                for j, (mf_raw, mf_line) in enumerate(lines[:count], start=1)
            ]
            # a rule's term number reaches that term in MATLAB; in fuzzylite, the first of its name
            names = [t.name for t in terms]
            reach[vname] = [names.index(n) if fuzzylite else k for k, n in enumerate(names)]
            terms = unique_terms(vname, terms, notes)
            try:
                if prefix == "Input":
                    out.append(InputVariable(vname, rng[0], rng[1], terms))
                else:
                    out.append(_output(vname, rng, terms, defuzz, fuzzylite, notes))
            except DefinitionError as exc:
                raise FileFormatError(str(exc), line, path) from None
        return out

    reach: dict[str, list[int]] = {}
    inputs = variables("Input", "NumInputs")
    outputs = variables("Output", "NumOutputs", len(inputs))

    def op(key, kind_, role, default):
        raw, line = get(system, key, sys_line, f"'{default}'")
        name = _unquote(raw) or default  # fuzzylite writes '' for none
        try:
            return _norms.get(name, kind_, role).name
        except DefinitionError as exc:
            raise FileFormatError(str(exc), line, path) from None

    settings = {
        "conjunction": op("AndMethod", "t", "conjunction", "min"),
        "disjunction": op("OrMethod", "s", "disjunction", "max"),
        "implication": op("ImpMethod", "t", "implication", "min" if kind != "sugeno" else "prod"),
        "aggregation": op("AggMethod", "s", "aggregation", "max" if kind != "sugeno" else "sum"),
    }
    rules = []
    for n, line in by_name["Rules"][3] if "Rules" in by_name else []:
        try:
            rule = _rule(line, n, inputs, outputs, path, fuzzylite, reach)
        except FileFormatError as exc:
            if errors is None:
                raise
            errors.append(exc)
            continue
        if rule is None:
            # fuzzylite writes a rule that tests only outputs with no input: its own reader
            # cannot load it and leaves it out; so does fkbs
            notes.append(f"line {n}: a rule on no input, left out as fuzzylite leaves it out")
        else:
            # Octave codes hedges as fuzzylite does; they are read with fuzzylite's meaning
            rules.append(fuzzylite_rule(rule))
    name = _unquote(get(system, "Name", sys_line, "'engine'")[0])
    try:
        engine = Engine(inputs, outputs, rules, name=name, **settings)
    except FKBSError as exc:
        raise FileFormatError(str(exc), 0, path) from None
    engine.dialect = "fuzzylite" if fuzzylite else None
    engine.notes = notes
    return engine


def _output(name, rng, terms, defuzz, fuzzylite, notes) -> OutputVariable:
    weighted = defuzz in ("weighted_average", "weighted_sum")
    sugeno = bool(terms) and all(t.sugeno or t.kind == "singleton" for t in terms)
    if sugeno and not weighted:
        # a hybrid file names one method for all its outputs; a Sugeno one can only weigh
        notes.append(f"{name}: Takagi-Sugeno terms, so weighted average (not {defuzz})")
        defuzz, weighted = "weighted_average", True
    if not fuzzylite:
        # MATLAB answers the middle of the range when no rule fires
        return OutputVariable(name, rng[0], rng[1], terms, defuzz, 0.5 * (rng[0] + rng[1]))
    monotonic = bool(terms) and all(t.monotonic for t in terms)
    return OutputVariable(
        name,
        rng[0],
        rng[1],
        terms,
        defuzz,
        aggregation="sum" if weighted else None,
        tsukamoto=weighted and monotonic,
    )


def _proposition(v, code: float, n, path, reach=None):
    """A term number of an antecedent: its sign negates, its fraction (fuzzylite) is a hedge."""
    whole = math.floor(abs(code) + 1e-9)
    fraction = round(abs(code) - whole, 6)
    hedges: tuple[str, ...] = ()
    if fraction == _ANY:
        p = Proposition(v.name, None, ("any",))
    else:
        if fraction:
            if fraction not in _HEDGE_CODES:
                raise FileFormatError(f"no hedge is coded {fraction:g} in {fmt(code)}", n, path)
            hedges = _HEDGE_CODES[fraction]  # Octave's and fuzzylite's code
        if not 1 <= whole <= len(v.terms):
            raise FileFormatError(f"input {v.name!r} has no term number {fmt(code)}", n, path)
        k = (reach or range(len(v.terms)))[int(whole) - 1]
        p = Proposition(v.name, v.terms[k].name, hedges)
    if code >= 0:
        return p
    if p.hedges:  # fuzzylite: `not` first, then the hedges
        return Proposition(p.variable, p.term, ("not", *p.hedges))
    return Not(p)


def _rule(line, n, inputs, outputs, path, fuzzylite=False, reach=None) -> Rule | None:
    m = _RULE.match(line)
    if not m:
        raise FileFormatError(f"expected a rule like '1 2, 1 (1) : 1', got {line!r}", n, path)
    try:
        ante = [float(x) for x in m.group(1).split()]
        cons = [float(x) for x in m.group(2).split()]
    except ValueError:
        raise FileFormatError(f"bad number in rule {line!r}", n, path) from None
    if not all(math.isfinite(x) for x in ante + cons):
        raise FileFormatError(f"bad number in rule {line!r}", n, path)
    if len(ante) != len(inputs) or len(cons) != len(outputs):
        raise FileFormatError(
            f"rule has {len(ante)} input and {len(cons)} output indices; expected {len(inputs)} "
            f"and {len(outputs)}",
            n,
            path,
        )
    reach = reach or {}
    props = [
        _proposition(v, idx, n, path, reach.get(v.name))
        for v, idx in zip(inputs, ante, strict=True)
        if idx
    ]
    if not props:
        if fuzzylite:
            return None
        raise FileFormatError("rule uses no input", n, path)
    conn = int(m.group(4))
    if conn not in (1, 2):
        raise FileFormatError(f"connection must be 1 (AND) or 2 (OR), got {conn}", n, path)
    ante_node = props[0] if len(props) == 1 else (And if conn == 1 else Or)(tuple(props))
    consequents = []
    for v, idx in zip(outputs, cons, strict=True):
        if idx == 0:
            continue
        if idx < 0:
            raise FileFormatError(f"negated consequent for {v.name!r} is not supported", n, path)
        whole = math.floor(idx + 1e-9)
        fraction = round(idx - whole, 6)
        hedges = _HEDGE_CODES.get(fraction, ())
        if (fraction and not hedges) or not 1 <= whole <= len(v.terms):
            raise FileFormatError(f"output {v.name!r} has no term number {fmt(idx)}", n, path)
        k = reach.get(v.name, range(len(v.terms)))[int(whole) - 1]
        consequents.append(Consequent(v.name, v.terms[k].name, hedges))
    if not consequents:
        raise FileFormatError("rule concludes nothing", n, path)
    try:
        weight = float(m.group(3))
    except ValueError:
        raise FileFormatError(f"bad weight in rule {line!r}", n, path) from None
    if not 0.0 <= weight <= 1.0:
        raise FileFormatError(f"rule weight {fmt(weight)} is outside [0, 1]", n, path)
    return Rule(ante_node, tuple(consequents), weight)


def _flat(rule: Rule, number: int, fuzzylite: bool):
    node = rule.antecedent
    if isinstance(node, And | Or):
        conn, items = (1 if isinstance(node, And) else 2), node.operands
    else:
        conn, items = 1, (node,)
    out = {}
    for item in items:
        neg = False
        if isinstance(item, Not):
            neg, item = True, item.operand
        if not isinstance(item, Proposition):
            raise ExportError(
                f"rule {number} mixes AND/OR or nests NOT; .fis cannot express it: {rule.text}"
            )
        hedges = item.hedges
        if hedges[:1] == ("not",):
            neg, hedges = not neg, hedges[1:]
        if hedges and not (fuzzylite and (hedges in _HEDGE_OF or hedges == ("any",))):
            raise ExportError(f"rule {number} uses hedges, which .fis cannot express: {rule.text}")
        if item.variable in out:
            raise ExportError(
                f"rule {number} uses {item.variable!r} twice; .fis cannot express it: {rule.text}"
            )
        out[item.variable] = (item.term, neg, hedges)
    return conn, out


def _code(index: int, hedges: tuple, neg: bool) -> str:
    value = _ANY if hedges == ("any",) else index + _HEDGE_OF.get(hedges, 0.0)
    return fmt(-value if neg else value)


def dumps_fis(engine: Engine, dialect: str = "matlab") -> str:
    """`.fis` text for `engine` (raises `ExportError` for what the format cannot express).

    `dialect="fuzzylite"` writes fuzzylite's `.fis`, with its terms, hedges and hybrid systems.
    """
    if dialect not in ("matlab", "fuzzylite"):
        raise ExportError(f"unknown .fis dialect {dialect!r}; valid: matlab, fuzzylite")
    fuzzylite = dialect == "fuzzylite"
    kinds = {o.is_sugeno for o in engine.outputs}
    if len(kinds) > 1 and not fuzzylite:
        raise ExportError(".fis cannot mix Mamdani and Sugeno outputs")
    sugeno = kinds == {True}
    mamdani = [o for o in engine.outputs if not o.is_sugeno] if len(kinds) > 1 else engine.outputs
    methods = {o.defuzzifier for o in mamdani}
    if len(methods) > 1:
        raise ExportError(f".fis has one DefuzzMethod; outputs use {', '.join(sorted(methods))}")
    for o in engine.outputs:
        if o.lock_previous or o.lock_range:
            raise ExportError(f"output {o.name!r}: .fis has no lock-previous or lock-range")
        if fuzzylite and o.aggregation is not None and o.aggregation.name != "sum":
            raise ExportError(f"output {o.name!r}: .fis has one aggregation, for Mamdani outputs")
    kind = "hybrid" if len(kinds) > 1 else ("sugeno" if sugeno else "mamdani")
    rules = [p for r in engine.rules for p in (fuzzylite_pieces(r) if fuzzylite else [r])]
    lines = ["# fuzzylite .fis, written by fkbs", ""] if fuzzylite else []
    lines += [
        "[System]",
        f"Name='{engine.name}'",
        f"Type='{kind}'",
        "Version=2.0",
        f"NumInputs={len(engine.inputs)}",
        f"NumOutputs={len(engine.outputs)}",
        f"NumRules={len(rules)}",
        f"AndMethod='{engine.conjunction.fis}'",
        f"OrMethod='{engine.disjunction.fis}'",
        f"ImpMethod='{engine.implication.fis}'",
        f"AggMethod='{engine.aggregation.fis}'",
        f"DefuzzMethod='{_DEFUZZ_OUT[methods.pop() if methods else 'weighted_average']}'",
    ]
    for prefix, variables in (("Input", engine.inputs), ("Output", engine.outputs)):
        for i, v in enumerate(variables, start=1):
            lines += [
                "",
                f"[{prefix}{i}]",
                f"Name='{v.name}'",
                f"Range=[{fmt(v.minimum)} {fmt(v.maximum)}]",
            ]
            lines.append(f"NumMFs={len(v.terms)}")
            for j, t in enumerate(v.terms, start=1):
                lines.append(f"MF{j}='{t.name}':{_mf_text(v, t, fuzzylite)}")
    lines += ["", "[Rules]"]
    in_pos = {v.name: i for i, v in enumerate(engine.inputs)}
    for number, r in enumerate(rules, start=1):
        conn, props = _flat(r, number, fuzzylite)
        ante = ["0"] * len(engine.inputs)
        for var, (term, neg, hedges) in props.items():
            idx = engine.input(var).term_names().index(term) + 1 if term else 0
            ante[in_pos[var]] = _code(idx, hedges, neg)
        cons = ["0"] * len(engine.outputs)
        for c in r.consequents:
            if c.hedges and not (fuzzylite and c.hedges in _HEDGE_OF):
                raise ExportError(f"rule {number} uses hedges, which .fis cannot express: {r.text}")
            k = engine.outputs.index(engine.output(c.variable))
            idx = engine.output(c.variable).term_names().index(c.term) + 1
            cons[k] = _code(idx, c.hedges, False)
        lines.append(f"{' '.join(ante)}, {' '.join(cons)} ({fmt(r.weight)}) : {conn}")
    return "\n".join(lines) + "\n"


def _mf_text(v, t, fuzzylite: bool = False) -> str:
    kind, params = t.kind, list(t.params)
    if kind == "singleton":
        kind = "constant"
    elif kind == "rectangle" and not fuzzylite:
        kind, params = "trapezoid", [params[0], params[0], params[1], params[1]]
    elif kind == "function" and fuzzylite:
        return f"'function',[{t.formula.text}]"
    elif kind == "points" and fuzzylite:
        params = [x for p in t.points() for x in p]
    table = _MF_OUT_FUZZYLITE if fuzzylite else _MF_OUT
    if kind not in table:
        raise ExportError(f"term {t.name!r} of {v.name!r} ({t.kind}) has no .fis form")
    name, order = table[kind]
    if order is not None:
        inv = [0] * len(order)
        for pos, k in enumerate(order):
            inv[k] = pos
        params = [params[k] for k in inv]
    return f"'{name}',[{' '.join(fmt(p) for p in params)}]"
