"""Versions: list, diff, activate (the next decision uses it), roll back; audit entries."""

import pytest
from django.urls import reverse

from dashboard.models import AuditEntry
from dashboard.workbench import drafts, versions
from robot.knowledge.rule_bases import BASELINE_FILE, active_rule_base, save_version
from robot.models import RuleBaseVersion
from robot.pipeline import decide
from tests.cognition import observe

pytestmark = pytest.mark.django_db

BASELINE = BASELINE_FILE.read_text()
WITHOUT_RULE_7 = BASELINE.replace(
    "    RULE 7 : IF head IS low THEN nurse_call IS yes, record IS yes;\n", ""
)


def a_changed_version(baseline, expert):
    """The baseline with rule 7 gone and head.low moved, saved from a draft."""
    draft = drafts.start_draft(baseline, expert)
    rules = [r for n, r in enumerate(draft.spec["rules"], start=1) if n != 7]
    drafts.set_rules(draft, rules, expert)
    drafts.update_term(draft, "head", "low", "triangle", [10, 25, 40], expert)
    return drafts.save_as_version(draft, expert, "without rule 7, head.low narrower")


def test_the_diff_of_two_versions_names_the_rules_and_terms_that_changed(client, expert, baseline):
    newer = a_changed_version(baseline, expert)
    diff = versions.diff(baseline, newer)
    assert diff["changed"]
    assert diff["terms"] == ["head.low: triangle(5, 25, 45) → triangle(10, 25, 40)"]
    removed = [(a, text) for sign, a, b, text in diff["rules"] if sign == "-"]
    assert removed == [(7, "IF head IS low THEN nurse_call IS yes, record IS yes")]
    assert not [line for line in diff["rules"] if line[0] == "+"]
    assert versions.diff(baseline, baseline)["changed"] is False

    client.force_login(expert)
    page = client.get(reverse("workbench-diff"), {"a": baseline.pk, "b": newer.pk})
    text = page.content.decode()
    assert "head.low: triangle(5, 25, 45) → triangle(10, 25, 40)" in text
    assert '<tr class="removed"><td>-</td><td>7</td><td></td><td>IF head IS low' in text


def test_activating_in_the_workbench_reaches_the_next_decision_without_a_restart(
    client, expert, visit, baseline
):
    first = decide(observe(visit, 0, face="calm", sound=40.0, head=25.0).pk)
    assert first.rule_base == baseline
    newer = a_changed_version(baseline, expert)
    client.force_login(expert)
    response = client.post(reverse("workbench-version-activate", args=[newer.pk]))
    assert response.status_code == 302
    after = decide(observe(visit, 1, face="calm", sound=40.0, head=25.0).pk)
    assert after.rule_base == newer
    assert len(after.rule_strengths) == 8
    assert active_rule_base().version_id == newer.pk
    entry = AuditEntry.objects.get(action="version.activated")
    assert (entry.actor, entry.before, entry.after) == (
        expert,
        {"active": baseline.pk},
        {"active": newer.pk},
    )


def test_rolling_back_to_an_earlier_version_is_logged_as_a_roll_back(
    client, expert, visit, baseline
):
    newer = save_version(WITHOUT_RULE_7, author=expert, note="without rule 7")
    versions.activate(newer, expert)
    client.force_login(expert)
    client.post(reverse("workbench-version-activate", args=[baseline.pk]))
    assert RuleBaseVersion.objects.get(is_active=True) == baseline
    assert decide(observe(visit, 0).pk).rule_base == baseline
    entry = AuditEntry.objects.latest("pk")
    assert entry.action == "version.rolled_back"
    assert entry.summary == f"rolled back to v{baseline.pk} (was v{newer.pk})"


def test_saving_and_activating_at_once(client, expert, visit, baseline):
    draft = drafts.start_draft(baseline, expert)
    client.force_login(expert)
    client.post(
        reverse("workbench-draft-save", args=[draft.pk]), {"note": "same rules", "activate": "on"}
    )
    version = RuleBaseVersion.objects.get(is_active=True)
    assert version != baseline and version.note == "same rules"
    assert decide(observe(visit, 0).pk).rule_base == version
    actions = list(AuditEntry.objects.order_by("pk").values_list("action", flat=True))
    assert actions == ["draft.started", "version.saved", "version.activated"]


def test_the_version_list_shows_author_time_and_which_is_active(client, expert, baseline):
    newer = save_version(WITHOUT_RULE_7, author=expert, note="without rule 7")
    client.force_login(expert)
    page = client.get(reverse("workbench-home")).content.decode()
    row = page[page.index(f'id="version-{newer.pk}"') :]
    row = row[: row.index("</tr>")]
    assert "without rule 7" in row and "ezra" in row and newer.created_at.strftime("%Y") in row
    assert f"Activate v{newer.pk}" in row
    active = page[page.index(f'id="version-{baseline.pk}"') :]
    assert "<strong>active</strong>" in active[: active.index("</tr>")]
    versions.activate(newer, expert)
    page = client.get(reverse("workbench-home")).content.decode()
    assert f"Roll back to v{baseline.pk}" in page
