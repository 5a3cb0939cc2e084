"""Tasks start only after their records are committed, and in-process they leave the server free."""

import asyncio
import os
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest
from celery import shared_task
from channels.db import database_sync_to_async
from django.db import transaction

from robot import task_queue

pytestmark = pytest.mark.django_db(transaction=True)

ran: list[tuple[str, str]] = []


@shared_task(name="tests.remember")
def remember(label: str, seconds: float = 0.0) -> None:
    time.sleep(seconds)
    ran.append((label, threading.current_thread().name))


@pytest.fixture(autouse=True)
def in_process(settings):
    settings.TASKS_IN_PROCESS = True
    ran.clear()
    yield
    task_queue.bind_server_loop(None)


def test_without_a_server_a_task_runs_at_once_after_commit():
    with transaction.atomic():
        task_queue.enqueue(remember, "admitted")
        assert ran == []
    assert [label for label, _ in ran] == ["admitted"]


def test_a_rolled_back_transaction_starts_no_task():
    with pytest.raises(RuntimeError), transaction.atomic():
        task_queue.enqueue(remember, "never")
        raise RuntimeError("the observation could not be stored")
    assert ran == []


async def _loop_lag_while(condition, period=0.01) -> float:
    """Largest delay, in seconds, of a 10 ms heartbeat on this loop while condition() holds."""
    worst = 0.0
    deadline = time.monotonic() + 10
    while condition() and time.monotonic() < deadline:
        started = time.monotonic()
        await asyncio.sleep(period)
        worst = max(worst, time.monotonic() - started - period)
    return worst


async def test_in_process_tasks_run_in_order_on_their_own_thread_without_blocking_the_loop():
    task_queue.bind_server_loop(asyncio.get_running_loop())

    @database_sync_to_async
    def store_two_observations():
        with transaction.atomic():
            task_queue.enqueue(remember, "first", 0.3)
            task_queue.enqueue(remember, "second", 0.3)

    await store_two_observations()
    lag = await _loop_lag_while(lambda: len(ran) < 2)
    assert [label for label, _ in ran] == ["first", "second"]
    assert all(thread.startswith("rna-task") for _, thread in ran)
    # The tasks slept 0.6 s in all; the loop kept its 10 ms heartbeat meanwhile.
    assert lag < 0.1


def test_a_failing_task_is_logged_and_does_not_break_the_caller(caplog):
    @shared_task(name="tests.explode")
    def explode():
        raise ValueError("corrupt frame")

    task_queue.enqueue(explode)
    assert "task tests.explode() failed in process" in caplog.text
    assert "corrupt frame" in caplog.text


def test_with_workers_the_task_goes_to_the_broker(settings, monkeypatch):
    settings.TASKS_IN_PROCESS = False
    sent = []
    monkeypatch.setattr(remember, "apply_async", lambda args: sent.append(args))
    with transaction.atomic():
        task_queue.enqueue(remember, "to-a-worker")
        assert sent == []
    assert sent == [("to-a-worker",)]
    assert ran == []


def test_a_server_stopping_while_a_task_waits_for_its_loop_exits_at_once():
    # A task that finishes as the server stops waits for the stopped loop to announce its
    # decision; the task thread must not hold the process open (Ctrl-C on make demo).
    script = (
        "import threading, sys; from robot import task_queue; "
        "task_queue.TaskThread().submit(threading.Event().wait); "
        "print('stopping'); sys.exit(0)"
    )
    started = time.monotonic()
    done = subprocess.run(
        [sys.executable, "-c", script],
        cwd=Path(__file__).resolve().parent.parent,
        env={**os.environ, "DJANGO_SETTINGS_MODULE": "rna_site.settings"},
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert (done.returncode, done.stdout.strip()) == (0, "stopping"), done.stderr
    assert time.monotonic() - started < 30
