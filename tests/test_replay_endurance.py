"""Replay over long history while robots stream: it finishes, the live robot keeps being decided,
a run whose worker died says so, and a period beyond the retention window is named."""

import datetime
import threading

import pytest
from django.db import connection
from django.utils import timezone

from dashboard.models import ReplayRun
from dashboard.workbench import replay
from robot import pipeline
from robot.knowledge.rule_bases import BASELINE_FILE
from robot.models import Decision, Observation
from tests.cognition import START, observe, stream

# The live robot and the replay each commit on their own connection, as a server's would.
pytestmark = [pytest.mark.django_db(transaction=True), pytest.mark.embedded]

WINDOW = (START - datetime.timedelta(minutes=1), START + datetime.timedelta(hours=1))


def a_replay_of(visit, expert) -> ReplayRun:
    return ReplayRun.objects.create(
        fcl=BASELINE_FILE.read_text(),
        patient=visit.patient,
        start=WINDOW[0],
        end=WINDOW[1],
        created_by=expert,
    )


class LiveRobot(threading.Thread):
    """A robot streaming at 5 frames a second on the same visit's patient, decided as it comes."""

    def __init__(self, visit, from_s: float):
        super().__init__(daemon=True)
        self.visit, self.seconds = visit, from_s
        self.stop = threading.Event()
        self.decided, self.errors = 0, []

    def run(self):
        try:
            while not self.stop.is_set():
                observation = observe(self.visit, self.seconds, face="distressed", sound=45.0)
                decision, waiting = pipeline.run(observation.pk)
                self.decided += decision is not None and not waiting
                self.seconds += 0.2
                self.stop.wait(0.05)
        except Exception as error:  # the assertion below shows it
            self.errors.append(repr(error))
        finally:
            connection.close()


def test_a_replay_finishes_while_the_robot_streams_and_the_robot_is_still_decided(
    visit, expert, monkeypatch
):
    history = stream(visit, 0, 60, face="calm")  # a minute of the visit, decided live
    job = a_replay_of(visit, expert)
    # Small chunks and a progress write for every hundred rows: many short turns at the
    # database while the robot's frames are stored and decided between them.
    monkeypatch.setattr(replay, "CHUNK", 50)
    monkeypatch.setattr(replay, "PROGRESS_WRITE_S", 0.0)
    live = LiveRobot(visit, from_s=60)
    live.start()
    try:
        while live.decided < 5 and live.is_alive():
            live.stop.wait(0.05)
        status = replay.run(job.pk)
        decided_during_replay = live.decided
    finally:
        live.stop.set()
        live.join(timeout=30)

    assert live.errors == []
    job.refresh_from_db()
    assert (status, job.status, job.error) == ("done", "done", "")
    # Every frame decided before the replay began was replayed, and the live frames too.
    assert job.result["observations"] >= len(history)
    assert job.done == job.total >= len(history)
    assert decided_during_replay >= 5
    live_frames = Observation.objects.filter(
        visit=visit, ts__gte=START + datetime.timedelta(seconds=60)
    )
    assert set(live_frames.values_list("status", flat=True)) == {"decided"}
    assert Decision.objects.filter(visit=visit).count() == len(history) + live.decided


def test_a_replay_whose_worker_stopped_is_failed_with_the_reason_and_a_live_one_is_not(
    visit, expert
):
    now = timezone.now()
    stalled = a_replay_of(visit, expert)
    going = a_replay_of(visit, expert)
    ReplayRun.objects.filter(pk=stalled.pk).update(
        status="running", heartbeat_at=now - datetime.timedelta(minutes=4)
    )
    ReplayRun.objects.filter(pk=going.pk).update(
        status="running", heartbeat_at=now - datetime.timedelta(seconds=30)
    )

    assert replay.fail_abandoned(now) == 1
    stalled.refresh_from_db()
    going.refresh_from_db()
    assert stalled.status == "failed"
    assert "stopped before it finished" in stalled.error
    assert going.status == "running"
    # Running it again does not fail it a second time.
    assert replay.fail_abandoned(now) == 0


def test_a_replay_says_which_part_of_the_period_is_beyond_the_retention_window(settings):
    settings.RAW_RETENTION_HOURS = 72
    now = datetime.datetime(2026, 12, 10, 12, 0, tzinfo=datetime.UTC)
    kept_from = now - datetime.timedelta(hours=72)
    assert replay.beyond_retention(now - datetime.timedelta(hours=24), now) is None
    beyond = replay.beyond_retention(now - datetime.timedelta(days=10), now)
    assert beyond == {
        "from": (now - datetime.timedelta(days=10)).isoformat(),
        "to": kept_from.isoformat(),
    }
