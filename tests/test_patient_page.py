"""The patient page starts with what matters: the state now and the timeline, then the
episodes (spans of one state and one behaviour), the profile folded."""

import pytest
from django.db import connection
from django.test.utils import CaptureQueriesContext
from django.urls import reverse
from django.utils import timezone

from dashboard.episode_log import episode_log
from robot.models import Decision
from tests.cognition import stream
from tests.pages import spread_over_the_last_minutes

pytestmark = pytest.mark.django_db


def test_thirty_decisions_that_read_the_same_are_one_episode_with_its_count_and_span(visit):
    decisions = stream(visit, 0, 6, face="calm")
    rows = episode_log(visit.patient)
    # The robot starts recording after its first frames; from then on, one episode.
    assert sum(row.frames for row in rows) == 30 and len(rows) <= 3
    newest = rows[0]
    assert newest.frames >= 20
    assert (newest.ended_at, newest.mood) == (decisions[-1].ts, "calm")


def test_a_change_or_a_call_starts_a_new_episode(visit):
    stream(visit, 0, 4, face="calm")
    stream(visit, 4, 10, face="distressed")
    rows = episode_log(visit.patient)
    assert sum(row.frames for row in rows) == 50 and len(rows) <= 8
    assert sum(row.calls for row in rows) == 1
    assert {row.mood for row in rows} == {"calm", "distressed"}
    assert [row.started_at for row in rows] == sorted((r.started_at for r in rows), reverse=True)
    # Neighbouring episodes never read the same, or they would be one.
    keys = [(tuple(r.actions), r.expression, r.mood) for r in rows]
    assert all(a != b for a, b in zip(keys, keys[1:], strict=False))


def test_the_log_reads_a_bounded_number_of_rows(visit):
    stream(visit, 0, 2, face="calm")
    with CaptureQueriesContext(connection) as queries:
        episode_log(visit.patient)
    assert all("LIMIT" in q["sql"].upper() for q in queries.captured_queries)


def test_an_episode_opens_onto_what_drove_it_and_its_decisions(client, nurse, visit):
    stream(visit, 0, 4, face="calm")
    stream(visit, 4, 10, face="distressed")
    calling = next(row for row in episode_log(visit.patient) if row.calls)
    client.force_login(nurse)
    html = client.get(reverse("dashboard-episode", args=[visit.patient.pk, calling.pk])).content
    html = html.decode()
    assert "What drove it" in html and "Rule 1, in" in html
    assert "called the nurses" in html
    assert (
        html.count("<li><details>")
        == Decision.objects.filter(ts__gte=calling.started_at, ts__lte=calling.ended_at).count()
    )


def test_the_page_puts_the_state_and_timeline_first_and_folds_the_profile(client, nurse, visit):
    spread_over_the_last_minutes(stream(visit, 0, 6, face="distressed"), timezone.now())
    client.force_login(nurse)
    html = client.get(visit.patient.get_absolute_url()).content.decode()
    order = [
        html.index(mark) for mark in ('id="now"', 'id="timeline"', 'id="episodes"', 'id="profile"')
    ]
    assert order == sorted(order)
    assert '<details class="profile" id="profile">' in html
    now = html[html.index('id="now"') : html.index('id="timeline"')]
    assert "distressed" in now and "Call unanswered since" in now
    assert html.count('<li class="mood-') < 10
