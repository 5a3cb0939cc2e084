"""RNA settings, read from the environment (see the README's table of settings).

The embedded default needs nothing: SQLite in the data folder, an in-process channel
layer and Celery tasks run inside the server. ``DATABASE_URL`` moves the records to
PostgreSQL; ``REDIS_URL`` moves the channel layer and the Celery broker to Redis, so
several ASGI servers and Celery workers on any number of machines share one state.
"""

import datetime
import os
import secrets
from pathlib import Path

import dj_database_url
from django.core.exceptions import ImproperlyConfigured

from rna_site.env import env_bool, env_choice, env_int, env_list, env_str, redis_url

BASE_DIR = Path(__file__).resolve().parent.parent
DATA_DIR = Path(env_str("RNA_DATA_DIR", str(BASE_DIR / "var"))).resolve()

DEBUG = env_bool("DEBUG", False)


def _secret_key() -> str:
    """SECRET_KEY from the environment, else one made once and kept in the data folder.

    Several servers behind one address must share a key, so production sets it; a single
    machine keeps a random one of its own instead of a key written in the source.
    """
    key = env_str("SECRET_KEY")
    if key:
        if len(key) < 32:
            raise ImproperlyConfigured("SECRET_KEY must be at least 32 characters long")
        return key
    key_file = DATA_DIR / "secret_key"
    if not key_file.exists():
        DATA_DIR.mkdir(parents=True, exist_ok=True)
        key_file.touch(mode=0o600)
        key_file.write_text(secrets.token_urlsafe(50))
    return key_file.read_text().strip()


SECRET_KEY = _secret_key()

ALLOWED_HOSTS = env_list("ALLOWED_HOSTS", ["127.0.0.1", "localhost"])
CSRF_TRUSTED_ORIGINS = env_list("CSRF_TRUSTED_ORIGINS", [])

# Behind TLS (daphne's SSL endpoint or a reverse proxy), cookies travel only over HTTPS.
HTTPS = env_bool("RNA_HTTPS", False)
SESSION_COOKIE_SECURE = HTTPS
CSRF_COOKIE_SECURE = HTTPS
if HTTPS:
    SECURE_PROXY_SSL_HEADER = ("HTTP_X_FORWARDED_PROTO", "https")
    # Browsers go to HTTPS on their own from the second visit (a year, the usual value).
    SECURE_SSL_REDIRECT = env_bool("RNA_SSL_REDIRECT", True)
    SECURE_HSTS_SECONDS = env_int("RNA_HSTS_SECONDS", 365 * 24 * 3600, minimum=0)
    SECURE_HSTS_INCLUDE_SUBDOMAINS = env_bool("RNA_HSTS_INCLUDE_SUBDOMAINS", True)
    # Only a header: the host joins browsers' preload list only if someone submits it.
    SECURE_HSTS_PRELOAD = env_bool("RNA_HSTS_PRELOAD", True)
# Pages are never framed by another site, nor sniffed into another content type.
X_FRAME_OPTIONS = "DENY"
SECURE_CONTENT_TYPE_NOSNIFF = True
SECURE_REFERRER_POLICY = "same-origin"
SECURE_CROSS_ORIGIN_OPENER_POLICY = "same-origin"
SESSION_COOKIE_AGE = env_int("RNA_SESSION_SECONDS", 12 * 3600, minimum=300)

INSTALLED_APPS = [
    "daphne",
    "django.contrib.admin",
    "django.contrib.auth",
    "django.contrib.contenttypes",
    "django.contrib.sessions",
    "django.contrib.messages",
    "whitenoise.runserver_nostatic",
    "django.contrib.staticfiles",
    "channels",
    "axes",
    "robot",
    "dashboard",
]

MIDDLEWARE = [
    "django.middleware.security.SecurityMiddleware",
    "whitenoise.middleware.WhiteNoiseMiddleware",
    "django.contrib.sessions.middleware.SessionMiddleware",
    "django.middleware.common.CommonMiddleware",
    "django.middleware.csrf.CsrfViewMiddleware",
    "django.contrib.auth.middleware.AuthenticationMiddleware",
    "django.contrib.messages.middleware.MessageMiddleware",
    "django.middleware.clickjacking.XFrameOptionsMiddleware",
    # Last, as django-axes asks: it turns a locked-out sign-in into the lockout page.
    "axes.middleware.AxesMiddleware",
]

