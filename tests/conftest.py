"""Shared personas and the real servers the integration tests talk to.

Tests marked ``services`` need PostgreSQL and Redis. On a laptop without them they skip;
with RNA_REQUIRE_SERVICES=1 (CI) a missing server fails them instead.
"""

import os
import threading
import uuid
from urllib.parse import urlsplit, urlunsplit

import pytest
import redis
from celery.signals import task_postrun
from django.conf import settings
from django.contrib.auth import get_user_model
from django.db import close_old_connections

from dashboard.models import WardMembership
from dashboard.roles import ADMIN, EXPERT, NURSE, assign_role
from rna_site.settings import redis_channel_layers
from robot.models import Patient, Robot, Ward

# Flushed around tests: never a database anything else keeps data in. Two runs side by side
# (two checkouts on one machine) give each its own, and each pytest-xdist worker takes the next
# one down (15, 14, ...), as it takes a PostgreSQL test database of its own.
_XDIST_WORKER = int(os.environ.get("PYTEST_XDIST_WORKER", "gw0").removeprefix("gw") or 0)
TEST_REDIS_DB = int(os.environ.get("RNA_TEST_REDIS_DB", "15")) - _XDIST_WORKER

PASSWORD = "correct-horse-battery-staple"


def _redis_of_this_test_process() -> None:
    """Point the broker, the channel layer and the cache, and every server or worker a test
    starts (they read REDIS_URL), at this process's own Redis database, so no two pytest-xdist
    workers share a queue: one's worker would take the other's tasks."""
    if not settings.REDIS_URL:
        return
    parts = urlsplit(settings.REDIS_URL)
    url = urlunsplit((parts.scheme, parts.netloc, f"/{TEST_REDIS_DB}", "", ""))
    if url == settings.REDIS_URL:
        return
    os.environ["REDIS_URL"] = settings.REDIS_URL = url
    settings.CHANNEL_LAYERS = redis_channel_layers(url)
    settings.CACHES = {
        **settings.CACHES,
        "default": {**settings.CACHES["default"], "LOCATION": url},
    }
    if not settings.TASKS_IN_PROCESS:
        settings.CELERY_BROKER_URL = settings.CELERY_RESULT_BACKEND = url


_redis_of_this_test_process()


@pytest.fixture(autouse=True, scope="session")
def _no_persistent_connections(django_db_setup, django_db_blocker):
    # Async tests reach the database from Channels' and the task queue's threads; kept
    # connections there would hold the PostgreSQL test database open at teardown.
    from django.db import connection, connections

    for each in connections.all():
        each.settings_dict["CONN_MAX_AGE"] = 0
    yield
    if connection.vendor == "postgresql":
        # Playwright's event loop gives the browser tests' ORM calls connections of their
        # own context, out of reach of close_all(): end them so the test database can go.
        with django_db_blocker.unblock(), connection.cursor() as cursor:
            cursor.execute(
                "SELECT pg_terminate_backend(pid) FROM pg_stat_activity"
                " WHERE datname = current_database() AND pid <> pg_backend_pid()"
            )


@task_postrun.connect(weak=False)
def _close_worker_thread_connections(**kwargs):
    # A worker thread started by a test keeps its connection otherwise (a real worker's
    # Django fix-up closes it); the test's own thread keeps its transaction.
    if threading.current_thread() is not threading.main_thread():
        close_old_connections()


def _service_missing(reason: str):
    if os.environ.get("RNA_REQUIRE_SERVICES") == "1":
        pytest.fail(f"{reason} (RNA_REQUIRE_SERVICES=1: CI needs the real servers)")
    pytest.skip(reason)


@pytest.fixture
def redis_url():
    """The tests' own Redis database on the server REDIS_URL names, flushed around each test."""
    parts = urlsplit(os.environ.get("REDIS_URL") or "redis://127.0.0.1:6379")
    url = urlunsplit((parts.scheme, parts.netloc, f"/{TEST_REDIS_DB}", "", ""))
    client = redis.Redis.from_url(url, socket_connect_timeout=1)
    try:
        client.ping()
    except redis.RedisError as error:
        _service_missing(f"Redis is not answering at {url}: {error}")
    client.flushdb()
    yield url
    client.flushdb()
    client.close()


@pytest.fixture
def redis_channel_layer(settings, redis_url):
    """The channel layer exactly as settings build it for REDIS_URL, on the tests' database."""
    settings.CHANNEL_LAYERS = redis_channel_layers(redis_url)
    return redis_url


def _user(username: str, role: str | None):
    user = get_user_model().objects.create_user(username=username, password=PASSWORD)
    if role:
        assign_role(user, role)
    return user


@pytest.fixture
def nurse(ward):
    """A nurse of ``ward``: she sees its patients and answers its alerts."""
    user = _user("nina", NURSE)
    WardMembership.objects.create(user=user, ward=ward)
    return user


@pytest.fixture
def expert(db):
    return _user("ezra", EXPERT)


@pytest.fixture
def admin(db):
    return _user("ada", ADMIN)


@pytest.fixture
def nobody(db):
    """Signed in, but given no role yet."""
    return _user("noel", None)


@pytest.fixture
def ward(db):
    return Ward.objects.create(name="Ward 3", description="Geriatrics")


@pytest.fixture
def robot(ward):
    return Robot.objects.create(name="R1", serial="D2-0001", ward=ward)


@pytest.fixture
def patient(ward, robot):
    return Patient.objects.create(
        hospital_id="MRN-1001",
        full_name="Margaret Ellis",
        date_of_birth="1941-03-14",
        ward=ward,
        room="12",
        assigned_robot=robot,
    )


@pytest.fixture
def baseline(db):
    """The research's rule base, active (as the first migration leaves it)."""
    from robot.knowledge.rule_bases import ensure_baseline
    from robot.models import RuleBaseVersion

    ensure_baseline()
    return RuleBaseVersion.objects.get(is_active=True)


@pytest.fixture
def visit(patient, robot, baseline):
    from robot.models import Visit

    return Visit.objects.create(robot=robot, patient=patient)


@pytest.fixture(autouse=True)
def _a_cache_of_its_own(settings):
    """Each test starts with an empty cache: robots' sign-in attempts are counted there, and
    a count left by an earlier test (or run) would slow this one's sign-ins."""
    settings.CACHES = {
        "default": {
            "BACKEND": "django.core.cache.backends.locmem.LocMemCache",
            "LOCATION": f"test-{uuid.uuid4().hex}",
        }
    }


@pytest.fixture(autouse=True, scope="session")
def _media_in_a_temporary_folder(tmp_path_factory):
    # Session-wide, so live servers forked by tests and worker threads share one folder.
    from django.conf import settings
    from django.test import override_settings

    media = override_settings(
        MEDIA_ROOT=tmp_path_factory.mktemp("media"),
        # The tests' observations carry fixed dates in the past: the history's purge, which
        # servers run by themselves, keeps them unless a test says otherwise.
        RAW_RETENTION_HOURS=24 * 365 * 10,
        # Pages find static files where they lie; the hashed manifest is collectstatic's.
        STORAGES={
            **settings.STORAGES,
            "staticfiles": {"BACKEND": "django.contrib.staticfiles.storage.StaticFilesStorage"},
        },
    )
    media.enable()
    yield
    media.disable()
