"""Hand a Celery task its work once the records it reads are committed.

With Redis the task goes to the workers. In-process (the embedded default) it runs on
the thread of its queue, in order like a worker with concurrency 1, awaited by the
server's event loop: not on the loop, which would freeze every socket, and not on the
thread that Channels shares with all consumers' database calls, which would stall them.
Only this module knows the mode; the task code is the same under a real worker.
"""

import asyncio
import logging
import os
import queue
import threading
from concurrent.futures import Executor, Future

from channels.db import DatabaseSyncToAsync
from django.conf import settings
from django.db import transaction

logger = logging.getLogger(__name__)


class TaskThread(Executor):
    """One thread that runs what is submitted to it, in order, like a worker with concurrency 1.

    A daemon, unlike ThreadPoolExecutor's threads: a task that finishes while the server shuts
    down waits for the server's event loop to announce its decision, and that loop has stopped,
    so a thread the interpreter joins at exit would hold the server open for ever (Ctrl-C on
    ``make demo``). What the task committed stays committed; an observation it had not decided
    yet is still waiting, and the next server's sweep reads it (robot.recovery).
    """

    def __init__(self, name: str = "rna-task"):
        self._name = name
        self._calls: queue.SimpleQueue = queue.SimpleQueue()
        self._thread: threading.Thread | None = None
        self._starting = threading.Lock()

    def submit(self, fn, /, *args, **kwargs) -> Future:
        future = Future()
        self._calls.put((future, fn, args, kwargs))
        with self._starting:
            if self._thread is None:
                self._thread = threading.Thread(target=self._run, name=self._name, daemon=True)
                self._thread.start()
        return future

    def _run(self) -> None:
        while True:
            future, fn, args, kwargs = self._calls.get()
            if not future.set_running_or_notify_cancel():
                continue
            try:
                future.set_result(fn(*args, **kwargs))
            except BaseException as error:  # handed to whoever awaits the future
                future.set_exception(error)


# One thread for each queue, as workers take them: a long replay on ``default`` never holds up
# the robots' frames on ``perception``.
_task_threads: dict[str, TaskThread] = {}
_server_loop: asyncio.AbstractEventLoop | None = None
# The loop keeps only weak references to its tasks; these keep running tasks alive.
_running: set[asyncio.Task] = set()


def _new_task_thread_after_fork() -> None:
    # A forked server process inherits the executors but not their threads.
    _task_threads.clear()


def task_thread(task) -> TaskThread:
    """The in-process thread of the task's queue."""
    queue = task.app.amqp.router.route({}, task.name)["queue"].name
    if queue not in _task_threads:
        _task_threads[queue] = TaskThread(f"rna-task-{queue}")
    return _task_threads[queue]


os.register_at_fork(after_in_child=_new_task_thread_after_fork)


def bind_server_loop(loop: asyncio.AbstractEventLoop | None) -> None:
    """Name the event loop that in-process tasks report back to (the ASGI server's)."""
    global _server_loop
    if loop is not None and loop is not _server_loop and settings.TASKS_IN_PROCESS:
        _start_beat(loop)
    _server_loop = loop


def _start_beat(loop: asyncio.AbstractEventLoop) -> None:
    """In process there is no celery beat: run its schedule's tasks on this loop's timers."""
    from celery import current_app

    current_app.loader.import_default_modules()
    for entry in current_app.conf.beat_schedule.values():
        task = current_app.tasks[entry["task"]]
        loop.call_soon(_every, loop, float(entry["schedule"]), task)


def _every(loop: asyncio.AbstractEventLoop, seconds: float, task) -> None:
    _start_on_loop(loop, task, ())
    loop.call_later(seconds, _every, loop, seconds, task)


class ServerLoopMiddleware:
    """ASGI wrapper that remembers the server's event loop for in-process tasks."""

    def __init__(self, app):
        self.app = app

    async def __call__(self, scope, receive, send):
        bind_server_loop(asyncio.get_running_loop())
        return await self.app(scope, receive, send)


def enqueue(task, *args) -> None:
    """Run ``task(*args)`` after the current transaction commits (at once outside one)."""
    transaction.on_commit(lambda: _send(task, args))


def _send(task, args: tuple) -> None:
    if not settings.TASKS_IN_PROCESS:
        task.apply_async(args=args)
        return
    loop = _server_loop
    if loop is None or loop.is_closed() or not loop.is_running():
        # No server here (a management command, a shell): run it now, in this thread.
        _run_in_process(task, args)
    else:
        # enqueue runs in sync code (Django refuses on_commit on the loop), so hop to it.
        loop.call_soon_threadsafe(_start_on_loop, loop, task, args)


def _start_on_loop(loop: asyncio.AbstractEventLoop, task, args: tuple) -> None:
    running = loop.create_task(_await_in_process(task, args))
    _running.add(running)
    running.add_done_callback(_running.discard)


async def _await_in_process(task, args: tuple) -> None:
    run = DatabaseSyncToAsync(_run_in_process, thread_sensitive=False, executor=task_thread(task))
    await run(task, args)


def _run_in_process(task, args: tuple):
    result = task.apply(args=args)
    if result.failed():
        logger.error(
            "task %s%r failed in process: %r",
            task.name,
            args,
            result.result,
            extra={"task": task.name},
        )
    return result