# Sign-in is throttled: after AXES_FAILURE_LIMIT wrong passwords for one username from one
# address, that pair is locked out for the cool-off time (an admin can lift it sooner in
# the admin, "Access attempts"). A ward's shared computer does not lock out every nurse.
AUTHENTICATION_BACKENDS = [
    "axes.backends.AxesStandaloneBackend",
    "django.contrib.auth.backends.ModelBackend",
]
AXES_FAILURE_LIMIT = env_int("RNA_SIGN_IN_FAILURE_LIMIT", 5, minimum=1)
AXES_COOLOFF_TIME = datetime.timedelta(
    minutes=env_int("RNA_SIGN_IN_LOCKOUT_MINUTES", 15, minimum=1)
)
AXES_LOCKOUT_PARAMETERS = [["username", "ip_address"]]
AXES_RESET_ON_SUCCESS = True
AXES_LOCKOUT_TEMPLATE = "registration/locked_out.html"
AXES_VERBOSE = False

ROOT_URLCONF = "rna_site.urls"
ASGI_APPLICATION = "rna_site.asgi.application"

TEMPLATES = [
    {
        "BACKEND": "django.template.backends.django.DjangoTemplates",
        "DIRS": [BASE_DIR / "templates"],
        "APP_DIRS": True,
        "OPTIONS": {
            "context_processors": [
                "django.template.context_processors.request",
                "django.contrib.auth.context_processors.auth",
                "django.contrib.messages.context_processors.messages",
                "dashboard.context_processors.role",
                "dashboard.context_processors.time_zone",
            ],
        },
    },
]


def _databases() -> dict:
    url = env_str("DATABASE_URL")
    if not url:
        return {
            "default": {
                "ENGINE": "django.db.backends.sqlite3",
                "NAME": DATA_DIR / "rna.sqlite3",
                # Workers and the server write concurrently: take the write lock at BEGIN
                # so a read-then-write transaction waits instead of failing "database is locked".
                # In WAL mode, synchronous=NORMAL syncs the log at checkpoints, not at every
                # commit (a commit cost 10 ms, a frame's whole decision takes less): the file
                # stays whole through a crash; a power cut may lose the last commits before it.
                "OPTIONS": {
                    "transaction_mode": "IMMEDIATE",
                    "timeout": 20,
                    "init_command": "PRAGMA journal_mode=WAL; PRAGMA synchronous=NORMAL;",
                },
                # A file, not memory, so live-server tests with real WebSockets can share it;
                # one per test run, so two runs on one machine never write the same file.
                "TEST": {"NAME": DATA_DIR / f"test-{os.getpid()}.sqlite3"},
            }
        }
    try:
        config = dj_database_url.parse(
            url, conn_max_age=env_int("DATABASE_CONN_MAX_AGE", 60, minimum=0)
        )
    except ValueError as error:
        raise ImproperlyConfigured(f"DATABASE_URL cannot be read: {error}") from None
    # Named outright: Channels' live-server tests would otherwise prefix "test_" twice.
    config["TEST"] = {"NAME": f"test_{config['NAME']}"}
    return {"default": config}


DATABASES = _databases()
DEFAULT_AUTO_FIELD = "django.db.models.BigAutoField"

AUTH_PASSWORD_VALIDATORS = [
    {"NAME": "django.contrib.auth.password_validation.UserAttributeSimilarityValidator"},
    {
        "NAME": "django.contrib.auth.password_validation.MinimumLengthValidator",
        "OPTIONS": {"min_length": 10},
    },
    {"NAME": "django.contrib.auth.password_validation.CommonPasswordValidator"},
    {"NAME": "django.contrib.auth.password_validation.NumericPasswordValidator"},
]
LOGIN_URL = "login"
LOGIN_REDIRECT_URL = "dashboard-wards"
LOGOUT_REDIRECT_URL = "login"

LANGUAGE_CODE = "en-gb"
TIME_ZONE = env_str("TIME_ZONE", "UTC")
USE_I18N = True
USE_TZ = True

STATIC_URL = "static/"
STATIC_ROOT = DATA_DIR / "static"
STATICFILES_DIRS = [BASE_DIR / "static"]
STATICFILES_FINDERS = [
    "django.contrib.staticfiles.finders.FileSystemFinder",
    "django.contrib.staticfiles.finders.AppDirectoriesFinder",
    "dashboard.staticfiles.PlotlyFinder",
]
STORAGES = {
    "default": {"BACKEND": "django.core.files.storage.FileSystemStorage"},
    "staticfiles": {"BACKEND": "whitenoise.storage.CompressedManifestStaticFilesStorage"},
}
MEDIA_ROOT = DATA_DIR / "media"


