"""Rule-base versions: stored, validated before saving, and followed by workers on activation."""

import pytest
from django.core.exceptions import ValidationError
from django.db import IntegrityError, transaction

from robot.knowledge.rule_bases import (
    BASELINE_FILE,
    activate_version,
    active_rule_base,
    ensure_baseline,
    save_version,
)
from robot.models import RuleBaseVersion
from robot.pipeline import decide
from tests.cognition import observe

pytestmark = pytest.mark.django_db

BASELINE = BASELINE_FILE.read_text()


def test_the_baseline_is_the_active_version_from_the_first_migration(baseline):
    assert baseline.fcl == BASELINE
    assert "nine rules" in baseline.note
    assert ensure_baseline() is None
    assert RuleBaseVersion.objects.count() == 1


def test_a_rule_base_with_a_syntax_error_is_refused_naming_the_line_and_nothing_is_saved(baseline):
    broken = BASELINE.replace("RULE 7 : IF head IS low", "RULE 7 : IF head IS lwo")
    with pytest.raises(ValidationError) as error:
        save_version(broken, note="typo")
    message = error.value.messages[0]
    assert message.startswith("The rule base cannot be read:")
    assert "'lwo'" in message and "line" in message
    assert RuleBaseVersion.objects.count() == 1


def test_a_rule_base_without_the_robots_outputs_is_refused(baseline):
    renamed = BASELINE.replace("nurse_call", "call_staff")
    with pytest.raises(ValidationError, match="needs the output 'nurse_call' with the term 'yes'"):
        save_version(renamed)
    assert RuleBaseVersion.objects.count() == 1


def test_activating_a_version_reaches_the_next_decision_without_a_restart(visit, expert, baseline):
    before = decide(observe(visit, 0, face="calm", sound=40.0, head=25.0).pk)
    assert before.rule_base == baseline
    # An expert drops rule 7 ("head is low → call"): the quiet, looking-down patient weighs less.
    gentler = BASELINE.replace(
        "    RULE 7 : IF head IS low THEN nurse_call IS yes, record IS yes;\n", ""
    )
    version = save_version(gentler, author=expert, note="without rule 7", activate=True)
    after = decide(observe(visit, 1, face="calm", sound=40.0, head=25.0).pk)
    assert after.rule_base == version
    assert len(after.rule_strengths) == 8
    assert active_rule_base().version_id == version.pk
    baseline.refresh_from_db()
    assert not baseline.is_active


def test_rolling_back_reactivates_an_earlier_version(baseline):
    newer = save_version(BASELINE, note="copy", activate=True)
    activate_version(baseline)
    assert active_rule_base().version_id == baseline.pk
    newer.refresh_from_db()
    assert not newer.is_active


def test_the_database_refuses_two_active_versions(baseline):
    with pytest.raises(IntegrityError), transaction.atomic():
        RuleBaseVersion.objects.create(fcl=BASELINE, is_active=True)
