"""Changes made in the Django admin reach the same audit log as the workbench's."""

import pytest
from django.urls import reverse

from dashboard.models import AuditEntry
from robot.models import RuleBaseVersion

pytestmark = pytest.mark.django_db


def test_activating_a_version_in_the_admin_is_audited(client, admin, baseline):
    newer = RuleBaseVersion.objects.create(fcl=baseline.fcl, note="same rules, checked")
    client.force_login(admin)
    response = client.post(
        reverse("admin:robot_rulebaseversion_changelist"),
        {"action": "activate", "_selected_action": [newer.pk], "index": 0},
        follow=True,
    )
    assert f"Rule base v{newer.pk} is now active" in response.content.decode()
    assert RuleBaseVersion.objects.get(is_active=True) == newer
    entry = AuditEntry.objects.get(action=AuditEntry.Action.VERSION_ACTIVATED)
    assert (entry.actor, entry.version, entry.after) == (admin, newer, {"active": newer.pk})
    assert entry.before == {"active": baseline.pk}


def test_the_audit_log_cannot_be_edited_in_the_admin(client, admin, baseline):
    client.force_login(admin)
    assert client.get(reverse("admin:dashboard_auditentry_add")).status_code == 403
    assert client.get(reverse("admin:dashboard_auditentry_changelist")).status_code == 200
