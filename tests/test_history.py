"""History in tiers: a month on a ward keeps every episode, minute and behaviour change, and
lets the per-frame records go after the retention window, without losing what a nurse relied on."""

import datetime

import pytest
from django.core.files.base import ContentFile

from dashboard.models import Alert
from robot import history
from robot.cognition.explain import explain
from robot.models import (
    Decision,
    Episode,
    HistoryHold,
    HistoryMark,
    MinuteRollup,
    Observation,
)
from tests.cognition import START, observe, stream
from tests.robots import jpeg_of_a_face

pytestmark = [pytest.mark.django_db, pytest.mark.embedded]


@pytest.fixture(autouse=True)
def three_days_of_frames(settings):
    settings.RAW_RETENTION_HOURS = 72


HOUR = datetime.timedelta(hours=1)


def a_visit_with_distress(visit):
    """A minute and a half calm, twenty seconds distressed (one call), a minute calm again."""
    return (
        stream(visit, 0, 90, face="calm", fps=2)
        + stream(visit, 90, 110, face="distressed", fps=2)
        + stream(visit, 110, 170, face="calm", fps=2)
    )


def long_after(seconds: float = 0) -> datetime.datetime:
    """A moment well past the retention window of the stream."""
    return START + datetime.timedelta(hours=100, seconds=seconds)


def test_episodes_follow_the_patients_state_and_the_robots_behaviour(visit):
    decisions = a_visit_with_distress(visit)
    episodes = list(Episode.objects.filter(visit=visit).order_by("started_at"))
    # Every frame belongs to exactly one episode, in time order, without gaps or overlaps.
    assert sum(e.frames for e in episodes) == len(decisions)
    for earlier, later in zip(episodes, episodes[1:], strict=False):
        assert earlier.ended_at < later.started_at
    distressed = [e for e in episodes if e.mood == "distressed"]
    assert distressed, [(e.mood, e.actions) for e in episodes]
    calling = [e for e in episodes if "call_nurses" in e.actions]
    assert sum(e.calls for e in episodes) == 1 == sum(d.call_raised for d in decisions)
    assert calling and calling[0].reasons.get("1")
    assert min(e.peak_valence for e in distressed) < -0.5
    assert episodes[0].mood == "calm" and episodes[0].started_at == decisions[0].ts


def test_a_minute_rolls_up_its_frames_and_rolling_up_again_changes_nothing(visit):
    decisions = a_visit_with_distress(visit)
    history.roll_up(now=long_after())
    rows = list(MinuteRollup.objects.filter(patient=visit.patient))
    assert sum(r.frames for r in rows) == len(decisions)
    assert [r.minute for r in rows] == [START + i * history.MINUTE for i in range(3)]
    second = rows[1]
    assert second.moods.get("distressed", 0) >= 30
    assert second.calls == 1
    assert second.valence_min < -0.5
    assert second.call_max >= 0.4 and second.call_mean < second.call_max
    assert set(second.readings) >= {"sound", "head", "face_negative"}
    before = [(r.minute, r.frames, r.moods, r.readings, r.call_max) for r in rows]
    HistoryMark.objects.all().delete()
    history.roll_up(now=long_after())
    after = [
        (r.minute, r.frames, r.moods, r.readings, r.call_max)
        for r in MinuteRollup.objects.filter(patient=visit.patient)
    ]
    assert after == before


def test_past_the_window_raw_records_go_and_what_a_nurse_relied_on_stays(visit):
    decisions = a_visit_with_distress(visit)
    changed = [d for d in decisions if d.changes]
    alert = Alert.objects.get()
    assert alert.decision.call_raised
    recorded = observe(visit, 200, face="calm")
    recorded.frame.save("kept.jpg", ContentFile(jpeg_of_a_face()))

    result = history.keep_history(now=long_after())

    assert result["raw_removed"] == len(decisions) - len(changed)
    # Every behaviour change, with its explanation; the alert and what it was raised from.
    assert sorted(Decision.objects.values_list("pk", flat=True)) == sorted(d.pk for d in changed)
    call = Decision.objects.get(call_raised=True)
    assert any("fired" in line for line in explain(call))
    assert Alert.objects.get().decision == call
    # Episodes and minutes stay; a frame kept in a recording keeps its observation.
    assert Episode.objects.filter(visit=visit).count() >= 3
    assert MinuteRollup.objects.filter(patient=visit.patient).count() == 3
    assert Observation.objects.filter(pk=recorded.pk).exists()


