"""Drafts of the rule base: start one from a version, edit rules, variables and terms, save.

Every edit is checked against the whole rule base before it is kept (it must still build an
engine and give the robot the outputs it decides with), so a draft is always one that could
be saved; every kept edit is written to the audit log with its before and after.
"""

import math
import re
from pathlib import PurePath

from django.core.exceptions import ValidationError
from django.db import transaction

import fkbs
from dashboard import labels
from dashboard.models import Draft
from dashboard.workbench import audit, versions
from dashboard.workbench import spec as specs
from fkbs import check
from fkbs.hedges import HEDGES
from fkbs.rules import KEYWORDS, propositions
from robot.knowledge import rule_bases

# An FCL file may be IEC's, jFuzzyLogic's or fuzzylite's: fkbs tells which from the text.
IMPORT_FORMATS = {".fcl": fkbs.loads_fcl, ".fis": fkbs.loads_fis, ".fll": fkbs.loads_fll}
MAX_IMPORT_BYTES = 1_000_000
# Limits on what an expert types: a rule a line, names one word.
MAX_RULE_CHARS = 1000
MAX_RULES = 500
MAX_NAME_CHARS = 64


class DraftError(ValueError):
    """An edit that would leave the draft unusable; nothing was changed."""

    def __init__(self, message: str, errors: list[dict] | None = None):
        super().__init__(message)
        self.errors = errors or []


def checked_fcl(spec: dict) -> str:
    """The spec as FCL once the robot can use it; ``DraftError`` with the reason otherwise."""
    try:
        fcl = specs.fcl_from_spec(spec)
        rule_bases.compile_rule_base(fcl)
    except fkbs.FKBSError as error:
        raise DraftError(str(error)) from None
    except ValidationError as error:
        raise DraftError(error.messages[0]) from None
    return fcl


@transaction.atomic
def start_draft(version, by, title: str = "") -> Draft:
    spec = specs.spec_from_fcl(version.fcl)
    title = title or f"Draft from v{version.pk}" + (f" ({version.note})" if version.note else "")
    draft = Draft.objects.create(title=title[:120], spec=spec, base_version=version, author=by)
    audit.record(
        by, audit.Action.DRAFT_STARTED, f"started {draft.title}", draft=draft, version=version
    )
    return draft


def _keep(draft: Draft, spec: dict, by, action: str, summary: str, before, after) -> None:
    checked_fcl(spec)
    draft.spec = spec
    draft.save(update_fields=["spec", "updated_at"])
    audit.record(by, action, summary, before=before, after=after, draft=draft)


# ------------------------------------------------------------------------------------ rules


def validate_rules(spec: dict, rules: list[dict]) -> tuple[list[dict], list[dict]]:
    """(rules in canonical form, errors), one error per bad row with line (row), column,
    message and the valid names at that point."""
    canonical, errors = [], []
    if len(rules) > MAX_RULES:
        return [], [{"line": MAX_RULES + 1, "column": 0, "message": f"at most {MAX_RULES} rules"}]
    for line, rule in enumerate(rules, start=1):
        text = str(rule.get("text", "")).strip()
        if len(text) > MAX_RULE_CHARS:
            errors.append(
                {
                    "line": line,
                    "column": 0,
                    "message": f"keep a rule to {MAX_RULE_CHARS} characters (this has {len(text)})",
                }
            )
            continue
        try:
            weight = float(rule.get("weight", 1.0))
        except (TypeError, ValueError):
            weight = -1.0
        if not 0.0 <= weight <= 1.0:
            errors.append(
                {"line": line, "column": 0, "message": "the weight must be between 0 and 1"}
            )
            continue
        if not text:
            errors.append({"line": line, "column": 1, "message": "the rule is empty", "valid": []})
            continue
        try:
            parsed = specs.check_rule(spec, text, line)
        except fkbs.RuleSyntaxError as error:
            errors.append(
                {
                    "line": line,
                    "column": error.column,
                    "message": error.reason,
                    "valid": error.valid,
                }
            )
            continue
        entry = {"text": parsed.text, "weight": weight, "enabled": bool(rule.get("enabled", True))}
        # A WITH written in the text wins over the weight box.
        specs.split_weight(entry)
        canonical.append(entry)
    return canonical, errors


