"""A seeded history holds what a ward's month would: every alert and episode kept, every
minute rolled up, per-frame records only within the retention window, pages over both tiers."""

import datetime

import pytest
from django.contrib.auth import get_user_model
from django.db.models import Q, Sum
from django.urls import reverse
from django.utils import timezone

from dashboard.models import Alert, ReplayRun
from dashboard.tooling import history_seed
from dashboard.workbench import replay
from robot import history
from robot.models import (
    Decision,
    Episode,
    HistoryMark,
    MinuteRollup,
    Observation,
    RuleBaseVersion,
    Visit,
)

OPTIONS = history_seed.SeedOptions(robots=1, days=3, fps=2.0, hours_per_day=0.1, visit_minutes=3)
FRAMES_A_DAY = 6 * 60 * 2


@pytest.fixture
def seeded(db, settings, baseline):
    settings.RAW_RETENTION_HOURS = 1
    now = timezone.now()
    return history_seed.seed(OPTIONS, now=now), now


def _minutes(start, end) -> set:
    minute, last = start.replace(second=0, microsecond=0), end.replace(second=0, microsecond=0)
    found = set()
    while minute <= last:
        found.add(minute)
        minute += datetime.timedelta(minutes=1)
    return found


def test_it_keeps_every_call_as_an_alert_and_every_frame_in_an_episode(seeded):
    calls = Decision.objects.filter(call_raised=True).count()
    assert calls > 0
    assert Alert.objects.aggregate(n=Sum("calls"))["n"] == calls
    assert Episode.objects.aggregate(n=Sum("frames"))["n"] == OPTIONS.days * FRAMES_A_DAY
    assert Episode.objects.aggregate(n=Sum("calls"))["n"] == calls


def test_it_rolls_up_each_settled_minute_of_streaming(seeded):
    rolled = HistoryMark.objects.get(name="rolled_up").at
    streamed = set()
    for visit in Visit.objects.all():
        streamed |= _minutes(visit.started_at, visit.ended_at)
    rollups = set(MinuteRollup.objects.values_list("minute", flat=True))
    assert rollups == {minute for minute in streamed if minute < rolled}
    assert MinuteRollup.objects.aggregate(n=Sum("frames"))["n"] == (
        Episode.objects.aggregate(n=Sum("frames"))["n"]
        - Decision.objects.filter(ts__gte=rolled).count()
    )


def to_twelve_digits(value):
    if isinstance(value, float):
        return float(f"{value:.12g}")
    if isinstance(value, dict):
        return {key: to_twelve_digits(item) for key, item in value.items()}
    if isinstance(value, list | tuple):
        return [to_twelve_digits(item) for item in value]
    return value


def test_its_rollups_are_the_ones_the_history_makes_from_the_frames(seeded):
    report, now = seeded
    rolled = HistoryMark.objects.get(name="rolled_up").at
    start = report.raw_from.replace(second=0, microsecond=0) + datetime.timedelta(minutes=1)
    fields = ["minute", "frames", "moods", "valence_mean", "readings", "call_max", "calls"]
    seeded_rows = list(MinuteRollup.objects.filter(minute__gte=start).values_list(*fields))
    history.roll_up_minutes(start, rolled)
    # The same to twelve digits: PostgreSQL's jsonb gives a frame's emotions back in another key
    # order, so their sums may round differently in the last bit.
    rolled_rows = list(MinuteRollup.objects.filter(minute__gte=start).values_list(*fields))
    assert to_twelve_digits(rolled_rows) == to_twelve_digits(seeded_rows)
    assert history.keep_history(now) == {"minutes_rolled_up": 0, "raw_removed": 0}


def test_it_keeps_per_frame_records_only_within_the_retention_window(seeded):
    report, _ = seeded
    behaviour_changed = Q(decision__call_raised=True) | ~Q(decision__changes={})
    older = Observation.objects.filter(ts__lt=report.raw_from)
    assert older.exists()
    assert older.count() == older.filter(behaviour_changed).count()
    assert Observation.objects.filter(ts__gte=report.raw_from).count() == FRAMES_A_DAY


def test_the_timeline_draws_both_tiers_and_replay_gives_back_the_decisions(seeded, client):
    report, now = seeded
    client.force_login(get_user_model().objects.get(username=history_seed.NURSE_NAME))
    url = reverse("dashboard-timeline", args=[report.patients[0]])
    points = client.get(url, {"hours": 72}).json()["points"]
    summed = [p for p in points if p.get("summed")]
    assert summed and len(summed) < len(points)
    oldest = datetime.datetime.fromisoformat(summed[0]["ts"])
    assert oldest < now - datetime.timedelta(days=OPTIONS.days - 1)

    visit = Visit.objects.order_by("-started_at").first()
    job = ReplayRun.objects.create(
        fcl=RuleBaseVersion.objects.get(is_active=True).fcl,
        patient=visit.patient,
        start=visit.started_at,
        end=visit.ended_at,
    )
    assert replay.run(job.pk) == ReplayRun.Status.DONE
    job.refresh_from_db()
    assert job.result["observations"] > 0
    assert job.result["changed"] == 0


def test_it_will_not_seed_a_ward_twice(seeded):
    with pytest.raises(history_seed.SeedError, match="already holds a seeded history"):
        history_seed.seed(OPTIONS)


def test_the_decisions_export_lists_each_kept_decision_once_in_time_order(seeded, client):
    client.force_login(get_user_model().objects.get(username=history_seed.NURSE_NAME))
    response = client.get(reverse("dashboard-decisions-csv"))
    lines = b"".join(response.streaming_content).decode().splitlines()[1:]
    exported = [int(line.split(",", 1)[0]) for line in lines]
    assert exported == list(Decision.objects.order_by("ts", "pk").values_list("pk", flat=True))
