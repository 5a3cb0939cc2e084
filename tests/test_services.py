"""The same code on the real servers: Celery and Channels through Redis, records in PostgreSQL.

These run in CI against the machine's PostgreSQL and Redis (RNA_REQUIRE_SERVICES=1); on a
laptop without them they are skipped.
"""

import asyncio
import os

import pytest
from channels.layers import get_channel_layer
from django.db import connection

from rna_site.celery import create_app
from robot.events import notify_ward_async, ward_group, ward_message
from tests.sockets import browser_socket
from tests.workers import real_worker

pytestmark = pytest.mark.services


@pytest.fixture
def celery_on_redis(redis_url):
    """RNA's Celery app pointed at the tests' Redis database, with a real worker thread."""
    with real_worker(redis_url, ["default"]) as app:
        yield app


@pytest.mark.django_db
def test_the_records_live_in_postgresql_in_ci():
    if os.environ.get("RNA_REQUIRE_SERVICES") != "1":
        pytest.skip("only CI promises PostgreSQL (DATABASE_URL)")
    assert connection.vendor == "postgresql"


def test_a_worker_answers_a_task_sent_through_real_redis(celery_on_redis):
    result = celery_on_redis.tasks["robot.ping"].apply_async()
    answer = result.get(timeout=20)
    assert answer["worker"]
    assert answer["at"]


def test_observations_go_to_the_perception_queue_and_the_rest_to_default():
    app = create_app("rna-routes")
    route = app.amqp.router.route
    assert route({}, "robot.perception.process_observation")["queue"].name == "perception"
    assert route({}, "dashboard.sweep_alerts")["queue"].name == "default"
    assert route({}, "robot.ping")["queue"].name == "default"


async def test_a_group_message_crosses_real_redis(redis_channel_layer):
    layer = get_channel_layer()
    channel = await layer.new_channel()
    await layer.group_add(ward_group(3), channel)
    await layer.group_send(ward_group(3), ward_message("robot.online", {"robot": 1}))
    message = await asyncio.wait_for(layer.receive(channel), timeout=5)
    assert message == ward_message("robot.online", {"robot": 1})
    await layer.group_discard(ward_group(3), channel)
    await layer.flush()


@pytest.mark.django_db(transaction=True)
async def test_an_idle_ward_socket_stays_open_for_ten_seconds_on_redis(
    redis_channel_layer, ward, nurse
):
    # redis-py 8's default 5 s socket timeout would end this socket with code 1011.
    socket = await browser_socket(f"/ws/wards/{ward.pk}/", nurse)
    connected, _ = await socket.connect()
    assert connected
    assert await socket.receive_nothing(timeout=10, interval=0.5)
    await notify_ward_async(ward.pk, "robot.offline", {"robot": 1})
    assert await socket.receive_json_from(timeout=5) == {
        "kind": "robot.offline",
        "data": {"robot": 1},
    }
    await socket.disconnect()
