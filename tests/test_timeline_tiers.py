"""The timeline over any window, from a minute to a month: per-frame points for what history
has not rolled up yet, per-minute or per-hour sums before it, never more than a bounded number,
and no dip and no call lost on the way."""

import datetime

import pytest

from dashboard import timeline as timelines
from robot import history
from robot.models import MinuteRollup
from tests.cognition import START, stream

pytestmark = pytest.mark.django_db

MINUTE = datetime.timedelta(minutes=1)


def test_a_window_that_spans_rolled_up_and_raw_history_draws_both_in_order(visit):
    decisions = stream(visit, 0, 60, face="calm", fps=2) + stream(
        visit, 60, 240, face="distressed", fps=2
    )
    # Minutes 0 and 1 are rolled up; the rest is still per frame.
    history.roll_up(now=START + 4 * MINUTE)
    points = timelines.timeline(visit.patient, hours=1, now=START + 4 * MINUTE)
    summed = [p for p in points if p.get("summed")]
    raw = [p for p in points if not p.get("summed")]
    assert [p["ts"] for p in summed] == [START.isoformat(), (START + MINUTE).isoformat()]
    assert sum(p["frames"] for p in summed) == 240
    assert len(raw) == len(decisions) - 240
    assert raw[0]["ts"] == (START + 2 * MINUTE).isoformat()
    assert [p["ts"] for p in points] == sorted(p["ts"] for p in points)
    # The distress that began in minute 1 is in its sum: its lowest valence, and its call.
    assert summed[1]["valence_min"] < -0.5
    assert summed[1]["call_raised"]


def test_a_month_is_drawn_an_hour_a_point_and_keeps_its_deepest_dip(visit):
    month = 30 * 24 * 60
    rows = [
        MinuteRollup(
            patient=visit.patient,
            minute=START + i * MINUTE,
            frames=300,
            moods={"calm": 300},
            valence_mean=0.05,
            valence_min=-0.1,
            valence_max=0.2,
            call_mean=0.1,
            call_max=0.15,
        )
        for i in range(month)
    ]
    dip = rows[10_000]
    dip.valence_min, dip.call_max, dip.calls = -0.95, 0.9, 1
    MinuteRollup.objects.bulk_create(rows, batch_size=5000)
    history._set_mark("rolled_up", START + month * MINUTE)
    points = timelines.timeline(visit.patient, hours=30 * 24, now=START + month * MINUTE)
    assert len(points) == 30 * 24 <= timelines.MAX_POINTS
    deepest = min(points, key=lambda p: p["valence_min"])
    assert deepest["valence_min"] == -0.95 and deepest["call_raised"]
    assert deepest["appraisal"]["call"] == 0.9
    assert sum(p["call_raised"] for p in points) == 1


def test_many_frames_are_thinned_but_every_change_and_each_slices_lowest_valence_stays(
    visit, monkeypatch
):
    monkeypatch.setattr(timelines, "MAX_POINTS", 30)
    decisions = stream(visit, 0, 20, face="calm", fps=5) + stream(
        visit, 20, 40, face="distressed", fps=5
    )
    points = timelines.timeline(visit.patient, hours=1, now=START + MINUTE)
    assert len(points) < len(decisions) / 2
    kept = {p["decision"] for p in points}
    changed = [d for d in decisions if d.changes]
    assert {d.pk for d in changed} <= kept
    assert min(p["valence"] for p in points) == min(d.perception["valence"] for d in decisions)
