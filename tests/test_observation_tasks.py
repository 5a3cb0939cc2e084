"""Observations become decisions through the Celery task, in-process or on a real worker."""

import asyncio

import pytest
from channels.db import database_sync_to_async
from django.db import connection

from robot import events, task_queue
from robot.models import Decision, Observation
from robot.tasks import process_observation
from tests.cognition import observe
from tests.sockets import browser_socket
from tests.workers import real_worker


@pytest.mark.django_db
def test_the_task_run_twice_for_one_observation_leaves_one_decision(visit):
    observation = observe(visit, 0, face="distressed")
    first = process_observation.apply(args=[observation.pk]).get()
    second = process_observation.apply(args=[observation.pk]).get()
    assert first == second
    assert Decision.objects.filter(observation=observation).count() == 1


@pytest.mark.django_db
def test_the_task_shrugs_at_an_observation_that_no_longer_exists(db):
    assert process_observation.apply(args=[999]).get() is None


@pytest.mark.django_db
def test_the_decision_is_announced_inside_its_transaction(visit):
    seen = []

    def receiver(sender, decision, **kwargs):
        seen.append((decision.pk, connection.in_atomic_block))

    events.decision_made.connect(receiver)
    try:
        decision = process_observation.apply(args=[observe(visit, 0).pk]).get()
    finally:
        events.decision_made.disconnect(receiver)
    assert seen == [(decision, True)]


@pytest.mark.django_db(transaction=True)
async def test_in_process_a_stored_observation_reaches_the_ward_socket(settings, visit, nurse):
    settings.TASKS_IN_PROCESS = True
    task_queue.bind_server_loop(asyncio.get_running_loop())
    socket = await browser_socket(f"/ws/wards/{visit.patient.ward_id}/", nurse)
    assert (await socket.connect())[0]

    @database_sync_to_async
    def store_and_enqueue():
        observation = observe(visit, 0, face="distressed")
        task_queue.enqueue(process_observation, observation.pk)
        return observation

    observation = await store_and_enqueue()
    message = await socket.receive_json_from(timeout=5)
    assert message["kind"] == "decision"
    assert message["data"]["patient"] == visit.patient_id
    assert message["data"]["valence"] == pytest.approx(-0.9)
    count = database_sync_to_async(Decision.objects.filter(observation=observation).count)
    assert await count() == 1
    await socket.disconnect()
    task_queue.bind_server_loop(None)


@pytest.mark.services
@pytest.mark.django_db(transaction=True)
def test_a_real_celery_worker_on_redis_turns_observations_into_decisions(redis_url, visit):
    with real_worker(redis_url, ["perception"]) as app:
        task = app.tasks["robot.perception.process_observation"]
        decision_ids = []
        for t in range(15):
            # As a robot streams: each frame stored and sent to the worker in its turn.
            observation = observe(visit, t / 5, face="distressed")
            decision_ids.append(task.apply_async(args=[observation.pk]).get(timeout=30))
    assert len(set(decision_ids)) == 15
    assert Observation.objects.filter(status=Observation.Status.DECIDED).count() == 15
    assert Decision.objects.filter(call_raised=True).count() == 1


@pytest.mark.services
@pytest.mark.django_db(transaction=True)
def test_a_backlog_on_a_real_worker_is_read_from_its_newest_frames_and_every_task_ends(
    redis_url, visit
):
    backlog = [observe(visit, t / 5, face="distressed") for t in range(15)]
    with real_worker(redis_url, ["perception"]) as app:
        task = app.tasks["robot.perception.process_observation"]
        results = [task.apply_async(args=[o.pk]) for o in backlog]
        decision_ids = [result.get(timeout=30) for result in results]
    statuses = [Observation.objects.get(pk=o.pk).status for o in backlog]
    # Three seconds behind: the oldest were shed, the newest second decided, each once.
    assert statuses == ["shed"] * 10 + ["decided"] * 5
    assert decision_ids[:10] == [None] * 10 and len(set(decision_ids[10:])) == 5
