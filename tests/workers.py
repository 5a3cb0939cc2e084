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
