"""The patient page starts with what matters: the state now and the timeline, then the
decisions (those that read the same merged into one row), the profile folded."""

import pytest
from django.db import connection
from django.test.utils import CaptureQueriesContext
from django.utils import timezone

from dashboard.decision_log import decision_log
from tests.cognition import stream
from tests.pages import spread_over_the_last_minutes

pytestmark = pytest.mark.django_db


def test_thirty_decisions_that_read_the_same_are_one_row_with_their_count_and_span(visit):
    stream(visit, 0, 6, face="calm")
    rows = decision_log(visit.patient)
    # The robot starts recording after its first frames; from then on, one row.
    assert sum(row.count for row in rows) == 30 and len(rows) <= 3
    newest = rows[0]
    assert newest.count >= 20
    assert newest.span == f"{newest.first_at:%H:%M:%S}–09:00:05"
    assert newest.mood == "calm" and newest.explanation


def test_a_change_or_a_call_starts_a_new_row(visit):
    stream(visit, 0, 4, face="calm")
    stream(visit, 4, 10, face="distressed")
    rows = decision_log(visit.patient)
    assert sum(row.count for row in rows) == 50 and len(rows) <= 8
    called = [row for row in rows if row.call_raised]
    assert len(called) == 1 and called[0].count == 1
    assert {row.mood for row in rows} == {"calm", "distressed"}
    assert [row.last_at for row in rows] == sorted((row.last_at for row in rows), reverse=True)
    # Neighbouring rows never read the same, or they would be one.
    keys = [(tuple(r.actions), r.expression, r.mood, r.call_raised) for r in rows]
    assert all(a != b for a, b in zip(keys, keys[1:], strict=False))


def test_the_log_reads_a_bounded_number_of_decisions(visit):
    stream(visit, 0, 2, face="calm")
    with CaptureQueriesContext(connection) as queries:
        decision_log(visit.patient)
    assert all("LIMIT" in q["sql"].upper() for q in queries.captured_queries)


def test_the_page_puts_the_state_and_timeline_first_and_folds_the_profile(client, nurse, visit):
    spread_over_the_last_minutes(stream(visit, 0, 6, face="distressed"), timezone.now())
    client.force_login(nurse)
    html = client.get(visit.patient.get_absolute_url()).content.decode()
    order = [
        html.index(mark) for mark in ('id="now"', 'id="timeline"', 'id="decisions"', 'id="profile"')
    ]
    assert order == sorted(order)
    assert '<details class="profile" id="profile">' in html
    now = html[html.index('id="now"') : html.index('id="timeline"')]
    assert "distressed" in now and "Call unanswered since" in now
    assert html.count("<li><details>") < 10
