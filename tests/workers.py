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


@contextmanager
def worker_process(
    redis_url: str, queues: list[str], log_path, name: str, redelivery_s: float = 2.0, **env
):
    """A real Celery worker in a process of its own (solo pool) on the tests' database.

    Yields the process; leaving the block ends it if it still runs.
    """
    import os
    import signal
    import subprocess
    import sys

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
    args = ["-Q", ",".join(queues), "-P", "solo", "-n", f"{name}@%h", "-l", "INFO"]
    with open(log_path, "ab") as log:
        process = subprocess.Popen(
            [sys.executable, "-c", _WORKER_MAIN, str(redelivery_s), *args],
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