@transaction.atomic
def set_rules(draft: Draft, rules: list[dict], by) -> Draft:
    draft = Draft.objects.select_for_update().get(pk=draft.pk)
    canonical, errors = validate_rules(draft.spec, rules)
    if errors:
        raise DraftError(f"{len(errors)} rule(s) cannot be read; nothing was saved", errors)
    spec = specs.copy_spec(draft.spec)
    before = spec["rules"]
    spec["rules"] = canonical
    if before != canonical:
        _keep(
            draft,
            spec,
            by,
            audit.Action.RULES_CHANGED,
            f"changed the rules of {draft}",
            before,
            canonical,
        )
    return draft


def term_usage(spec: dict) -> dict[tuple[str, str], list[int]]:
    """(variable, term) -> the row numbers of the rules that read or conclude it."""
    usage: dict[tuple[str, str], list[int]] = {}
    for line, rule in enumerate(spec["rules"], start=1):
        parsed = specs.check_rule(spec, specs.rule_line(rule), line)
        pairs = [(p.variable, p.term) for p in propositions(parsed.antecedent)]
        pairs += [(c.variable, c.term) for c in parsed.consequents]
        for pair in dict.fromkeys(pairs):
            usage.setdefault(pair, []).append(line)
    return usage


# -------------------------------------------------------------------------------- variables


def _find(spec: dict, name: str) -> tuple[str, dict]:
    try:
        return specs.variable(spec, name)
    except KeyError:
        raise DraftError(f"there is no variable {name!r}") from None


def _term_index(var: dict, name: str) -> int:
    for index, term in enumerate(var["terms"]):
        if term["name"] == name:
            return index
    raise DraftError(f"variable {var['name']!r} has no term {name!r}")


def _name(value: str, what: str) -> str:
    name = str(value or "").strip()
    if len(name) > MAX_NAME_CHARS:
        raise DraftError(f"{what} must be at most {MAX_NAME_CHARS} characters")
    if not name.isidentifier() or name.lower() in KEYWORDS | set(HEDGES):
        raise DraftError(
            f"{what} {name!r} must be one word of letters, digits and _ (not a keyword)"
        )
    return name


@transaction.atomic
def add_variable(draft: Draft, role: str, name: str, minimum: float, maximum: float, by) -> Draft:
    """A new input (a user action, an environment fact...) or output, with terms low and high."""
    draft = Draft.objects.select_for_update().get(pk=draft.pk)
    if role not in ("inputs", "outputs"):
        raise DraftError("a variable is an input or an output")
    name = _name(name, "the variable name")
    spec = specs.copy_spec(draft.spec)
    if any(v["name"] == name for v in spec["inputs"] + spec["outputs"]):
        raise DraftError(f"there is already a variable {name!r}")
    lo, hi = float(minimum), float(maximum)
    if not lo < hi:
        raise DraftError("the range needs minimum < maximum")
    mid = (lo + hi) / 2
    var = {
        "name": name,
        "min": lo,
        "max": hi,
        "terms": [
            {"name": "low", "kind": "trapezoid", "params": [lo, lo, lo, mid + (hi - lo) / 4]},
            {"name": "high", "kind": "trapezoid", "params": [mid - (hi - lo) / 4, hi, hi, hi]},
        ],
    }
    if role == "outputs":
        var.update(defuzzifier="centroid", default=lo)
    spec[role].append(var)
    _keep(
        draft,
        spec,
        by,
        audit.Action.VARIABLE_ADDED,
        f"added the {role[:-1]} {name} to {draft}",
        None,
        var,
    )
    return draft


# ------------------------------------------------------------------------------------ terms


def _valid_term(term: dict) -> dict:
    try:
        built = specs.make_term(term)
    except (fkbs.FKBSError, TypeError, ValueError) as error:
        raise DraftError(str(error)) from None
    return {"name": built.name, "kind": built.kind, "params": list(built.params)}


@transaction.atomic
def update_term(draft: Draft, variable: str, name: str, kind: str, params: list, by) -> Draft:
    draft = Draft.objects.select_for_update().get(pk=draft.pk)
    spec = specs.copy_spec(draft.spec)
    _, var = _find(spec, variable)
    index = _term_index(var, name)
    before = var["terms"][index]
    after = _valid_term({"name": name, "kind": kind, "params": params})
    if after != before:
        var["terms"][index] = after
        _keep(
            draft,
            spec,
            by,
            audit.Action.TERM_CHANGED,
            f"changed {variable}.{name} in {draft}",
            before,
            after,
        )
    return draft


