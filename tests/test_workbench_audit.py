"""The audit log: every change to rules, terms, weights and the active version, before/after."""

import pytest
from django.urls import reverse

from dashboard.models import AuditEntry
from dashboard.workbench import drafts, versions, weights

pytestmark = pytest.mark.django_db


def test_every_kind_of_change_writes_who_what_and_before_and_after(expert, baseline, ward):
    draft = drafts.start_draft(baseline, expert)
    rules = draft.spec["rules"][:-1]
    drafts.set_rules(draft, rules, expert)
    drafts.update_term(draft, "sound", "low", "trapezoid", [30, 30, 42, 55], expert)
    drafts.add_term(draft, "sound", "very_high", expert, "trapezoid", [80, 88, 90, 90])
    drafts.rename_term(draft, "sound", "very_high", "deafening", expert)
    drafts.delete_term(draft, "sound", "deafening", expert)
    drafts.add_variable(draft, "inputs", "light", 0, 1000, expert)
    version = drafts.save_as_version(draft, expert, "tidy")
    versions.activate(version, expert)
    versions.activate(baseline, expert)
    profile = weights.profile_for(expert, ward=ward)
    change = weights.set_weights(profile, 0.3, 0.4, 0.3, expert)
    weights.revert(change, expert)

    entries = list(AuditEntry.objects.order_by("pk"))
    assert [e.action for e in entries] == [
        "draft.started",
        "rules.changed",
        "term.changed",
        "term.added",
        "term.renamed",
        "term.deleted",
        "variable.added",
        "version.saved",
        "version.activated",
        "version.rolled_back",
        "weights.changed",
        "weights.changed",
        "weights.reverted",
    ]
    assert all(e.actor == expert and e.at for e in entries)
    by_action = {e.action: e for e in entries}
    assert len(by_action["rules.changed"].before) == 9
    assert len(by_action["rules.changed"].after) == 8
    assert by_action["term.changed"].before["params"] == [30, 30, 40, 55]
    assert by_action["term.changed"].after["params"] == [30, 30, 42, 55]
    assert by_action["term.renamed"].after == {"term": "deafening"}
    assert by_action["term.deleted"].before["name"] == "deafening"
    assert by_action["variable.added"].after["name"] == "light"
    assert by_action["version.rolled_back"].after == {"active": baseline.pk}
    assert by_action["weights.reverted"].after == {"ea": 0.25, "fkbs": 0.5, "p": 0.25}


def test_a_refused_change_writes_nothing(expert, baseline):
    draft = drafts.start_draft(baseline, expert)
    with pytest.raises(drafts.DraftError):
        drafts.delete_term(draft, "emotion", "negative", expert)
    with pytest.raises(drafts.DraftError):
        drafts.update_term(draft, "emotion", "neutral", "triangle", [0.5, 0, -0.5], expert)
    assert list(AuditEntry.objects.values_list("action", flat=True)) == ["draft.started"]


def test_admins_and_experts_read_the_log_with_user_text_escaped(client, admin, expert, baseline):
    draft = drafts.start_draft(baseline, expert, title="<b>bold</b> idea")
    drafts.save_as_version(draft, expert, "note")
    client.force_login(admin)
    page = client.get(reverse("workbench-audit")).content.decode()
    assert "started a draft" in page and "saved a version" in page and "ezra" in page
    assert "<b>bold</b>" not in page and "&lt;b&gt;bold&lt;/b&gt;" in page
