"""The ward board: a tile per patient, who needs a nurse first, and every query bounded
whatever the length of the history."""

import datetime

import pytest
from django.db import connection
from django.test.utils import CaptureQueriesContext
from django.urls import reverse
from django.utils import timezone

from dashboard import board
from robot.models import Decision, Observation, Visit
from tests.cognition import stream
from tests.pages import a_nurse, a_ward_in_three_states, spread_over_the_last_minutes

pytestmark = pytest.mark.django_db


def months_of_history(patient, decisions: int, days: int = 90):
    """``decisions`` old decisions of the patient spread over the last ``days`` (copies of
    one real decision), written in bulk."""
    visit = Visit.objects.create(robot=patient.assigned_robot, patient=patient)
    model = stream(visit, 0, 0.2, face="calm")[0]
    start = timezone.now() - datetime.timedelta(days=days)
    step = datetime.timedelta(days=days) / decisions
    observations = Observation.objects.bulk_create(
        Observation(
            robot=visit.robot, visit=visit, seq=10_000 + n, ts=start + n * step, status="decided"
        )
        for n in range(decisions)
    )
    fields = [
        f.name
        for f in Decision._meta.concrete_fields
        if f.name not in ("id", "observation", "ts", "decided_at")
    ]
    Decision.objects.bulk_create(
        Decision(
            observation=observation,
            ts=observation.ts,
            **{name: getattr(model, name) for name in fields},
        )
        for observation in observations
    )


def test_the_unanswered_call_comes_first_then_distress_then_the_rest():
    ward, patients = a_ward_in_three_states()
    tiles = board.ward_board(ward)
    assert [t.patient for t in tiles] == [
        patients["alert"],
        patients["distressed"],
        patients["calm"],
    ]
    alert, distressed, calm = tiles
    assert (alert.rank, alert.alert.state, alert.mood) == (0, "active", "distressed")
    assert (distressed.rank, distressed.alert, distressed.mood) == (1, None, "distressed")
    assert (calm.rank, calm.mood) == (2, "calm")
    assert alert.last_call_at is not None and calm.last_call_at is None
    assert all(t.robot_online and t.robot.battery == 0.82 for t in tiles)
    # The sparkline: one mean a five-second slot of the last ten minutes.
    assert 1 < len(calm.spark) <= 121
    assert all(-1 <= v <= 1 for _, v in calm.spark)
    assert len(calm.polyline.split()) == len(calm.spark)


def test_an_old_reading_is_not_the_patients_state_now(patient, visit):
    decisions = stream(visit, 0, 2, face="distressed")
    spread_over_the_last_minutes(decisions, timezone.now() - datetime.timedelta(hours=2))
    (tile,) = board.ward_board(patient.ward)
    assert tile.mood == "no recent reading" and tile.rank == board.RANK_OTHERS
    assert tile.spark == []


def test_months_of_history_change_neither_the_board_nor_the_rows_it_reads(client, ward, patient):
    nurse = a_nurse(ward)
    visit = Visit.objects.create(robot=patient.assigned_robot, patient=patient)
    spread_over_the_last_minutes(stream(visit, 0, 4, face="calm"), timezone.now())
    client.force_login(nurse)
    url = reverse("dashboard-ward", args=[ward.pk])
    with CaptureQueriesContext(connection) as fresh:
        client.get(url)
    points = board.ward_board(ward)[0].spark

    months_of_history(patient, 5000)
    with CaptureQueriesContext(connection) as months:
        page = client.get(url)
    assert page.status_code == 200
    assert len(months.captured_queries) == len(fresh.captured_queries)
    assert board.ward_board(ward)[0].spark == points
    # Each read of decisions is an index range: the patient's latest, or the last ten minutes.
    reads = [q["sql"] for q in months.captured_queries if '"robot_decision"' in q["sql"]]
    assert reads
    for sql in reads:
        assert "LIMIT" in sql.upper() or '"robot_decision"."ts" >=' in sql, sql


def test_the_board_page_renders_each_tile_in_words_and_for_the_socket(client, ward):
    ward, patients = a_ward_in_three_states()
    client.force_login(a_nurse(ward))
    page = client.get(reverse("dashboard-ward", args=[ward.pk]))
    html = page.content.decode()
    assert html.index("Alma Byrne") < html.index("Dora Quinn") < html.index("Carl Ortiz")
    assert "Call unanswered since" in html and "distressed" in html and "calm" in html
    assert '<div id="alarms"' in html
    assert page.context["sparks"][str(patients["calm"].pk)]
