"""A real Celery worker, in a thread of the test process, on RNA's own task routes."""

from contextlib import contextmanager

from celery.contrib.testing.worker import start_worker

from rna_site.celery import app as rna_app
from rna_site.celery import create_app


@contextmanager
def real_worker(broker_url: str, queues: list[str]):
    app = create_app(f"rna-test-{'-'.join(queues)}")
    app.conf.update(broker_url=broker_url, result_backend=broker_url, task_always_eager=False)
    try:
        with start_worker(app, pool="solo", perform_ping_check=False, queues=queues):
            yield app
    finally:
        app.close()
        # start_worker made its app the current one; tasks defined later must bind to RNA's.
        rna_app.set_current()


# A worker as its own process (it can be killed), redelivering what a dead worker held within
# seconds rather than the broker's default hour.
_WORKER_MAIN = """
import sys
from rna_site.celery import app
app.conf.broker_transport_options = {
    "visibility_timeout": float(sys.argv[1]),
    "unacked_restore_interval": 1,
    "unacked_restore_throttle": 1,
}
app.worker_main(["worker", *sys.argv[2:]])
"""

WORKER_DATABASE_CLIENT = "rna-test-worker"


def database_url_for_workers() -> str:
    """The test database as a worker process reaches it, its connections named for the tests."""
    from django.db import connection

    db = connection.settings_dict
    password = f":{db['PASSWORD']}" if db.get("PASSWORD") else ""
    host = f"{db.get('HOST') or '127.0.0.1'}:{db.get('PORT') or 5432}"
    return (
        f"postgres://{db['USER']}{password}@{host}/{db['NAME']}"
        f"?application_name={WORKER_DATABASE_CLIENT}"
    )


def _environment(redis_url: str, env: dict) -> dict:
    import os

    from django.conf import settings

    environment = {
        **os.environ,
        "DATABASE_URL": database_url_for_workers(),
        "REDIS_URL": redis_url,
        "SECRET_KEY": settings.SECRET_KEY,
        "LOG_LEVEL": "INFO",
        **env,
    }
    environment.pop("RNA_TASKS_IN_PROCESS", None)
    return environment


@contextmanager
def _process(command: list[str], environment: dict, log_path):
    """A process in a session of its own, its output in ``log_path``; ended on leaving."""
    import os
    import signal
    import subprocess

    from django.conf import settings

    with open(log_path, "ab") as log:
        process = subprocess.Popen(
            command,
            cwd=settings.BASE_DIR,
            env=environment,
            stdout=log,
            stderr=subprocess.STDOUT,
            start_new_session=True,
        )
    try:
        yield process
    finally:
        if process.poll() is None:
            os.killpg(process.pid, signal.SIGTERM)
            try:
                process.wait(timeout=20)
            except subprocess.TimeoutExpired:
                os.killpg(process.pid, signal.SIGKILL)
                process.wait()


@contextmanager
def worker_process(
    redis_url: str, queues: list[str], log_path, name: str, redelivery_s: float = 2.0, **env
):
    """A real Celery worker in a process of its own (solo pool) on the tests' database.

    Yields the process; leaving the block ends it if it still runs.
    """
    import sys

    args = ["-Q", ",".join(queues), "-P", "solo", "-n", f"{name}@%h", "-l", "INFO"]
    command = [sys.executable, "-c", _WORKER_MAIN, str(redelivery_s), *args]
    with _process(command, _environment(redis_url, env), log_path) as process:
        yield process


@contextmanager
def beat_process(redis_url: str, log_path, schedule_path, **env):
    """celery beat in a process of its own, sending RNA's periodic tasks (the alert sweep)."""
    import sys

    command = [sys.executable, "-m", "celery", "-A", "rna_site", "beat", "-l", "INFO"]
    command += ["-s", str(schedule_path)]
    with _process(command, _environment(redis_url, env), log_path) as process:
        yield process
