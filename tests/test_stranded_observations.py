"""An observation whose task was lost (broker down, retries spent) is read in the end."""

import datetime

import pytest
from django.utils import timezone

from robot.models import Observation
from robot.recovery import STRANDED_AFTER_S
from robot.tasks import requeue_stranded_observations
from tests.cognition import observe

pytestmark = pytest.mark.django_db


@pytest.fixture
def in_process(settings):
    settings.TASKS_IN_PROCESS = True


def stored_ago(observation, seconds: float):
    received = timezone.now() - datetime.timedelta(seconds=seconds)
    Observation.objects.filter(pk=observation.pk).update(received_at=received)
    return observation


def status(observation) -> str:
    return Observation.objects.get(pk=observation.pk).status


def test_an_observation_left_waiting_is_read_and_decided_by_the_next_sweep(
    visit, in_process, django_capture_on_commit_callbacks
):
    # Stored while the broker was down: kept, but no task ever reached a worker.
    stranded = stored_ago(observe(visit, 0, face="distressed"), STRANDED_AFTER_S + 5)
    # Just stored: its task is on its way, and the sweep leaves it alone.
    fresh = observe(visit, 1)
    with django_capture_on_commit_callbacks(execute=True):
        assert requeue_stranded_observations.apply().get() == 1
    assert (status(stranded), status(fresh)) == ("decided", "pending")
    assert Observation.objects.get(pk=stranded.pk).decision.perception["valence"] < 0


def test_decided_and_shed_observations_are_never_sent_again(
    visit, in_process, django_capture_on_commit_callbacks
):
    decided = stored_ago(observe(visit, 0), 600)
    with django_capture_on_commit_callbacks(execute=True):
        requeue_stranded_observations.apply().get()
    shed = stored_ago(observe(visit, 1), 600)
    Observation.objects.filter(pk=shed.pk).update(status="shed")
    with django_capture_on_commit_callbacks(execute=True):
        assert requeue_stranded_observations.apply().get() == 0
    assert (status(decided), status(shed)) == ("decided", "shed")
