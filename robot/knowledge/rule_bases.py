"""The knowledge base's rule bases: stored versions, the active one, and its compiled engine.

Each process compiles the active version once and follows the knowledge base's revision
(robot.revision) to see whether another version has been activated since, so workers follow an
expert's activation at their next round, without a restart.
"""

import functools
import threading
from dataclasses import dataclass
from pathlib import Path

from django.conf import settings
from django.core.exceptions import ValidationError
from django.db import transaction

import fkbs
from fkbs import rules as fkbs_rules
from robot import revision
from robot.models import RuleBaseVersion

BASELINE_FILE = Path(settings.BASE_DIR) / "rules" / "rna_baseline.fcl"
# Each behaviour the robot selects reads one output of the rule base and its "do it" term.
BEHAVIOUR_OUTPUTS = {
    "call": ("nurse_call", "yes"),
    "record": ("record", "yes"),
    "smile": ("expression", "smile"),
}


class NoActiveRuleBase(RuntimeError):
    pass


@dataclass(frozen=True)
class CompiledRuleBase:
    version_id: int
    engine: fkbs.Engine
    # behaviour -> indices of the rules that conclude its "do it" term
    evidence_rules: dict[str, tuple[int, ...]]

    def evidence(self, strengths: list[float]) -> dict[str, float]:
        """How strongly the rules fired that conclude each behaviour should happen."""
        return {
            behaviour: max((strengths[i] for i in rules), default=0.0)
            for behaviour, rules in self.evidence_rules.items()
        }

    def reasons(self, memberships: dict, strengths: list[float]) -> dict[str, list[dict]]:
        """For each behaviour, the rules that fired for it, strongest first, as data: the rule's
        number, its strength and each condition with the degree its input met it. What a nurse
        reads as the reason for a call is put into words from this (never from rule text)."""
        reasons = {}
        for behaviour, rules in self.evidence_rules.items():
            fired: list[dict] = [
                {
                    "rule": index + 1,
                    "strength": strengths[index],
                    "when": [
                        {
                            **condition,
                            "degree": memberships[condition["variable"]][condition["term"]],
                        }
                        for condition in conditions_of(self.engine.rules[index].antecedent)
                    ],
                }
                for index in rules
                if strengths[index] > 0
            ]
            reasons[behaviour] = sorted(fired, key=lambda reason: -reason["strength"])
        return reasons


def conditions_of(node, negated: bool = False) -> list[dict]:
    """The propositions of a rule's antecedent, left to right: variable, term, hedges, and
    whether a NOT applies to it."""
    if isinstance(node, fkbs_rules.Proposition):
        return [
            {
                "variable": node.variable,
                "term": node.term,
                "hedges": list(node.hedges),
                "negated": negated,
            }
        ]
    if isinstance(node, fkbs_rules.Not):
        return conditions_of(node.operand, not negated)
    return [condition for operand in node.operands for condition in conditions_of(operand, negated)]


def compile_rule_base(fcl_text: str, version_id: int = 0) -> CompiledRuleBase:
    """Parse and check FCL; raises ``ValidationError`` with the parser's own message."""
    try:
        engine = fkbs.loads_fcl(fcl_text)
    except fkbs.FKBSError as error:
        raise ValidationError(f"The rule base cannot be read: {error}") from None
    outputs = {variable.name: variable for variable in engine.outputs}
    evidence_rules = {}
    for behaviour, (output, term) in BEHAVIOUR_OUTPUTS.items():
        if output not in outputs or term not in [t.name for t in outputs[output].terms]:
            raise ValidationError(
                f"The robot needs the output {output!r} with the term {term!r} "
                f"to decide whether to {behaviour}."
            )
        evidence_rules[behaviour] = tuple(
            index
            for index, rule in enumerate(engine.rules)
            if any(c.variable == output and c.term == term for c in rule.consequents)
        )
    return CompiledRuleBase(version_id, engine, evidence_rules)


_cache_lock = threading.Lock()
_cache: CompiledRuleBase | None = None


def active_rule_base() -> CompiledRuleBase:
    global _cache
    version_id = revision.kept(("rule base",), _active_version_id)
    if version_id is None:
        raise NoActiveRuleBase("No rule-base version is active; an expert must activate one.")
    with _cache_lock:
        if _cache is None or _cache.version_id != version_id:
            fcl = RuleBaseVersion.objects.values_list("fcl", flat=True).get(pk=version_id)
            _cache = compile_rule_base(fcl, version_id)
        return _cache


def _active_version_id() -> int | None:
    return RuleBaseVersion.objects.filter(is_active=True).values_list("pk", flat=True).first()


def rule_texts(version_id: int | None) -> list[str]:
    """The rules' texts of a stored version, in order."""
    if version_id is None:
        return []
    fcl = RuleBaseVersion.objects.filter(pk=version_id).values_list("fcl", flat=True).first()
    return [] if fcl is None else list(_texts_of(fcl))


@functools.lru_cache(maxsize=32)
def _texts_of(fcl: str) -> tuple[str, ...]:
    return tuple(rule.text for rule in compile_rule_base(fcl).engine.rules)


@transaction.atomic
def save_version(fcl_text: str, author=None, note: str = "", activate: bool = False):
    """Store a new version once it parses and gives the robot what it needs; nothing otherwise."""
    compile_rule_base(fcl_text)
    version = RuleBaseVersion.objects.create(fcl=fcl_text, author=author, note=note)
    if activate:
        activate_version(version)
    return version


@transaction.atomic
def activate_version(version: RuleBaseVersion) -> None:
    RuleBaseVersion.objects.filter(is_active=True).exclude(pk=version.pk).update(is_active=False)
    RuleBaseVersion.objects.filter(pk=version.pk).update(is_active=True)
    version.is_active = True
    revision.changed()


def ensure_baseline() -> RuleBaseVersion | None:
    """Load rules/rna_baseline.fcl as the active version when the knowledge base is empty."""
    if RuleBaseVersion.objects.exists():
        return None
    return save_version(
        BASELINE_FILE.read_text(), note="Baseline: the research's nine rules", activate=True
    )