def test_nothing_within_the_window_or_in_a_running_replays_window_is_removed(visit):
    decisions = a_visit_with_distress(visit)
    HistoryHold.objects.create(
        start=START + datetime.timedelta(seconds=100),
        end=START + datetime.timedelta(seconds=120),
        expires_at=datetime.datetime.now(datetime.UTC) + HOUR,
        reason="replay",
    )
    history.keep_history(now=long_after())
    held = Observation.objects.filter(
        ts__gte=START + datetime.timedelta(seconds=100),
        ts__lte=START + datetime.timedelta(seconds=120),
    )
    assert held.count() == sum(
        1
        for d in decisions
        if START + datetime.timedelta(seconds=100)
        <= d.ts
        <= START + datetime.timedelta(seconds=120)
    )
    # Within the window (the same history, a day later): nothing goes.
    more = stream(visit, 400, 410, face="calm", fps=2)
    history.keep_history(now=START + datetime.timedelta(hours=24))
    assert all(Observation.objects.filter(pk=d.observation_id).exists() for d in more)


def test_a_purge_stopped_midway_goes_on_from_where_it_was(visit, monkeypatch):
    decisions = a_visit_with_distress(visit)
    monkeypatch.setattr(history, "PURGE_ROWS_PER_BATCH", 100)
    history.roll_up(now=long_after())
    real = history.purge_batch
    calls = []

    def dies_on_the_third_batch(limit, since):
        calls.append(since)
        if len(calls) == 3:
            raise RuntimeError("the worker was stopped")
        return real(limit, since)

    monkeypatch.setattr(history, "purge_batch", dies_on_the_third_batch)
    with pytest.raises(RuntimeError):
        history.purge(now=long_after())
    left_after_the_crash = Observation.objects.count()
    assert len(decisions) > left_after_the_crash > len(decisions) - 210
    monkeypatch.setattr(history, "purge_batch", real)
    history.purge(now=long_after())
    kept = [d for d in decisions if d.changes]
    assert Observation.objects.count() == len(kept)
    # Again: nothing more to do, nothing more removed.
    assert history.purge(now=long_after()) == 0
    assert Observation.objects.count() == len(kept)


def test_a_report_reads_the_same_before_and_after_the_raw_records_go(visit, settings):
    from dashboard.reports import Period, patient_report

    settings.TIME_ZONE = "UTC"
    a_visit_with_distress(visit)
    day = START.date()
    period = Period(day, day)
    before = patient_report(visit.patient, period)
    history.keep_history(now=long_after())
    after = patient_report(visit.patient, period)
    assert (after.mood_by_day, after.decisions, after.actions, after.smiles) == (
        before.mood_by_day,
        before.decisions,
        before.actions,
        before.smiles,
    )
    assert after.decisions > Decision.objects.count()


def test_a_timeline_over_rolled_up_and_raw_history_draws_both_in_order_with_the_call(visit):
    from dashboard.timeline import timeline

    decisions = a_visit_with_distress(visit)
    now = START + datetime.timedelta(seconds=170) + history.SETTLED_AFTER
    history.roll_up(now=now)
    rolled_until = HistoryMark.objects.get(name="rolled_up").at

    points = timeline(visit.patient, hours=1, now=now)

    summed = [p for p in points if p.get("summed")]
    raw = [p for p in points if not p.get("summed")]
    # The minutes rolled up are a point each; the frames after them, one point a frame.
    assert [p["ts"] for p in summed] == [
        (START + i * history.MINUTE).isoformat() for i in range(len(summed))
    ]
    assert summed and raw
    assert len(raw) == sum(1 for d in decisions if d.ts >= rolled_until)
    stamps = [datetime.datetime.fromisoformat(p["ts"]) for p in points]
    assert stamps == sorted(stamps) and max(stamps[: len(summed)]) < rolled_until <= stamps[-1]
    # The call made in a rolled-up minute is still marked, and its lowest valence kept.
    calling = [p for p in summed if p["call_raised"]]
    assert len(calling) == 1 and calling[0]["valence_min"] < -0.5


def test_a_frames_records_are_written_as_compact_json_on_the_embedded_default(visit):
    from django.db import connection

    if connection.vendor != "sqlite":
        pytest.skip("PostgreSQL keeps JSON as jsonb, whatever its text")
    decision = stream(visit, 0, 1, face="distressed")[-1]
    with connection.cursor() as cursor:
        cursor.execute(
            "SELECT d.reasons, d.perception, d.rule_strengths, o.emotions FROM robot_decision d"
            " JOIN robot_observation o ON o.id = d.observation_id WHERE d.id = %s",
            [decision.pk],
        )
        texts = cursor.fetchone()
    assert all(", " not in text and ": " not in text for text in texts), texts
    # Read back, they are the same values.
    assert Decision.objects.get(pk=decision.pk).reasons == decision.reasons