# Channels and Celery: Redis when REDIS_URL is set, otherwise everything in this process.
def redis_channel_layers(url: str) -> dict:
    return {
        "default": {
            "BACKEND": "channels_redis.core.RedisChannelLayer",
            # redis-py 8 times sockets out after 5 s, the same as channels-redis's blocking
            # read, which would close every WebSocket idle for 5 s with code 1011.
            "CONFIG": {"hosts": [{"address": url, "socket_timeout": None}]},
        }
    }


REDIS_URL = redis_url("REDIS_URL")
if REDIS_URL:
    CHANNEL_LAYERS = redis_channel_layers(REDIS_URL)
else:
    CHANNEL_LAYERS = {"default": {"BACKEND": "channels.layers.InMemoryChannelLayer"}}

if REDIS_URL:
    CACHES = {
        "default": {
            "BACKEND": "django.core.cache.backends.redis.RedisCache",
            "LOCATION": REDIS_URL,
            "KEY_PREFIX": "rna",
        }
    }
else:
    CACHES = {"default": {"BACKEND": "django.core.cache.backends.locmem.LocMemCache"}}

# Robot link (robot/link/PROTOCOL.md).
ROBOT_MAX_FRAME_BYTES = env_int("RNA_MAX_FRAME_BYTES", 512 * 1024, minimum=1024)
ROBOT_MAX_MESSAGE_BYTES = env_int("RNA_MAX_MESSAGE_BYTES", 256 * 1024, minimum=1024)
ROBOT_HELLO_TIMEOUT_S = env_int("RNA_HELLO_TIMEOUT_S", 10, minimum=1)
ROBOT_SESSION_RESUME_S = env_int("RNA_SESSION_RESUME_S", 300, minimum=0)
# Decoding a frame costs with its pixels, not its bytes: a small JPEG can be 6000 × 6000.
ROBOT_MAX_FRAME_PIXELS = env_int("RNA_MAX_FRAME_PIXELS", 4_000_000, minimum=16 * 16)
# Each robot's socket, averaged with a burst allowance: five frames a second at the frame
# limit fit, a flood does not.
ROBOT_MAX_OBSERVATIONS_PER_S = env_int("RNA_MAX_OBSERVATIONS_PER_S", 15, minimum=1)
ROBOT_MAX_BYTES_PER_S = env_int("RNA_MAX_BYTES_PER_S", 4 * 1024 * 1024, minimum=64 * 1024)
ROBOT_RATE_BURST_S = env_int("RNA_RATE_BURST_S", 2, minimum=1)
# The ASGI server's own limit on a WebSocket message: above RNA's, so that an oversized message
# gets RNA's error and the socket stays; the server drops the socket past this one (1009).
ROBOT_SOCKET_MAX_BYTES = env_int("RNA_SOCKET_MAX_BYTES", 8 * 1024 * 1024, minimum=1024)
# `manage.py runserver` (daphne's) reads these; the daphne command takes them as options.
DAPHNE_WEBSOCKET_MAX_MESSAGE_SIZE = DAPHNE_WEBSOCKET_MAX_FRAME_SIZE = ROBOT_SOCKET_MAX_BYTES
if max(ROBOT_MAX_FRAME_BYTES, ROBOT_MAX_MESSAGE_BYTES) >= ROBOT_SOCKET_MAX_BYTES:
    raise ImproperlyConfigured(
        "RNA_SOCKET_MAX_BYTES must be above RNA_MAX_FRAME_BYTES and RNA_MAX_MESSAGE_BYTES"
    )
if ROBOT_MAX_BYTES_PER_S * ROBOT_RATE_BURST_S < ROBOT_MAX_FRAME_BYTES + ROBOT_MAX_MESSAGE_BYTES:
    raise ImproperlyConfigured(
        "RNA_MAX_BYTES_PER_S × RNA_RATE_BURST_S must hold a largest frame and its message"
    )
