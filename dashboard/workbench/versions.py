"""Rule-base versions: activate one (a roll back when it is older), and the diff of two."""

import difflib

from django.db import transaction

from dashboard.workbench import audit
from dashboard.workbench import spec as specs
from robot.knowledge import rule_bases
from robot.models import RuleBaseVersion


@transaction.atomic
def activate(version: RuleBaseVersion, by) -> RuleBaseVersion | None:
    """Make ``version`` the one the robots use; workers follow it at their next decision.

    Activating a version older than the active one is a roll back, and the log says so.
    Returns the version that was active before.
    """
    previous = RuleBaseVersion.objects.select_for_update().filter(is_active=True).first()
    if previous is not None and previous.pk == version.pk:
        return previous
    rule_bases.activate_version(version)
    rolled_back = previous is not None and (version.created_at, version.pk) < (
        previous.created_at,
        previous.pk,
    )
    action = audit.Action.VERSION_ROLLED_BACK if rolled_back else audit.Action.VERSION_ACTIVATED
    words = "rolled back to" if rolled_back else "activated"
    audit.record(
        by,
        action,
        f"{words} v{version.pk}" + (f" (was v{previous.pk})" if previous else ""),
        before={"active": previous.pk if previous else None},
        after={"active": version.pk},
        version=version,
    )
    return previous


def _fmt(value) -> str:
    return "NaN" if value is None else f"{value:g}"


def _term_text(term: dict) -> str:
    return f"{term['kind']}({', '.join(_fmt(p) for p in term['params'])})"


def _variables(old: dict, new: dict, role: str) -> list[str]:
    lines = []
    before = {v["name"]: v for v in old[role]}
    after = {v["name"]: v for v in new[role]}
    word = role[:-1]
    for name in before.keys() - after.keys():
        lines.append(f"removed {word} {name}")
    for name in [n for n in after if n not in before]:
        v = after[name]
        terms = ", ".join(f"{t['name']} = {_term_text(t)}" for t in v["terms"])
        lines.append(f"added {word} {name} [{_fmt(v['min'])}, {_fmt(v['max'])}]: {terms}")
    for name in [n for n in after if n in before]:
        a, b = before[name], after[name]
        if (a["min"], a["max"]) != (b["min"], b["max"]):
            lines.append(
                f"{name}: range [{_fmt(a['min'])}, {_fmt(a['max'])}] → "
                f"[{_fmt(b['min'])}, {_fmt(b['max'])}]"
            )
        for key in ("defuzzifier", "default"):
            if a.get(key) != b.get(key):
                lines.append(f"{name}: {key} {a.get(key)} → {b.get(key)}")
        ta = {t["name"]: t for t in a["terms"]}
        tb = {t["name"]: t for t in b["terms"]}
        for term in [t for t in ta if t not in tb]:
            lines.append(f"{name}: removed term {term} = {_term_text(ta[term])}")
        for term in [t for t in tb if t not in ta]:
            lines.append(f"{name}: added term {term} = {_term_text(tb[term])}")
        for term in [t for t in tb if t in ta and ta[t] != tb[t]]:
            lines.append(f"{name}.{term}: {_term_text(ta[term])} → {_term_text(tb[term])}")
    return lines


def _labels(old: dict, new: dict) -> list[str]:
    """What changed in the words nurses read, one line per input or term."""

    def flat(spec: dict) -> dict[str, str]:
        words = {}
        for variable, entry in spec.get("labels", {}).items():
            for key in ("label", "unit"):
                if entry.get(key):
                    words[f"{key} of {variable}"] = entry[key]
            for term, said in entry.get("terms", {}).items():
                words[f"words for {variable}.{term}"] = said
        return words

    a, b = flat(old), flat(new)
    return [
        f"{what}: {a.get(what, '(default)')} → {b.get(what, '(default)')}"
        for what in sorted(a.keys() | b.keys())
        if a.get(what) != b.get(what)
    ]


def _rule_lines(spec: dict) -> list[str]:
    return [
        specs.rule_line(r) + ("" if r.get("enabled", True) else "   (disabled)")
        for r in spec["rules"]
    ]


def diff(old: RuleBaseVersion, new: RuleBaseVersion) -> dict:
    """What changed from ``old`` to ``new``: settings, variables and terms, rules line by line.

    ``rules`` is a list of (sign, number in old, number in new, text): sign " " kept, "-"
    removed, "+" added.
    """
    a, b = specs.spec_from_fcl(old.fcl), specs.spec_from_fcl(new.fcl)
    settings = [
        f"{key}: {a['settings'].get(key)} → {b['settings'].get(key)}"
        for key in sorted(set(a["settings"]) | set(b["settings"]))
        if a["settings"].get(key) != b["settings"].get(key)
    ]
    terms = _variables(a, b, "inputs") + _variables(a, b, "outputs") + _labels(a, b)
    ra, rb = _rule_lines(a), _rule_lines(b)
    rules = []
    matcher = difflib.SequenceMatcher(a=ra, b=rb, autojunk=False)
    for tag, i1, i2, j1, j2 in matcher.get_opcodes():
        if tag == "equal":
            rules += [
                (" ", i + 1, j + 1, ra[i])
                for i, j in zip(range(i1, i2), range(j1, j2), strict=True)
            ]
            continue
        rules += [("-", i + 1, None, ra[i]) for i in range(i1, i2)]
        rules += [("+", None, j + 1, rb[j]) for j in range(j1, j2)]
    changed = bool(settings or terms or any(sign != " " for sign, *_ in rules))
    return {"settings": settings, "terms": terms, "rules": rules, "changed": changed}
