"""The Celery application: workers read and decide the robots' observations, and the rest.

Queues: ``perception`` (each observation is perceived and decided there, in one step: the face,
voice and head models, then the fuzzy knowledge base and the appraisal; give it GPU hosts) and
``default`` (escalations, replays, sweeps). A task is routed by its explicit name, so a worker
started with ``-Q perception`` takes the observations alone.
"""

import os

from celery import Celery
from django.conf import settings
from kombu import Queue

from rna_site import broker_fault

os.environ.setdefault("DJANGO_SETTINGS_MODULE", "rna_site.settings")
# Workers survive a broker restart (rna_site/broker_fault.py).
broker_fault.guard()

QUEUES = ("perception", "default")
TASK_ROUTES = {"robot.perception.*": {"queue": "perception"}}


def create_app(name: str = "rna") -> Celery:
    """A Celery app configured from the Django settings (``CELERY_*``) with RNA's queues."""
    app = Celery(name, set_as_current=name == "rna")
    app.config_from_object("django.conf:settings", namespace="CELERY")
    app.conf.task_queues = [Queue(queue) for queue in QUEUES]
    app.conf.task_default_queue = "default"
    app.conf.task_routes = TASK_ROUTES
    app.conf.beat_schedule = {
        "purge-expired-recordings": {"task": "robot.purge_recordings", "schedule": 24 * 3600},
        # A few seconds of work a minute keeps the history in step (robot.history).
        "keep-history": {"task": "robot.keep_history", "schedule": 60},
        "fail-abandoned-replays": {
            "task": "dashboard.workbench.fail_abandoned_replays",
            "schedule": 60,
        },
        # Escalations and re-alerts are due times in the database, fired by this sweep: no
        # worker holds a countdown that a broker restart or a dead worker could lose.
        "sweep-alerts": {"task": "dashboard.sweep_alerts", "schedule": settings.ALERT_SWEEP_S},
        "requeue-stranded-observations": {
            "task": "robot.requeue_stranded_observations",
            "schedule": 30,
        },
    }
    app.autodiscover_tasks()
    # Packages inside an app whose tasks a worker must know too (autodiscovery looks only
    # for each app's own tasks module).
    app.autodiscover_tasks(["dashboard.workbench"])
    return app


app = create_app()
