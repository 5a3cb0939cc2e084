"""The patient page's episode log: the visits' spans of one emotion state and one behaviour.

A robot decides several times a second; a nurse reads the afternoon as a few episodes ("calm,
recording, 12 min"; "distressed, calling, 40 s"). Episodes are kept for good (robot.history),
so the log reads the same after a month; an episode opens onto its per-frame decisions for as
long as they are kept (``settings.RAW_RETENTION_HOURS``), thinned to the ones that tell.
"""

import datetime

from django.conf import settings
from django.utils import timezone

from robot.knowledge.rule_bases import rule_texts
from robot.models import Decision, Episode

ROWS = 30
# An episode's decisions shown at most: each slice's most telling frame and every change.
MOST_DECISIONS = 60
MOST_DECISIONS_READ = 3_000


def episode_log(patient, rows: int = ROWS):
    """The patient's latest episodes, newest first (one indexed range)."""
    return list(
        Episode.objects.filter(patient=patient)
        .select_related("first_decision")
        .order_by("-started_at")[:rows]
    )


def driving_rules(episode: Episode) -> list[tuple[int, str, int]]:
    """The rules that fired for calling in the episode, most often first: (number, text,
    frames)."""
    if not episode.reasons:
        return []
    version = episode.first_decision.rule_base_id if episode.first_decision else None
    texts = rule_texts(version)
    ranked = sorted(episode.reasons.items(), key=lambda item: -item[1])
    return [
        (int(rule), texts[int(rule) - 1] if 0 < int(rule) <= len(texts) else "", frames)
        for rule, frames in ranked[:3]
    ]


def retained_from() -> datetime.datetime:
    return timezone.now() - datetime.timedelta(hours=settings.RAW_RETENTION_HOURS)


def episode_decisions(episode: Episode) -> list[Decision]:
    """The episode's decisions that are still kept, thinned to at most ``MOST_DECISIONS``: each
    slice's frame of lowest valence and every change (a call, a recording, a smile).

    The thinning reads only each frame's time, changes and valence; the few decisions shown
    are then read whole (an hour's episode is 18,000 frames, each with its full trace)."""
    frames = list(
        Decision.objects.filter(
            visit_id=episode.visit_id, ts__gte=episode.started_at, ts__lte=episode.ended_at
        )
        .order_by("ts")
        .values_list("pk", "changes", "perception__valence")[:MOST_DECISIONS_READ]
    )
    if len(frames) <= MOST_DECISIONS:
        chosen = [pk for pk, _, _ in frames]
    else:
        size = -(-len(frames) // (MOST_DECISIONS // 2))
        chosen = []
        for at in range(0, len(frames), size):
            chunk = frames[at : at + size]
            kept = {pk for pk, changes, _ in chunk if changes}
            kept.add(min(chunk, key=lambda frame: frame[2] or 0.0)[0])
            chosen += kept
    return list(
        Decision.objects.filter(pk__in=chosen).select_related("observation").order_by("ts", "pk")
    )
