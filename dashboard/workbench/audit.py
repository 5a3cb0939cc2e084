"""The audit log of the robot's knowledge: every change to rules, terms, weights, versions."""

from itertools import chain

from dashboard.models import AuditEntry
from robot.models import WeightChange

Action = AuditEntry.Action


def record(actor, action: str, summary: str, before=None, after=None, **refs) -> AuditEntry:
    """Write one entry; ``refs`` are ``draft``, ``version`` or ``weight_change``."""
    return AuditEntry.objects.create(
        actor=actor, action=action, summary=summary[:300], before=before, after=after, **refs
    )


def log(limit: int = 500) -> list[dict]:
    """Newest first: the workbench's entries and the weight changes learned from nurses."""
    entries = AuditEntry.objects.select_related("actor")[:limit]
    audited = AuditEntry.objects.filter(weight_change__isnull=False).values("weight_change")
    learned = (
        WeightChange.objects.exclude(pk__in=audited)
        .select_related("changed_by", "profile__ward", "profile__patient")
        .order_by("-changed_at", "-pk")[:limit]
    )
    rows = chain(
        (
            {
                "at": e.at,
                "actor": e.actor,
                "action": e.get_action_display(),
                "summary": e.summary,
                "before": e.before,
                "after": e.after,
            }
            for e in entries
        ),
        (
            {
                "at": c.changed_at,
                "actor": c.changed_by,
                "action": "changed weights",
                "summary": f"weights of {c.profile.scope}: {c.reason}",
                "before": c.before,
                "after": c.after,
            }
            for c in learned
        ),
    )
    return sorted(rows, key=lambda row: row["at"], reverse=True)[:limit]