# A new term of each kind, drawn in the middle of a range starting at lo, q a quarter of it.
NEW_TERM_SHAPES = {
    "triangle": lambda lo, q: [lo + q, lo + 2 * q, lo + 3 * q],
    "trapezoid": lambda lo, q: [lo + q, lo + 1.5 * q, lo + 2.5 * q, lo + 3 * q],
    "gaussian": lambda lo, q: [lo + 2 * q, q / 2],
    "bell": lambda lo, q: [q, 2.0, lo + 2 * q],
    "sigmoid": lambda lo, q: [5 / q, lo + 2 * q],
    "sshape": lambda lo, q: [lo + q, lo + 3 * q],
    "zshape": lambda lo, q: [lo + q, lo + 3 * q],
    "pishape": lambda lo, q: [lo, lo + q, lo + 3 * q, lo + 4 * q],
    "rectangle": lambda lo, q: [lo + q, lo + 3 * q],
    "singleton": lambda lo, q: [lo + 2 * q],
}


def _new_term_params(var: dict, kind: str) -> list[float]:
    if kind not in NEW_TERM_SHAPES:
        raise DraftError(f"give the parameters of a new {kind} term")
    return NEW_TERM_SHAPES[kind](var["min"], (var["max"] - var["min"]) / 4)


@transaction.atomic
def add_term(
    draft: Draft, variable: str, name: str, by, kind: str = "triangle", params: list | None = None
) -> Draft:
    draft = Draft.objects.select_for_update().get(pk=draft.pk)
    spec = specs.copy_spec(draft.spec)
    _, var = _find(spec, variable)
    name = _name(name, "the term name")
    if any(t["name"] == name for t in var["terms"]):
        raise DraftError(f"{variable} already has a term {name!r}")
    params = params or _new_term_params(var, kind)
    term = _valid_term({"name": name, "kind": kind, "params": params})
    var["terms"].append(term)
    _keep(
        draft, spec, by, audit.Action.TERM_ADDED, f"added {variable}.{name} to {draft}", None, term
    )
    return draft


def _renamed(text: str, variable: str, old: str, new: str) -> str:
    hedges = "|".join(HEDGES)
    pattern = rf"\b({re.escape(variable)} IS (?:(?:{hedges}) )*){re.escape(old)}\b"
    return re.sub(pattern, rf"\g<1>{new}", text)


@transaction.atomic
def rename_term(draft: Draft, variable: str, old: str, new: str, by) -> Draft:
    """Rename a term, and the rules that use it with it."""
    draft = Draft.objects.select_for_update().get(pk=draft.pk)
    spec = specs.copy_spec(draft.spec)
    _, var = _find(spec, variable)
    index = _term_index(var, old)
    new = _name(new, "the term name")
    if any(t["name"] == new for t in var["terms"]):
        raise DraftError(f"{variable} already has a term {new!r}")
    var["terms"][index]["name"] = new
    for rule in spec["rules"]:
        rule["text"] = _renamed(rule["text"], variable, old, new)
    words = spec.get("labels", {}).get(variable, {}).get("terms", {})
    if old in words:
        words[new] = words.pop(old)
    _keep(
        draft,
        spec,
        by,
        audit.Action.TERM_RENAMED,
        f"renamed {variable}.{old} to {new} in {draft}",
        {"term": old},
        {"term": new},
    )
    return draft


@transaction.atomic
def delete_term(draft: Draft, variable: str, name: str, by) -> Draft:
    """Delete a term no rule uses; one that a rule uses is refused, naming the rule."""
    draft = Draft.objects.select_for_update().get(pk=draft.pk)
    spec = specs.copy_spec(draft.spec)
    _, var = _find(spec, variable)
    index = _term_index(var, name)
    users = term_usage(spec).get((variable, name), [])
    if users:
        text = spec["rules"][users[0] - 1]["text"]
        more = f" (and {len(users) - 1} more)" if len(users) > 1 else ""
        raise DraftError(f"{variable}.{name} is used by rule {users[0]}: {text}{more}")
    if len(var["terms"]) == 1:
        raise DraftError(f"{variable} needs at least one term")
    before = var["terms"].pop(index)
    spec.get("labels", {}).get(variable, {}).get("terms", {}).pop(name, None)
    _keep(
        draft,
        spec,
        by,
        audit.Action.TERM_DELETED,
        f"deleted {variable}.{name} from {draft}",
        before,
        None,
    )
    return draft


# ------------------------------------------------------------------------ words for nurses


def label_defaults(spec: dict) -> dict:
    """The words each input and term has without an expert's own: what an alert says now."""
    words = labels.Words()
    return {
        v["name"]: {
            "label": words.variable(v["name"]),
            "unit": words.unit(v["name"]),
            "terms": {t["name"]: words.term(v["name"], t["name"]) for t in v["terms"]},
        }
        for v in spec["inputs"]
    }