# A robot's clock is used within this far of the server's; beyond, the server's is.
ROBOT_CLOCK_AHEAD_S = env_int("RNA_CLOCK_AHEAD_S", 2, minimum=0)
ROBOT_CLOCK_BEHIND_S = env_int("RNA_CLOCK_BEHIND_S", 30, minimum=0)
# An alert nobody acknowledges within this many seconds escalates to the ward's charge nurse
# (every ward when it has none).
ALERT_ESCALATE_AFTER_S = env_int("RNA_ALERT_ESCALATE_AFTER_S", 120, minimum=10)
# A nurse's answer to an alert moves the weights of that patient ("patient") or of their
# ward ("ward"), never every ward's.
LEARNING_SCOPE = env_choice("RNA_LEARNING_SCOPE", "patient", {"patient", "ward"})
# An acknowledged alert whose patient is still calling this many seconds after the
# acknowledgement (or calls again any time later) is announced again as unanswered.
ALERT_REALERT_AFTER_S = env_int("RNA_ALERT_REALERT_AFTER_S", 120, minimum=10)
# How often the sweep (celery beat, or the server itself in process) fires the escalations and
# re-alerts that are due: each happens at most this many seconds after its time.
ALERT_SWEEP_S = env_int("RNA_ALERT_SWEEP_S", 5, minimum=1)
# Frames kept in a visit's recording (consenting patients only) are deleted after this many days.
RECORDING_RETENTION_DAYS = env_int("RNA_RECORDING_RETENTION_DAYS", 30, minimum=1)
# Per-frame records (readings, the decision's trace) are kept this long; behaviour changes,
# episodes and per-minute rollups for good (robot.history).
RAW_RETENTION_HOURS = env_int("RNA_RAW_RETENTION_HOURS", 72, minimum=1)
# FHIR exports: the code system of RNA's own codes, and the hospital's patient identifiers.
FHIR_SYSTEM = env_str("RNA_FHIR_SYSTEM", "urn:rna")
FHIR_HOSPITAL_ID_SYSTEM = env_str("RNA_FHIR_HOSPITAL_ID_SYSTEM", "urn:rna:hospital-id")
# Sound level in dB SPL of a full-scale sine on the robot's microphone.
ROBOT_MIC_CALIBRATION_DB = env_int("RNA_MIC_CALIBRATION_DB", 90, minimum=0)

# In-process tasks run on a thread of their own that the server's event loop awaits
# (robot.task_queue), never on the loop itself and never on the thread shared with consumers.
TASKS_IN_PROCESS = env_bool("RNA_TASKS_IN_PROCESS", not REDIS_URL)
if TASKS_IN_PROCESS and not REDIS_URL:
    CELERY_BROKER_URL = "memory://"
    CELERY_RESULT_BACKEND = None
else:
    if not REDIS_URL:
        raise ImproperlyConfigured("RNA_TASKS_IN_PROCESS=false needs REDIS_URL for the workers")
    CELERY_BROKER_URL = REDIS_URL
    CELERY_RESULT_BACKEND = REDIS_URL
CELERY_TASK_ALWAYS_EAGER = TASKS_IN_PROCESS
# Most frames one perception task reads together: its own and the next waiting frame of each
# other robot, their faces in one pass of the network (robot.pipeline); 1 reads each alone.
# It pays where one reader serves many robots (in process, or one GPU worker); several CPU
# worker processes are better left to read in parallel (README, Perception).
PERCEPTION_BATCH = env_int("RNA_PERCEPTION_BATCH", 8 if TASKS_IN_PROCESS else 1, minimum=1)
CELERY_TASK_SERIALIZER = "json"
CELERY_ACCEPT_CONTENT = ["json"]
CELERY_RESULT_EXPIRES = 3600
CELERY_WORKER_PREFETCH_MULTIPLIER = 1
CELERY_BROKER_CONNECTION_RETRY_ON_STARTUP = True
# A task whose worker died unacknowledged goes back to the queue after this many seconds
# (Redis's default is an hour). Longer than the longest task (a large replay), since a task
# still running past it would be handed to a second worker.
CELERY_BROKER_TRANSPORT_OPTIONS = {
    "visibility_timeout": env_int("RNA_TASK_REDELIVERY_S", 600, minimum=30),
}

LOG_LEVEL = env_choice("LOG_LEVEL", "INFO", {"DEBUG", "INFO", "WARNING", "ERROR"})
LOGGING = {
    "version": 1,
    "disable_existing_loggers": False,
    "formatters": {"plain": {"format": "%(asctime)s %(levelname)s %(name)s %(message)s"}},
    "filters": {"one_line_for_refusals": {"()": "dashboard.logs.OneLineForRefusals"}},
    "handlers": {"console": {"class": "logging.StreamHandler", "formatter": "plain"}},
    "root": {"handlers": ["console"], "level": LOG_LEVEL},
    "loggers": {
        "django": {"level": "INFO" if LOG_LEVEL == "DEBUG" else LOG_LEVEL},
        # A 403 or 404 is a line, not a traceback.
        "django.request": {"filters": ["one_line_for_refusals"]},
        # One line per task is noise at 5 frames a second; failures are still logged.
        "celery.app.trace": {"level": "DEBUG" if LOG_LEVEL == "DEBUG" else "WARNING"},
        # Every sign-in would be a line; lockouts are warnings and still logged.
        "axes": {"level": "DEBUG" if LOG_LEVEL == "DEBUG" else "WARNING"},
    },
}