@transaction.atomic
def set_labels(draft: Draft, words, by) -> Draft:
    """The words nurses read in an alert's reason for the draft's inputs and terms."""
    draft = Draft.objects.select_for_update().get(pk=draft.pk)
    try:
        kept = labels.clean(words, draft.spec["inputs"])
    except labels.LabelError as error:
        raise DraftError(str(error)) from None
    spec = specs.copy_spec(draft.spec)
    before = spec.get("labels", {})
    if kept != before:
        spec["labels"] = kept
        _keep(
            draft,
            spec,
            by,
            audit.Action.LABELS_CHANGED,
            f"changed the words for nurses in {draft}",
            before,
            kept,
        )
    return draft


# ------------------------------------------------------------------------ lint and versions


def lint(spec: dict) -> list[dict]:
    """The findings of ``fkbs check`` on the draft's enabled rules."""
    try:
        engine = specs.engine_from_spec(spec)
    except fkbs.FKBSError as error:
        return [{"level": "error", "code": "definition", "message": str(error)}]
    return [{"level": f.level, "code": f.code, "message": f.message} for f in check.lint(engine)]


@transaction.atomic
def save_as_version(draft: Draft, by, note: str, activate: bool = False):
    draft = Draft.objects.select_for_update().get(pk=draft.pk)
    fcl = checked_fcl(draft.spec)
    version = rule_bases.save_version(fcl, author=by, note=note)
    draft.saved_as = version
    draft.save(update_fields=["saved_as", "updated_at"])
    audit.record(
        by,
        audit.Action.VERSION_SAVED,
        f"saved {draft} as v{version.pk}: {note}",
        after={"version": version.pk, "note": note, "fcl": fcl},
        draft=draft,
        version=version,
    )
    if activate:
        versions.activate(version, by)
    return version


def _unkept(engine) -> str:
    """What a spec would lose of an imported engine, and so change its numbers: a spec keeps the
    engine's operators and finite term parameters, not an output's own accumulation or locks."""
    for o in engine.outputs:
        agg = o.aggregation
        weighted = o.is_sugeno or o.defuzzifier in ("weighted_average", "weighted_sum")
        if agg is not None and agg.name != ("sum" if weighted else engine.aggregation.name):
            return f"the own aggregation of output {o.name!r}"
        if o.tsukamoto or o.lock_previous or o.lock_range:
            return f"Tsukamoto or the locks of output {o.name!r}"
    for v in engine.inputs + engine.outputs:
        if any(not math.isfinite(p) for t in v.terms for p in t.params):
            return f"an infinite parameter of {v.name!r}"
    return ""


@transaction.atomic
def import_rule_base(filename: str, content: bytes, by) -> Draft:
    """A new draft from an uploaded ``.fcl``, ``.fis`` or ``.fll`` file, whole or not at all."""
    suffix = PurePath(filename).suffix.lower()
    if suffix not in IMPORT_FORMATS:
        raise DraftError("choose an .fcl, a .fis or an .fll file")
    if len(content) > MAX_IMPORT_BYTES:
        raise DraftError("the file is larger than 1 MB")
    try:
        text = content.decode("utf-8")
    except UnicodeDecodeError:
        raise DraftError("the file is not UTF-8 text") from None
    try:
        engine = IMPORT_FORMATS[suffix](text, path=PurePath(filename).name)
    except fkbs.FKBSError as error:
        raise DraftError(f"nothing was imported: {error}") from None
    unkept = _unkept(engine)
    if unkept:
        raise DraftError(f"nothing was imported: a draft cannot keep {unkept}")
    disabled = [(int(n), r) for n, r in specs.DISABLED.findall(text)]
    spec = specs.spec_from_engine(engine, disabled, labels.parse(text))
    try:
        checked_fcl(spec)
    except DraftError as error:
        raise DraftError(f"nothing was imported: {error}") from None
    title = f"Imported from {PurePath(filename).name}"[:120]
    draft = Draft.objects.create(title=title, spec=spec, author=by)
    audit.record(
        by,
        audit.Action.VERSION_IMPORTED,
        f"imported {PurePath(filename).name}",
        after={"file": PurePath(filename).name, "text": text},
        draft=draft,
    )
    return draft


def export(spec: dict, fmt: str) -> str:
    """The rule base as FCL or MATLAB .fis text; ``DraftError`` if .fis cannot express it."""
    if fmt == "fcl":
        return specs.fcl_from_spec(spec)
    try:
        return fkbs.dumps_fis(specs.engine_from_spec(spec))
    except fkbs.FKBSError as error:
        raise DraftError(f"cannot export as .fis: {error}") from None
